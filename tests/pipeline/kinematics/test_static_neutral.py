"""The static trial is the anatomical neutral for every marker set: regression tests of the knee offset.

Before the fix, the video path (wild keypoints → OpenCap's augmenter → scaling + IK with ``Markers_LSTM.xml``)
read RRIS walking with a constant knee flexion offset of +23° / +20° against marker-based IK: the wheel's LSTM
scaling setup leaves hips and knees free while the MarkerPlacer solves the static pose, which it solved as a
28° crouch, and that pose became the zero of every later angle, while the marker-based reference held its
knees at 0 (``docs/kinematics-static-pose.md``). The scene here is the benchmark's (SIMULATED detections of the
real RRIS walking and static recordings, default corruption, seed 0), through the same code.
"""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core.errors import InvalidConfig
from anatomocap.core.kinematics import KinematicsConfig, Subject, static_pose_of
from anatomocap.core.reconstruction import reconstruct
from anatomocap.core.synthetic.corruption import CorruptionModel
from anatomocap.core.synthetic.wild_keypoints import simulate_wild_scene
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.ground_truth import read_ground_truth
from anatomocap.pipeline.augment import augment_trajectories
from anatomocap.pipeline.kinematics.marker_sets import PROFILES
from anatomocap.pipeline.kinematics.opensim_tools import scale_model, static_pose_deg
from anatomocap.pipeline.kinematics.run import reference_from_markers, run_kinematics
from anatomocap.pipeline.simulate import source_trajectories

SUBJECT = Subject(1.70, 65.0)


def _augmented_and_truth(recording) -> tuple[Trajectories, Trajectories]:
    """OpenCap's augmented markers from simulated wild-keypoint detections of ``recording`` (8-camera ring,
    default corruption, seed 0, strategic triangulation), and the recording's markers at the same video times."""
    wild = simulate_wild_scene(source_trajectories(recording), None, CorruptionModel.preset("default"), 0)
    keypoints = reconstruct(wild.scene.rig, wild.scene.detections, "strategic").markers
    keypoints = Trajectories(keypoints.points, keypoints.names, keypoints.frame_rate, wild.anatomical.time_s)
    return augment_trajectories(keypoints, SUBJECT.height_m, SUBJECT.mass_kg).augmented.markers, wild.anatomical


@pytest.fixture(scope="module")
def rris_video_path(shared_data, tmp_path_factory):
    """(augmented walk's summary against the marker-based reference, reference summary), default config."""
    work = tmp_path_factory.mktemp("static-neutral")
    walk, walk_truth = _augmented_and_truth(shared_data / "mocap" / "rris-walking.tsv")
    static, static_truth = _augmented_and_truth(shared_data / "mocap" / "rris-static.tsv")
    (work / "ref").mkdir()
    (work / "aug").mkdir()
    reference, ref_summary = reference_from_markers(walk_truth, SUBJECT, static=static_truth, work=work / "ref")
    augmented = run_kinematics(walk, SUBJECT, static=static, marker_set="lstm", reference=reference,
                               work=work / "aug")
    return augmented.summary, ref_summary


def test_no_constant_knee_offset_on_the_video_path(rris_video_path):
    summary, _ = rris_video_path
    bias = {name: entry["bias_deg"] for name, entry in summary["coordinates"].items()
            if entry["bias_deg"] is not None}
    for knee in ("knee_angle_r", "knee_angle_l"):
        assert abs(bias[knee]) < 3.0, bias          # was +23.0 / +19.6
    lower = [n for n in bias if n.startswith(("pelvis_", "hip_", "knee_", "ankle_"))]
    assert max(abs(bias[n]) for n in lower) < 4.0, bias     # hips were +5.4 / +3.8, ankles +17.0 / +14.5
    assert summary["coordinates"]["knee_angle_r"]["rmse_deg"] < 5.0


def test_both_paths_take_the_static_trial_as_the_neutral(rris_video_path):
    summary, ref_summary = rris_video_path
    for document in (summary, ref_summary):
        static = document["static"]
        assert static["neutral"] == list(KinematicsConfig().neutral_coordinates())
        solved = static["solved_deg"]
        assert set(solved) == {f"{j}_{s}" for j in ("hip_flexion", "knee_angle", "ankle_angle") for s in "rl"}
        assert np.all(np.abs(list(solved.values())) < 1.5), solved  # the augmented static solved as 28° knee
    # both marker sets measure the upright static from its markers and read it upright (#29)
    limits = dict(KinematicsConfig().static_posture_limit_deg)
    for document in (summary, ref_summary):
        measured = document["static"]["measured_deg"]
        assert set(measured) == set(solved), measured
        assert all(abs(angle) < limits[name[:-2]] for name, angle in measured.items()), (document["marker_set"],
                                                                                         measured)
        # the only warning: RRIS's static lasts 0.39 s, less than OpenCap's 1 s
        assert [w["type"] for w in document["warnings"]] == ["static-too-short"], document["warnings"]



def test_no_hip_flexion_offset_on_the_video_path(rris_video_path):
    """The MarkerPlacer holds the lumbar joint as IK does (#29): with it free, RRIS's static solved at 4.4° of
    lumbar extension, IK pulled the lumbar back to 0 and tilted the pelvis under the torso markers, and the
    video path read hip flexion −3.0° / −2.2° against the reference (docs/kinematics-static-pose.md)."""
    summary, _ = rris_video_path
    for hip in ("hip_flexion_r", "hip_flexion_l"):
        assert abs(summary["coordinates"][hip]["bias_deg"]) < 2.0, summary["coordinates"][hip]


def test_the_static_is_solved_with_the_lumbar_joint_as_ik_holds_it(shared_data, tmp_path):
    static = read_ground_truth(shared_data / "mocap" / "rris-static.tsv")
    profile, config = PROFILES["rris40"], KinematicsConfig()
    pose = static_pose_of(static, profile.required, config, static_trial=True)
    scale_model(static, pose, profile, SUBJECT, tmp_path, neutral=config.neutral_coordinates(),
                neutral_weight=config.static_neutral_weight)
    lumbar = static_pose_deg(tmp_path, ["L5_S1_Flex_Ext"])["L5_S1_Flex_Ext"]
    assert abs(lumbar) < 1.5, lumbar       # 4.4° with the lumbar joint free

def test_the_static_neutral_is_checked():
    assert KinematicsConfig(static_neutral=["knee_angle"]).neutral_coordinates() == ("knee_angle_r", "knee_angle_l")
    assert KinematicsConfig(static_neutral=None).neutral_coordinates() is None
    with pytest.raises(InvalidConfig, match="elbow_flex"):
        KinematicsConfig(static_neutral=("knee_angle", "elbow_flex"))
    with pytest.raises(InvalidConfig, match="static_neutral_weight"):
        KinematicsConfig(static_neutral_weight=0.0)


@pytest.fixture(scope="module")
def rris_video_path_without_static(shared_data, tmp_path_factory):
    """The augmented walk scaled from itself (no static trial), against the marker-based reference scaled
    from the recording's static trial; default config, with the dynamic placement off, and with the upright
    frames searched by IK of every frame rather than at ``dynamic_search_rate_hz``."""
    work = tmp_path_factory.mktemp("dynamic-placement")
    walk, walk_truth = _augmented_and_truth(shared_data / "mocap" / "rris-walking.tsv")
    _, static_truth = _augmented_and_truth(shared_data / "mocap" / "rris-static.tsv")
    (work / "ref").mkdir()
    reference, _ = reference_from_markers(walk_truth, SUBJECT, static=static_truth, work=work / "ref")
    summaries = {}
    configs = (("placed", KinematicsConfig()), ("generic", KinematicsConfig(dynamic_placement=False)),
               ("searched at every frame", KinematicsConfig(dynamic_search_rate_hz=1000.0)))
    for label, config in configs:
        (work / label).mkdir()
        summaries[label] = run_kinematics(walk, SUBJECT, marker_set="lstm", reference=reference, config=config,
                                          work=work / label).summary
    return summaries


def test_no_constant_knee_offset_without_a_static_trial(rris_video_path_without_static):
    """Regression (#30): scaled from the walk alone, the markers at the generic places gave knee offsets of
    +23.7 / +21.4° (mean 9.0°); placed per leg on its mid-stance, held at 0°, under 5°."""
    placed, generic = rris_video_path_without_static["placed"], rris_video_path_without_static["generic"]
    assert placed["static"]["source"] == "dynamic-trial"
    assert set(placed["static"]["placement"]) == {"right", "left"}
    assert "most upright frames" in placed["static"]["description"] and generic["static"]["placement"] is None
    for knee in ("knee_angle_r", "knee_angle_l"):
        assert abs(placed["coordinates"][knee]["bias_deg"]) < 5.0, placed["coordinates"][knee]
        assert generic["coordinates"][knee]["bias_deg"] > 15.0      # the offset the placement removes
    lower = [n for n in placed["coordinates"] if n.startswith(("pelvis_", "hip_", "knee_", "ankle_angle"))]
    means = [np.mean([s["coordinates"][n]["rmse_deg"] for n in lower]) for s in (placed, generic)]
    assert means[0] < 5.0 < means[1], means          # the benchmark's 13 coordinates: 3.24° against 9.01°


def test_upright_frames_found_from_a_subsampled_solve(rris_video_path_without_static):
    """The IK that chooses the upright frames runs at 15 Hz (every 3rd frame of this 50 fps walk, every 4th of
    60 fps video): the frames it picks stay within 2 of those the solve of every frame picks, and the angles that
    follow are as close to marker-based IK. (Measured 2026-12-25: frames 51 / 125 against 52 / 126, mean RMSE
    3.21° against 3.24°; a window one frame later moves ankle_angle_l by 1.4° RMS: the placement's own
    sensitivity to its frame, the same either way.)"""
    placed, full = rris_video_path_without_static["placed"], rris_video_path_without_static["searched at every frame"]
    for side in ("right", "left"):
        assert abs(placed["static"]["placement"][side]["frame"] - full["static"]["placement"][side]["frame"]) <= 2, \
            (side, placed["static"]["placement"][side], full["static"]["placement"][side])
    lower = [n for n in placed["coordinates"] if n.startswith(("pelvis_", "hip_", "knee_", "ankle_angle"))]
    rmse = {n: (placed["coordinates"][n]["rmse_deg"], full["coordinates"][n]["rmse_deg"]) for n in lower}
    assert all(ours < theirs + 1.0 for ours, theirs in rmse.values()), rmse
    means = [np.mean([pair[k] for pair in rmse.values()]) for k in (0, 1)]
    assert means[0] < means[1] + 0.2, means
