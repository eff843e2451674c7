import json

import numpy as np
import pytest

from anatomocap.core.errors import InvalidConfig, InvalidTrajectories, UnknownMarkers
from anatomocap.core.markerset import RRIS40_HAND_LABELS, RRIS40_LABELS, mirror
from anatomocap.core.synthetic.corruption import CorruptionModel, Event
from anatomocap.core.synthetic.procedural import procedural_walk
from anatomocap.core.synthetic.rig import ring_rig
from anatomocap.core.synthetic.scene import LIMBS, limb_groups, self_occlusion, simulate_scene
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.qualisys_tsv import read_qualisys_tsv


@pytest.fixture(scope="module")
def walk():
    return procedural_walk(1000, 200.0, rng=0)


@pytest.fixture(scope="module")
def rris_walking(shared_data):
    return read_qualisys_tsv(shared_data / "mocap" / "rris-walking.tsv")


def _triangulate_dlt(rig, keypoints_px: np.ndarray) -> np.ndarray:
    """Plain linear least squares (DLT, SVD) over all cameras: (C, F, K, 2) pixels -> (F, K, 3)."""
    rows = []
    for camera, pixels in zip(rig, keypoints_px, strict=True):
        projection = np.hstack([camera.cam_from_world_rotation, camera.translation[:, None]])
        normalized = camera.normalized(pixels.reshape(-1, 2))
        rows.append(normalized[:, :1] * projection[2] - projection[0])
        rows.append(normalized[:, 1:] * projection[2] - projection[1])
    system = np.stack(rows, axis=1)
    homogeneous = np.linalg.svd(system)[2][:, -1]
    return (homogeneous[:, :3] / homogeneous[:, 3:]).reshape(keypoints_px.shape[1:3] + (3,))


def test_scene_is_reproducible_from_the_seed_and_says_how_it_was_made(walk):
    model = CorruptionModel.default()
    first = simulate_scene(walk, None, model, 5)
    second = simulate_scene(walk, None, model, np.random.default_rng(5))
    other = simulate_scene(walk, None, model, 6)
    np.testing.assert_array_equal(first.detections.keypoints, second.detections.keypoints)
    np.testing.assert_array_equal(first.events, second.events)
    assert not np.array_equal(np.nan_to_num(first.detections.keypoints), np.nan_to_num(other.detections.keypoints))
    meta = first.detections.metadata
    assert meta["simulated"] is True and meta["seed"] == 5 and meta["corruption"] == model.as_dict()
    assert meta["rig"] == "fitted ring" and meta["exposure_s"] == 0.0039
    assert meta["ground_truth"]["generator"] == "procedural_walk"
    assert second.detections.metadata["rng_state"]["bit_generator"] == "PCG64"
    json.dumps(meta)  # goes into the detections file as JSON
    assert first.detections.keypoint_names == RRIS40_LABELS == first.ground_truth.names
    assert first.detections.camera_names == first.rig.names and first.detections.frame_rate == 50.0


@pytest.fixture(scope="module")
def default_scenes(walk):
    return [simulate_scene(walk, None, CorruptionModel.default(), seed) for seed in (1, 2, 3, 4)]


#: The limbs a detector inverts as a whole (right-side codes), as the corruption model's docstring states.
LEG = ("FLE", "FME", "TAM", "FAL", "FCC", "FMT1", "FMT5")
ARM = ("HLE", "HME", "RSP", "USP", "CAP", "HMC2")


def _overlap_by_definition(true_px, visible, right, left, scale):
    """The documented limb overlap, camera by camera and frame by frame: exp(−½ (d / (s·r))²)."""
    out = np.zeros(true_px.shape[:2])
    for c, f in np.ndindex(*out.shape):
        both = visible[c, f, right] & visible[c, f, left]
        if both.sum() >= 2:
            a, b = true_px[c, f, np.asarray(right)[both]], true_px[c, f, np.asarray(left)[both]]
            size = np.mean([np.sqrt(np.mean(np.sum((x - x.mean(axis=0)) ** 2, axis=1))) for x in (a, b)])
            out[c, f] = np.exp(-0.5 * (np.linalg.norm(a.mean(axis=0) - b.mean(axis=0)) / (scale * size)) ** 2)
    return out


def _expected_limb_inversion_share(true_px, visible, names, model, frame_rate=50.0):
    """Expected share of the leg and arm markers' visible keypoints that are inverted (before masking by
    occlusion, outliers and misses): the exact occupancy of each camera × limb chain, from its stationary
    start and the per-frame hazard, plus the single-pair share on the frames the limb leaves alone."""
    off = 1 - np.exp(-1 / (model.swap_duration_s * frame_rate))
    inverted = counted = 0.0
    for codes in (LEG, ARM):
        right = [names.index("R" + code) for code in codes if "R" + code in names]
        left = [names.index("L" + code) for code in codes if "L" + code in names]
        overlap = _overlap_by_definition(true_px, visible, right, left, model.limb_swap_overlap)
        on = 1 - np.exp(-model.limb_swap_rate_hz * overlap / frame_rate)
        occupancy = np.empty_like(on)
        occupancy[:, 0] = on[:, 0] / (on[:, 0] + off)
        for f in range(1, on.shape[1]):
            occupancy[:, f] = occupancy[:, f - 1] * (1 - off) + (1 - occupancy[:, f - 1]) * on[:, f]
        both = visible[:, :, right] & visible[:, :, left]
        inverted += 2 * (both * occupancy[..., None]).sum()
        counted += visible[:, :, right + left].sum()
    limb_share = inverted / counted
    pair_on = 1 - np.exp(-model.pair_swap_rate_hz / frame_rate)
    return limb_share + (1 - limb_share) * pair_on / (pair_on + off)


def test_default_detector_errors_look_like_a_real_keypoint_detector(default_scenes):
    model = CorruptionModel.default()
    scenes = default_scenes
    errors = np.concatenate([np.linalg.norm(s.detections.keypoints[..., :2] - s.true_px, axis=-1)[
        np.isfinite(s.detections.keypoints[..., 0])] for s in scenes])
    events = np.concatenate([s.events[s.visible] for s in scenes])
    # Median a few pixels, 95th percentile 10-20 px, a few per cent gross errors (shared/data/README.md).
    assert 2.0 < np.median(errors) < 5.0
    assert 8.0 < np.percentile(errors, 95) < 20.0
    assert 0.01 < np.mean(errors > 20) < 0.08
    missed = 1 - (1 - model.miss_probability) * (1 - model.frame_miss_probability)
    assert np.mean(events == Event.MISSED) == pytest.approx(missed, rel=0.15)
    assert np.mean(events == Event.OUTLIER) == pytest.approx(model.outlier_probability * (1 - missed), rel=0.2)
    # Single-pair swaps: the stationary share of the per-pair chain, for the 36 of 40 markers that have a
    # mirror, where no other kind masks them (about 60 bursts here, so about ±25 % sampling error; the rates
    # are checked closely in test_corruption.py).
    on = 1 - np.exp(-model.pair_swap_rate_hz / 50)
    off = 1 - np.exp(-1 / (model.swap_duration_s * 50))
    not_masked = np.mean(~np.isin(events, [Event.MISSED, Event.OUTLIER, Event.OCCLUDED, Event.LIMB_SWAPPED]))
    assert np.mean(events == Event.SWAPPED) == pytest.approx(on / (on + off) * 36 / 40 * not_masked, rel=0.5)
    # Wrong guesses come at low confidence, inversions at normal confidence.
    confidence = np.concatenate([s.detections.keypoints[..., 2][s.visible] for s in scenes])
    assert confidence[events == Event.OCCLUDED].max() <= model.occlusion_confidence_max + 1e-6
    assert confidence[events == Event.SWAPPED].mean() > 0.6
    assert confidence[events == Event.LIMB_SWAPPED].mean() > 0.6


def test_default_inversions_are_about_two_percent_of_the_limb_detections(walk, default_scenes):
    model = CorruptionModel.default()
    names = default_scenes[0].detections.keypoint_names
    limb = [names.index(side + code) for code in LEG + ARM for side in "RL"]
    first = default_scenes[0]
    expected = _expected_limb_inversion_share(first.true_px, first.visible, names, model)
    events = np.concatenate([s.events[:, :, limb][s.visible[:, :, limb]] for s in default_scenes])
    not_masked = np.mean(~np.isin(events, [Event.MISSED, Event.OUTLIER, Event.OCCLUDED]))
    # The calibration: about 2 % of the leg and arm markers' detections (the docstring's 1.5–3 % band) ...
    assert 0.015 < expected * not_masked < 0.03
    # ... which the simulated scenes reproduce. Pose-caused, camera-coupled bursts make a 5 s trial vary a
    # lot (about ±40 % from seed to seed), so four seeds agree to about ±20 %; ±60 % is three of those.
    inverted = np.isin(events, [Event.SWAPPED, Event.LIMB_SWAPPED])
    detected = ~np.isin(events, [Event.MISSED, Event.DROPPED])
    assert np.mean(inverted[detected]) == pytest.approx(expected * not_masked / np.mean(detected), rel=0.6)
    # Inversions start where the two limbs overlap in the image.
    leg = ([names.index("R" + code) for code in LEG], [names.index("L" + code) for code in LEG])
    starts, overlaps = [], []
    for scene in default_scenes:
        overlap = _overlap_by_definition(scene.true_px, scene.visible, *leg, model.limb_swap_overlap)
        inverted_leg = (scene.events[:, :, leg[0]] == Event.LIMB_SWAPPED).any(axis=-1)
        started = inverted_leg.copy()
        started[:, 1:] &= ~inverted_leg[:, :-1]
        starts.append(overlap[started])
        overlaps.append(overlap.ravel())
    assert np.concatenate(starts).size > 20
    assert np.concatenate(starts).mean() > 3 * np.concatenate(overlaps).mean()


def test_limb_groups_follow_the_marker_set():
    groups = limb_groups(RRIS40_LABELS)
    as_labels = [([RRIS40_LABELS[i] for i in right], [RRIS40_LABELS[i] for i in left])
                 for right, left in groups]
    assert as_labels == [(["R" + c for c in LEG], ["L" + c for c in LEG]),
                         (["R" + c for c in ARM], ["L" + c for c in ARM]),
                         (["RTEMP", "RHEAD"], ["LTEMP", "LHEAD"])]
    assert set(LIMBS) == {"leg", "arm", "head"}
    grouped = {label for right, left in as_labels for label in right + left}
    assert grouped.isdisjoint({"RASIS", "LASIS", "RPSIS", "LPSIS", "RACR", "LACR", "STER", "C7"})
    # Only markers whose mirror is present: the RRIS recordings lack the hand markers; a lone side is out.
    labels = [label for label in RRIS40_LABELS if label not in RRIS40_HAND_LABELS and label != "LFCC"]
    legs, arms, _ = [([labels[i] for i in right], [labels[i] for i in left])
                     for right, left in limb_groups(labels)]
    assert legs[0] == ["R" + c for c in LEG if c != "FCC"] and legs[1] == [mirror(x) for x in legs[0]]
    assert arms[0] == ["RHLE", "RHME", "RRSP", "RUSP"]
    assert limb_groups(["RFLE", "STER", "LASIS"]) == []


def test_inversions_in_a_scene_report_the_mirror_marker(walk):
    model = CorruptionModel(limb_swap_rate_hz=5.0, pair_swap_rate_hz=0.5)
    scene = simulate_scene(walk, None, model, 3)
    names = scene.detections.keypoint_names
    partner = np.array([names.index(mirror(n)) if mirror(n) in names else k for k, n in enumerate(names)])
    xy = scene.detections.keypoints[..., :2]
    for kind in (Event.SWAPPED, Event.LIMB_SWAPPED):
        swapped = scene.events == kind
        assert swapped.sum() > 500
        to_partner = np.linalg.norm(xy - scene.true_px[:, :, partner], axis=-1)[swapped]
        to_own = np.linalg.norm(xy - scene.true_px, axis=-1)[swapped]
        assert np.median(to_partner) < 6 and np.median(to_own) > 20
    # Limb inversions stay on the limbs.
    limb_swapped = {names[k] for k in np.flatnonzero((scene.events == Event.LIMB_SWAPPED).any(axis=(0, 1)))}
    assert limb_swapped == {side + code for code in LEG + ARM + ("TEMP", "HEAD") for side in "RL"}


def test_facing_away_markers_are_wrongly_guessed_more_often(walk):
    scene = simulate_scene(walk, None, CorruptionModel.default(), 4)
    occluded = scene.events == Event.OCCLUDED
    facing, away = scene.occlusion < 0.1, scene.occlusion > 0.6
    assert occluded[away].mean() > 3 * occluded[facing].mean()
    # Medial knee markers face away from the cameras on the other side.
    names = scene.detections.keypoint_names
    medial = scene.occlusion[:, :, names.index("RFME")]
    lateral = scene.occlusion[:, :, names.index("RFLE")]
    centres = scene.rig.centers_world
    right_side = centres[:, 1] < centres[:, 1].mean()  # cameras at −y see the right side
    assert medial[right_side].mean() > 0.4 > lateral[right_side].mean()


def test_self_occlusion_score_by_hand():
    # A marker at the origin whose inside (the mean of its pair) is at −x: it faces +x.
    points = np.array([[[0.0, 0.0, 0.0], [-0.1, 0.0, 0.0]]])
    centres = np.array([[5.0, 0.0, 0.0], [-5.0, 0.0, 0.0], [0.0, 5.0, 0.0], [-5.0, 5.0, 0.0]])
    score = self_occlusion(points, ["RFLE", "RFME"], centres)
    assert score.shape == (4, 1, 2)
    np.testing.assert_allclose(score[:, 0, 0], [0.0, 1.0, 0.0, np.sqrt(0.5)], atol=1e-12)
    # Markers with no reference, or whose references are missing, score 0.
    assert self_occlusion(points, ["RFLE", "OTHER"], centres)[:, :, 0].max() == 0
    assert self_occlusion(points, ["OTHER", "RFLE"], centres).max() == 0
    gaps = np.array([[[0.0, 0.0, 0.0], [np.nan] * 3]])
    assert self_occlusion(gaps, ["RFLE", "RFME"], centres).max() == 0


def test_ground_truth_gaps_are_not_detected_and_markers_can_be_chosen(walk):
    points = walk.points.copy()
    points[100:140, walk.index("LFCC")] = np.nan
    gappy = walk.with_points(points)
    scene = simulate_scene(gappy, None, CorruptionModel.default(), 1, markers=["LFCC", "RFCC", "STER"])
    assert scene.detections.keypoint_names == ("LFCC", "RFCC", "STER") == scene.ground_truth.names
    video_s = scene.ground_truth.time_s
    gap = (video_s > 100 / 200 - 0.005) & (video_s < 139 / 200 + 0.005)
    assert np.isnan(scene.ground_truth.points[gap, 0]).all() and np.isfinite(scene.ground_truth.points[~gap]).all()
    assert (scene.events[:, gap, 0] == Event.NOT_VISIBLE).all()
    assert np.isnan(scene.detections.keypoints[:, gap, 0, :2]).all()
    with pytest.raises(UnknownMarkers):
        simulate_scene(walk, None, CorruptionModel.default(), 1, markers=["RFCC", "NOSE"])
    stranger = Trajectories(walk.points[:, :2], ("a", "b"), 200.0)
    with pytest.raises(UnknownMarkers):
        simulate_scene(stranger, None, CorruptionModel.default(), 1)
    with pytest.raises(InvalidConfig):
        simulate_scene(walk, None, CorruptionModel.default(), 1, frame_rate=0.0)
    with pytest.raises(InvalidConfig):
        simulate_scene(walk, None, CorruptionModel.default(), 1, exposure_s=-0.001)
    with pytest.raises(InvalidTrajectories, match="first video frame"):
        simulate_scene(Trajectories(walk.points[:1], walk.names, 200.0), None, CorruptionModel.default(), 1)


def test_a_given_rig_is_used_and_points_outside_its_images_are_not_detected(walk):
    rig = ring_rig(4, radius_m=3.0, target_world=(0.0, 0.0, 0.9))  # too close: the walk leaves the images
    scene = simulate_scene(walk, rig, CorruptionModel.clean(), 2)
    assert scene.rig is rig and scene.detections.metadata["rig"] == "given"
    assert 0.1 < scene.visible.mean() < 0.95
    detected = np.isfinite(scene.detections.keypoints[..., 0])
    np.testing.assert_array_equal(detected, scene.visible)
    assert (scene.events[~scene.visible] == Event.NOT_VISIBLE).all()


def test_real_walking_stays_in_view_and_clean_projections_triangulate_to_the_truth(rris_walking):
    scene = simulate_scene(rris_walking, None, CorruptionModel.clean(), 0, exposure_s=0.0039)
    present = tuple(label for label in RRIS40_LABELS if label in rris_walking.names)
    assert len(present) == 36 and scene.detections.keypoint_names == present
    # Video frames at 50 fps over the 3.58 s trial, at mid-exposure times on the mocap clock.
    assert scene.detections.n_frames == 179
    np.testing.assert_allclose(scene.ground_truth.time_s[:2], 2.665 + np.array([0.0, 0.02]) + 0.0039 / 2)
    source = rris_walking.marker("RFCC")
    for axis in range(3):
        np.testing.assert_allclose(scene.ground_truth.marker("RFCC")[:, axis],
                                   np.interp(scene.ground_truth.time_s, rris_walking.time_s, source[:, axis]),
                                   atol=1e-12)
    # The fitted 8-camera ring at 1.7 m keeps the whole subject inside every image in >= 99 % of frames.
    np.testing.assert_allclose(scene.rig.centers_world[:, 2], 1.7)
    assert np.mean(scene.visible.all(axis=(0, 2))) >= 0.99
    # Noise-free projections triangulate back to the ground truth.
    estimate = _triangulate_dlt(scene.rig, scene.detections.keypoints[..., :2].astype(np.float64))
    error = np.linalg.norm(estimate - scene.ground_truth.points, axis=-1)
    assert np.nanmax(error) < 1e-3 and np.isfinite(error).mean() > 0.99
    # In this rig the default detector model inverts about 2 % of the leg and arm markers' keypoints.
    share = _expected_limb_inversion_share(scene.true_px, scene.visible, present, CorruptionModel.default())
    assert 0.015 < share < 0.03
