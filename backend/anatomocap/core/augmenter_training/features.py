"""What the network sees and predicts: positions in the pelvis heading frame, in units of the subject's height.

For frame f, with the mid-hip keypoint o_f (mean of ``left_hip`` and ``right_hip``) and the subject's heading
(the horizontal direction from the left to the right hip and shoulder keypoints, averaged over a moving
window of ``HEADING_WINDOW_S`` so that a short left/right swap cannot turn the frame round), a point p (m, Z up)
becomes ``R_fᵀ (p − o_f) / height`` with ``R_f`` = [right, forward, up]. Inputs are the K keypoints so
expressed (3K values) followed by the height (m) and mass (kg); targets are the M markers so expressed. This
is OpenCap's preparation (mid-hip subtracted, divided by height, height and mass appended;
``Pose2Sim/markerAugmentation.py``) plus the heading frame, which makes the model independent of the
direction the subject faces.

All positions are Z up (``core.vertical.to_z_up`` puts a recording there).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from anatomocap.core.errors import InvalidTrajectories

HIP_KEYPOINTS = ("left_hip", "right_hip")
HEADING_PAIRS = (("left_hip", "right_hip"), ("left_shoulder", "right_shoulder"))
HEADING_WINDOW_S = 0.5


def resample(values: np.ndarray, time_s: np.ndarray, new_time_s: np.ndarray) -> np.ndarray:
    """Linear interpolation along the first axis; a new sample is NaN when either neighbour is NaN.

    Args:
        values: (F, ...) samples at ``time_s`` (F,), increasing.
        new_time_s: (G,) times inside ``[time_s[0], time_s[-1]]`` (clipped there).

    Returns:
        (G, ...) samples.
    """
    t = np.clip(new_time_s, time_s[0], time_s[-1])
    upper = np.clip(np.searchsorted(time_s, t, side="right"), 1, len(time_s) - 1) if len(time_s) > 1 else \
        np.zeros(len(t), dtype=int)
    lower = np.maximum(upper - 1, 0)
    span = time_s[upper] - time_s[lower]
    weight = np.where(span > 0, (t - time_s[lower]) / np.where(span > 0, span, 1.0), 0.0)
    weight = weight.reshape((-1,) + (1,) * (values.ndim - 1))
    return values[lower] * (1 - weight) + values[upper] * weight


def fill_gaps(points: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """Linear interpolation over each keypoint's missing frames (held at the ends).

    Args:
        points: (F, K, 3) metres, NaN where missing.

    Raises:
        InvalidTrajectories: a keypoint that is missing in every frame (named).
    """
    out = np.array(points, dtype=np.float64)
    frames = np.arange(out.shape[0])
    absent = [name for k, name in enumerate(names) if not np.isfinite(out[:, k]).all(axis=1).any()]
    if absent:
        raise InvalidTrajectories(f"keypoints missing in every frame: {absent}", missing=absent)
    for k in range(out.shape[1]):
        seen = np.isfinite(out[:, k]).all(axis=1)
        if not seen.all():
            for axis in range(3):
                out[:, k, axis] = np.interp(frames, frames[seen], out[seen, k, axis])
    return out


def _moving_mean(values: np.ndarray, width: int) -> np.ndarray:
    """Centred moving mean along axis 0 (edges averaged over what exists)."""
    width = min(width, len(values))
    if width <= 1:
        return values
    kernel = np.ones(width)
    sums = np.stack([np.convolve(values[:, j], kernel, mode="same") for j in range(values.shape[1])], axis=1)
    counts = np.convolve(np.ones(len(values)), kernel, mode="same")[:, None]
    return sums / counts


def heading_frames(keypoints: np.ndarray, names: Sequence[str], rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """The per-frame origin and rotation of the pelvis heading frame.

    Args:
        keypoints: (F, K, 3) metres, Z up, without gaps (:func:`fill_gaps`).
        names: (K,) keypoint names; ``left_hip`` and ``right_hip`` are needed, the shoulders help.
        rate_hz: the frame rate (for the heading's moving window).

    Returns:
        origin (F, 3) metres; rotation (F, 3, 3) whose columns are right, forward, up (world_from_heading).

    Raises:
        InvalidTrajectories: no hip keypoints; hips that coincide horizontally over the whole window.
    """
    index = {name: k for k, name in enumerate(names)}
    missing = [name for name in HIP_KEYPOINTS if name not in index]
    if missing:
        raise InvalidTrajectories(f"the augmenter needs the hip keypoints {missing}", missing=missing)
    origin = 0.5 * (keypoints[:, index["left_hip"]] + keypoints[:, index["right_hip"]])
    right = np.zeros((keypoints.shape[0], 2))
    for left_name, right_name in HEADING_PAIRS:
        if left_name in index and right_name in index:
            across = keypoints[:, index[right_name], :2] - keypoints[:, index[left_name], :2]
            right += across / np.maximum(np.linalg.norm(across, axis=1, keepdims=True), 1e-9)
    right = _moving_mean(right, max(1, int(round(HEADING_WINDOW_S * rate_hz))))
    length = np.linalg.norm(right, axis=1, keepdims=True)
    if (length < 1e-6).any():
        raise InvalidTrajectories("the subject's heading is undefined (left and right keypoints coincide)")
    right /= length
    rotation = np.zeros((keypoints.shape[0], 3, 3))
    rotation[:, 0, 0], rotation[:, 1, 0] = right[:, 0], right[:, 1]
    rotation[:, 0, 1], rotation[:, 1, 1] = -right[:, 1], right[:, 0]
    rotation[:, 2, 2] = 1.0
    return origin, rotation


def to_local(points: np.ndarray, origin: np.ndarray, rotation: np.ndarray, height_m: float) -> np.ndarray:
    """(F, N, 3) world metres → heading-frame positions in heights."""
    return np.einsum("fji,fnj->fni", rotation, points - origin[:, None, :]) / height_m


def to_world(local: np.ndarray, origin: np.ndarray, rotation: np.ndarray, height_m: float) -> np.ndarray:
    """Inverse of :func:`to_local`."""
    return np.einsum("fij,fnj->fni", rotation, local * height_m) + origin[:, None, :]


def input_features(keypoints: np.ndarray, names: Sequence[str], height_m: float, mass_kg: float,
                   rate_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The network's inputs for one sequence.

    Args:
        keypoints: (F, K, 3) metres, Z up, NaN where missing (gaps are filled first).

    Returns:
        features (F, 3K + 2) float32; origin (F, 3); rotation (F, 3, 3) (for :func:`to_world` and targets).
    """
    filled = fill_gaps(keypoints, names)
    origin, rotation = heading_frames(filled, names, rate_hz)
    local = to_local(filled, origin, rotation, height_m).reshape(len(filled), -1)
    extra = np.broadcast_to(np.array([height_m, mass_kg]), (len(filled), 2))
    return np.concatenate([local, extra], axis=1).astype(np.float32), origin, rotation
