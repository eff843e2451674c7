"""The lab augmenter's core: OpenCap's augmenter plus the lab's correction in the segments' frames — exactly
OpenCap at the start, training that recovers a known placement, a held-out check on real recordings, the
keypoint errors of the noisy copies, and refusals of a mismatched base or marker set."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from anatomocap.core.augmenter_training.augmentations import as_triangulated, corrupt_keypoints, mirror_permutation
from anatomocap.core.augmenter_training.config import NO_AUGMENTATION, AugmenterTrainingConfig, preset
from anatomocap.core.augmenter_training.data import INPUT_KEYPOINTS, lab_marker_names, training_recording
from anatomocap.core.augmenter_training.residual import (
    UP_WORLD,
    ResidualAugmenter,
    ResidualCorrection,
    marker_rotations,
)
from anatomocap.core.augmenter_training.segment_frames import (
    ELBOW_PLANE_FROM_DEG,
    ELBOW_PLANE_FULL_DEG,
    MARKER_SEGMENTS,
    elbow_plane_weight,
    segment_frames,
)
from anatomocap.core.augmenter_training.train import train_residual
from anatomocap.core.errors import InvalidAugmenterModel, InvalidConfig, InvalidDataset, UnknownMarkers
from anatomocap.core.synthetic.procedural import procedural_walk
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.augmenter_model import load_opencap_lstm
from anatomocap.pipeline.augmenter_training import prepare, read_recordings

MARKERS = lab_marker_names([procedural_walk(2, rng=1)])


@pytest.fixture(scope="module")
def opencap():
    return load_opencap_lstm()


def _recording(seed: int, frames: int = 300, rate: float = 100.0, height: float = 1.7):
    markers = procedural_walk(frames, rate, rng=seed, height_m=height)
    return training_recording(f"walk-{seed}", markers, lab_marker_names([markers]), height, 70.0)


def _keypoints(rec) -> Trajectories:
    return Trajectories(rec.keypoints, INPUT_KEYPOINTS, 1.0 / rec.frame_period_s, rec.time_s)


def _yaw(points: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return points @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]).T


def test_the_untrained_residual_is_exactly_opencap(opencap):
    keypoints = _keypoints(_recording(1, frames=120))
    names = tuple(n for n in MARKERS if n in MARKER_SEGMENTS)
    ours = ResidualAugmenter(opencap, ResidualCorrection.zero(names, opencap), "lab", "1" * 64)
    result, theirs = ours.augment(keypoints, 1.7, 70.0), opencap.augment(keypoints, 1.7, 70.0)
    np.testing.assert_array_equal(result.markers.points, theirs.markers.points)
    assert result.markers.names == theirs.markers.names and result.sources == theirs.sources
    assert result.model == "lab" and result.markers.metadata["marker_sources"]["augmenter"]["sha256"] == "1" * 64
    assert result.details["base"] == {"name": opencap.name, "sha256": opencap.sha256}
    assert len(names) == 29 and result.details["frames_without_segment_frame"] == 0


def test_segment_frames_are_rotations_that_turn_with_the_body():
    rec = _recording(2, frames=80)
    frames = segment_frames(rec.keypoints, INPUT_KEYPOINTS, UP_WORLD)
    turned = segment_frames(_yaw(rec.keypoints, 1.3) + [2.0, -1.0, 0.0], INPUT_KEYPOINTS, UP_WORLD)
    c, s = np.cos(1.3), np.sin(1.3)
    yaw = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    for name, rotation in frames.items():
        np.testing.assert_allclose(np.einsum("fji,fjk->fik", rotation, rotation), np.broadcast_to(np.eye(3),
                                   rotation.shape), atol=1e-9, err_msg=name)
        np.testing.assert_allclose(np.linalg.det(rotation), 1.0, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(turned[name], yaw @ rotation, atol=1e-9, err_msg=name)
    # the thigh frame's z runs from the knee up to the hip; the foot's y from the heel to the toe
    k = {n: i for i, n in enumerate(INPUT_KEYPOINTS)}
    thigh = rec.keypoints[:, k["right_hip"]] - rec.keypoints[:, k["right_knee"]]
    np.testing.assert_allclose(frames["right_thigh"][..., 2], thigh / np.linalg.norm(thigh, axis=1)[:, None],
                               atol=1e-12)
    assert (frames["left_foot"][..., 1] @ (rec.keypoints[:, k["left_big_toe"]] - rec.keypoints[:, k["left_heel"]])
            .T).diagonal().min() > 0


def _bent_arm(rec, flexion_deg: float, turn_rad: np.ndarray):
    """The recording's keypoints with the right wrist placed at ``flexion_deg`` of elbow flexion, the flexion
    plane turned by ``turn_rad`` (F,) about the humerus; and the ``"trunk-x"`` upper arm's x and y, a and b
    (the turn is about z from a toward b)."""
    k = {n: i for i, n in enumerate(INPUT_KEYPOINTS)}
    points = rec.keypoints.copy()
    elbow = points[:, k["right_elbow"]]
    a, _, z = np.moveaxis(segment_frames(points, INPUT_KEYPOINTS, UP_WORLD, "trunk-x")["right_upper_arm"], -1, 0)
    b = np.cross(z, a)
    flexion = np.radians(flexion_deg)
    bend = np.cos(turn_rad)[:, None] * b - np.sin(turn_rad)[:, None] * a
    points[:, k["right_wrist"]] = elbow + 0.25 * (-np.cos(flexion) * z + np.sin(flexion) * bend)
    return points, a, b


def test_the_elbow_plane_arm_frames_see_the_humerus_turn_where_the_elbow_is_bent():
    rec = _recording(2, frames=40)
    turn = np.linspace(-0.9, 0.9, 40)
    points, a, b = _bent_arm(rec, 60.0, turn)
    bent = segment_frames(points, INPUT_KEYPOINTS, UP_WORLD, "elbow-plane")
    old = segment_frames(points, INPUT_KEYPOINTS, UP_WORLD, "trunk-x")
    expected = np.cos(turn)[:, None] * a + np.sin(turn)[:, None] * b
    # the hinge axis is square to the humerus and the forearm: both arm segments' x
    for segment in ("right_upper_arm", "right_forearm"):
        np.testing.assert_allclose(bent[segment][..., 0], expected, atol=1e-9, err_msg=segment)
        np.testing.assert_allclose(np.linalg.det(bent[segment]), 1.0, atol=1e-9, err_msg=segment)
    np.testing.assert_allclose(old["right_upper_arm"][..., 0], a, atol=1e-9)  # trunk-x cannot see the turn
    for name in old:
        if not name.endswith(("upper_arm", "forearm")):  # the other segments are as they were
            np.testing.assert_array_equal(bent[name], old[name], err_msg=name)
    # a nearly straight elbow keeps today's frame; half-way the x lies between the two
    straight, _, _ = _bent_arm(rec, ELBOW_PLANE_FROM_DEG - 5, turn)
    for segment in ("right_upper_arm", "right_forearm"):
        np.testing.assert_allclose(segment_frames(straight, INPUT_KEYPOINTS, UP_WORLD, "elbow-plane")[segment],
                                   segment_frames(straight, INPUT_KEYPOINTS, UP_WORLD, "trunk-x")[segment],
                                   atol=1e-12, err_msg=segment)
    half, _, _ = _bent_arm(rec, 0.5 * (ELBOW_PLANE_FROM_DEG + ELBOW_PLANE_FULL_DEG), turn)
    x = segment_frames(half, INPUT_KEYPOINTS, UP_WORLD, "elbow-plane")["right_upper_arm"][..., 0]
    seen = np.arctan2(np.sum(x * b, axis=1), np.sum(x * a, axis=1))
    assert np.all(np.abs(seen[turn != 0]) > 0.2 * np.abs(turn[turn != 0]))
    assert np.all(np.abs(seen) < np.abs(turn) + 1e-12)
    np.testing.assert_allclose(elbow_plane_weight(np.array([0.0, ELBOW_PLANE_FROM_DEG, 22.5, ELBOW_PLANE_FULL_DEG,
                                                            90.0])), [0, 0, 0.5, 1, 1])
    with pytest.raises(InvalidConfig, match="unknown segment frame definition 'isb'"):
        segment_frames(points, INPUT_KEYPOINTS, UP_WORLD, "isb")
    with pytest.raises(InvalidAugmenterModel, match="segment frames 'isb'"):
        ResidualCorrection(("RHLE",), np.zeros((1, 3)), "base", "0" * 64, "isb")


def test_training_recovers_a_known_placement_and_lowers_the_error(opencap):
    """A lab whose markers are OpenCap's own moved by known vectors in their segments' frames: training finds
    the vectors (the clean copy only, so the targets are exact)."""
    names = ("RFLE", "LTAM", "RASIS", "RFCC", "LHLE")
    true_m = np.array([[0.010, -0.006, 0.0], [0.0, 0.008, -0.005], [-0.009, 0.0, 0.006], [0.0, -0.011, 0.0],
                       [0.006, 0.006, 0.006]])  # 9-12 mm, inside the 20 mm bound
    recordings = []
    for seed in (3, 4):
        rec = _recording(seed)
        base = opencap.augment(_keypoints(rec), 1.7, 70.0).markers.select(names).points
        lab = base + np.einsum("fmij,mj->fmi", marker_rotations(rec.keypoints, INPUT_KEYPOINTS, names), true_m)
        recordings.append(replace(rec, markers=lab))
    config = preset("tiny", noisy_draws=0, max_iterations=150, prior_s=0.0)
    trained = train_residual(recordings[:1], INPUT_KEYPOINTS, names, opencap, config, holdout=recordings[1:])
    np.testing.assert_allclose(trained.correction.offsets_m, true_m, atol=0.0015)
    assert trained.train_error_mm < 1.5 and trained.base_train_error_mm > 8.0
    assert trained.holdout_error_mm < 1.5 and trained.base_holdout_error_mm > 8.0
    errors = [r["train_error_mm"] for r in trained.log]
    assert errors[-1] < 0.5 * errors[0] and len(errors) == 15
    # the pull toward zero and the bound: a prior of many seconds shrinks every correction, none exceeds 20 mm
    pulled = train_residual(recordings[:1], INPUT_KEYPOINTS, names, opencap, replace(config, prior_s=30.0))
    assert (np.linalg.norm(pulled.correction.offsets_m, axis=1) < 0.5 * np.linalg.norm(true_m, axis=1)).all()
    far = [replace(recordings[0], markers=recordings[0].markers + [0.3, 0.0, 0.0])]
    bounded = train_residual(far, INPUT_KEYPOINTS, names, opencap, config)
    assert np.linalg.norm(bounded.correction.offsets_m, axis=1).max() < 0.020


def test_held_out_real_recording_of_the_same_lab(opencap, shared_data):
    """Learnt from RRIS walking (3.6 s), tested on the same lab's static trial, never seen: below OpenCap's
    error and within issue 29's 25 mm goal."""
    walking, static = read_recordings([shared_data / "mocap" / "rris-walking.tsv",
                                       shared_data / "mocap" / "rris-static.tsv"])
    (train,), lab = prepare([walking])
    (held,), _ = prepare([static], lab)
    trained = train_residual([train], INPUT_KEYPOINTS, lab, opencap, preset("tiny"), holdout=[held])
    assert trained.holdout_error_mm < 0.8 * trained.base_holdout_error_mm
    assert trained.holdout_error_mm <= 25.0
    assert trained.training["not_given"] == ["RTEMP", "RHEAD", "LHEAD", "LTEMP", "STER", "XPRO", "T10"]


def test_the_gate_keeps_a_correction_that_holds_on_other_blocks_and_zeroes_one_that_does_not(opencap, shared_data):
    """RRIS walking (real keypoints, 3.6 s): the lab's LTAM sits 12 mm from OpenCap's, the same in every frame
    (kept); its RFLE sits 12 mm one way in the first two thirds and the other way in the last third, so the
    correction learnt on the first three blocks is wrong on the fourth (zeroed: OpenCap's place, where the
    ungated training moves it); its RFCC is OpenCap's own (nothing to gain on any block: zeroed by the
    margin)."""
    (walking,) = read_recordings([shared_data / "mocap" / "rris-walking.tsv"])
    (rec,), _ = prepare([walking])
    names = ("LTAM", "RFLE", "RFCC")
    base = opencap.augment(_keypoints(rec), walking.height_m, walking.mass_kg).markers.select(names).points
    early = np.arange(len(rec.time_s)) < 2 * len(rec.time_s) // 3
    offsets = np.zeros((len(rec.time_s), 3, 3))
    offsets[:, 0] = [0.0, 0.012, 0.0]
    offsets[:, 1, 0] = np.where(early, 0.012, -0.012)
    lab = base + np.einsum("fmij,fmj->fmi", marker_rotations(rec.keypoints, INPUT_KEYPOINTS, names), offsets)
    rec = replace(rec, markers=lab)
    config = preset("tiny", noisy_draws=0, max_iterations=150, gate_blocks=4)
    gated = train_residual([rec], INPUT_KEYPOINTS, names, opencap, config)
    gate = gated.training["gate"]
    assert gate["kept"] == ["LTAM"] and gate["zeroed"] == ["RFLE", "RFCC"]
    assert min(gate["gain_mm"]["LTAM"]) > 8.0 and min(gate["gain_mm"]["RFLE"]) < -5.0
    np.testing.assert_allclose(gated.correction.offsets_m[0], [0.0, 0.012, 0.0], atol=0.0015)
    np.testing.assert_array_equal(gated.correction.offsets_m[1:], 0.0)
    # without the gate RFLE is moved toward the first two thirds' placement
    ungated = train_residual([rec], INPUT_KEYPOINTS, names, opencap, replace(config, gate_blocks=0))
    assert ungated.training["gate"] is None and ungated.correction.offsets_m[1, 0] > 0.008


def test_a_residual_on_another_base_or_marker_set_is_refused(opencap):
    names = ("RFLE", "RFME")
    other = ResidualCorrection(names, np.zeros((2, 3)), opencap.name, "f" * 64)
    with pytest.raises(InvalidAugmenterModel, match=r"a residual on top of opencap-lstm-v0.3 \(sha256 ffffffffffff…\)"
                                                     r", not of the installed opencap-lstm-v0.3") as info:
        ResidualAugmenter(opencap, other, "lab", "0" * 64)
    assert info.value.fields["installed_sha256"] == opencap.sha256
    renamed = ResidualCorrection(names, np.zeros((2, 3)), "marker-enhancer-v1", opencap.sha256)
    with pytest.raises(InvalidAugmenterModel, match="on top of marker-enhancer-v1"):
        ResidualAugmenter(opencap, renamed, "lab", "0" * 64)
    with pytest.raises(InvalidAugmenterModel, match=r"no segment carries: \['RHEAD'\]"):
        ResidualCorrection(("RHEAD",), np.zeros((1, 3)), opencap.name, opencap.sha256)


def test_too_little_data_says_how_much_is_needed(opencap):
    with pytest.raises(InvalidDataset, match=r"too little training data: 10 frames .* at least 20 frames"):
        train_residual([_recording(8, frames=10)], INPUT_KEYPOINTS, MARKERS, opencap, preset("tiny"))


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
    assert mirror_permutation(["left_hip", "nose", "right_hip"]).tolist() == [2, 1, 0]


def test_recording_without_the_input_markers_is_named():
    markers = procedural_walk(50, 100.0, rng=1)
    kept = [n for n in markers.names if n not in ("RFME", "LTAM")]
    with pytest.raises(UnknownMarkers, match=r"lacks the markers \['LTAM', 'RFME'\]") as info:
        training_recording("no-medial.trc", markers.select(kept), kept, 1.7, 70.0)
    assert info.value.fields["missing"] == ["LTAM", "RFME"]


def test_bad_parameters_are_refused():
    with pytest.raises(InvalidConfig, match="bound_mm"):
        AugmenterTrainingConfig(bound_mm=0.0)
    with pytest.raises(InvalidConfig, match="no dropouts"):
        AugmenterTrainingConfig(augmentation=replace(NO_AUGMENTATION, dropout_rate_hz=0.1))
    with pytest.raises(InvalidConfig, match="unknown augmenter preset"):
        preset("huge")


def test_noisy_copies_are_smoothed_as_the_pipeline_feeds_the_augmenter():
    """``smoothed``: the corrupted keypoints pass the temporal model's output smoother (7 Hz), as the service's
    default triangulation hands them on: white noise is cut, a slow offset and the motion are kept."""
    rec = _recording(3, frames=600)
    white = replace(NO_AUGMENTATION, noise_m=0.01)
    raw = corrupt_keypoints(rec.keypoints, INPUT_KEYPOINTS, white, 100.0, np.random.default_rng(0))
    smoothed = corrupt_keypoints(rec.keypoints, INPUT_KEYPOINTS, replace(white, smoothed=True), 100.0,
                                 np.random.default_rng(0))
    assert np.std(raw - rec.keypoints) == pytest.approx(0.01, rel=0.05)
    assert np.std(smoothed - rec.keypoints) < 0.5 * np.std(raw - rec.keypoints)
    clean = as_triangulated(rec.keypoints, 100.0)
    assert np.linalg.norm(clean - rec.keypoints, axis=-1).mean() < 0.001  # a walk passes the 7 Hz smoother
    slow = replace(NO_AUGMENTATION, bias_m=0.01, bias_time_s=0.3, smoothed=True)
    biased = corrupt_keypoints(rec.keypoints, INPUT_KEYPOINTS, slow, 100.0, np.random.default_rng(1))
    assert np.std(biased - rec.keypoints) > 0.7 * 0.01
    holed = rec.keypoints.copy()
    holed[100:130, 0] = np.nan  # 0.3 s: longer than the smoother bridges (max_gap_s 0.1 s)
    holed[300:305, 1] = np.nan  # 0.05 s: bridged
    out = as_triangulated(holed, 100.0)
    assert np.isnan(out[100:130, 0]).all() and np.isfinite(out[300:305, 1]).all()
    with pytest.raises(InvalidConfig, match="smoothed"):
        replace(NO_AUGMENTATION, smoothed="yes")
