"""One trial from 2D detections to 3D virtual markers: the composition the command line and workers share."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anatomocap.core.camera import Rig
from anatomocap.core.detections import Detections
from anatomocap.core.trajectories import Trajectories
from anatomocap.core.triangulation import (
    DEFAULT_METHOD,
    PRESETS,
    StrategicConfig,
    TemporalConfig,
    TriangulationResult,
    detection_rays,
    triangulate_detections,
    triangulation_function,
)


@dataclass(frozen=True, eq=False)
class Reconstruction:
    """3D markers of a trial with the per-point diagnostics.

    Attributes:
        markers: (F, K, 3) metres in the calibration's world frame, named like the detections' keypoints,
            at the video frame times k / frame_rate; metadata records method, config and provenance.
        result: the triangulation's diagnostics, aligned with ``markers`` (bit c of the camera mask is
            ``camera_names[c]``).
        camera_names: (C,) the rig's camera order.
    """

    markers: Trajectories
    result: TriangulationResult
    camera_names: tuple[str, ...]


def reconstruct(rig: Rig, detections: Detections, method: str = DEFAULT_METHOD,
                config: StrategicConfig | None = None, progress=None,
                temporal: TemporalConfig | None = None) -> Reconstruction:
    """Triangulate every keypoint of a trial (paper §III-D; ALGORITHMS.md §3).

    Args:
        rig: the calibration.
        detections: (C, F, K, 3) keypoints; every keypoint is triangulated.
        method: ``"strategic"``, ``"weighted"`` (all cameras) or ``"temporal"`` (strategic + temporal model;
            the default, ``DEFAULT_METHOD``).
        config: parameters, default the ``paper`` preset.
        progress: ``progress(done_frames, total_frames)``.
        temporal: the temporal model's parameters (``"temporal"`` only; default ``robust-smoother``); they
            are recorded in the metadata as ``temporal``, and the filled samples as ``filled`` (see
            ``filled_runs``).

    Raises:
        InvalidDetections, InvalidConfig, InvalidCalibration: see ``triangulate_detections``.
    """
    config = config or PRESETS["paper"]
    result = triangulate_detections(rig, detections, method, config, progress, temporal)
    metadata = {
        "method": method,
        "config": config.to_dict(),
        "source": "triangulation",
        "simulated": bool(detections.metadata.get("simulated", False)),
        "detector": detections.metadata.get("detector"),
        "cameras": list(rig.names),
    }
    if method == "temporal":
        metadata["temporal"] = (temporal or TemporalConfig()).to_dict()
        metadata["filled"] = filled_runs(result.filled, detections.keypoint_names)
    markers = Trajectories(result.points_world, detections.keypoint_names, detections.frame_rate,
                           metadata=metadata)
    return Reconstruction(markers, result, rig.names)


def filled_runs(filled: np.ndarray, names) -> list[dict]:
    """Runs of filled samples as ``[{"marker", "first_frame", "last_frame"}, ...]`` (0-based, inclusive).

    Args:
        filled: (F, K) bool; names: (K,) marker names.
    """
    runs = []
    for k, name in enumerate(names):
        edges = np.diff(np.concatenate([[0], filled[:, k].astype(np.int8), [0]]))
        for first, stop in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
            runs.append({"marker": name, "first_frame": int(first), "last_frame": int(stop - 1)})
    return runs


def subset_triangulator(rig: Rig, detections: Detections, method: str = DEFAULT_METHOD,
                        config: StrategicConfig | None = None):
    """A ``triangulate(camera_indices) -> points_world (F, K, 3)`` for the camera-subset study.

    The rays are computed once; each call triangulates with the rig's cameras at those indices only.

    Raises:
        InvalidConfig: an unknown method (at once, not at the first call).
    """
    config = config or PRESETS["paper"]
    run = triangulation_function(method, frame_rate=detections.frame_rate)
    centers, directions, weights = detection_rays(rig, detections)

    def triangulate(camera_indices: tuple[int, ...]) -> np.ndarray:
        index = list(camera_indices)
        return run(centers[index], directions[index], weights[index], config).points_world

    return triangulate
