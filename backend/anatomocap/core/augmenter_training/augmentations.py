"""Random changes that make a lab augmenter general: geometry (yaw, scale, mirror) on keypoints and markers
together, and the errors of detection and triangulation on the keypoints alone.

The keypoint errors follow the detector model of ``core.synthetic.corruption`` in 3D: a triangulated keypoint
carries white noise and a slowly varying offset (AR(1), correlation ``bias_time_s``), gaps, left/right
swaps in bursts and single-frame outliers. Bursts are two-state Markov chains started in their stationary
state with per-frame probabilities ``1 − exp(−rate·Δt)``, as there.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from anatomocap.core.augmenter_training.config import AugmentationConfig
from anatomocap.core.markerset import mirror


@dataclass(frozen=True, eq=False)
class Window:
    """One training sample: keypoints and markers over the same frames, Z up, metres.

    Attributes:
        keypoints: (T, K, 3), NaN where missing.
        markers: (T, M, 3), NaN where the recording has no marker.
        height_m, mass_kg: the subject's.
    """

    keypoints: np.ndarray
    markers: np.ndarray
    height_m: float
    mass_kg: float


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


def augment_window(window: Window, keypoint_names: Sequence[str], marker_names: Sequence[str],
                   config: AugmentationConfig, rate_hz: float, rng: np.random.Generator) -> Window:
    """A randomly changed copy of ``window`` (see :class:`AugmentationConfig`)."""
    keypoints = np.array(window.keypoints, dtype=np.float64)
    markers = np.array(window.markers, dtype=np.float64)
    height_m, mass_kg = window.height_m, window.mass_kg
    centre = np.nanmean(keypoints.reshape(-1, 3), axis=0) * np.array([1.0, 1.0, 0.0])
    keypoints, markers = keypoints - centre, markers - centre
    if config.yaw:
        angle = rng.uniform(-np.pi, np.pi)
        c, s = np.cos(angle), np.sin(angle)
        rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        keypoints, markers = keypoints @ rotation.T, markers @ rotation.T
    low, high = config.scale_range
    scale = rng.uniform(low, high)
    keypoints, markers = keypoints * scale, markers * scale
    height_m, mass_kg = height_m * scale, mass_kg * scale**2
    if rng.random() < config.mirror_probability:
        flip = np.array([1.0, -1.0, 1.0])
        keypoints = (keypoints * flip)[:, mirror_permutation(keypoint_names)]
        markers = (markers * flip)[:, mirror_permutation(marker_names)]
    keypoints = corrupt_keypoints(keypoints, keypoint_names, config, rate_hz, rng)
    return Window(keypoints + centre, markers + centre, height_m, mass_kg)


def corrupt_keypoints(keypoints: np.ndarray, names: Sequence[str], config: AugmentationConfig, rate_hz: float,
                      rng: np.random.Generator) -> np.ndarray:
    """Triangulation and detection errors on (T, K, 3) keypoints (metres); NaN marks the dropouts."""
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
    return out
