"""Choosing the target subject among several people, and OpenPose JSON frames with several people."""

from __future__ import annotations

import json

import numpy as np

from anatomocap.core.detection.base import PersonKeypoints, TargetTracker, box_iou
from anatomocap.io.openpose_json import LAYOUTS, read_openpose_camera


def people(*boxes):
    boxes = np.array(boxes, np.float32)
    keypoints = np.zeros((len(boxes), 2, 3), np.float32)
    keypoints[:, 0, :2], keypoints[:, 1, :2] = boxes[:, :2], boxes[:, 2:]
    return PersonKeypoints(boxes, np.ones(len(boxes), np.float32), keypoints)


def test_iou_by_hand():
    assert box_iou(np.array([[0, 0, 2, 2]], float), np.array([1, 1, 3, 3], float))[0] == 1 / 7


def test_the_subject_is_followed_when_a_larger_person_walks_in():
    tracker = TargetTracker()
    assert tracker.choose(people([100, 100, 200, 400])) == 0
    # A bigger person appears beside the subject, listed first: the subject keeps being chosen.
    assert tracker.choose(people([400, 50, 700, 700], [105, 100, 205, 400])) == 1
    assert tracker.choose(people([410, 50, 710, 700], [110, 102, 210, 402])) == 1
    assert tracker.choose(PersonKeypoints.nobody(2)) is None


def test_the_largest_person_is_taken_when_the_subject_is_lost():
    tracker = TargetTracker()
    tracker.choose(people([100, 100, 200, 400]))
    assert tracker.choose(people([600, 50, 700, 300], [800, 50, 1000, 700])) == 1


def test_openpose_frames_with_two_people_and_empty_frames(tmp_path):
    n = len(LAYOUTS["BODY_25B"])

    def person(x0):
        row = np.zeros((n, 3))
        row[:, 0], row[:, 1], row[:, 2] = x0 + np.arange(n), 100 + 10 * np.arange(n), 0.8
        row[3] = 0  # not detected
        return {"pose_keypoints_2d": row.ravel().tolist()}

    frames = [[person(100)], [person(900), person(102)], [{}], []]
    for i, frame in enumerate(frames):
        (tmp_path / f"cam01.{i:04d}.json").write_text(json.dumps({"version": 1.3, "people": frame}))
    keypoints = read_openpose_camera(tmp_path, "BODY_25B")
    assert keypoints.shape == (4, n, 3)
    assert keypoints[1, 0, 0] == 102  # the same person as in frame 0, not the one listed first
    assert np.isnan(keypoints[0, 3, :2]).all() and keypoints[0, 3, 2] == 0
    assert np.isnan(keypoints[2:, :, 0]).all()
