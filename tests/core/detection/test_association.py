"""The subject chosen across cameras: a bystander larger in one view, a bystander listed first everywhere, a
view where the subject is hidden — on the project's procedural subject seen by a virtual ring of cameras."""

from __future__ import annotations

import numpy as np

from anatomocap.core.detection.association import Candidates, associate_subject
from anatomocap.core.detection.base import keypoint_box
from anatomocap.core.synthetic.procedural import procedural_walk
from anatomocap.core.synthetic.rig import ring_rig

N_FRAMES = 30


def scene(bystander_offset_m=(0.0, 1.2, 0.0)):
    """Subject and a bystander (the same walk, shifted and scaled to a child's size, so that the subject is the
    largest person in every view), projected into 4 cameras with 1 px noise."""
    rng = np.random.default_rng(0)
    rig = ring_rig(4, radius_m=4.0)
    subject = procedural_walk(N_FRAMES, frame_rate=50.0, rng=1).points
    subject = subject - np.nanmean(subject, axis=(0, 1)) + np.array([0.0, 0.0, 0.9])
    centroid = np.nanmean(subject, axis=(0, 1))
    bystander = (subject - centroid) * 0.6 + centroid + np.asarray(bystander_offset_m)
    people = []
    for camera in rig.cameras:
        per_person = [camera.project(p.reshape(-1, 3)).reshape(N_FRAMES, -1, 2) for p in (subject, bystander)]
        people.append(np.stack(per_person, axis=1) + rng.normal(0, 1.0, (N_FRAMES, 2, subject.shape[1], 2)))
    xy = np.stack(people)  # (C, F, P, K, 2)
    keypoints = np.concatenate([xy, np.full(xy.shape[:-1] + (1,), 0.9)], axis=-1).astype(np.float32)
    return rig, keypoints


def boxes_of(keypoints):
    return np.apply_along_axis(lambda flat: keypoint_box(flat.reshape(-1, 3)), -1,
                               keypoints.reshape(keypoints.shape[:3] + (-1,)))


def test_the_subject_is_chosen_in_every_view_even_where_the_bystander_is_larger():
    rig, keypoints = scene()
    # The bystander is listed first everywhere, and in camera 0 it is made to look twice as large.
    keypoints = keypoints[:, :, ::-1].copy()
    boxes = boxes_of(keypoints)
    centre = (boxes[0, :, 0, :2] + boxes[0, :, 0, 2:]) / 2
    boxes[0, :, 0, :2], boxes[0, :, 0, 2:] = centre - (centre - boxes[0, :, 0, :2]) * 2, \
        centre + (boxes[0, :, 0, 2:] - centre) * 2
    # The subject is the largest person of camera 1 (its box is enlarged there), so it starts there.
    centre1 = (boxes[1, :, 1, :2] + boxes[1, :, 1, 2:]) / 2
    boxes[1, :, 1, :2], boxes[1, :, 1, 2:] = centre1 - (centre1 - boxes[1, :, 1, :2]) * 3, \
        centre1 + (boxes[1, :, 1, 2:] - centre1) * 3
    chosen = associate_subject(rig, Candidates(keypoints, boxes))
    np.testing.assert_array_equal(chosen, keypoints[:, :, 1])


def test_a_view_where_only_the_bystander_is_seen_gives_no_keypoints():
    rig, keypoints = scene()
    boxes = boxes_of(keypoints)
    keypoints[2, 10:20, 0] = np.nan  # the subject is hidden in camera 2 for frames 10-19
    boxes[2, 10:20, 0] = np.nan
    chosen = associate_subject(rig, Candidates(keypoints, boxes))
    assert np.isnan(chosen[2, 10:20, :, 0]).all() and (chosen[2, 10:20, :, 2] == 0).all()
    np.testing.assert_array_equal(chosen[2, :10], keypoints[2, :10, 0])
    np.testing.assert_array_equal(chosen[[0, 1, 3]], keypoints[[0, 1, 3], :, 0])


def test_nobody_anywhere():
    rig, keypoints = scene()
    keypoints[:] = np.nan
    boxes = np.full(keypoints.shape[:3] + (4,), np.nan, np.float32)
    chosen = associate_subject(rig, Candidates(keypoints, boxes))
    assert np.isnan(chosen[..., 0]).all()
