"""Triangulation of 2D detections into 3D markers (paper §III-D/E; ALGORITHMS.md §2–3).

- ``triangulate_rays``: weighted ray-distance triangulation of batches of rays (eq. 2).
- ``triangulate_strategic``: the paper's strategic triangulation over a trial (compiled).
- ``triangulate_all_cameras``: eq. 2 with every camera that saw the marker (the "weighted" method).
- ``temporal.triangulate_temporal``: strategic triangulation, then gated re-triangulation and a robust smoother
  over time (beyond the paper; docs/temporal-model.md).
- ``triangulate_detections``: any method from a calibrated ``Rig`` and ``Detections``.
- ``reference.triangulate_strategic_reference``: the literal, slow implementation used as the oracle.
"""

from __future__ import annotations

import functools

import numpy as np

from anatomocap.core.camera import Rig
from anatomocap.core.detections import Detections
from anatomocap.core.errors import InvalidConfig
from anatomocap.core.triangulation.config import MAX_STRATEGIC_CAMERAS, PRESETS, StrategicConfig
from anatomocap.core.triangulation.strategic import (
    Progress,
    TriangulationResult,
    triangulate_all_cameras,
    triangulate_strategic,
)
from anatomocap.core.triangulation.temporal import (
    TEMPORAL_PRESETS,
    TemporalConfig,
    apply_temporal_model,
    triangulate_temporal,
)
from anatomocap.core.triangulation.weighted import RELATIVE_DETERMINANT_MIN, triangulate_rays
from anatomocap.core.triangulation_methods import DEFAULT_METHOD, METHODS

__all__ = [
    "DEFAULT_METHOD",
    "MAX_STRATEGIC_CAMERAS",
    "METHODS",
    "PRESETS",
    "RELATIVE_DETERMINANT_MIN",
    "StrategicConfig",
    "TEMPORAL_PRESETS",
    "TemporalConfig",
    "TriangulationResult",
    "apply_temporal_model",
    "detection_rays",
    "triangulate_all_cameras",
    "triangulate_detections",
    "triangulate_rays",
    "triangulate_strategic",
    "triangulate_temporal",
    "triangulation_function",
]


def detection_rays(rig: Rig, detections: Detections) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rays of detections through a rig, cameras in the rig's order.

    Returns:
        ``(centers_world (C, 3), directions_world (C, F, K, 3), weights (C, F, K))`` with C = ``len(rig)``;
        a camera of the rig without detections, and every undetected keypoint (NaN x/y), has NaN directions
        and weight 0. The weights are the confidences.

    Raises:
        InvalidDetections: detections of a camera the rig lacks, or fewer than two shared cameras.
    """
    ordered = detections.for_rig(rig)
    n_frames, n_keypoints = ordered.keypoints.shape[1:3]
    directions = np.full((len(rig), n_frames, n_keypoints, 3), np.nan)
    weights = np.zeros((len(rig), n_frames, n_keypoints))
    for camera, keypoints in zip(ordered.camera_names, ordered.keypoints, strict=True):
        c = rig.names.index(camera)
        xy = keypoints[..., :2]
        directions[c] = rig[camera].rays(xy.reshape(-1, 2)).reshape(n_frames, n_keypoints, 3)
        weights[c] = np.where(np.isfinite(xy).all(axis=-1), keypoints[..., 2], 0.0)
    return rig.centers_world, directions, weights


def triangulation_function(method: str, *, frame_rate: float | None = None,
                           temporal: TemporalConfig | None = None):
    """The trial-level triangulation of ``method``: ``run(centers, directions, weights, config, progress)``.

    ``triangulate_strategic``, ``triangulate_all_cameras``, or ``triangulate_temporal`` bound to the trial's
    ``frame_rate`` (required for it) and ``temporal`` parameters (default: the ``robust-smoother`` preset).

    Raises:
        InvalidConfig: an unknown method, or ``"temporal"`` without a frame rate.
    """
    if method not in METHODS:
        raise InvalidConfig(f"unknown triangulation method {method!r}; use one of {list(METHODS)}",
                            field="method", value=method, allowed=list(METHODS))
    if method == "temporal":
        if frame_rate is None:
            raise InvalidConfig("the temporal method needs the trial's frame rate", field="frame_rate")
        return functools.partial(triangulate_temporal, frame_rate=frame_rate, temporal=temporal)
    return triangulate_strategic if method == "strategic" else triangulate_all_cameras


def triangulate_detections(rig: Rig, detections: Detections, method: str = DEFAULT_METHOD,
                           config: StrategicConfig | None = None,
                           progress: Progress | None = None,
                           temporal: TemporalConfig | None = None) -> TriangulationResult:
    """Triangulate every keypoint of ``detections`` (select the markers first with ``select_keypoints``).

    Args:
        rig: the trial's calibration; bit c of ``camera_mask`` is ``rig.cameras[c]``.
        detections: 2D keypoints with confidences (the weights), any camera order.
        method: ``"strategic"`` (paper §III-D), ``"weighted"`` (all cameras, no acceptance limit) or
            ``"temporal"`` (strategic, then the temporal model at the detections' frame rate; the default,
            :data:`DEFAULT_METHOD`).
        config: parameters (default: the ``paper`` preset).
        progress: ``progress(done_frames, total_frames)`` after each chunk of frames.
        temporal: the temporal model's parameters (``"temporal"`` only; default ``robust-smoother``).

    Returns:
        ``TriangulationResult`` (F, K) in the order of ``detections.keypoint_names``.

    Raises:
        InvalidConfig: an unknown method.
        InvalidDetections: detections that do not match the rig.
        InvalidCalibration: a rig too large for the method.
    """
    run = triangulation_function(method, frame_rate=detections.frame_rate, temporal=temporal)
    centers, directions, weights = detection_rays(rig, detections)
    return run(centers, directions, weights, config, progress)
