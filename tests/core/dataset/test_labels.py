"""Labels from real mocap: mid-exposure interpolation and projection against an independent computation
(OpenCV ``projectPoints`` on hand-interpolated samples), visibility, self-occlusion, wild joint centres."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from anatomocap.core.camera import Camera, Rig
from anatomocap.core.dataset.labels import (
    HIDDEN,
    UNLABELLED,
    VISIBLE,
    LabelConfig,
    VideoTiming,
    label_session,
)
from anatomocap.core.errors import InvalidConfig, InvalidDataset
from anatomocap.core.markerset import KEYPOINTS67, RRIS40_LABELS
from anatomocap.core.synthetic.rig import look_at_rotation
from tests.core.dataset.scenes import rig_for, walking

# A 50 fps hardware-triggered video starting 0.1 s after the mocap's first sample, 3.888 ms exposure (paper).
TIMING = dict(frame_period_s=0.02, trigger_delay_s=6.969e-5, exposure_s=0.003888)


def _independent_labels(raw_points: np.ndarray, raw_time_s: np.ndarray, camera: Camera, times_s: np.ndarray,
                        ) -> np.ndarray:
    """Linear interpolation between the two enclosing 200 Hz samples by hand, then cv2.projectPoints."""
    period = raw_time_s[1] - raw_time_s[0]
    position = (times_s - raw_time_s[0]) / period
    left = np.floor(position).astype(int)
    weight = (position - left)[:, None, None]
    points = (1 - weight) * raw_points[left] + weight * raw_points[left + 1]
    projected = cv2.projectPoints(points.reshape(-1, 1, 3), camera.rotation, camera.translation, camera.matrix,
                                  camera.distortion)[0]
    return projected.reshape(points.shape[0], points.shape[1], 2)


def test_projection_matches_opencv_with_mid_exposure_interpolation(shared_data):
    markers, _ = walking(shared_data)
    offset = float(markers.time_s[0]) + 0.1
    timing = VideoTiming(time_offset_s=offset, **TIMING)
    n_frames = 150
    rig = rig_for(markers, list(range(0, 700, 50)))
    labels = label_session(markers, rig, timing, n_frames)
    times = offset + np.arange(n_frames) * 0.02 + 6.969e-5 + 0.003888 / 2
    np.testing.assert_allclose(labels.times_s, times, atol=1e-12)
    anatomical = markers.select(RRIS40_LABELS, allow_missing=True)
    worst = 0.0
    for camera in rig:
        expected = _independent_labels(anatomical.points, markers.time_s, camera, times)
        got = labels.view(camera.name).keypoints_px[:, : len(RRIS40_LABELS)]
        both = np.isfinite(got).all(axis=-1)
        assert both.sum() > 0.8 * np.isfinite(expected).all(axis=-1).sum()
        assert np.array_equal(both, np.isfinite(expected).all(axis=-1)
                              & (labels.view(camera.name).visibility[:, : len(RRIS40_LABELS)] > 0))
        worst = max(worst, float(np.abs(got[both] - expected[both]).max()))
    print(f"largest difference from OpenCV: {worst:.2e} px")
    assert worst < 1e-3, f"projection differs from OpenCV by {worst:.2e} px"
    # The mid-exposure interpolation matters at this speed: taking the nearest mocap sample is off by pixels.
    nearest = np.clip(np.rint((times - markers.time_s[0]) * 200).astype(int), 0, markers.n_frames - 1)
    camera = rig.cameras[0]
    naive = cv2.projectPoints(anatomical.points[nearest].reshape(-1, 1, 3), camera.rotation, camera.translation,
                              camera.matrix, camera.distortion)[0].reshape(n_frames, -1, 2)
    got = labels.view(camera.name).keypoints_px[:, : len(RRIS40_LABELS)]
    ok = np.isfinite(got).all(axis=-1) & np.isfinite(naive).all(axis=-1)
    print(f"nearest-sample projection is off by up to {np.abs(naive[ok] - got[ok]).max():.2f} px")
    assert np.abs(naive[ok] - got[ok]).max() > 1.0


def test_each_camera_is_labelled_at_its_fitted_exposure_offset(shared_data):
    markers, _ = walking(shared_data)
    offset = float(markers.time_s[0]) + 0.1
    rig = rig_for(markers, [0, 300])
    late = rig.cameras[1].name
    timing = VideoTiming(time_offset_s=offset, camera_offsets_s={late: 0.0012}, **TIMING)
    labels = label_session(markers, rig, timing, 60)
    nominal = offset + np.arange(60) * 0.02 + 6.969e-5 + 0.003888 / 2
    np.testing.assert_allclose(timing.times_s(60, late), nominal + 0.0012, atol=1e-12)
    anatomical = markers.select(RRIS40_LABELS, allow_missing=True)
    for camera, times in ((rig.cameras[0], nominal), (rig.cameras[1], nominal + 0.0012)):
        expected = _independent_labels(anatomical.points, markers.time_s, camera, times)
        got = labels.view(camera.name).keypoints_px[:, : len(RRIS40_LABELS)]
        both = np.isfinite(got).all(axis=-1) & np.isfinite(expected).all(axis=-1)
        assert both.sum() > 100 and np.abs(got[both] - expected[both]).max() < 1e-3
    # At walking speed 1.2 ms moves the labels by a visible fraction of a pixel.
    at_nominal = _independent_labels(anatomical.points, markers.time_s, rig.cameras[1], nominal)
    got = labels.view(late).keypoints_px[:, : len(RRIS40_LABELS)]
    both = np.isfinite(got).all(axis=-1) & np.isfinite(at_nominal).all(axis=-1)
    assert np.abs(got[both] - at_nominal[both]).max() > 0.05
    with pytest.raises(InvalidConfig, match="finite"):
        VideoTiming(frame_period_s=0.02, camera_offsets_s={late: float("nan")})


def test_wild_joint_centres_are_augmented_and_other_wild_keypoints_unlabelled(shared_data):
    markers, _ = walking(shared_data)
    rig = rig_for(markers, [100, 110])
    labels = label_session(markers, rig, VideoTiming(frame_period_s=0.005, time_offset_s=float(markers.time_s[100])),
                           2)
    knee = 0.5 * (markers.marker("LFLE")[100] + markers.marker("LFME")[100])
    np.testing.assert_allclose(labels.points_world.points[0, KEYPOINTS67.index("left_knee")], knee, atol=1e-9)
    flags = labels.views[0].visibility[0]
    for name in ("left_hip", "right_knee", "left_ankle", "right_shoulder", "left_elbow", "right_wrist"):
        assert flags[KEYPOINTS67.index(name)] == VISIBLE, name
    for name in ("nose", "left_big_toe", "right_heel", "left_forefinger1"):
        assert flags[KEYPOINTS67.index(name)] == UNLABELLED, name
    for hand in ("RCAP", "LHMC2"):      # not in the RRIS recording
        assert flags[KEYPOINTS67.index(hand)] == UNLABELLED


def _facing_camera(markers, frame: int, front: bool) -> Camera:
    pelvis = 0.5 * (markers.marker("RASIS")[frame] + markers.marker("LASIS")[frame])
    back = 0.5 * (markers.marker("RPSIS")[frame] + markers.marker("LPSIS")[frame])
    forward = pelvis - back
    forward[2] = 0
    forward /= np.linalg.norm(forward)
    centre = pelvis + (4.0 if front else -4.0) * forward
    centre[2] = 1.2
    rotation = look_at_rotation(centre, pelvis)
    return Camera("front" if front else "back", (1920, 1200), np.array([[1500, 0, 959.5], [0, 1500, 599.5], [0, 0, 1]]),
                  np.zeros(5), cv2.Rodrigues(rotation)[0].reshape(3), -rotation @ centre)


def test_self_occlusion_hides_the_far_side(shared_data):
    markers, _ = walking(shared_data)
    frame = 300
    rig = Rig((_facing_camera(markers, frame, True), _facing_camera(markers, frame, False)))
    timing = VideoTiming(frame_period_s=0.005, time_offset_s=float(markers.time_s[frame]))
    plain = label_session(markers, rig, timing, 1)
    occluding = label_session(markers, rig, timing, 1, LabelConfig(occlusion=True))
    for label in ("RASIS", "LASIS", "RPSIS", "LPSIS", "C7", "STER"):
        assert plain.view("front").visibility[0, KEYPOINTS67.index(label)] == VISIBLE
    front, back = occluding.view("front").visibility[0], occluding.view("back").visibility[0]
    for label in ("RASIS", "LASIS", "STER", "XPRO"):
        assert front[KEYPOINTS67.index(label)] == VISIBLE and back[KEYPOINTS67.index(label)] == HIDDEN, label
    for label in ("RPSIS", "LPSIS", "C7", "T10"):
        assert front[KEYPOINTS67.index(label)] == HIDDEN and back[KEYPOINTS67.index(label)] == VISIBLE, label


def test_outside_the_image_is_unlabelled(shared_data):
    markers, _ = walking(shared_data)
    camera = _facing_camera(markers, 300, True)
    small = Camera("crop", (200, 200), camera.matrix - np.array([[0, 0, 860], [0, 0, 500], [0, 0, 0]]),
                   camera.distortion, camera.rotation, camera.translation)
    labels = label_session(markers, Rig((camera, small)), VideoTiming(0.005, time_offset_s=float(markers.time_s[300])),
                           1)
    inside = labels.view("crop").visibility[0] > 0
    assert 0 < inside.sum() < labels.view("front").visibility[0].astype(bool).sum()
    pixels = labels.view("crop").keypoints_px[0]
    assert np.isnan(pixels[~inside]).all() and ((pixels[inside] >= -0.5) & (pixels[inside] <= 199.5)).all()


def test_missing_markers_and_frames_outside_the_mocap_are_clear_errors(shared_data):
    markers, _ = walking(shared_data)
    rig = rig_for(markers, [0, 10])
    timing = VideoTiming(frame_period_s=0.02, time_offset_s=float(markers.time_s[0]))
    without = markers.select([n for n in markers.names if n not in ("LFLE", "RASIS")])
    with pytest.raises(InvalidDataset, match="LFLE") as info:
        label_session(without, rig, timing, 10)
    assert sorted(info.value.fields["missing_markers"]) == ["LFLE", "RASIS"]
    # Not required: the same recording is fine, the knee and hip centres just stay unlabelled.
    relaxed = label_session(without, rig, timing, 10, LabelConfig(required_markers=("C7",)))
    assert (relaxed.views[0].visibility[:, KEYPOINTS67.index("left_knee")] == UNLABELLED).all()
    late = VideoTiming(frame_period_s=0.02, time_offset_s=float(markers.time_s[-1]) + 1.0)
    with pytest.raises(InvalidDataset, match="lies within the mocap"):
        label_session(markers, rig, late, 10)
