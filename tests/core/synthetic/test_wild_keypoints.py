import numpy as np
import pytest

from anatomocap.core.detection.mediapipe_pose import MEDIAPIPE_KEYPOINTS
from anatomocap.core.errors import UnknownMarkers
from anatomocap.core.joint_centres import joint_centres
from anatomocap.core.markerset import mirror
from anatomocap.core.synthetic.corruption import CorruptionModel, Event
from anatomocap.core.synthetic.procedural import procedural_walk
from anatomocap.core.synthetic.scene import limb_groups
from anatomocap.core.synthetic.wild_keypoints import WildKeypointConfig, simulate_wild_scene, wild_keypoints
from anatomocap.io.ground_truth import read_ground_truth


@pytest.fixture(scope="module")
def walk():
    return procedural_walk(400, 200.0, rng=1)


def test_joint_keypoints_are_our_joint_centres_and_feet_follow_the_foot_markers(walk):
    wild = wild_keypoints(walk)
    centres = joint_centres(walk)
    np.testing.assert_allclose(wild.marker("right_hip"), centres.marker("RHJC"))
    np.testing.assert_allclose(wild.marker("left_shoulder"), centres.marker("LSJC"))
    np.testing.assert_allclose(wild.marker("left_knee"), 0.5 * (walk.marker("LFLE") + walk.marker("LFME")))
    np.testing.assert_allclose(wild.marker("right_heel"), walk.marker("RFCC"))
    # the big-toe tip lies 30 % of the heel-to-MT1 distance beyond MT1, on the same line
    beyond = wild.marker("right_big_toe") - walk.marker("RFMT1")
    foot = walk.marker("RFMT1") - walk.marker("RFCC")
    np.testing.assert_allclose(np.linalg.norm(beyond, axis=1), 0.3 * np.linalg.norm(foot, axis=1))
    assert np.all(np.sum(beyond * foot, axis=1) > 0)
    # the eyes sit below the eyebrow markers (Z is up in the procedural walk)
    assert np.all(wild.marker("left_eye")[:, 2] < walk.marker("LHEAD")[:, 2])
    assert wild.metadata["wild_keypoints"]["synthesised"] is True
    assert wild.metadata["wild_keypoints"]["shoulder_axis"] == "thorax"


def test_keypoints_without_their_markers_are_left_out_and_named(walk):
    without = walk.select([n for n in walk.names if n not in ("RFME", "XPRO")])
    wild = wild_keypoints(without)
    assert "right_knee" not in wild.names and "left_knee" in wild.names
    assert wild.metadata["wild_keypoints"]["absent"]["right_knee"] == ["RFME"]
    # no xiphoid marker: the shoulders use the trunk axis instead of the thorax axis
    assert wild.metadata["wild_keypoints"]["shoulder_axis"] == "trunk"
    assert np.isfinite(wild.marker("right_shoulder")).all()
    with pytest.raises(UnknownMarkers, match="none of the wild keypoints"):
        wild_keypoints(walk.select(["STER"]))


def test_a_longer_toe_setting_moves_only_the_toes(walk):
    longer = wild_keypoints(walk, WildKeypointConfig(big_toe_extension=0.5))
    default = wild_keypoints(walk)
    assert not np.allclose(longer.marker("left_big_toe"), default.marker("left_big_toe"))
    np.testing.assert_allclose(longer.marker("left_small_toe"), default.marker("left_small_toe"))


def test_simulated_wild_detections_are_the_projections_of_the_keypoints(walk):
    clean = simulate_wild_scene(walk, None, CorruptionModel.clean(), 0, frame_rate=60.0,
                                keypoints=MEDIAPIPE_KEYPOINTS)
    scene = clean.scene
    assert "left_small_toe" not in clean.keypoints  # MediaPipe reports no small toes
    assert scene.detections.keypoint_names == clean.keypoints
    assert scene.detections.metadata["simulated"] is True
    index = [scene.ground_truth.names.index(k) for k in clean.keypoints]
    visible = scene.visible[:, :, index]
    np.testing.assert_allclose(scene.detections.keypoints[..., :2][visible], scene.true_px[:, :, index][visible],
                               atol=1e-4)
    assert clean.anatomical.names[0] == "RTEMP" and clean.anatomical.n_frames == scene.detections.n_frames


def test_wild_keypoints_invert_with_their_limb(walk):
    wild = wild_keypoints(walk)
    names = list(walk.names) + list(wild.names)
    groups = limb_groups(names)
    leg_right, leg_left = next(g for g in groups if names.index("RFLE") in g[0])
    assert names.index("right_knee") in leg_right and names.index("left_knee") in leg_left
    assert mirror("right_knee") == "left_knee"
    scene = simulate_wild_scene(walk, None, CorruptionModel.harsh(), 3, frame_rate=60.0).scene
    wild_columns = [scene.ground_truth.names.index(k) for k in wild.names]
    assert (scene.events[:, :, wild_columns] == Event.LIMB_SWAPPED).any()


def test_real_recordings_give_the_keypoints_they_can(shared_data):
    walking = wild_keypoints(read_ground_truth(shared_data / "mocap" / "rris-walking.tsv"))
    assert len(walking.names) == 23 and "right_forefinger1" not in walking.names  # no hand markers at RRIS
    hip = wild_keypoints(read_ground_truth(shared_data / "mocap" / "biobuddy-right-hip.c3d"))
    assert "nose" not in hip.names and hip.metadata["wild_keypoints"]["shoulder_axis"] == "trunk"
    # both knees 40-60 cm below the hips while standing or walking
    for wild in (walking, hip):
        drop = wild.marker("left_hip")[:, 2] - wild.marker("left_knee")[:, 2]
        assert 0.3 < np.nanmedian(drop) < 0.6
