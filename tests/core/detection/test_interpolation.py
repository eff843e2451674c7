"""Detecting fewer frames: the skipped frames' 2D tracks interpolated by hand-checkable rules."""

from __future__ import annotations

import numpy as np

from anatomocap.core.detection.interpolation import interpolate_skipped


def _person(x: float, y: float, confidence: float, n_keypoints: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Keypoints (K, 3) on a horizontal line from (x, y), 10 px apart, and their box."""
    keypoints = np.array([[x + 10 * k, y, confidence] for k in range(n_keypoints)], np.float32)
    return keypoints, np.array([x - 20, y - 50, x + 40, y + 50], np.float32)


def _empty(frames: int, people: int = 2, n_keypoints: int = 3) -> tuple[np.ndarray, np.ndarray]:
    keypoints = np.full((frames, people, n_keypoints, 3), np.nan, np.float32)
    keypoints[..., 2] = 0.0
    return keypoints, np.full((frames, people, 4), np.nan, np.float32)


def test_the_frames_between_are_linear_in_time_with_the_smaller_confidence():
    keypoints, boxes = _empty(4)
    keypoints[0, 0], boxes[0, 0] = _person(100, 200, 0.9)
    keypoints[3, 0], boxes[3, 0] = _person(106, 212, 0.6)
    keypoints[3, 0, 2, :2] = np.nan   # the last keypoint is not seen at the end
    interpolate_skipped(keypoints, boxes, np.array([True, False, False, True]))
    np.testing.assert_allclose(keypoints[1, 0, :2, :2], [[102, 204], [112, 204]], atol=1e-4)
    np.testing.assert_allclose(keypoints[2, 0, :2, :2], [[104, 208], [114, 208]], atol=1e-4)
    np.testing.assert_allclose(keypoints[1:3, 0, :2, 2], 0.6)
    assert np.isnan(keypoints[1:3, 0, 2, :2]).all() and (keypoints[1:3, 0, 2, 2] == 0).all()
    np.testing.assert_allclose(boxes[1, 0], [82, 154, 142, 254], atol=1e-4)
    assert np.isnan(boxes[1:3, 1]).all()


def test_people_are_paired_by_their_boxes_not_their_slots():
    keypoints, boxes = _empty(3)
    keypoints[0, 0], boxes[0, 0] = _person(100, 200, 0.9)
    keypoints[0, 1], boxes[0, 1] = _person(800, 200, 0.8)
    keypoints[2, 0], boxes[2, 0] = _person(810, 200, 0.9)   # the second person is first in the later frame
    keypoints[2, 1], boxes[2, 1] = _person(104, 200, 0.7)
    interpolate_skipped(keypoints, boxes, np.array([True, False, True]))
    np.testing.assert_allclose(keypoints[1, :, 0, 0], [102, 805], atol=1e-4)


def test_a_person_without_a_partner_is_not_carried_into_the_frames_between():
    keypoints, boxes = _empty(3)
    keypoints[0, 0], boxes[0, 0] = _person(100, 200, 0.9)
    keypoints[2, 0], boxes[2, 0] = _person(900, 200, 0.9)   # far away: another person (IoU 0)
    interpolate_skipped(keypoints, boxes, np.array([True, False, True]))
    assert np.isnan(keypoints[1, ..., :2]).all() and np.isnan(boxes[1]).all()
    np.testing.assert_allclose(keypoints[2, 0, 0, 0], 900)   # the detected frames are left as they are
