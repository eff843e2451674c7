"""Gait events (Zeni et al. 2008), spatiotemporal parameters and cycle normalisation on a synthetic walk whose
events and lengths are known by construction."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core import gait
from anatomocap.core.trajectories import Trajectories

RATE = 100.0
SPEED = 1.2          # m/s along +X
STRIDE_S = 1.0       # s
AMPLITUDE = 0.3      # m: heel position relative to the pelvis swings ±0.3 m


def _walk(seconds: float = 4.0) -> Trajectories:
    t = np.arange(int(seconds * RATE)) / RATE
    pelvis_x = SPEED * t
    names, points = [], []

    def add(name, x, y, z=0.05):
        names.append(name)
        points.append(np.stack([x, np.full_like(t, y), np.full_like(t, z)], axis=1))

    for side, phase, y in (("R", 0.0, -0.1), ("L", 0.5, 0.1)):
        relative = AMPLITUDE * np.cos(2 * np.pi * (t / STRIDE_S - phase))   # maxima at t = phase + k
        add(f"{side}FCC", pelvis_x + relative, y)
        add(f"{side}FMT1", pelvis_x + relative, y)   # toe behind the pelvis most when the heel is
    for name, dx, dy in (("RASIS", 0.1, -0.12), ("LASIS", 0.1, 0.12), ("RPSIS", -0.1, -0.05),
                         ("LPSIS", -0.1, 0.05)):
        add(name, pelvis_x + dx, dy, 1.0)
    return Trajectories(np.stack(points, axis=1), tuple(names), RATE)


NAMES = gait.GaitMarkers({"right": "RFCC", "left": "LFCC"}, {"right": "RFMT1", "left": "LFMT1"},
                         ("RASIS", "LASIS", "RPSIS", "LPSIS"))


def test_heel_strikes_at_the_heel_maxima_and_toe_offs_at_the_toe_minima():
    events = gait.gait_events(_walk(), NAMES)
    np.testing.assert_allclose(events.heel_strike_s["right"], [1.0, 2.0, 3.0], atol=0.011)
    np.testing.assert_allclose(events.heel_strike_s["left"], [0.5, 1.5, 2.5, 3.5], atol=0.011)
    np.testing.assert_allclose(events.toe_off_s["right"], [0.5, 1.5, 2.5, 3.5], atol=0.011)
    np.testing.assert_allclose(events.direction, [1, 0, 0], atol=1e-9)
    assert events.pelvis_speed_m_s == pytest.approx(SPEED, rel=0.01)


def test_spatiotemporal_parameters_match_the_construction():
    walk = _walk()
    params = gait.spatiotemporal(walk, NAMES, gait.gait_events(walk, NAMES))["right"]
    assert params["cycles"] == 2
    assert params["stride_time_s"]["mean"] == pytest.approx(STRIDE_S, abs=0.01)
    assert params["cadence_steps_per_min"]["mean"] == pytest.approx(120.0, abs=1.5)
    assert params["stride_length_m"]["mean"] == pytest.approx(SPEED * STRIDE_S, abs=0.015)
    assert params["speed_m_s"]["mean"] == pytest.approx(SPEED, abs=0.02)
    # at a right heel strike the right heel is +0.3 m and the left heel (half a cycle later) -0.3 m
    assert params["step_length_m"]["mean"] == pytest.approx(2 * AMPLITUDE, abs=0.01)
    assert params["stance_share_percent"]["mean"] == pytest.approx(50.0, abs=1.5)


def test_cycles_are_resampled_to_101_points_between_strikes():
    t = np.arange(0, 3.0, 0.01)
    values = 10 * np.sin(2 * np.pi * t)
    cycles = gait.normalise_cycles(t, values, [0.5, 1.5, 2.5])
    assert cycles.shape == (2, gait.CYCLE_SAMPLES)
    expected = 10 * np.sin(2 * np.pi * np.linspace(0.5, 1.5, 101))
    np.testing.assert_allclose(cycles[0], expected, atol=0.01)
    summary = gait.curve_summary(cycles)
    assert summary["cycles"] == 2 and len(summary["mean_deg"]) == 101 and max(summary["sd_deg"]) < 0.02
    assert gait.curve_summary(gait.normalise_cycles(t, values, [0.5])) is None
