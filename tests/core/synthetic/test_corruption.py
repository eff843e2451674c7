import dataclasses

import numpy as np
import pytest

from anatomocap.core.errors import InvalidConfig
from anatomocap.core.synthetic.corruption import CorruptionModel, Event, corrupt, corrupt_with_events, limb_overlap

RATE = 50.0
C, F, K = 4, 3000, 10
PAIRS = [(0, 1), (2, 3), (4, 5), (6, 7), (8, 9)]


def _truth(seed: int = 0) -> np.ndarray:
    """(C, F, K, 2) true pixels: keypoints spread over a person-sized box, drifting slowly."""
    rng = np.random.default_rng(seed)
    base = rng.uniform([700, 300], [1200, 900], size=(C, 1, K, 2))
    drift = np.linspace(0, 50, F)[None, :, None, None]
    return base + drift


def _per_frame(rate_hz: float) -> float:
    return 1 - np.exp(-rate_hz / RATE)


def _stationary(start_hz: float, duration_s: float) -> float:
    on, off = _per_frame(start_hz), _per_frame(1 / duration_s)
    return on / (on + off)


def _runs(mask: np.ndarray) -> np.ndarray:
    """Lengths of the runs of True along axis 1 that neither start nor end at the edges."""
    lengths = []
    for row in mask.transpose(0, 2, 1).reshape(-1, mask.shape[1]):
        edges = np.flatnonzero(np.diff(np.concatenate([[0], row.astype(int), [0]])))
        for start, stop in zip(edges[::2], edges[1::2], strict=True):
            if start > 0 and stop < row.size:
                lengths.append(stop - start)
    return np.array(lengths)


def test_clean_model_reports_the_exact_projections():
    truth = _truth()
    keypoints = corrupt(truth, np.ones((C, F, K), bool), CorruptionModel.clean(), np.random.default_rng(0),
                        pairs=PAIRS)
    assert keypoints.dtype == np.float32 and keypoints.shape == (C, F, K, 3)
    np.testing.assert_allclose(keypoints[..., :2], truth, atol=1e-3)
    np.testing.assert_array_equal(keypoints[..., 2], 1.0)


def test_same_generator_state_gives_the_same_detections():
    truth, visible = _truth(), np.ones((C, F, K), bool)
    model = CorruptionModel.default()
    model = dataclasses.replace(model, limb_swap_rate_hz=5.0, limb_swap_overlap=5.0)
    limbs = [((0, 2), (1, 3)), ((4, 6, 8), (5, 7, 9))]
    first = corrupt_with_events(truth, visible, model, np.random.default_rng(7), pairs=PAIRS, limbs=limbs)
    second = corrupt_with_events(truth, visible, model, np.random.default_rng(7), pairs=PAIRS, limbs=limbs)
    other = corrupt_with_events(truth, visible, model, np.random.default_rng(8), pairs=PAIRS, limbs=limbs)
    np.testing.assert_array_equal(first.keypoints, second.keypoints)
    np.testing.assert_array_equal(first.events, second.events)
    assert (first.events == Event.LIMB_SWAPPED).sum() > 1000
    assert not np.array_equal(np.nan_to_num(first.keypoints), np.nan_to_num(other.keypoints))
    assert not np.array_equal(first.events == Event.LIMB_SWAPPED, other.events == Event.LIMB_SWAPPED)


def test_event_rates_match_the_model_parameters():
    model = dataclasses.replace(CorruptionModel.default(), occlusion_rate_hz=0.5, pair_swap_rate_hz=0.5,
                                outlier_probability=0.02, miss_probability=0.03, frame_miss_probability=0.01)
    events = corrupt_with_events(_truth(), np.ones((C, F, K), bool), model, np.random.default_rng(1),
                                 pairs=PAIRS, frame_rate=RATE).events
    missed = 1 - (1 - model.miss_probability) * (1 - model.frame_miss_probability)
    outlier = model.outlier_probability * (1 - missed)
    occluded_state = _stationary(model.occlusion_rate_hz, model.occlusion_duration_s)
    occluded = occluded_state * (1 - model.outlier_probability) * (1 - missed)
    swapped = (_stationary(model.pair_swap_rate_hz, model.swap_duration_s) * (1 - occluded_state)
               * (1 - model.outlier_probability) * (1 - missed))
    share = {event: np.mean(events == event) for event in Event}
    assert share[Event.MISSED] == pytest.approx(missed, rel=0.10)
    assert share[Event.OUTLIER] == pytest.approx(outlier, rel=0.10)
    assert share[Event.OCCLUDED] == pytest.approx(occluded, rel=0.15)
    assert share[Event.SWAPPED] == pytest.approx(swapped, rel=0.20)
    assert share[Event.DROPPED] == share[Event.NOT_VISIBLE] == 0.0
    # A swap hits both markers of a pair in the same frame.
    np.testing.assert_array_equal((events[..., 0::2] == Event.SWAPPED) & (events[..., 1::2] == Event.SWAPPED),
                                  ((events[..., 0::2] == Event.SWAPPED) | (events[..., 1::2] == Event.SWAPPED))
                                  & (events[..., 0::2] != Event.MISSED) & (events[..., 1::2] != Event.MISSED)
                                  & (events[..., 0::2] != Event.OUTLIER) & (events[..., 1::2] != Event.OUTLIER)
                                  & (events[..., 0::2] != Event.OCCLUDED) & (events[..., 1::2] != Event.OCCLUDED))


def test_burst_lengths_are_geometric_with_the_model_mean():
    model = dataclasses.replace(CorruptionModel.default(), occlusion_rate_hz=0.5, pair_swap_rate_hz=0.0,
                                outlier_probability=0.0, miss_probability=0.0, frame_miss_probability=0.0)
    events = corrupt_with_events(_truth(), np.ones((C, F, K), bool), model, np.random.default_rng(2),
                                 frame_rate=RATE).events
    lengths = _runs(events == Event.OCCLUDED)
    assert lengths.size > 500
    assert lengths.mean() == pytest.approx(1 / _per_frame(1 / model.occlusion_duration_s), rel=0.08)


def test_clean_errors_follow_the_confidence_scaled_noise():
    model = CorruptionModel.default()
    truth = _truth()
    out = corrupt_with_events(truth, np.ones((C, F, K), bool), model, np.random.default_rng(3), pairs=PAIRS)
    clean = out.events == Event.CLEAN
    confidence = out.keypoints[..., 2][clean].astype(np.float64)
    assert confidence.mean() == pytest.approx(model.confidence_mean, abs=0.003)
    assert confidence.std() == pytest.approx(model.confidence_std, abs=0.003)
    sigma = np.hypot(model.noise_px * (1 + model.noise_confidence_gain * (1 - confidence)), model.bias_px)
    z = (out.keypoints[..., :2][clean] - truth[clean]) / sigma[:, None]
    assert z.std(axis=0) == pytest.approx([1.0, 1.0], rel=0.03)
    assert np.mean(np.abs(z) < 1.959964) == pytest.approx(0.95, abs=0.005)
    # Low confidence means larger errors: the worst-scoring fifth errs more than the best fifth.
    error = np.linalg.norm(out.keypoints[..., :2][clean] - truth[clean], axis=1)
    low, high = np.quantile(confidence, [0.2, 0.8])
    assert np.median(error[confidence < low]) > 1.3 * np.median(error[confidence > high])


def test_swapped_keypoints_take_the_mirror_position_at_normal_confidence():
    model = dataclasses.replace(CorruptionModel.default(), pair_swap_rate_hz=1.0)
    truth = _truth()
    out = corrupt_with_events(truth, np.ones((C, F, K), bool), model, np.random.default_rng(4), pairs=PAIRS)
    mirror = np.array([j for pair in PAIRS for j in pair[::-1]])
    swapped = out.events == Event.SWAPPED
    assert swapped.sum() > 1000
    xy = out.keypoints[..., :2]
    to_mirror = np.linalg.norm(xy - truth[:, :, mirror], axis=-1)[swapped]
    to_own = np.linalg.norm(xy - truth, axis=-1)[swapped]
    apart = np.linalg.norm(truth - truth[:, :, mirror], axis=-1)[swapped] > 40
    assert np.median(to_mirror) < 6 and np.all(to_mirror[apart] < to_own[apart]) and apart.mean() > 0.8
    assert out.keypoints[..., 2][swapped].mean() == pytest.approx(model.confidence_mean, abs=0.01)


def test_occlusion_guesses_drift_linearly_at_low_confidence():
    model = dataclasses.replace(CorruptionModel.default(), noise_px=0.0, bias_px=0.0, occlusion_rate_hz=1.0,
                                pair_swap_rate_hz=0.0, outlier_probability=0.0, miss_probability=0.0,
                                frame_miss_probability=0.0)
    truth = _truth()
    out = corrupt_with_events(truth, np.ones((C, F, K), bool), model, np.random.default_rng(5))
    occluded = out.events == Event.OCCLUDED
    confidence = out.keypoints[..., 2][occluded]
    assert confidence.min() >= model.occlusion_confidence_min - 1e-6
    assert confidence.max() <= model.occlusion_confidence_max + 1e-6
    offset = out.keypoints[..., :2].astype(np.float64) - truth
    # Inside a burst the offset is a straight line in time: second differences vanish.
    inner = occluded[:, :-2] & occluded[:, 1:-1] & occluded[:, 2:]
    curvature = offset[:, 2:] - 2 * offset[:, 1:-1] + offset[:, :-2]
    assert np.abs(curvature[inner]).max() < 1e-3
    # The first frame of each burst carries the start offset, N(0, occlusion_offset_px) per axis.
    first = occluded.copy()
    first[:, 1:] &= ~occluded[:, :-1]
    first[:, 0] = False
    assert offset[first].std() == pytest.approx(model.occlusion_offset_px, rel=0.08)
    # Its per-frame change is the drift velocity × frame period, N(0, drift/rate) per axis.
    step = offset[:, 1:] - offset[:, :-1]
    assert step[occluded[:, 1:] & occluded[:, :-1]].std() == pytest.approx(model.occlusion_drift_px_s / RATE,
                                                                           rel=0.15)


def test_self_occlusion_score_raises_bursts_and_lowers_confidence():
    model = CorruptionModel.default()
    truth, visible = _truth(), np.ones((C, F, K), bool)
    hidden = corrupt_with_events(truth, visible, model, np.random.default_rng(6), occlusion=np.ones((C, F, K)))
    facing = corrupt_with_events(truth, visible, model, np.random.default_rng(6), occlusion=np.zeros((C, F, K)))
    share_hidden = np.mean(hidden.events == Event.OCCLUDED)
    share_facing = np.mean(facing.events == Event.OCCLUDED)
    not_missed = (1 - model.miss_probability) * (1 - model.frame_miss_probability) * (1 - model.outlier_probability)
    assert share_hidden == pytest.approx(
        _stationary(model.occlusion_rate_hidden_hz, model.occlusion_duration_s) * not_missed, rel=0.15)
    assert share_facing == pytest.approx(
        _stationary(model.occlusion_rate_hz, model.occlusion_duration_s) * not_missed, rel=0.30)
    clean_hidden = hidden.keypoints[..., 2][hidden.events == Event.CLEAN]
    assert clean_hidden.mean() == pytest.approx(model.confidence_mean * (1 - model.occlusion_confidence_loss),
                                                abs=0.005)


def test_outliers_fall_near_the_person_with_random_confidence():
    model = dataclasses.replace(CorruptionModel.default(), outlier_probability=0.05)
    truth = _truth()
    out = corrupt_with_events(truth, np.ones((C, F, K), bool), model, np.random.default_rng(7))
    outlier = out.events == Event.OUTLIER
    low = truth.min(axis=2, keepdims=True) - model.outlier_margin_px
    high = truth.max(axis=2, keepdims=True) + model.outlier_margin_px
    xy = out.keypoints[..., :2]
    assert np.all((xy >= low - 1e-3) & (xy <= high + 1e-3), axis=-1)[outlier].all()
    assert np.median(np.linalg.norm(xy - truth, axis=-1)[outlier]) > 50
    assert out.keypoints[..., 2][outlier].mean() == pytest.approx(0.5, abs=0.02)


def test_hidden_and_out_of_image_points_are_not_detected():
    model = dataclasses.replace(CorruptionModel.default(), outlier_probability=0.2)
    truth = _truth()
    truth[0, :10, 3] = np.nan
    visible = np.isfinite(truth).all(axis=-1)
    visible[1, :, 0] = False
    out = corrupt_with_events(truth, visible, model, np.random.default_rng(8), image_size_px=(1100, 1200))
    not_visible = out.events == Event.NOT_VISIBLE
    assert not_visible[0, :10, 3].all() and not_visible[1, :, 0].all()
    assert not_visible.sum() == 10 + F
    undetected = np.isin(out.events, [Event.NOT_VISIBLE, Event.MISSED, Event.DROPPED])
    np.testing.assert_array_equal(np.isnan(out.keypoints[..., 0]), undetected)
    np.testing.assert_array_equal(out.keypoints[..., 2][undetected], 0.0)
    assert (out.events == Event.DROPPED).sum() > 100  # outliers beyond x = 1099
    assert np.nanmax(out.keypoints[..., 0]) <= 1099


@pytest.mark.parametrize("field, value", [
    ("miss_probability", 1.5), ("noise_px", -1.0), ("occlusion_duration_s", 0.0), ("confidence_std", 0.5),
    ("occlusion_confidence_min", 0.9), ("pair_swap_rate_hz", float("nan")), ("limb_swap_rate_hz", -1.0),
    ("limb_swap_overlap", 0.0), ("limb_swap_coupling", 1.5),
])
def test_invalid_parameters_are_rejected_by_name(field, value):
    with pytest.raises(InvalidConfig) as error:
        dataclasses.replace(CorruptionModel.default(), **{field: value})
    assert error.value.fields["field"] == field


def test_presets_and_shape_checks():
    assert CorruptionModel.preset("default") == CorruptionModel()
    assert CorruptionModel.preset("harsh").miss_probability > CorruptionModel().miss_probability
    assert CorruptionModel.preset("clean").as_dict()["noise_px"] == 0.0
    with pytest.raises(InvalidConfig, match="unknown corruption preset"):
        CorruptionModel.preset("medium")
    with pytest.raises(InvalidConfig):
        corrupt(np.zeros((2, 3, 4, 2)), np.ones((2, 3, 5), bool), CorruptionModel(), np.random.default_rng(0))
    with pytest.raises(InvalidConfig):
        corrupt(np.zeros((2, 3, 4, 2)), np.ones((2, 3, 4), bool), CorruptionModel(), np.random.default_rng(0),
                pairs=[(0, 4)])


# A hand-made limb: side A (keypoints 0, 1, 2) is a vertical bar at x = 600 px, y = 400, 500, 600; side B
# (3, 4, 5, the mirrors of 0, 1, 2) is the same bar upside down, its centroid a camera-dependent distance
# to the right. Each side's RMS radius about its centroid is sqrt((100² + 0 + 100²) / 3) px. Keypoints 6, 7
# are an unrelated left/right pair that belongs to no limb.
LIMB = ((0, 1, 2), (3, 4, 5))
LIMB_PAIRS = [(0, 3), (1, 4), (2, 5), (6, 7)]
LIMB_SIZE_PX = np.sqrt(2e4 / 3)


def _limb_truth(distances_px, n_frames: int) -> np.ndarray:
    """(C, F, 8, 2): camera c sees the two sides' centroids ``distances_px[c]`` apart."""
    truth = np.empty((len(distances_px), n_frames, 8, 2))
    for c, distance in enumerate(distances_px):
        truth[c, :, :3] = [[600, 400], [600, 500], [600, 600]]
        truth[c, :, 3:6] = [[600 + distance, 600], [600 + distance, 500], [600 + distance, 400]]
        truth[c, :, 6:] = [[900, 300], [1000, 300]]
    return truth


def _only_limb_swaps(**changes) -> CorruptionModel:
    return dataclasses.replace(CorruptionModel.default(), occlusion_rate_hz=0.0, occlusion_rate_hidden_hz=0.0,
                               pair_swap_rate_hz=0.0, outlier_probability=0.0, miss_probability=0.0,
                               frame_miss_probability=0.0, **changes)


def test_limb_overlap_by_hand():
    half_size = 0.5 * LIMB_SIZE_PX
    truth = _limb_truth([0.0, half_size, 2 * LIMB_SIZE_PX, 10 * LIMB_SIZE_PX], 2)
    visible = np.ones(truth.shape[:3], bool)
    visible[:, 1, 2] = False  # frame 1: only the pairs (0, 3) and (1, 4) count
    overlap = limb_overlap(truth, visible, [LIMB], 0.5)
    assert overlap.shape == (4, 2, 1)
    # Frame 0: centroid distance / (0.5 · size) = 0, 1, 4, 20.
    np.testing.assert_allclose(overlap[:, 0, 0], np.exp(-0.5 * np.array([0.0, 1.0, 16.0, 400.0])), rtol=1e-12)
    # Frame 1: the sides are (600, 400), (600, 500) and (600 + d, 600), (600 + d, 500): centroids 100 px apart
    # vertically, RMS radius 50 px each.
    d = np.array([0.0, half_size, 2 * LIMB_SIZE_PX, 10 * LIMB_SIZE_PX])
    np.testing.assert_allclose(overlap[:, 1, 0], np.exp(-0.5 * (np.hypot(d, 100.0) / 25.0) ** 2), rtol=1e-12)
    # Sides of different sizes: the limb's size is their mean.
    stretched = truth.copy()
    stretched[..., 3:6, 1] = 500 + 2 * (stretched[..., 3:6, 1] - 500)
    expected = np.exp(-0.5 * (d / (0.5 * 1.5 * LIMB_SIZE_PX)) ** 2)
    np.testing.assert_allclose(limb_overlap(stretched, np.ones_like(visible), [LIMB], 0.5)[:, 0, 0], expected,
                               rtol=1e-12)
    # One visible pair has no size: no overlap; nor has a limb whose markers coincide.
    one_pair = np.zeros_like(visible)
    one_pair[..., [0, 3]] = True
    assert limb_overlap(truth, one_pair, [LIMB], 0.5).max() == 0.0
    assert limb_overlap(np.full_like(truth, 700.0), visible, [LIMB], 0.5).max() == 0.0


def test_limb_inversion_moves_every_visible_marker_of_the_limb_at_normal_confidence():
    model = dataclasses.replace(CorruptionModel.default(), limb_swap_rate_hz=3.0)
    truth = _limb_truth([20.0, 20.0, 20.0], 3000)
    visible = np.ones(truth.shape[:3], bool)
    visible[:, :500, 1] = False  # the limb is partly hidden at first (its sides still overlap)
    out = corrupt_with_events(truth, visible, model, np.random.default_rng(11), pairs=LIMB_PAIRS,
                              limbs=[LIMB])
    events = out.events[..., :6]
    inverted = events == Event.LIMB_SWAPPED
    masked = np.isin(events, [Event.OCCLUDED, Event.OUTLIER, Event.MISSED])
    # Later frames: whenever one marker of the limb is inverted, all six are (or a higher kind masks them).
    later = inverted[:, 500:].any(axis=-1)
    assert later.sum() > 1000
    assert (inverted | masked)[:, 500:][later].all()
    assert inverted[:, 500:].all(axis=-1).sum() > 0.8 * later.sum()
    # Early frames: the pairs visible on both sides swap together, the marker whose mirror is hidden does not.
    early = inverted[:, :500, [0, 2, 3, 5]].any(axis=-1)
    assert early.sum() > 150
    assert (inverted | masked)[:, :500, [0, 2, 3, 5]][early].all()
    assert not inverted[:, :500, [1, 4]].any()
    assert (out.events[:, :500, 1] == Event.NOT_VISIBLE).all()
    # The pair outside the limb is never part of a limb inversion.
    assert not np.isin(out.events[..., 6:], [Event.LIMB_SWAPPED]).any()
    # Each inverted marker lies at its mirror's place, at a clean detection's confidence.
    mirror = np.array([3, 4, 5, 0, 1, 2])
    xy = out.keypoints[..., :6, :2]
    to_mirror = np.linalg.norm(xy - truth[:, :, mirror], axis=-1)[inverted]
    to_own = np.linalg.norm(xy - truth[..., :6, :], axis=-1)[inverted]
    far = np.linalg.norm(truth[..., :6, :] - truth[:, :, mirror], axis=-1)[inverted] > 100
    assert np.median(to_mirror) < 6 and np.all(to_mirror[far] < to_own[far]) and far.mean() > 0.6
    assert out.keypoints[..., :6, 2][inverted].mean() == pytest.approx(model.confidence_mean, abs=0.01)


def test_limb_inversion_hazard_grows_as_the_limbs_overlap_in_the_image():
    # The sides' centroids coincide in camera 0, are half a limb size apart in camera 1, one size in camera 2
    # and ten sizes in camera 3. Tolerances: about 3 sampling standard deviations (bursts per camera: ~600,
    # ~500, ~130).
    model = _only_limb_swaps(limb_swap_rate_hz=2.0, limb_swap_coupling=0.0)
    distances = np.array([0.0, 0.5, 1.0, 10.0]) * LIMB_SIZE_PX
    truth = _limb_truth(distances, 20000)
    events = corrupt_with_events(truth, np.ones(truth.shape[:3], bool), model, np.random.default_rng(12),
                                 pairs=LIMB_PAIRS, limbs=[LIMB], frame_rate=RATE).events
    share = np.mean(events[..., :6] == Event.LIMB_SWAPPED, axis=(1, 2))
    overlap = np.exp(-0.5 * (distances / (model.limb_swap_overlap * LIMB_SIZE_PX)) ** 2)
    expected = [_stationary(model.limb_swap_rate_hz * o, model.swap_duration_s) for o in overlap]
    assert share[0] == pytest.approx(expected[0], rel=0.12)
    assert share[1] == pytest.approx(expected[1], rel=0.12)
    assert share[2] == pytest.approx(expected[2], rel=0.3)
    assert share[0] > share[1] > 3 * share[2] > 0 and share[3] == 0.0
    # Bursts last a geometric number of frames with the model's mean.
    lengths = _runs(events[:2, :, :1] == Event.LIMB_SWAPPED)
    assert lengths.mean() == pytest.approx(1 / _per_frame(1 / model.swap_duration_s), rel=0.1)


def test_coupled_cameras_invert_together_with_unchanged_rates():
    truth = _limb_truth([0.0, 0.0, 0.0], 20000)
    visible = np.ones(truth.shape[:3], bool)
    runs = {}
    for coupling in (0.0, 0.5, 1.0):
        model = _only_limb_swaps(limb_swap_rate_hz=2.0, limb_swap_coupling=coupling)
        events = corrupt_with_events(truth, visible, model, np.random.default_rng(13), limbs=[LIMB]).events
        runs[coupling] = events[..., 0] == Event.LIMB_SWAPPED
        # Each camera keeps the stationary share of its own chain, whatever the coupling (±3 sampling SDs).
        np.testing.assert_allclose(runs[coupling].mean(axis=1),
                                   _stationary(model.limb_swap_rate_hz, model.swap_duration_s), rtol=0.12)
    # Fully coupled cameras with the same view err in exactly the same frames ...
    np.testing.assert_array_equal(runs[1.0][0], runs[1.0][1])
    np.testing.assert_array_equal(runs[1.0][0], runs[1.0][2])
    # ... independent ones only by chance, and half-coupled ones in between.
    together = {c: np.mean(r[0] & r[1]) / np.mean(r[0]) for c, r in runs.items()}
    assert together[0.0] == pytest.approx(runs[0.0][1].mean(), rel=0.15)
    assert together[0.0] + 0.2 < together[0.5] < together[1.0] - 0.2


def test_limbs_must_be_consistent():
    truth, visible = _truth()[:, :5], np.ones((C, 5, K), bool)
    model = CorruptionModel.default()
    rng = np.random.default_rng(0)
    for limbs, pairs in ((([0, 2], [1]), ()), (([0, 2], [1, 10]), ()), (([0, 2], [1, 2]), ()),
                         (([0], [2]), PAIRS), (([], []), ())):
        with pytest.raises(InvalidConfig) as error:
            corrupt(truth, visible, model, rng, pairs=pairs, limbs=[limbs])
        assert error.value.fields["field"] == "limbs"
    with pytest.raises(InvalidConfig):
        limb_overlap(truth, visible, [([0, 2], [1, 3])], 0.0)
