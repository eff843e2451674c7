"""The lab augmenter's core: heading-frame features, augmentations, training with early stopping, bad input."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from anatomocap.core.augmenter_training.augmentations import (
    Window,
    augment_window,
    corrupt_keypoints,
    mirror_permutation,
)
from anatomocap.core.augmenter_training.config import NO_AUGMENTATION, AugmentationConfig, preset
from anatomocap.core.augmenter_training.data import INPUT_KEYPOINTS, lab_marker_names, training_recording
from anatomocap.core.augmenter_training.features import input_features, to_local, to_world
from anatomocap.core.augmenter_training.lab import LabAugmenter
from anatomocap.core.augmenter_training.train import nearest_keypoints, train_augmenter
from anatomocap.core.errors import InvalidConfig, InvalidDataset, UnknownMarkers
from anatomocap.core.synthetic.procedural import procedural_walk
from anatomocap.core.trajectories import Trajectories

MARKERS = lab_marker_names([procedural_walk(2, rng=1)])


def _recording(seed: int, frames: int = 400, rate: float = 100.0, height: float = 1.7):
    markers = procedural_walk(frames, rate, rng=seed, height_m=height)
    return training_recording(f"walk-{seed}", markers, lab_marker_names([markers]), height, 70.0)


def _yaw(points: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return points @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]).T


def test_features_do_not_depend_on_heading_or_position_and_invert_exactly():
    rec = _recording(1)
    features, origin, rotation = input_features(rec.keypoints, INPUT_KEYPOINTS, 1.7, 70.0, 100.0)
    moved = _yaw(rec.keypoints, 2.1) + np.array([3.0, -1.0, 0.0])
    features_moved, _, _ = input_features(moved, INPUT_KEYPOINTS, 1.7, 70.0, 100.0)
    np.testing.assert_allclose(features_moved, features, atol=1e-5)
    assert features.shape == (len(rec.keypoints), 3 * len(INPUT_KEYPOINTS) + 2)
    np.testing.assert_allclose(features[:, -2:], np.tile([1.7, 70.0], (len(features), 1)))
    local = to_local(rec.markers, origin, rotation, 1.7)
    np.testing.assert_allclose(to_world(local, origin, rotation, 1.7), rec.markers, atol=1e-12)
    # The heading frame's x is the subject's right: the right ASIS lies at positive x.
    rasis = local[:, MARKERS.index("RASIS")]
    assert (rasis[:, 0] > 0.05).all()


def test_mirror_swaps_left_and_right_labels_of_keypoints_and_markers():
    rec = _recording(2, frames=50)
    names = MARKERS
    window = Window(rec.keypoints, rec.markers, 1.7, 70.0)
    mirrored = augment_window(window, INPUT_KEYPOINTS, names, replace(NO_AUGMENTATION, mirror_probability=1.0),
                              100.0, np.random.default_rng(0))
    k = {n: i for i, n in enumerate(INPUT_KEYPOINTS)}
    m = {n: i for i, n in enumerate(names)}
    centre = np.nanmean(rec.keypoints.reshape(-1, 3), axis=0) * [1, 1, 0]
    reflect = np.array([1.0, -1.0, 1.0])
    np.testing.assert_allclose(mirrored.keypoints[:, k["left_knee"]],
                               (rec.keypoints[:, k["right_knee"]] - centre) * reflect + centre, atol=1e-12)
    np.testing.assert_allclose(mirrored.markers[:, m["LASIS"]],
                               (rec.markers[:, m["RASIS"]] - centre) * reflect + centre, atol=1e-12)
    np.testing.assert_allclose(mirrored.markers[:, m["C7"]], (rec.markers[:, m["C7"]] - centre) * reflect + centre,
                               atol=1e-12)
    assert mirror_permutation(["left_hip", "nose", "right_hip"]).tolist() == [2, 1, 0]


def test_keypoint_errors_follow_their_parameters():
    rec = _recording(3, frames=2000)
    rng = np.random.default_rng(0)
    same = corrupt_keypoints(rec.keypoints, INPUT_KEYPOINTS, NO_AUGMENTATION, 100.0, rng)
    np.testing.assert_array_equal(same, rec.keypoints)
    noisy = corrupt_keypoints(rec.keypoints, INPUT_KEYPOINTS, replace(NO_AUGMENTATION, noise_m=0.01), 100.0, rng)
    assert np.std(noisy - rec.keypoints) == pytest.approx(0.01, rel=0.05)
    swaps = replace(NO_AUGMENTATION, swap_rate_hz=0.5, swap_duration_s=0.2)
    swapped = corrupt_keypoints(rec.keypoints, INPUT_KEYPOINTS, swaps, 100.0, rng)
    left, right = INPUT_KEYPOINTS.index("left_ankle"), INPUT_KEYPOINTS.index("right_ankle")
    inverted = np.all(swapped[:, left] == rec.keypoints[:, right], axis=1)
    assert 0.02 < inverted.mean() < 0.2  # stationary share 0.5·0.2 / (1 + 0.5·0.2) ≈ 0.09
    gaps = corrupt_keypoints(rec.keypoints, INPUT_KEYPOINTS, replace(NO_AUGMENTATION, dropout_rate_hz=0.5), 100.0,
                             rng)
    assert 0.02 < np.isnan(gaps[..., 0]).mean() < 0.2


def test_tiny_training_learns_and_the_augmenter_labels_its_output():
    config = preset("tiny", max_iterations=60, eval_every=10, patience=10)
    trained = train_augmenter([_recording(4)], INPUT_KEYPOINTS, MARKERS, config, holdout=[_recording(5)])
    errors = [r["holdout_error_mm"] for r in trained.log]
    assert len(errors) == 6 and trained.training["holdout"] == ["walk-5"]
    assert trained.holdout_error_mm == min(errors) < 0.8 * errors[0]
    augmenter = LabAugmenter(trained.net, trained.keypoint_names, trained.marker_names, config.rate_hz, "tiny",
                             "0" * 64)
    rec = _recording(6, frames=150)
    keypoints = Trajectories(rec.keypoints, INPUT_KEYPOINTS, 100.0)
    result = augmenter.augment(keypoints, 1.7, 70.0)
    assert result.model == "tiny" and result.sources["RASIS"] == "augmented"
    assert result.sources["left_hip"] == "detected"
    assert result.markers.metadata["marker_sources"]["augmenter"] == {"name": "tiny", "sha256": "0" * 64}
    assert np.isfinite(result.markers.select(trained.marker_names).points).all()


def test_early_stopping_keeps_the_best_weights():
    config = preset("tiny", max_iterations=200, eval_every=5, patience=2, learning_rate=0.5)
    trained = train_augmenter([_recording(7)], INPUT_KEYPOINTS, MARKERS,
                              config)
    assert trained.training["stopped"] == "early" and trained.log[-1]["iteration"] < 200
    assert trained.holdout_error_mm == min(r["holdout_error_mm"] for r in trained.log)
    assert trained.training["holdout"] == ["walk-7[300:]"]  # the last quarter, a block of time


def test_too_little_data_says_how_much_is_needed():
    with pytest.raises(InvalidDataset, match=r"too little training data: 25 frames .* at least 64 frames"):
        train_augmenter([_recording(8, frames=50)], INPUT_KEYPOINTS, ("RASIS",), preset("tiny"),
                        holdout=[_recording(9)])


def test_recording_without_the_input_markers_is_named():
    markers = procedural_walk(50, 100.0, rng=1)
    kept = [n for n in markers.names if n not in ("RFME", "LTAM")]
    with pytest.raises(UnknownMarkers, match=r"lacks the markers \['LTAM', 'RFME'\]") as info:
        training_recording("no-medial.trc", markers.select(kept), kept, 1.7, 70.0)
    assert info.value.fields["missing"] == ["LTAM", "RFME"]


def test_bad_parameters_are_refused():
    with pytest.raises(InvalidConfig):
        AugmentationConfig(scale_range=(1.2, 0.8))
    with pytest.raises(InvalidConfig, match="unknown augmenter preset"):
        preset("huge")


def test_each_marker_is_anchored_to_its_nearest_keypoint():
    rec = _recording(10, frames=100)
    anchors = nearest_keypoints([Window(rec.keypoints, rec.markers, 1.7, 70.0)])
    anchor = {marker: INPUT_KEYPOINTS[k] for marker, k in zip(MARKERS, anchors, strict=True)}
    assert anchor["RFLE"] == "right_knee" and anchor["LTAM"] == "left_ankle" and anchor["RHME"] == "right_elbow"
    assert anchor["LFCC"] == "left_heel" and anchor["RUSP"] == "right_wrist"
