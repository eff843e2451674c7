"""The pipeline on files: read inputs, run a core stage, write outputs — shared by the CLI and the workers.

Every stage computes everything first and writes afterwards, each file atomically, so bad input raises a
typed error (``anatomocap.core.errors``) and leaves nothing half-written.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from anatomocap.core.calibration.coverage import coverage_from_metadata, coverage_summary, uncovered_points
from anatomocap.core.errors import InvalidTrajectories
from anatomocap.core.evaluation.report import TrialReport, trial_report
from anatomocap.core.joint_centres import JointCentreConfig, joint_centres_from
from anatomocap.core.reconstruction import Reconstruction, reconstruct, subset_triangulator
from anatomocap.core.timing import resample, rig_exposure_offset_s
from anatomocap.core.trajectories import Trajectories
from anatomocap.core.triangulation import PRESETS, StrategicConfig
from anatomocap.core.vertical import to_z_up
from anatomocap.io._files import atomic_path
from anatomocap.io.calibration import read_calibration
from anatomocap.io.calibration_toml import write_calibration_toml
from anatomocap.io.detections_npz import read_detections, write_detections
from anatomocap.io.markers import read_markers, write_markers
from anatomocap.io.report_files import write_report_json
from anatomocap.io.trc import write_trc
from anatomocap.io.triangulation_npz import write_triangulation_diagnostics

if TYPE_CHECKING:
    from anatomocap.core.evaluation import SubsetStudy
    from anatomocap.core.synthetic.scene import Scene

#: The procedural subject's source name on the command line and in reports.
PROCEDURAL = "procedural"


def _method_description(reconstruction: Reconstruction, method: str) -> dict:
    return {"name": method, "triangulation": method, "cameras": list(reconstruction.camera_names),
            "detector": reconstruction.markers.metadata.get("detector")}


def triangulate_files(calibration_path: str | os.PathLike, detections_path: str | os.PathLike,
                      output_path: str | os.PathLike, *, method: str = "strategic",
                      config: StrategicConfig | None = None, report_path: str | os.PathLike | None = None,
                      diagnostics_path: str | os.PathLike | None = None, y_up: bool = False,
                      progress=None) -> tuple[Reconstruction, TrialReport]:
    """Triangulate a detections file with a calibration file and write the markers (TRC, C3D or CSV).

    Args:
        calibration_path: ``.toml`` (Pose2Sim/anipose) or ``.qca.txt``.
        detections_path: detections ``.npz`` (DESIGN.md contract); every keypoint is triangulated.
        output_path: markers file, mm in the calibration's world frame (``y_up`` for OpenSim's axes, TRC only).
        report_path: optional JSON report of the triangulation quality (ray counts, maxRayDistance, gaps).
        diagnostics_path: optional ``.npz`` of per-point cameras used, ray counts, maxRayDistance and the
            ``uncovered`` flags.

    The calibration file's ``[metadata]`` is used when it has them: ``time_offsets_s`` (the cameras' fitted
    exposure offsets) move the markers' time stamps to the rig's mean exposure time
    (``core.timing.rig_exposure_offset_s``); ``image_coverage`` flags, per point, the rays through image cells
    the calibration points did not cover (``core.calibration.coverage``: the report's
    ``calibration_coverage``, the diagnostics' ``uncovered`` (F, K)).

    Raises:
        InvalidCalibration, InvalidDetections, InvalidConfig, InvalidTrajectories: nothing is written then.
    """
    from anatomocap.io.calibration_report import calibration_metadata

    config = config or PRESETS["paper"]
    rig = read_calibration(calibration_path)
    metadata = calibration_metadata(calibration_path)
    coverages = {c.camera: c for c in coverage_from_metadata(rig, metadata)}
    detections = read_detections(detections_path)
    reconstruction = reconstruct(rig, detections, method, config, progress)
    reconstruction = replace(reconstruction, markers=exposure_timed(
        reconstruction.markers, metadata.get("time_offsets_s"), reconstruction.camera_names))
    result = reconstruction.result
    report = trial_report(reconstruction.markers, method=_method_description(reconstruction, method),
                          config=config.to_dict(), ray_count=result.ray_count,
                          max_ray_distance_m=result.max_ray_distance_m)
    uncovered = None
    if coverages:
        keypoints = np.stack([detections.keypoints[detections.camera_names.index(name)]
                              for name in reconstruction.camera_names])
        uncovered = uncovered_points(coverages, reconstruction.camera_names, keypoints, result.camera_mask)
        report = replace(report, calibration_coverage=coverage_summary(
            uncovered, reconstruction.markers.points, reconstruction.markers.names))
    write_markers(reconstruction.markers, output_path, y_up=y_up, ray_count=result.ray_count,
                  max_ray_distance_m=result.max_ray_distance_m)
    if diagnostics_path is not None:
        write_triangulation_diagnostics(result, reconstruction.camera_names, reconstruction.markers.names,
                                        diagnostics_path, uncovered=uncovered)
    if report_path is not None:
        write_report_json(report, report_path)
    return reconstruction, report


def exposure_timed(markers: Trajectories, time_offsets_s: dict | None,
                   camera_names: tuple[str, ...]) -> Trajectories:
    """Triangulated markers with their time stamps at the rig's mean exposure time: the nominal time plus
    ``core.timing.rig_exposure_offset_s`` of the calibration's per-camera offsets, recorded as the metadata's
    ``exposure_offset_s`` (the markers unchanged without offsets)."""
    offset_s = rig_exposure_offset_s(time_offsets_s or {}, camera_names)
    if offset_s == 0.0:
        return markers
    return Trajectories(markers.points, markers.names, markers.frame_rate, markers.time_s + offset_s,
                        {**markers.metadata, "exposure_offset_s": offset_s})


def joint_centres_files(markers_path: str | os.PathLike, output_path: str | os.PathLike, *,
                        config: JointCentreConfig | None = None, y_up: bool = False) -> Trajectories:
    """Compute the 12 joint centres (ALGORITHMS.md §4) from a markers file and write them: from the RRIS40
    landmarks when the file has them, otherwise the triangulated wild joint keypoints (a MediaPipe trial)."""
    markers = read_markers(markers_path)
    centres = joint_centres_from(markers, config or JointCentreConfig())
    write_markers(centres, output_path, y_up=y_up)
    return centres


def align_ground_truth(estimate: Trajectories, ground_truth: Trajectories, time_offset_s: float = 0.0) -> Trajectories:
    """Ground truth at the estimate's frames: mocap interpolated to each frame's time plus ``time_offset_s``.

    The offset is the video frame's trigger delay plus half its exposure (paper §III-B.1). Ground truth that is
    already on the estimate's frames (same count and times, offset 0) is taken as it is.
    """
    times = estimate.time_s + float(time_offset_s)
    if (time_offset_s == 0 and ground_truth.n_frames == estimate.n_frames
            and np.allclose(ground_truth.time_s, estimate.time_s, atol=1e-6)):
        return ground_truth
    aligned = resample(ground_truth, times, frame_rate=estimate.frame_rate)
    if not np.isfinite(aligned.points).any():
        raise InvalidTrajectories(
            f"the ground truth ({ground_truth.time_s[0]:.3f}–{ground_truth.time_s[-1]:.3f} s) does not overlap "
            f"the estimate's frames ({times[0]:.3f}–{times[-1]:.3f} s)")
    return Trajectories(aligned.points, aligned.names, estimate.frame_rate, estimate.time_s,
                        dict(ground_truth.metadata))


def evaluate_files(estimate_path: str | os.PathLike, ground_truth_path: str | os.PathLike, *,
                   report_path: str | os.PathLike | None = None, plots_dir: str | os.PathLike | None = None,
                   marker_set: str = "auto", time_offset_s: float = 0.0,
                   joint_centre_config: JointCentreConfig | None = None) -> TrialReport:
    """Compare estimated markers with a marker-based recording (ALGORITHMS.md §5) and write the report."""
    from anatomocap.io.ground_truth import read_ground_truth
    from anatomocap.io.report_files import write_report_plots

    estimate = read_markers(estimate_path)
    ground_truth = align_ground_truth(estimate, read_ground_truth(ground_truth_path, marker_set), time_offset_s)
    method = {"name": estimate.metadata.get("method", Path(estimate_path).stem), "estimate": Path(estimate_path).name}
    report = trial_report(estimate, ground_truth, method=method,
                          config={"time_offset_s": time_offset_s, "marker_set": marker_set},
                          joint_centre_config=joint_centre_config or JointCentreConfig())
    if report_path is not None:
        write_report_json(report, report_path)
    if plots_dir is not None:
        write_report_plots(report, plots_dir)
    return report


def subset_study_files(calibration_path: str | os.PathLike, detections_path: str | os.PathLike,
                       ground_truth_path: str | os.PathLike, *, method: str = "strategic",
                       config: StrategicConfig | None = None, marker_set: str = "auto",
                       time_offset_s: float = 0.0, min_cameras: int = 2, progress=None) -> SubsetStudy:
    """The camera-subset study (paper §IV-G): every combination of ≥ ``min_cameras`` cameras, re-triangulated."""
    from anatomocap.core.evaluation import camera_subset_study
    from anatomocap.io.ground_truth import read_ground_truth

    rig = read_calibration(calibration_path)
    detections = read_detections(detections_path).for_rig(rig)
    frames = Trajectories(np.zeros((detections.n_frames, 0, 3)), (), detections.frame_rate)
    ground_truth = align_ground_truth(frames, read_ground_truth(ground_truth_path, marker_set), time_offset_s)
    return camera_subset_study(subset_triangulator(rig, detections, method, config), ground_truth, rig.names,
                               detections.keypoint_names, min_cameras=min_cameras, progress=progress)


def source_trajectories(source: str | os.PathLike, *, n_frames: int = 720, seed: int = 0) -> Trajectories:
    """Ground truth for a simulated scene: a marker-based recording, or ``"procedural"`` (the built-in subject).

    A recording is turned Z-up first (``core.vertical.to_z_up``; Y-up files such as OpenSim TRCs are rotated), since
    the virtual rig stands on the XY floor.
    """
    from anatomocap.core.synthetic.procedural import procedural_walk
    from anatomocap.io.ground_truth import read_ground_truth

    if str(source) == PROCEDURAL:
        return procedural_walk(n_frames, frame_rate=200.0, rng=np.random.default_rng(seed))
    return to_z_up(read_ground_truth(source))[0]


def simulate_scene_from(source: str | os.PathLike, *, n_cameras: int = 8, seed: int = 0,
                        corruption: str = "default", frame_rate: float = 50.0) -> Scene:
    """A simulated benchmark scene (labelled simulated): ground truth projected into a ring rig and corrupted."""
    from anatomocap.core.synthetic.corruption import CorruptionModel
    from anatomocap.core.synthetic.rig import fit_ring_rig
    from anatomocap.core.synthetic.scene import simulate_scene

    truth = source_trajectories(source, seed=seed)
    rig = fit_ring_rig(truth.points, n_cameras=n_cameras)
    return simulate_scene(truth, rig, CorruptionModel.preset(corruption), np.random.default_rng(seed),
                          frame_rate=frame_rate)


@dataclass(frozen=True)
class SceneFiles:
    """Where ``write_scene`` put a simulated scene."""

    calibration: Path
    detections: Path
    ground_truth: Path
    description: Path


def write_scene(scene: Scene, folder: str | os.PathLike, description: dict) -> SceneFiles:
    """Write a scene: ``calibration.toml``, ``detections.npz``, ``ground_truth.trc`` (on the video frames, times
    k / frame rate like the triangulated markers), and ``scene.json`` (how it was made, ``simulated: true``, and
    ``evaluate_time_offset_s``: the recording's time of frame 0's mid-exposure)."""
    folder = Path(folder)
    files = SceneFiles(folder / "calibration.toml", folder / "detections.npz", folder / "ground_truth.trc",
                       folder / "scene.json")
    truth = scene.ground_truth
    frame_truth = Trajectories(truth.points, truth.names, truth.frame_rate,
                               np.arange(truth.n_frames) / truth.frame_rate, dict(truth.metadata))
    write_calibration_toml(scene.rig, files.calibration, metadata={"simulated": True})
    write_detections(scene.detections, files.detections)
    write_trc(frame_truth, files.ground_truth)
    timing = {"evaluate_time_offset_s": float(truth.time_s[0]),
              "note": "ground_truth.trc is on the video frames; to evaluate against the original recording, "
                      "pass evaluate --time-offset-s evaluate_time_offset_s (the recording's time of frame 0's "
                      "mid-exposure)"}
    with atomic_path(files.description) as tmp:
        tmp.write_text(json.dumps({"simulated": True, **description, **timing}, indent=2), encoding="utf-8")
    return files

