"""The detector interface, and the choice of the target subject among the people a camera sees.

A detector takes one camera's frames in order (it may track from frame to frame) and returns, per frame, the
people it found with their keypoints (:class:`PersonKeypoints`). :class:`TargetTracker` picks the subject:
the largest person in the first frame where someone is seen, then in each frame the person whose box overlaps
the previous choice most (a person entering the view does not take over), falling back to the largest when
the subject was lost.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class PersonKeypoints:
    """The people one image shows, best first.

    Attributes:
        boxes_px: (P, 4) x1, y1, x2, y2 in image pixels.
        scores: (P,) person scores in [0, 1].
        keypoints: (P, K, 3) float32 x_px, y_px, confidence in [0, 1]; NaN x/y where a keypoint is not given.
    """

    boxes_px: np.ndarray
    scores: np.ndarray
    keypoints: np.ndarray

    @classmethod
    def nobody(cls, n_keypoints: int) -> PersonKeypoints:
        """An image without people."""
        return cls(np.zeros((0, 4), np.float32), np.zeros(0, np.float32), np.zeros((0, n_keypoints, 3), np.float32))


class Detector(Protocol):
    """A 2D keypoint detector for one camera's video, frames fed in order.

    Attributes:
        name: provenance written with the detections (``"mediapipe-pose-full"``, ``"keypoint-rcnn:<sha256>"``).
        keypoint_names: (K,) the names of the keypoints it returns, COCO-WholeBody / RRIS40 names.
        batch_size: frames it prefers per call (1 for a tracker, more on a GPU).
    """

    name: str
    keypoint_names: tuple[str, ...]
    batch_size: int

    def detect(self, frames_rgb: Sequence[np.ndarray]) -> list[PersonKeypoints]:
        """People in each frame (H, W, 3) uint8 RGB, one result per frame, in order."""
        ...

    def close(self) -> None:
        """Release what the detector holds (graphs, GPU memory)."""
        ...


def box_area(boxes_px: np.ndarray) -> np.ndarray:
    """(P,) areas of (P, 4) x1, y1, x2, y2 boxes, px²."""
    return np.clip(boxes_px[:, 2] - boxes_px[:, 0], 0, None) * np.clip(boxes_px[:, 3] - boxes_px[:, 1], 0, None)


def box_iou(boxes_px: np.ndarray, box_px: np.ndarray) -> np.ndarray:
    """(P,) intersection over union of (P, 4) boxes with one (4,) box."""
    x1 = np.maximum(boxes_px[:, 0], box_px[0])
    y1 = np.maximum(boxes_px[:, 1], box_px[1])
    x2 = np.minimum(boxes_px[:, 2], box_px[2])
    y2 = np.minimum(boxes_px[:, 3], box_px[3])
    inter = np.clip(x2 - x1, 0, None) * np.clip(y2 - y1, 0, None)
    union = box_area(boxes_px) + box_area(box_px[None])[0] - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1), 0.0)


def keypoint_box(keypoints: np.ndarray) -> np.ndarray:
    """(4,) x1, y1, x2, y2 around the given keypoints of one person (K, 3); NaN if none is given."""
    xy = keypoints[np.isfinite(keypoints[:, :2]).all(axis=1), :2]
    if not len(xy):
        return np.full(4, np.nan, np.float32)
    return np.array([*xy.min(axis=0), *xy.max(axis=0)], np.float32)


class TargetTracker:
    """Keeps choosing the same person in one camera's frames.

    Args:
        min_iou: the overlap with the previous choice below which the subject counts as lost (then the
            largest person is chosen again).
    """

    def __init__(self, min_iou: float = 0.1) -> None:
        self.min_iou = min_iou
        self._previous: np.ndarray | None = None

    def choose(self, people: PersonKeypoints) -> int | None:
        """Index of the subject among ``people``, or None when nobody is seen."""
        if not len(people.boxes_px):
            return None
        choice = int(np.argmax(box_area(people.boxes_px)))
        if self._previous is not None:
            overlap = box_iou(people.boxes_px, self._previous)
            if overlap.max() >= self.min_iou:
                choice = int(np.argmax(overlap))
        self._previous = people.boxes_px[choice].astype(np.float64)
        return choice
