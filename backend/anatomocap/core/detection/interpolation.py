"""Detecting fewer frames: the 2D tracks of the frames between two detected frames, interpolated.

Between detected frames a < b of one camera, each person of frame a is paired with the person of frame b
whose box overlaps it most (intersection over union ≥ ``min_iou``; people are ordered best first in each
frame, so slot p of one frame need not be slot p of the next); their keypoints (x, y) and boxes are
interpolated linearly in time, a keypoint only where it is seen in both frames, its confidence the smaller of
the two. A person of frame a with no partner in frame b is not carried into the frames between (he may have
left the view). The interpolated frames are as good as the motion between detected frames is close to a
straight line in the image: at 60 fps and every 2nd or 3rd frame (33–50 ms apart), docs/benchmarks.md (whole
trial) measures what that costs against Pose2Sim's triangulation of the pose2sim demo.
"""

from __future__ import annotations

import numpy as np

from anatomocap.core.detection.base import box_iou


def interpolate_skipped(keypoints: np.ndarray, boxes_px: np.ndarray, detected: np.ndarray, *,
                        min_iou: float = 0.3) -> None:
    """Fill the frames between detected frames, in place.

    Args:
        keypoints: (F, P, K, 3) float32 x_px, y_px, confidence; NaN x/y (confidence 0) where not seen; the rows
            of frames not detected are overwritten.
        boxes_px: (F, P, 4) x1, y1, x2, y2; NaN rows where nobody is; overwritten like ``keypoints``.
        detected: (F,) bool, the frames the detector ran on (the first and last frame among them, else frames
            before the first or after the last detected one stay empty).
        min_iou: the overlap of two detected frames' boxes that makes them the same person.
    """
    frames = np.flatnonzero(detected)
    for a, b in zip(frames[:-1], frames[1:], strict=True):
        if b - a < 2:
            continue
        between = np.arange(a + 1, b)
        weight = ((between - a) / (b - a)).astype(np.float32)[:, None, None]
        keypoints[between] = np.nan
        keypoints[between, ..., 2] = 0.0
        boxes_px[between] = np.nan
        later = np.isfinite(boxes_px[b, :, 0])
        if not later.any():
            continue
        slot = 0
        for p in np.flatnonzero(np.isfinite(boxes_px[a, :, 0])):
            overlap = np.where(later, box_iou(np.nan_to_num(boxes_px[b]), boxes_px[a, p]), -1.0)
            q = int(np.argmax(overlap))
            if overlap[q] < min_iou:
                continue
            start, end = keypoints[a, p], keypoints[b, q]
            seen = np.isfinite(start[:, :2]).all(axis=1) & np.isfinite(end[:, :2]).all(axis=1)
            track = start[None, :, :2] + weight * (end[None, :, :2] - start[None, :, :2])
            keypoints[between, slot, :, :2] = np.where(seen[None, :, None], track, np.nan)
            keypoints[between, slot, :, 2] = np.where(seen, np.minimum(start[:, 2], end[:, 2]), 0.0)
            boxes_px[between, slot] = boxes_px[a, p] + weight[:, :, 0] * (boxes_px[b, q] - boxes_px[a, p])
            slot += 1
