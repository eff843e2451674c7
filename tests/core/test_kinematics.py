"""The pure part of kinematics: subject data, the standing window, segment lengths of a dynamic trial, trial
checks, RMSE per coordinate."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core.errors import InvalidConfig, InvalidSubject, InvalidTrajectories, MissingMarkers, NoStaticPose
from anatomocap.core.kinematics import (
    JointAngles,
    KinematicsConfig,
    Subject,
    check_trial,
    coordinate_summary,
    dynamic_segment_lengths,
    static_motion,
    static_pose_of,
    static_warnings,
    still_window,
    upright_frame,
)
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.ground_truth import read_ground_truth


def test_subject_needs_height_and_mass_in_range():
    assert Subject(1.7, 70).mass_kg == 70
    with pytest.raises(InvalidSubject, match=r"^Joint angles need the subject's height \(m\), which is not recorded$") \
            as no_height:
        Subject(None, 70)
    assert no_height.value.fields == {"field": "height_m"}
    with pytest.raises(InvalidSubject, match="need a mass between 10 and 300 kg; the subject's is 5000 kg") as heavy:
        Subject(1.7, 5000)
    assert heavy.value.fields == {"field": "mass_kg", "value": 5000}


def _moving_then_still(rate=100.0):
    t = np.arange(300) / rate
    x = np.where(t < 2.0, 1.0 * t, 2.0)            # walks 1 m/s for 2 s, then stands
    points = np.stack([x, np.zeros_like(t), np.ones_like(t)], axis=1)[:, None, :].repeat(2, axis=1)
    points[:, 1, 1] = 0.3
    return Trajectories(points, ("A", "B"), rate)


def test_standing_window_is_the_stillest_part_of_the_trial():
    pose = static_pose_of(_moving_then_still(), ["A", "B"], KinematicsConfig(), static_trial=False)
    assert pose.source == "standing-window" and pose.start_s >= 2.0 and pose.mean_speed_m_s < 1e-9
    assert pose.end_s == pytest.approx(pose.start_s + 0.5)


def test_a_trial_without_a_still_window_has_no_static_pose():
    markers = _moving_then_still()
    moving = Trajectories(markers.points[:150], markers.names, markers.frame_rate)
    with pytest.raises(NoStaticPose, match="give a static trial"):
        static_pose_of(moving, ["A", "B"], KinematicsConfig(), static_trial=False)


def test_a_walk_has_no_still_window_and_is_scaled_from_itself():
    markers = _moving_then_still()
    moving = Trajectories(markers.points[:150], markers.names, markers.frame_rate)
    assert still_window(moving, ["A", "B"], KinematicsConfig()) is None
    assert still_window(markers, ["A", "B"], KinematicsConfig()).source == "standing-window"


def test_a_static_trial_that_moves_is_warned_about_naming_the_marker():
    rng = np.random.default_rng(4)
    still = np.zeros((102, 2, 3)) + [[0.0, 0.0, 1.0], [0.0, 0.3, 1.0]] + rng.normal(0, 0.003, (102, 2, 3))  # 1.01 s
    pose = static_pose_of(Trajectories(still, ("A", "B"), 100.0), ["A", "B"], KinematicsConfig(), static_trial=True)
    assert pose.motion.p95_m < 0.012 and static_warnings(pose.to_dict(), KinematicsConfig()) == []
    moving = still.copy()
    moving[51:, 1, 0] += 0.25                                    # B steps 25 cm halfway through
    moving[0, 0, 0] = 5.0                                        # one wild frame of A: the 95th percentile ignores it
    motion = static_motion(Trajectories(moving, ("A", "B"), 100.0), ["A", "B"])
    assert motion.marker == "B" and motion.p95_m == pytest.approx(0.125, abs=0.01)
    pose = static_pose_of(Trajectories(moving, ("A", "B"), 100.0), ["A", "B"], KinematicsConfig(), static_trial=True)
    [warning] = static_warnings(pose.to_dict(), KinematicsConfig())
    assert warning["type"] == "static-not-still" and warning["marker"] == "B" and warning["limit_mm"] == 60.0
    assert "B moves up to 12" in warning["detail"] and "standing still" in warning["detail"]
    assert static_warnings(pose.to_dict(), KinematicsConfig(static_still_limit_m=0.2)) == []


def test_a_static_shorter_than_a_second_is_warned_about_naming_its_length():
    """OpenCap takes a static window of at least 1 s (ALGORITHMS.md §9): a static trial shorter gets
    ``static-too-short`` with its length; a static of exactly 1 s, a standing window (its length is the
    configuration's) or the dynamic trial does not."""
    still = np.zeros((101, 2, 3)) + [[0.0, 0.0, 1.0], [0.0, 0.3, 1.0]]
    for frames, expected in ((101, []), (100, [0.99]), (40, [0.39])):
        pose = static_pose_of(Trajectories(still[:frames], ("A", "B"), 100.0), ["A", "B"], KinematicsConfig(),
                              static_trial=True)
        found = static_warnings(pose.to_dict(), KinematicsConfig())
        assert [w["duration_s"] for w in found] == expected, found
    [short] = found
    assert short["type"] == "static-too-short" and short["limit_s"] == 1.0
    assert short["detail"].startswith("The static trial lasts 0.39 s, shorter than the 1 s OpenCap takes")
    window = static_pose_of(_moving_then_still(), ["A", "B"], KinematicsConfig(), static_trial=False)
    assert window.source == "standing-window" and window.end_s - window.start_s == pytest.approx(0.5)
    assert static_warnings(window.to_dict(), KinematicsConfig()) == []
    assert static_warnings(pose.to_dict(), KinematicsConfig(static_min_s=0.39)) == []
    assert static_warnings({"source": "dynamic-trial", "start_s": 0.0, "end_s": 0.2}, KinematicsConfig()) == []
    with pytest.raises(InvalidConfig, match="static_min_s"):
        KinematicsConfig(static_min_s=0.0)


@pytest.mark.realdata
def test_the_real_rris_static_is_too_short(shared_data):
    """RRIS's static trial is 79 frames at 200 Hz (0.39 s): warned, naming its length; biobuddy's (1.37 s) is not."""
    config = KinematicsConfig()
    found = {}
    for recording in ("rris-static.tsv", "biobuddy-static.c3d"):
        static = read_ground_truth(shared_data / "mocap" / recording)
        pose = static_pose_of(static, ["RASIS", "LASIS", "RPSIS", "LPSIS"], config, static_trial=True)
        found[recording] = [w for w in static_warnings(pose.to_dict(), config) if w["type"] == "static-too-short"]
    assert found["biobuddy-static.c3d"] == [], found
    [short] = found["rris-static.tsv"]
    assert short["duration_s"] == pytest.approx(0.39) and short["limit_s"] == 1.0
    assert "The static trial lasts 0.39 s" in short["detail"] and "at least 1 s" in short["detail"]


def test_a_bent_static_pose_is_warned_about_naming_the_joint_and_the_angle():
    solved = {"hip_flexion_r": 0.4, "knee_angle_r": 12.3, "knee_angle_l": -4.9, "ankle_angle_r": -7.0}
    warnings = static_warnings({"solved_deg": solved}, KinematicsConfig())
    assert [(w["coordinate"], w["angle_deg"]) for w in warnings] == [("knee_angle_r", 12.3), ("ankle_angle_r", -7.0)]
    assert "knee_angle_r at 12.3° (limit ±5°)" in warnings[0]["detail"]
    assert static_warnings({"solved_deg": solved}, KinematicsConfig(static_bent_limit_deg=15.0)) == []
    assert static_warnings({"solved_deg": None}, KinematicsConfig()) == []
    with pytest.raises(InvalidConfig, match="static_bent_limit_deg"):
        KinematicsConfig(static_bent_limit_deg=0.0)


def test_a_static_measured_bent_is_warned_about_naming_the_side_the_joint_and_the_angle():
    """The markers' posture (``static.measured_deg``) is checked against per-joint limits; a coordinate warned
    about from it is not warned about again from the solved pose."""
    measured = {"hip_flexion_r": 12.0, "hip_flexion_l": -31.5, "knee_angle_r": 27.4, "knee_angle_l": 3.0,
                "ankle_angle_r": None, "ankle_angle_l": 14.0}
    warnings = static_warnings({"measured_deg": measured, "solved_deg": {"knee_angle_r": 0.4, "ankle_angle_l": 6.0}},
                               KinematicsConfig())
    assert [(w["source"], w["coordinate"], w["angle_deg"], w["limit_deg"]) for w in warnings] == [
        ("measured", "hip_flexion_l", -31.5, 30.0), ("measured", "knee_angle_r", 27.4, 25.0),
        ("solved", "ankle_angle_l", 6.0, 5.0)]
    assert "left hip extended 31.5°" in warnings[0]["detail"] and "more flexion" in warnings[0]["detail"]
    assert "right knee flexed 27.4°" in warnings[1]["detail"] and "less flexion" in warnings[1]["detail"]
    config = KinematicsConfig(static_posture_limit_deg={"hip_flexion": 40.0, "knee_angle": 30.0, "ankle_angle": 15.0})
    assert static_warnings({"measured_deg": measured}, config) == []
    assert config.to_dict()["static_posture_limit_deg"]["knee_angle"] == 30.0
    with pytest.raises(InvalidConfig, match="static_posture_limit_deg"):
        KinematicsConfig(static_posture_limit_deg={"knee_angle": 25.0})
    with pytest.raises(InvalidConfig, match="static_posture_limit_deg"):
        KinematicsConfig(static_posture_limit_deg={"hip_flexion": 30.0, "knee_angle": 0.0, "ankle_angle": 15.0})


def _walking_segment(rate=100.0, n=400, seed=0):
    """A 0.40 m rigid segment (A–B) swinging while carried at 1.2 m/s, 1 mm noise; C–D spans a 'joint' whose
    length is 0.30 m except in the fastest swing, where its markers slip (as a detector errs there); a
    few gross outliers. Returns the trajectories and the frames of the outliers."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    angle = 0.5 * np.sin(2 * np.pi * 0.9 * t)
    base = np.stack([1.2 * t, np.zeros_like(t), np.full_like(t, 1.0)], axis=1)
    tip = base + 0.40 * np.stack([np.sin(angle), np.zeros_like(t), -np.cos(angle)], axis=1)
    swing = np.abs(np.gradient(angle, t))
    slip = np.where(swing > np.quantile(swing, 0.95), 0.25, 0.0)
    d = base + np.array([0.0, 0.30, 0.0]) + slip[:, None] * np.array([0.0, 1.0, 0.0])
    points = np.stack([base, tip, base, d], axis=1) + rng.normal(0, 0.001, (n, 4, 3))
    outliers = rng.choice(n, n // 30, replace=False)
    points[outliers, 1] += 0.5
    points[::7, 3] = np.nan                           # C–D's marker D missing in some frames
    return Trajectories(points, ("A", "B", "C", "D"), rate)


def test_dynamic_segment_lengths_are_robust_to_outliers_and_the_fastest_frames():
    markers = _walking_segment()
    lengths = dynamic_segment_lengths(markers, [("A", "B"), ("C", "D"), ("A", "E")], KinematicsConfig())
    assert lengths.length_of(("A", "B")) == pytest.approx(0.40, abs=0.002)
    assert lengths.length_of(("C", "D")) == pytest.approx(0.30, abs=0.002)
    assert np.isnan(lengths.length_of(("A", "E"))) and lengths.frames[2] == 0      # E is not in the trial
    assert lengths.spread_m[0] < 0.005
    assert lengths.pose.source == "dynamic-trial" and lengths.pose.end_s == pytest.approx(3.99)
    assert lengths.frames[0] == pytest.approx(0.9 * 400, abs=2)     # the fastest 10 % left out
    plain = np.linalg.norm(markers.marker("A") - markers.marker("B"), axis=1).mean()
    assert abs(plain - 0.40) > 0.005                 # a plain mean would be off by the outliers
    assert lengths.pose.to_dict()["description"].startswith("scaled from the dynamic trial")


def test_dynamic_segment_lengths_need_enough_frames():
    markers = _walking_segment(n=8)
    with pytest.raises(NoStaticPose, match="confident frames"):
        dynamic_segment_lengths(markers, [("A", "B")], KinematicsConfig())


def test_trial_checks_name_missing_markers_and_too_few_frames():
    markers = _moving_then_still()
    with pytest.raises(MissingMarkers) as caught:
        check_trial(markers, ["A", "RFLE"], KinematicsConfig(), "trial")
    assert caught.value.fields["missing"] == ["RFLE"]
    short = Trajectories(markers.points[:5], markers.names, markers.frame_rate)
    with pytest.raises(InvalidTrajectories, match="5 frames"):
        check_trial(short, ["A"], KinematicsConfig(), "trial")


def test_rmse_per_coordinate_against_an_interpolated_reference():
    t = np.arange(0, 1.0, 0.01)
    angles = JointAngles(t, ("knee_angle_r", "pelvis_tx"), np.stack([np.full_like(t, 10.0), t], axis=1))
    ref_t = np.arange(0, 1.0, 0.02)
    reference = JointAngles(ref_t, ("knee_angle_r",), np.full((len(ref_t), 1), 7.0))
    summary = coordinate_summary(angles, reference)
    assert set(summary) == {"knee_angle_r"}          # translations are not angles
    assert summary["knee_angle_r"]["rmse_deg"] == pytest.approx(3.0)
    assert summary["knee_angle_r"]["bias_deg"] == pytest.approx(3.0)
    assert summary["knee_angle_r"]["range_deg"] == [10.0, 10.0]


def test_upright_frame_is_the_straightest_knee_while_the_foot_is_still():
    """Mid-stance, not heel strike: at frame 2 the knee is straightest but the foot still moves."""
    knee = np.array([30.0, 10.0, 2.0, 12.0, 6.0, 4.0, 9.0, 40.0, 60.0, 30.0])
    foot = np.array([1.0, 0.9, 0.8, 0.05, 0.02, 0.03, 0.04, 1.5, 2.0, 1.2])
    assert upright_frame(knee, foot, 0.4) == 5
    assert upright_frame(knee + 25.0, foot, 0.4) == 5          # a constant offset does not move it
    assert upright_frame(knee, foot, 1.0) == 2
    with pytest.raises(NoStaticPose):
        upright_frame(np.full(4, np.nan), np.ones(4), 0.5)
