"""The report of one trial: method, configuration, errors, joint-centre errors, subset study, quality figures.

:func:`trial_report` assembles a :class:`TrialReport` from arrays and results; ``TrialReport.to_dict()`` is
its JSON-ready form (distances in millimetres, ``None`` for undefined values). Writing it to files is the job
of ``anatomocap.io.report_files``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from anatomocap.core.errors import InvalidTrajectories
from anatomocap.core.evaluation.errors import DEFAULT_THRESHOLDS_M, ErrorReport, evaluate, json_number
from anatomocap.core.evaluation.subsets import SubsetStudy
from anatomocap.core.joint_centres import (
    JOINT_CENTRE_NAMES,
    JointCentreConfig,
    joint_centre_rules,
    joint_centres,
)
from anatomocap.core.trajectories import Trajectories

REPORT_FORMAT = "anatomocap-trial-report"
REPORT_VERSION = 1


@dataclass(frozen=True)
class MarkerQuality:
    """Triangulation quality of one marker (or of all markers pooled).

    Attributes:
        n_samples: frames (per marker) or frames × markers (pooled).
        reconstructed: samples with at least one ray (ray count > 0).
        mean_ray_count: mean ray count over reconstructed samples (NaN if none).
        mean_max_ray_distance_m, p95_max_ray_distance_m: mean and 95th percentile (numpy's linear
            interpolation) of maxRayDistance over reconstructed samples where it is finite, metres.
        gap_count: maximal runs of consecutive frames without reconstruction, including runs at the start and
            the end of the trial (pooled: summed over markers).
        longest_gap_frames: length of the longest such run, frames (pooled: the longest of any marker).
    """

    n_samples: int
    reconstructed: int
    mean_ray_count: float
    mean_max_ray_distance_m: float
    p95_max_ray_distance_m: float
    gap_count: int
    longest_gap_frames: int

    def to_dict(self) -> dict:
        return {
            "n_samples": int(self.n_samples),
            "reconstructed": int(self.reconstructed),
            "mean_ray_count": json_number(self.mean_ray_count),
            "mean_max_ray_distance_mm": json_number(self.mean_max_ray_distance_m * 1000.0),
            "p95_max_ray_distance_mm": json_number(self.p95_max_ray_distance_m * 1000.0),
            "gap_count": int(self.gap_count),
            "longest_gap_frames": int(self.longest_gap_frames),
        }


@dataclass(frozen=True, eq=False)
class TriangulationQuality:
    """Quality figures from triangulation diagnostics, per marker and pooled."""

    per_marker: dict[str, MarkerQuality]
    overall: MarkerQuality

    def to_dict(self) -> dict:
        return {"overall": self.overall.to_dict(),
                "per_marker": {name: q.to_dict() for name, q in self.per_marker.items()}}


def gap_lengths(reconstructed: np.ndarray) -> np.ndarray:
    """Lengths (frames) of the maximal runs of False in a (F,) boolean array, in time order.

    >>> gap_lengths(np.array([False, True, True, False, False, True, False])).tolist()
    [1, 2, 1]
    """
    missing = np.concatenate([[False], ~np.asarray(reconstructed, dtype=bool), [False]]).astype(np.int8)
    edges = np.diff(missing)
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


def _quality(ray_count: np.ndarray, max_ray_distance_m: np.ndarray, gaps: list[np.ndarray]) -> MarkerQuality:
    reconstructed = ray_count > 0
    distances = max_ray_distance_m[reconstructed & np.isfinite(max_ray_distance_m)]
    all_gaps = np.concatenate(gaps) if gaps else np.zeros(0, dtype=int)
    nan = float("nan")
    return MarkerQuality(
        n_samples=int(ray_count.size),
        reconstructed=int(reconstructed.sum()),
        mean_ray_count=float(ray_count[reconstructed].mean()) if reconstructed.any() else nan,
        mean_max_ray_distance_m=float(distances.mean()) if distances.size else nan,
        p95_max_ray_distance_m=float(np.percentile(distances, 95)) if distances.size else nan,
        gap_count=int(all_gaps.size),
        longest_gap_frames=int(all_gaps.max()) if all_gaps.size else 0,
    )


def triangulation_quality(ray_count: np.ndarray, max_ray_distance_m: np.ndarray,
                          names: Sequence[str]) -> TriangulationQuality:
    """Per-marker and pooled quality figures (see :class:`MarkerQuality`).

    Args:
        ray_count: (F, K) rays used per frame and marker; 0 (or NaN) where not reconstructed.
        max_ray_distance_m: (F, K) maxRayDistance of the chosen rays, metres; NaN where not reconstructed.
        names: (K,) marker names.

    Raises:
        InvalidTrajectories: shapes that do not match each other or ``names``.
    """
    ray_count = np.nan_to_num(np.asarray(ray_count, dtype=np.float64), nan=0.0)
    max_ray_distance_m = np.asarray(max_ray_distance_m, dtype=np.float64)
    names = tuple(names)
    if ray_count.ndim != 2 or ray_count.shape != max_ray_distance_m.shape or ray_count.shape[1] != len(names):
        raise InvalidTrajectories(
            f"ray_count {ray_count.shape} and max_ray_distance_m {max_ray_distance_m.shape} must both be "
            f"(frames, {len(names)} markers)", ray_count=list(ray_count.shape),
            max_ray_distance=list(max_ray_distance_m.shape), markers=len(names))
    gaps = [gap_lengths(ray_count[:, k] > 0) for k in range(len(names))]
    per_marker = {name: _quality(ray_count[:, k], max_ray_distance_m[:, k], [gaps[k]])
                  for k, name in enumerate(names)}
    return TriangulationQuality(per_marker, _quality(ray_count, max_ray_distance_m, gaps))


@dataclass(frozen=True, eq=False)
class JointCentreErrors:
    """Errors of the 12 joint centres computed from estimate and ground truth with the same rules."""

    config: JointCentreConfig
    errors: ErrorReport

    def to_dict(self) -> dict:
        return {"config": self.config.to_dict(), "rules": joint_centre_rules(self.config),
                **self.errors.to_dict()}


@dataclass(frozen=True, eq=False)
class TrialReport:
    """Everything reported about one processed trial.

    Attributes:
        method: what produced the estimate (name, detector, triangulation strategy, ...), JSON-ready.
        config: the configuration used, JSON-ready.
        simulated: True when any input says ``metadata["simulated"]`` (e.g. detections simulated from
            mocap): the figures then describe a simulation, not a real recording.
        n_frames, frame_rate: the estimate's frame count and rate (frames per second).
        markers: marker errors against ground truth (per marker, overall, accuracy profile and AUC), or None
            without ground truth.
        joint_centres: joint-centre errors, or None.
        subset_study: camera-subset study, or None.
        quality: triangulation quality figures, or None.
        notes: remarks on what was left out and why.
        calibration_coverage: which triangulated points rely on image regions the calibration points did not
            cover (``core.calibration.coverage.coverage_summary``), or None when the calibration records no
            image coverage.
        marker_set: what the markers are (``{"kind": "anatomical" | "augmented" | "wild", "detector",
            "augmenter", "reason", "sources"}``, ``services/stages/augment.marker_set``), or None.
    """

    method: dict
    config: dict
    simulated: bool
    n_frames: int
    frame_rate: float
    markers: ErrorReport | None = None
    joint_centres: JointCentreErrors | None = None
    subset_study: SubsetStudy | None = None
    quality: TriangulationQuality | None = None
    notes: tuple[str, ...] = ()
    calibration_coverage: dict | None = None
    marker_set: dict | None = None

    def to_dict(self) -> dict:
        """JSON-ready dict: distances in mm, ``None`` for NaN, absent parts as ``None``."""
        return {
            "format": REPORT_FORMAT,
            "version": REPORT_VERSION,
            "units": {"distance": "mm", "frame_rate": "Hz", "gap": "frames"},
            "method": dict(self.method),
            "config": dict(self.config),
            "simulated": bool(self.simulated),
            "n_frames": int(self.n_frames),
            "frame_rate": float(self.frame_rate),
            "markers": self.markers.to_dict() if self.markers is not None else None,
            "joint_centres": self.joint_centres.to_dict() if self.joint_centres is not None else None,
            "subset_study": self.subset_study.to_dict() if self.subset_study is not None else None,
            "triangulation_quality": self.quality.to_dict() if self.quality is not None else None,
            "calibration_coverage": (dict(self.calibration_coverage) if self.calibration_coverage is not None
                                     else None),
            "notes": list(self.notes),
            "marker_set": self.marker_set,
        }


def trial_report(estimate: Trajectories, ground_truth: Trajectories | None = None, *,
                 method: Mapping, config: Mapping, names: Sequence[str] | None = None,
                 joint_centre_config: JointCentreConfig | None = None,
                 ray_count: np.ndarray | None = None, max_ray_distance_m: np.ndarray | None = None,
                 subset_study: SubsetStudy | None = None,
                 thresholds_m: np.ndarray = DEFAULT_THRESHOLDS_M) -> TrialReport:
    """Assemble the report of a trial.

    Args:
        estimate: (F, K, 3) estimated markers, metres.
        ground_truth: time-aligned ground truth on the same F frames, or None.
        method, config: descriptions copied into the report (must be JSON-serialisable to be written).
        names: markers to compare (default: all shared names; see :func:`evaluate`).
        joint_centre_config: when given (and with ground truth), the 12 joint centres are computed from the
            estimate and from the ground truth with these rules and compared; missing estimated joint centres
            count as failures.
        ray_count, max_ray_distance_m: (F, K) triangulation diagnostics aligned with ``estimate.names``; both
            or neither.
        subset_study: a finished camera-subset study to include.
        thresholds_m: accuracy-profile thresholds (default 0…100 mm in 1 mm steps).

    Raises:
        InvalidTrajectories: mismatched frames or diagnostics, no shared marker, only one diagnostic given.
        UnknownMarkers: an explicitly named marker is absent.
    """
    if (ray_count is None) != (max_ray_distance_m is None):
        raise InvalidTrajectories("give both ray_count and max_ray_distance_m, or neither")
    inputs = [estimate] if ground_truth is None else [estimate, ground_truth]
    simulated = any(bool(t.metadata.get("simulated", False)) for t in inputs)
    notes = []
    markers = jc_errors = None
    if ground_truth is not None:
        markers = evaluate(estimate, ground_truth, names, thresholds_m)
        if joint_centre_config is not None:
            estimated = joint_centres(estimate, joint_centre_config)
            reference = joint_centres(ground_truth, joint_centre_config)
            jc_errors = JointCentreErrors(joint_centre_config,
                                          evaluate(estimated, reference, JOINT_CENTRE_NAMES, thresholds_m))
    elif joint_centre_config is not None:
        notes.append("joint-centre errors not computed: no ground truth")
    quality = None
    if ray_count is not None:
        ray_count = np.asarray(ray_count)
        if ray_count.shape[:1] != (estimate.n_frames,):
            raise InvalidTrajectories(f"diagnostics have shape {ray_count.shape}, estimate has "
                                      f"{estimate.n_frames} frames", shape=list(ray_count.shape),
                                      frames=estimate.n_frames)
        quality = triangulation_quality(ray_count, max_ray_distance_m, estimate.names)
    return TrialReport(dict(method), dict(config), simulated, estimate.n_frames, estimate.frame_rate, markers,
                       jc_errors, subset_study, quality, tuple(notes))
