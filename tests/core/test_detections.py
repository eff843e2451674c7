"""Validation of 2D detections: each bad value is refused with the problem and where it is."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core.detections import Detections
from anatomocap.core.errors import InvalidDetections


def _keypoints() -> np.ndarray:
    """2 cameras × 3 frames × 2 keypoints; keypoint 1 of camera 0 unseen in frame 1."""
    keypoints = np.random.default_rng(0).uniform(0, 1, (2, 3, 2, 3)).astype(np.float32)
    keypoints[0, 1, 1, :2] = np.nan
    return keypoints


def _detections(keypoints: np.ndarray) -> Detections:
    return Detections(keypoints, ("a", "b"), ("knee", "ankle"), 50.0)


def test_valid_detections_are_kept_read_only():
    detections = _detections(_keypoints())
    assert np.isnan(detections.keypoints[0, 1, 1, 0]) and not detections.keypoints.flags.writeable


@pytest.mark.parametrize("where", [(0, 2, 0, 0), (1, 0, 1, 1), (0, 1, 1, 0)])
def test_an_infinite_coordinate_is_refused(where):
    keypoints = _keypoints()
    keypoints[where] = -np.inf
    with pytest.raises(InvalidDetections, match="infinity"):
        _detections(keypoints)


def test_a_point_with_only_one_coordinate_is_refused_with_its_place():
    keypoints = _keypoints()
    keypoints[1, 2, 0, 1] = np.nan
    with pytest.raises(InvalidDetections, match="'knee' in camera 'b', frame 2 has only one of x, y") as refused:
        _detections(keypoints)
    assert refused.value.fields["frame"] == 2


def test_a_confidence_outside_zero_one_is_refused():
    keypoints = _keypoints()
    keypoints[0, 0, 1, 2] = 1.5
    with pytest.raises(InvalidDetections, match="outside \\[0, 1\\], first: 1.5 for 'ankle' in camera 'a', frame 0"):
        _detections(keypoints)
    keypoints[0, 1, 1, 2] = 7.0  # an unseen point's confidence is not checked
    keypoints[0, 0, 1, 2] = 0.5
    assert _detections(keypoints).n_frames == 3
