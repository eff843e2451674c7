"""A temporal model over strategic triangulation: gated re-triangulation and a robust smoother.

Beyond the paper (ALGORITHMS.md §3 solves each frame on its own); the method, its parameters and the scenes
they were chosen on are in ``docs/temporal-model.md``. Per marker (anatomical or wild keypoint alike):

1. the strategic track (paper §III-D, ``triangulate_strategic``) is cut into segments at gaps longer than
   ``max_gap_s``; each segment of at least ``MIN_SEGMENT_SAMPLES`` estimates is smoothed by a robust
   Whittaker smoother (penalised least squares on third differences, Huber-weighted by iterated reweighting)
   with the cut-off ``gate_cutoff_hz``: the *prediction*;
2. every ray of the frame whose angular distance from the prediction (perpendicular distance / range) is
   below ``gate_rad`` is an inlier; the inliers are triangulated with eq. 2, weighted by confidence² /
   range² (angular detector noise that grows as confidence falls). With fewer than two inliers (or a
   singular set) the strategic estimate is kept;
3. the re-triangulated track is cut at long gaps again and smoothed by the same robust smoother with the
   cut-off ``cutoff_hz``: the output. Frames of a segment without any estimate (a gap of at most
   ``max_gap_s``) get the smoother's value and are *filled*: no rays, ``filled`` True. Nothing is made up
   across longer gaps or beyond a segment's ends.

The smoother solves ``(W + λ DᵀD) x = W y`` per axis (D the third-difference matrix, a banded system) and
λ follows from the cut-off: the smoother's gain ``1 / (1 + λ (2 sin(π f / f_s))⁶)`` is ½ at f = cut-off
(Eilers 2003, "A perfect smoother", Anal. Chem. 75:3631). Long trials: the strategic stage runs in its chunks
(``StrategicConfig.chunk_frames``); the temporal stages are compiled loops over frames and markers that hold
nothing larger than the result (F × K) plus one segment's banded system, so their memory grows with the
trial as the result does, never with the rays (C × F × K).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from anatomocap.core.config import CheckedConfig, integer, number
from anatomocap.core.errors import InvalidConfig
from anatomocap.core.triangulation.config import MAX_STRATEGIC_CAMERAS, StrategicConfig
from anatomocap.core.triangulation.strategic import (
    Progress,
    TriangulationResult,
    check_rays,
    compiled_kernels,
    triangulate_strategic,
)

#: Order of the differences the smoother penalises (3: the jerk of a minimum-jerk movement).
PENALTY_ORDER = 3
#: A segment with fewer estimates than this is left as it is (the smoother needs at least order + 1).
MIN_SEGMENT_SAMPLES = PENALTY_ORDER + 1


@dataclass(frozen=True)
class TemporalConfig(CheckedConfig, what="temporal model", key="temporal"):
    """Parameters of the temporal model (``docs/temporal-model.md`` says how each was chosen).

    Attributes:
        gate_cutoff_hz: cut-off of the smoother that predicts each frame's point for ray gating, Hz; > 0.
        cutoff_hz: cut-off of the output smoother, Hz; > 0 (below the Nyquist frequency of the trial).
        gate_rad: a ray is an inlier when its perpendicular distance from the prediction divided by its
            range is below this, radians (0.01 ≈ 15 px at f = 1500 px); > 0.
        huber_m: the Huber threshold of both smoothers: residuals beyond it weigh δ/r, metres; > 0.
        huber_iterations: reweighting passes of each smoother; ≥ 1 (1: plain least squares).
        max_gap_s: longest run of frames without an estimate that is bridged (and flagged filled), seconds;
            ≥ 0 (0: never fill). Longer gaps split a trajectory into independently smoothed segments.

    Raises:
        InvalidConfig: a value outside its range, naming the field.
    """

    gate_cutoff_hz: float = number(5.5, above=0)
    cutoff_hz: float = number(7.0, above=0)
    gate_rad: float = number(0.01, above=0)
    huber_m: float = number(0.01, above=0)
    huber_iterations: int = integer(3, at_least=1)
    max_gap_s: float = number(0.1, at_least=0)


TEMPORAL_PRESETS: dict[str, TemporalConfig] = {"robust-smoother": TemporalConfig()}


def smoothing_lambda(cutoff_hz: float, frame_rate: float) -> float:
    """λ of the third-difference Whittaker smoother whose gain is ½ at ``cutoff_hz``.

    Raises:
        InvalidConfig: a cut-off at or above the Nyquist frequency.
    """
    if not cutoff_hz < frame_rate / 2:
        raise InvalidConfig(f"temporal model: a cut-off of {cutoff_hz} Hz is not below the Nyquist frequency "
                            f"({frame_rate / 2} Hz) of the trial", field="cutoff_hz", value=cutoff_hz)
    return (2.0 * math.sin(math.pi * cutoff_hz / frame_rate)) ** (-2 * PENALTY_ORDER)


def _penalty_band(n: int, lam: float) -> np.ndarray:
    """λ DᵀD in ``solveh_banded``'s upper form, (order + 1, n)."""
    coefficients = np.diff(np.eye(PENALTY_ORDER + 1), PENALTY_ORDER, axis=0)[0]
    band = np.zeros((PENALTY_ORDER + 1, n))
    for a in range(PENALTY_ORDER + 1):
        for b in range(a, PENALTY_ORDER + 1):
            band[PENALTY_ORDER - (b - a), b: n - PENALTY_ORDER + b] += lam * coefficients[a] * coefficients[b]
    return band


def robust_smooth(points: np.ndarray, lam: float, huber_m: float, iterations: int) -> np.ndarray:
    """Huber-robust Whittaker smoothing of one segment of a 3D track.

    Args:
        points: (N, 3) metres, NaN where there is no estimate (weight 0: the smoother bridges it); at least
            ``MIN_SEGMENT_SAMPLES`` estimates.
        lam: the penalty weight (``smoothing_lambda``).
        huber_m: residual norm beyond which a sample's weight is ``huber_m / residual``, metres.
        iterations: reweighting passes.

    Returns:
        (N, 3) the smoothed track, finite everywhere.

    Raises:
        ValueError: fewer than ``MIN_SEGMENT_SAMPLES`` estimates (the system is singular).
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    known = np.isfinite(points).all(axis=1)
    smoothed = np.empty_like(points)
    if known.sum() < MIN_SEGMENT_SAMPLES or not compiled_kernels().robust_smooth_kernel(
            points, known, _penalty_band(points.shape[0], lam), huber_m, iterations, smoothed):
        raise ValueError(f"a segment needs at least {MIN_SEGMENT_SAMPLES} estimates to be smoothed")
    return smoothed


def segments(known: np.ndarray, max_gap_frames: int) -> list[tuple[int, int]]:
    """Maximal frame ranges [start, stop) of a track that hold no gap longer than ``max_gap_frames``.

    Args:
        known: (F,) True where the track has an estimate.

    Returns:
        Ranges that start and end on an estimate, in time order (empty when there is none).
    """
    frames = np.flatnonzero(known)
    if frames.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(frames) > max_gap_frames + 1)
    starts = np.concatenate([[frames[0]], frames[breaks + 1]])
    stops = np.concatenate([frames[breaks], [frames[-1]]]) + 1
    return [(int(a), int(b)) for a, b in zip(starts, stops, strict=True)]


def smooth_tracks(points: np.ndarray, lam: float, config: TemporalConfig, max_gap_frames: int) -> np.ndarray:
    """Robust smoothing of every marker's track, segment by segment (see the module docstring).

    Args:
        points: (F, K, 3) metres, NaN where there is no estimate.

    Returns:
        (F, K, 3): smoothed segments, bridged gaps of at most ``max_gap_frames``; NaN across longer gaps and
        outside the segments; segments with fewer than ``MIN_SEGMENT_SAMPLES`` estimates as they were.
    """
    out = np.full_like(points, np.nan)
    known = np.isfinite(points).all(axis=2)
    for k in range(points.shape[1]):
        for start, stop in segments(known[:, k], max_gap_frames):
            if known[start:stop, k].sum() < MIN_SEGMENT_SAMPLES:
                out[start:stop, k] = points[start:stop, k]
            else:
                out[start:stop, k] = robust_smooth(points[start:stop, k], lam, config.huber_m,
                                                   config.huber_iterations)
    return out


def triangulate_temporal(centers_world: np.ndarray, directions_world: np.ndarray, weights: np.ndarray,
                         config: StrategicConfig | None = None, progress: Progress | None = None, *,
                         frame_rate: float, temporal: TemporalConfig | None = None) -> TriangulationResult:
    """Strategic triangulation followed by the temporal model (module docstring; docs/temporal-model.md).

    Args:
        centers_world, directions_world, weights: the trial's rays, as for ``triangulate_strategic``.
        config: the strategic stage's parameters (default: the ``paper`` preset).
        progress: ``progress(done_frames, total_frames)``, reported by the strategic stage.
        frame_rate: frames per second of the trial (the cut-offs are in Hz).
        temporal: the temporal model's parameters (default: the ``robust-smoother`` preset).

    Returns:
        See ``apply_temporal_model``.

    Raises:
        ValueError, InvalidCalibration: as ``triangulate_strategic``.
        InvalidConfig: a cut-off not below the Nyquist frequency, or a non-positive frame rate.
    """
    temporal = TemporalConfig() if temporal is None else temporal
    _lambdas(temporal, frame_rate)
    strategic = triangulate_strategic(centers_world, directions_world, weights, config, progress)
    return apply_temporal_model(centers_world, directions_world, weights, strategic, frame_rate=frame_rate,
                                temporal=temporal)


def _lambdas(temporal: TemporalConfig, frame_rate: float) -> tuple[float, float]:
    if not (math.isfinite(frame_rate) and frame_rate > 0):
        raise InvalidConfig(f"temporal model: the frame rate must be > 0, got {frame_rate}", field="frame_rate",
                            value=frame_rate)
    return smoothing_lambda(temporal.gate_cutoff_hz, frame_rate), smoothing_lambda(temporal.cutoff_hz, frame_rate)


def apply_temporal_model(centers_world: np.ndarray, directions_world: np.ndarray, weights: np.ndarray,
                         strategic: TriangulationResult, *, frame_rate: float,
                         temporal: TemporalConfig | None = None) -> TriangulationResult:
    """Steps 2–6 of the module docstring on a strategic result of the same rays.

    Args:
        centers_world, directions_world, weights: the trial's rays, as for ``triangulate_strategic``.
        strategic: ``triangulate_strategic``'s result for those rays (F, K).
        frame_rate: frames per second (the cut-offs are in Hz).
        temporal: parameters (default: the ``robust-smoother`` preset).

    Returns:
        ``TriangulationResult`` with ``method="temporal"``: the smoothed points; per point the inlier
        cameras, their count and the largest distance from the point to them (the strategic choice's where
        it was kept); ``filled`` True where a short gap was bridged (no rays; ray count 0); NaN across
        longer gaps.

    Raises:
        ValueError: rays that ``check_rays`` rejects, or a strategic result of another shape.
        InvalidConfig: a cut-off not below the Nyquist frequency, or a non-positive frame rate.
    """
    temporal = TemporalConfig() if temporal is None else temporal
    gate_lambda, output_lambda = _lambdas(temporal, frame_rate)
    max_gap_frames = int(math.floor(temporal.max_gap_s * frame_rate + 1e-9))
    centers, directions, weights = check_rays(centers_world, directions_world, weights, MAX_STRATEGIC_CAMERAS)
    n_frames, n_markers = weights.shape[1:]
    if strategic.points_world.shape != (n_frames, n_markers, 3):
        raise ValueError(f"the strategic result is {strategic.points_world.shape[:2]} (F, K), the rays "
                         f"{(n_frames, n_markers)}")
    kernels = compiled_kernels()
    predicted = smooth_tracks(strategic.points_world, gate_lambda, temporal, max_gap_frames)
    measured = strategic.points_world.copy()
    camera_mask = strategic.camera_mask.copy()
    ray_count = strategic.ray_count.copy()
    kernels.gated_triangulation(centers, directions, weights, predicted, temporal.gate_rad, measured, camera_mask,
                                ray_count)
    smoothed = smooth_tracks(measured, output_lambda, temporal, max_gap_frames)
    has_rays = np.isfinite(measured).all(axis=-1)
    filled = np.isfinite(smoothed).all(axis=-1) & ~has_rays
    camera_mask[~has_rays] = 0
    ray_count[~has_rays] = 0
    max_distance = np.full((n_frames, n_markers), np.nan)
    kernels.max_ray_distance(centers, directions, smoothed, camera_mask, max_distance)
    return TriangulationResult(smoothed, camera_mask, ray_count, max_distance, "temporal", filled)
