"""Non-subject people blurred inside smooth-edged boxes (paper §III-B.3, ALGORITHMS.md §7).

"Non-subject humans are automatically detected ... and blurred within a bounding box with smooth edges. ...
All the pixels within the bounding box of the target subject are not blurred." The people come from any
person detector (the service's detection backend); this module only blurs. Each other person's box gets a
weight that is 1 inside the box shrunk by ``feather_px`` and falls smoothly (a raised cosine) to 0 at the box
edge; the weight is then set to exactly 0 inside the subject's box, and the output is
``w · blurred + (1 − w) · image``. So the subject's box is bit-identical to the input.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from anatomocap.core.config import CheckedConfig, integer, number
from anatomocap.core.errors import InvalidConfig


@dataclass(frozen=True)
class BlurConfig(CheckedConfig, what="blur"):
    """Attributes:
        kernel_px: Gaussian blur kernel size (odd), pixels.
        feather_px: width of the smooth edge inside each blurred box, pixels.
    """

    kernel_px: int = integer(51, at_least=3)
    feather_px: float = number(12.0, at_least=0)

    def check(self) -> None:
        if self.kernel_px % 2 == 0:
            raise InvalidConfig(f"blur: kernel_px must be odd, got {self.kernel_px}", field="kernel_px")


def _edge_ramp(coordinate: np.ndarray, low: float, high: float, feather: float) -> np.ndarray:
    """1 between ``low + feather`` and ``high − feather``, raised-cosine down to 0 at ``low``/``high``."""
    if feather <= 0:
        return ((coordinate >= low) & (coordinate <= high)).astype(np.float64)
    inner = np.minimum(coordinate - low, high - coordinate) / feather
    return np.where(inner <= 0, 0.0, np.where(inner >= 1, 1.0, 0.5 - 0.5 * np.cos(np.pi * np.clip(inner, 0, 1))))


def box_weight(size_px: tuple[int, int], box_px: Sequence[float], feather_px: float) -> np.ndarray:
    """(H, W) weights in [0, 1] of one smooth-edged box ``(x1, y1, x2, y2)`` (pixels)."""
    width, height = size_px
    x1, y1, x2, y2 = (float(v) for v in box_px)
    wx = _edge_ramp(np.arange(width, dtype=np.float64), x1, x2, feather_px)
    wy = _edge_ramp(np.arange(height, dtype=np.float64), y1, y2, feather_px)
    return wy[:, None] * wx[None, :]


def blur_others(image: np.ndarray, other_boxes_px: np.ndarray, subject_box_px: Sequence[float] | None,
                config: BlurConfig = BlurConfig()) -> np.ndarray:
    """Blur the other people; the subject's box keeps its pixels exactly.

    Args:
        image: (H, W, 3) uint8.
        other_boxes_px: (P, 4) x1, y1, x2, y2 of the non-subject people (pixels).
        subject_box_px: (4,) the subject's box, or None.
        config: kernel and feather.

    Returns:
        A new (H, W, 3) uint8 image.
    """
    height, width = image.shape[:2]
    boxes = np.asarray(other_boxes_px, dtype=np.float64).reshape(-1, 4)
    if boxes.shape[0] == 0:
        return image.copy()
    weight = np.zeros((height, width))
    for box in boxes:
        weight = np.maximum(weight, box_weight((width, height), box, config.feather_px))
    if subject_box_px is not None:
        x1, y1, x2, y2 = subject_box_px
        cols = (np.arange(width) >= np.floor(x1)) & (np.arange(width) <= np.ceil(x2))
        rows = (np.arange(height) >= np.floor(y1)) & (np.arange(height) <= np.ceil(y2))
        weight[np.ix_(rows, cols)] = 0.0
    blurred = cv2.GaussianBlur(image, (config.kernel_px, config.kernel_px), 0)
    out = weight[..., None] * blurred + (1.0 - weight[..., None]) * image
    out = np.clip(np.rint(out), 0, 255).astype(np.uint8)
    out[weight == 0] = image[weight == 0]
    return out
