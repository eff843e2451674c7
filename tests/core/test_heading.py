"""The trial's heading (``core.heading``): found from the pelvis's travel, else its facing, and the turn that
faces it along the model's forward axis (world +Y, OpenSim +X)."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core.errors import MissingMarkers
from anatomocap.core.heading import FORWARD, find_heading, turned
from anatomocap.core.trajectories import Trajectories

PELVIS = ("RASIS", "LASIS", "RPSIS", "LPSIS")


def _pelvis(facing_deg: float, travel_m: float, frames: int = 50) -> Trajectories:
    """Four pelvis markers facing ``facing_deg`` (from world +X, counter-clockwise) moving ``travel_m`` that way."""
    a = np.radians(facing_deg)
    forward, left = np.array([np.cos(a), np.sin(a), 0.0]), np.array([-np.sin(a), np.cos(a), 0.0])
    local = {"RASIS": 0.1 * forward - 0.12 * left, "LASIS": 0.1 * forward + 0.12 * left,
             "RPSIS": -0.05 * forward - 0.05 * left, "LPSIS": -0.05 * forward + 0.05 * left}
    path = np.linspace(0.0, travel_m, frames)[:, None] * forward + [0.3, -0.2, 1.0]
    points = np.stack([path + local[name] for name in PELVIS], axis=1)
    return Trajectories(points, PELVIS, 50.0, np.arange(frames) / 50.0)


@pytest.mark.parametrize("facing_deg", [0.0, 90.0, -135.0, 180.0])
def test_a_walk_is_turned_to_face_forward(facing_deg):
    walk = _pelvis(facing_deg, 3.0)
    heading = find_heading(walk, PELVIS)
    assert heading.source == "travel" and heading.travel_m == pytest.approx(3.0)
    moved = turned(walk, heading.rotation_deg).points
    travel = moved[-1].mean(axis=0) - moved[0].mean(axis=0)
    np.testing.assert_allclose(travel / np.linalg.norm(travel), FORWARD, atol=1e-9)
    assert -180.0 <= heading.rotation_deg <= 180.0
    np.testing.assert_allclose(moved[..., 2], walk.points[..., 2])       # about the vertical


def test_a_standing_trial_is_turned_by_its_facing():
    static = _pelvis(-60.0, 0.02)
    static.points[::7, 0] = np.nan                                       # frames without a marker are skipped
    heading = find_heading(static, PELVIS)
    assert heading.source == "facing"
    assert heading.rotation_deg == pytest.approx(150.0)      # from −60° to +90°


def test_a_walk_backwards_is_turned_by_its_travel():
    """Travel, not facing, gives the direction of progression when the pelvis travels far enough."""
    backwards = _pelvis(0.0, -2.0)
    assert find_heading(backwards, PELVIS).rotation_deg == pytest.approx(-90.0)
    assert find_heading(backwards, PELVIS, min_travel_m=5.0).rotation_deg == pytest.approx(90.0)


def test_a_walk_there_and_back_is_not_turned():
    there = _pelvis(30.0, 3.0)
    back = _pelvis(210.0, 3.0)
    back = back.with_points(back.points + (there.points[-1].mean(axis=0) - back.points[0].mean(axis=0)))
    both = Trajectories(np.concatenate([there.points, back.points]), PELVIS, 50.0, np.arange(100) / 50.0)
    heading = find_heading(both, PELVIS)
    assert (heading.source, heading.rotation_deg) == ("none", 0.0) and heading.travel_m < 0.2


def test_no_pelvis_no_heading():
    walk = _pelvis(0.0, 3.0)
    walk.points[:, 2] = np.nan
    with pytest.raises(MissingMarkers, match="RPSIS"):
        find_heading(walk, PELVIS)
