"""Evaluation on files: estimated markers against a marker-based recording (ALGORITHMS.md §5), and the
camera-subset study (paper §IV-G)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from anatomocap.core.errors import InvalidTrajectories
from anatomocap.core.evaluation.report import TrialReport, trial_report
from anatomocap.core.joint_centres import JointCentreConfig
from anatomocap.core.reconstruction import subset_triangulator
from anatomocap.core.timing import resample
from anatomocap.core.trajectories import Trajectories
from anatomocap.core.triangulation import DEFAULT_METHOD, StrategicConfig
from anatomocap.io.calibration import read_calibration
from anatomocap.io.detections_npz import read_detections
from anatomocap.io.markers import read_markers
from anatomocap.io.report_files import write_report_json

if TYPE_CHECKING:
    from anatomocap.core.evaluation import SubsetStudy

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
                       ground_truth_path: str | os.PathLike, *, method: str = DEFAULT_METHOD,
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
