"""The pure part of kinematics: subject data, the standing window, trial checks, RMSE per coordinate."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core.errors import InvalidSubject, InvalidTrajectories, MissingMarkers, NoStaticPose
from anatomocap.core.kinematics import (
    JointAngles,
    KinematicsConfig,
    Subject,
    check_trial,
    coordinate_summary,
    static_pose_of,
)
from anatomocap.core.trajectories import Trajectories


def test_subject_needs_height_and_mass_in_range():
    assert Subject(1.7, 70).mass_kg == 70
    with pytest.raises(InvalidSubject, match="height_m"):
        Subject(None, 70)
    with pytest.raises(InvalidSubject, match="mass_kg"):
        Subject(1.7, 5000)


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
