"""The errors of detection and triangulation drawn on synthesised keypoints: the noisy copies a lab
augmenter is trained on (OpenCap's augmenter sees real keypoints with such errors).

The keypoint errors follow the detector model of ``core.synthetic.corruption`` in 3D: a triangulated keypoint
carries white noise and a slowly varying offset (AR(1), correlation ``bias_time_s``), gaps, left/right
swaps in bursts and single-frame outliers. Bursts are two-state Markov chains started in their stationary
state with per-frame probabilities ``1 − exp(−rate·Δt)``, as there.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from anatomocap.core.augmenter_training.config import AugmentationConfig
from anatomocap.core.markerset import mirror
from anatomocap.core.triangulation.temporal import TEMPORAL_PRESETS, smooth_tracks, smoothing_lambda


def mirror_permutation(names: Sequence[str]) -> np.ndarray:
    """Index of each name's mirror in ``names`` (itself for midline names or absent mirrors)."""
    index = {name: k for k, name in enumerate(names)}
    return np.array([index.get(mirror(name) or name, k) for k, name in enumerate(names)])


def _bursts(rng: np.random.Generator, shape: tuple[int, int], rate_hz: float, duration_s: float,
            dt_s: float) -> np.ndarray:
    """(T, N) booleans: a two-state Markov chain per column, started in its stationary state."""
    if rate_hz <= 0:
        return np.zeros(shape, dtype=bool)
    start = 1.0 - np.exp(-rate_hz * dt_s)
    end = 1.0 - np.exp(-dt_s / duration_s)
    state = rng.random(shape[1]) < rate_hz * duration_s / (1.0 + rate_hz * duration_s)
    draws = rng.random(shape)
    out = np.zeros(shape, dtype=bool)
    for t in range(shape[0]):
        state = np.where(state, draws[t] >= end, draws[t] < start)
        out[t] = state
    return out


def as_triangulated(keypoints: np.ndarray, rate_hz: float) -> np.ndarray:
    """(T, K, 3) metres: the temporal model's output smoother (``robust-smoother`` preset) on (T, K, 3) keypoints.

    The last stage of the service's default triangulation (``core.triangulation.temporal``): each track is
    smoothed by the robust Whittaker smoother at the preset's cut-off, gaps up to its ``max_gap_s`` bridged,
    NaN across longer ones. Its ray gating needs the cameras and is not reproduced here.

    Raises:
        InvalidConfig: a frame rate whose Nyquist frequency is not above the preset's cut-off.
    """
    temporal = TEMPORAL_PRESETS["robust-smoother"]
    lam = smoothing_lambda(temporal.cutoff_hz, rate_hz)
    return smooth_tracks(np.asarray(keypoints, dtype=np.float64), lam, temporal,
                         int(np.floor(temporal.max_gap_s * rate_hz + 1e-9)))


def corrupt_keypoints(keypoints: np.ndarray, names: Sequence[str], config: AugmentationConfig, rate_hz: float,
                      rng: np.random.Generator) -> np.ndarray:
    """Triangulation and detection errors on (T, K, 3) keypoints (metres); NaN marks the dropouts (those
    longer than the smoother bridges, with ``config.smoothed``); smoothed as the pipeline does (``as_triangulated``)
    with ``config.smoothed``."""
    frames, count, _ = keypoints.shape
    dt_s = 1.0 / rate_hz
    out = np.array(keypoints, dtype=np.float64)
    pairs = [(i, j) for i, j in enumerate(mirror_permutation(names)) if i < j]
    if pairs and config.swap_rate_hz > 0:
        swapped = _bursts(rng, (frames, len(pairs)), config.swap_rate_hz, config.swap_duration_s, dt_s)
        for p, (i, j) in enumerate(pairs):
            rows = swapped[:, p]
            out[rows, i], out[rows, j] = keypoints[rows, j], keypoints[rows, i]
    if config.bias_m > 0:
        phi = np.exp(-dt_s / config.bias_time_s)
        innovations = rng.normal(0.0, config.bias_m * np.sqrt(1 - phi**2), (frames, count, 3))
        bias = np.empty_like(innovations)
        bias[0] = rng.normal(0.0, config.bias_m, (count, 3))
        for t in range(1, frames):
            bias[t] = phi * bias[t - 1] + innovations[t]
        out += bias
    if config.noise_m > 0:
        out += rng.normal(0.0, config.noise_m, out.shape)
    if config.outlier_probability > 0:
        hit = rng.random((frames, count)) < config.outlier_probability
        out[hit] += rng.normal(0.0, config.outlier_m, (int(hit.sum()), 3))
    if config.dropout_rate_hz > 0:
        gone = _bursts(rng, (frames, count), config.dropout_rate_hz, config.dropout_duration_s, dt_s)
        gone[:, gone.all(axis=0)] = False  # a keypoint lost for the whole window is kept (nothing to fill from)
        out[gone] = np.nan
    return as_triangulated(out, rate_hz) if config.smoothed else out
