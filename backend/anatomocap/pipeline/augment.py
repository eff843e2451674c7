"""The augment stage on trajectories and files, shared by the CLI, ``anatomocap process`` and the workers.

Wild keypoints (MediaPipe's, OpenPose's) in → anatomical markers from OpenCap's augmenter out, labelled
detected/augmented by model (``core.augmentation``); joint centres from the augmented markers with our
formulas (``core.joint_centres``: Bell & Brand hips from ASIS/PSIS, epicondyle and malleolus midpoints,
styloid midpoints), the augmenter's own hip centres (``RHJC_study``/``LHJC_study``) compared beside them.
The augmenter gives no sternum, xiphoid or T10, so the Rab shoulder cannot be computed: the shoulder joint
centres are the detector's triangulated shoulder keypoints, and the metadata says so.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from anatomocap.core.augmentation import AugmentedMarkers, Augmenter
from anatomocap.core.augmentation.names import OPENCAP_HIP_CENTRES
from anatomocap.core.joint_centres import JointCentreConfig, has_anatomical_inputs, joint_centres
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.markers import read_markers, write_markers
from anatomocap.io.trc import read_trc

SHOULDERS_NOTE = ("The augmenter gives no sternum, xiphoid or T10 marker, so the Rab shoulder rule cannot be "
                  "applied: RSJC/LSJC are the detector's triangulated shoulder keypoints.")


@dataclass(frozen=True, eq=False)
class AugmentationResult:
    """Augmented markers, their joint centres and the comparison of hip centres.

    Attributes:
        augmented: the augmenter's result (markers labelled detected/augmented).
        joint_centres: the 12 joint centres (F, 12, 3), metres.
        hip_comparison: {``"RHJC"``, ``"LHJC"``: {mean_mm, median_mm, p95_mm, frames}} distance between our
            Bell & Brand hip centre and the augmenter's own.
    """

    augmented: AugmentedMarkers
    joint_centres: Trajectories
    hip_comparison: dict


def is_wild(markers: Trajectories) -> bool:
    """Markers are wild keypoints (no RRIS40 landmark the joint-centre formulas use): augmentation applies."""
    return not has_anatomical_inputs(markers)


def _distance_figures(a: np.ndarray, b: np.ndarray) -> dict:
    distance_mm = 1000 * np.linalg.norm(a - b, axis=1)
    distance_mm = distance_mm[np.isfinite(distance_mm)]
    if distance_mm.size == 0:
        return {"frames": 0, "mean_mm": None, "median_mm": None, "p95_mm": None}
    return {"frames": int(distance_mm.size), "mean_mm": float(distance_mm.mean()),
            "median_mm": float(np.median(distance_mm)), "p95_mm": float(np.percentile(distance_mm, 95))}


def augmented_joint_centres(markers: Trajectories, config: JointCentreConfig | None = None
                            ) -> tuple[Trajectories, dict]:
    """Our 12 joint centres from augmented markers, and our hips against the augmenter's own.

    Args:
        markers: detected and augmented markers (``AugmentedMarkers.markers``; their metadata's
            ``marker_sources`` names the augmenter), metres.
        config: the joint-centre rules.

    Returns:
        (joint centres (F, 12, 3) metres, hip comparison {name: figures}); the joint centres' metadata
        ``joint_centres`` adds ``source: "augmented-markers"``, the augmenter, the shoulder note and the
        comparison.
    """
    centres = joint_centres(markers, config or JointCentreConfig())
    points = centres.points.copy()
    for name, keypoint in (("RSJC", "right_shoulder"), ("LSJC", "left_shoulder")):
        if keypoint in markers.names:
            points[:, centres.index(name)] = markers.marker(keypoint)
    comparison = {ours: _distance_figures(centres.marker(ours), markers.marker(theirs))
                  for theirs, ours in OPENCAP_HIP_CENTRES.items() if theirs in markers.names}
    metadata = dict(centres.metadata)
    metadata["joint_centres"] = {**metadata["joint_centres"], "source": "augmented-markers",
                                 "augmenter": markers.metadata.get("marker_sources", {}).get("augmenter"),
                                 "shoulders": SHOULDERS_NOTE, "augmenter_hip_centres": comparison}
    return Trajectories(points, centres.names, centres.frame_rate, centres.time_s, metadata), comparison


def augment_trajectories(keypoints: Trajectories, height_m: float | None, mass_kg: float | None, *,
                         augmenter: Augmenter | None = None,
                         config: JointCentreConfig | None = None) -> AugmentationResult:
    """Run the augmenter (OpenCap's v0.3 from the wheel unless given) and derive the joint centres."""
    if augmenter is None:
        from anatomocap.io.augmenter_model import load_opencap_lstm

        augmenter = load_opencap_lstm()
    augmented = augmenter.augment(keypoints, height_m, mass_kg)
    centres, comparison = augmented_joint_centres(augmented.markers, config)
    return AugmentationResult(augmented=augmented, joint_centres=centres, hip_comparison=comparison)


def augment_files(keypoints_path: str | os.PathLike, output_path: str | os.PathLike, *, height_m: float | None,
                  mass_kg: float | None, joint_centres_path: str | os.PathLike | None = None, y_up: bool = False,
                  augmenter: Augmenter | None = None) -> AugmentationResult:
    """Augment a keypoints file (TRC, C3D, CSV; metres in memory, mm in files) and write the markers.

    Args:
        keypoints_path: triangulated wild keypoints.
        output_path: markers file (TRC, C3D or CSV) holding detected and augmented markers, labelled.
        height_m, mass_kg: the subject's.
        joint_centres_path: optional file for the 12 joint centres from the augmented markers.
        y_up: the TRC input is in OpenSim's Y-up axes (``--y-up`` of triangulate); the outputs are too.

    Raises:
        UnknownMarkers, InvalidTrajectories, InvalidSubject, InvalidAugmenterModel: nothing is written then.
    """
    keypoints = read_trc(keypoints_path, y_up=True) if y_up else read_markers(keypoints_path)
    result = augment_trajectories(keypoints, height_m, mass_kg, augmenter=augmenter)
    write_markers(result.augmented.markers, output_path, y_up=y_up)
    if joint_centres_path is not None:
        write_markers(result.joint_centres, joint_centres_path, y_up=y_up)
    return result
