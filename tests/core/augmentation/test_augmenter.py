import numpy as np
import pytest

from anatomocap.core.augmentation import Augmenter
from anatomocap.core.augmentation.names import APPROXIMATE_RRIS40, LOWER_RESPONSES, UPPER_RESPONSES
from anatomocap.core.augmentation.segments import SegmentPolicy, fill_short_gaps, segments
from anatomocap.core.detection.mediapipe_pose import MEDIAPIPE_KEYPOINTS
from anatomocap.core.errors import InvalidAugmenterModel, InvalidSubject, InvalidTrajectories, UnknownMarkers
from anatomocap.core.synthetic.procedural import procedural_walk
from anatomocap.core.synthetic.wild_keypoints import wild_keypoints
from anatomocap.io import augmenter_model
from anatomocap.io.augmenter_model import load_opencap_lstm
from anatomocap.io.ground_truth import read_ground_truth


@pytest.fixture(scope="module")
def augmenter():
    return load_opencap_lstm()


@pytest.fixture(scope="module")
def walk():
    return procedural_walk(240, 60.0, rng=2)


@pytest.fixture(scope="module")
def keypoints(walk):
    return wild_keypoints(walk)


def test_short_gaps_are_filled_long_ones_split_the_trial():
    time_s = np.arange(20) / 10.0
    values = np.arange(20, dtype=float)[:, None].repeat(3, axis=1)
    values[3:4] = np.nan  # 0.1 s: filled
    values[8:12] = np.nan  # 0.4 s: kept
    values[0] = np.nan  # edge: never extrapolated
    filled = fill_short_gaps(values, time_s, 0.15)
    np.testing.assert_allclose(filled[3], 3.0)
    assert np.isnan(filled[8:12]).all() and np.isnan(filled[0]).all()
    runs = segments(np.isfinite(filled).all(axis=1), time_s, 0.1)
    assert [(r.start, r.stop) for r in runs] == [(1, 8), (12, 20)]
    assert segments(np.array([True, False, True, True]), np.arange(4) / 10.0, 0.15) == []


def test_markers_are_labelled_detected_or_augmented_by_the_pinned_model(augmenter, keypoints):
    assert isinstance(augmenter, Augmenter)
    result = augmenter.augment(keypoints, 1.70, 68.0)
    assert result.detected_names == keypoints.names
    assert len(result.augmented_names) == len(LOWER_RESPONSES) + len(UPPER_RESPONSES)
    assert {"RASIS", "LPSIS", "RFLE", "LTAM", "C7", "RHLE", "LUSP", "RHJC_study", "r_thigh1_study"} \
        <= set(result.augmented_names)
    assert set(result.approximate) == APPROXIMATE_RRIS40
    assert result.sha256 == augmenter_model.MODEL_SHA256 and result.model == "opencap-lstm-v0.3"
    sources = result.markers.metadata["marker_sources"]
    assert sources["augmenter"] == {"name": "opencap-lstm-v0.3", "sha256": augmenter_model.MODEL_SHA256}
    assert sources["sources"]["RASIS"] == "augmented" and sources["sources"]["left_knee"] == "detected"
    assert np.isfinite(result.markers.points).all()
    assert result.details["derived_inputs"].keys() == {"Neck", "MidHip"}


def test_augmented_markers_land_near_the_true_ones_on_real_walking(augmenter, shared_data):
    truth = read_ground_truth(shared_data / "mocap" / "rris-walking.tsv")
    result = augmenter.augment(wild_keypoints(truth), 1.70, 65.0)
    errors_mm = {name: 1000 * np.nanmean(np.linalg.norm(result.markers.marker(name) - truth.marker(name), axis=1))
                 for name in result.augmented_names if name in truth.names}
    assert len(errors_mm) == 29
    print({name: round(value, 1) for name, value in errors_mm.items()})
    # OpenCap's published figure on the RRIS40 test set is 33.2 mm; perfect keypoints here give ~34 mm
    assert np.mean(list(errors_mm.values())) < 45.0
    assert errors_mm["RTAM"] < 25.0 and errors_mm["RACR"] < 25.0


def test_the_network_is_causal_and_each_long_gap_starts_a_new_segment(augmenter, keypoints):
    base = augmenter.augment(keypoints, 1.70, 68.0).markers
    later = keypoints.points.copy()
    later[150:] += 0.05
    changed = augmenter.augment(keypoints.with_points(later), 1.70, 68.0).markers
    np.testing.assert_allclose(changed.points[:150], base.points[:150], atol=1e-5)
    gapped = keypoints.points.copy()
    gapped[100:130, keypoints.index("right_knee")] = np.nan  # 0.5 s: beyond the 0.15 s limit
    gapped[50:53, keypoints.index("left_ankle")] = np.nan  # 0.05 s: filled
    result = augmenter.augment(keypoints.with_points(gapped), 1.70, 68.0)
    rasis = result.markers.marker("RASIS")
    assert np.isnan(rasis[100:130]).all() and np.isfinite(rasis[:100]).all() and np.isfinite(rasis[130:]).all()
    assert result.details["parts"]["v0.3_lower"]["segments"] == [[0, 100], [130, 240]]
    # the upper-body network does not use the knee: it runs through
    assert np.isfinite(result.markers.marker("RHLE")).all()


def test_a_trial_at_another_rate_is_resampled_to_the_trained_rate(augmenter):
    fast = wild_keypoints(procedural_walk(480, 120.0, rng=2))
    result = augmenter.augment(fast, 1.70, 68.0)
    native = load_opencap_lstm(trained_rate_hz=None).augment(fast, 1.70, 68.0)
    assert result.markers.n_frames == 480 and np.isfinite(result.markers.points).all()
    gap_mm = 1000 * np.linalg.norm(result.markers.marker("RFLE") - native.markers.marker("RFLE"), axis=1)
    assert np.median(gap_mm) > 0.1  # the rate reaches the network


def test_mediapipe_keypoints_get_derived_small_toes(augmenter, keypoints):
    mediapipe = keypoints.select([k for k in MEDIAPIPE_KEYPOINTS if k in keypoints.names])
    result = augmenter.augment(mediapipe, 1.70, 68.0)
    assert {"RSmallToe", "LSmallToe"} <= set(result.details["derived_inputs"])
    with_toes = augmenter.augment(keypoints, 1.70, 68.0)
    diff_mm = 1000 * np.nanmean(np.linalg.norm(result.markers.marker("RFMT5") - with_toes.markers.marker("RFMT5"),
                                               axis=1))
    assert diff_mm < 25.0


def test_bad_input_gets_one_clear_error(augmenter, keypoints):
    without = keypoints.select([k for k in keypoints.names if k != "right_knee"])
    with pytest.raises(UnknownMarkers, match="right_knee") as missing:
        augmenter.augment(without, 1.70, 68.0)
    assert missing.value.fields["missing"] == ["right_knee"]
    with pytest.raises(InvalidTrajectories, match="do not look like metres"):
        augmenter.augment(keypoints.with_points(keypoints.points * 1000), 1.70, 68.0)
    with pytest.raises(InvalidTrajectories, match="all gaps"):
        augmenter.augment(keypoints.with_points(np.full_like(keypoints.points, np.nan)), 1.70, 68.0)
    with pytest.raises(InvalidTrajectories, match="already holds augmented"):
        augmenter.augment(augmenter.augment(keypoints, 1.70, 68.0).markers, 1.70, 68.0)
    with pytest.raises(InvalidSubject, match=r"the subject's height \(m\), which is not recorded") as no_height:
        augmenter.augment(keypoints, None, 68.0)
    assert no_height.value.type == "invalid-subject" and no_height.value.fields["missing"] == ["height_m"]
    with pytest.raises(InvalidSubject, match=r"the subject's is 170 m \(heights are in metres, not cent") as tall:
        augmenter.augment(keypoints, 170.0, 68.0)
    assert tall.value.fields == {"field": "height_m", "value": 170.0}
    with pytest.raises(InvalidSubject, match="need a mass between 15 and 300 kg"):
        augmenter.augment(keypoints, 1.7, -3)
    with pytest.raises(Exception, match="max_gap_s"):
        SegmentPolicy(max_gap_s=-1)


def test_a_model_file_that_fails_its_pin_is_refused(monkeypatch):
    monkeypatch.setitem(augmenter_model.PINNED_SHA256, "v0.3_upper/std.npy", "0" * 64)
    with pytest.raises(InvalidAugmenterModel, match="v0.3_upper/std.npy"):
        load_opencap_lstm()


@pytest.mark.parametrize("layout", ["BODY_25", "HALPE_26"])
def test_openpose_layouts_use_their_own_neck_and_mid_hip(augmenter, keypoints, layout):
    from anatomocap.io.openpose_json import LAYOUTS

    mid_hip = {"BODY_25": "MidHip", "HALPE_26": "hip"}[layout]
    extra = {"Neck": 0.5 * (keypoints.marker("left_shoulder") + keypoints.marker("right_shoulder")) + [0, 0, 0.02],
             mid_hip: 0.5 * (keypoints.marker("left_hip") + keypoints.marker("right_hip"))}
    names = [n for n in LAYOUTS[layout] if n in keypoints.names or n in extra]
    points = np.stack([extra[n] if n in extra else keypoints.marker(n) for n in names], axis=1)
    result = augmenter.augment(keypoints.with_points(points, names), 1.70, 68.0)
    assert result.details["input_sources"]["MidHip"] == mid_hip and result.details["input_sources"]["Neck"] == "Neck"
    assert result.details["derived_inputs"] == {}
    assert np.isfinite(result.markers.marker("C7")).all()
