"""Gait events, spatiotemporal parameters and gait-cycle normalisation, from 3D foot and pelvis markers.

Events follow Zeni, Richards & Higginson 2008 ("Two simple methods for determining gait events during
treadmill and overground walking using kinematic data", Gait & Posture 27:710–714), the coordinate method:
in the direction of walking, with the pelvis centre as origin, a heel strike is a maximum of the heel
marker's position (the foot furthest ahead) and a toe off a minimum of the toe marker's position (the foot
furthest behind). Overground, the direction of walking is the pelvis centre's mean horizontal velocity
(a straight walk is assumed); vertical is the world's +Z.

Definitions (per side, over the trial's complete cycles): a cycle runs from a heel strike to the next heel
strike of the same foot; stride time and length are its duration and the heel's displacement along the
walking direction; the step length at a heel strike is the distance along the walking direction from the
other foot's heel to this heel; stance share = (toe off − heel strike) / stride time × 100; cadence =
60 × 2 / stride time (steps per minute); speed = stride length / stride time.

Units: metres, seconds, degrees.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.signal import find_peaks

from anatomocap.core.trajectories import Trajectories

SIDES = ("right", "left")
#: Samples of a normalised cycle: 0, 1, …, 100 % of the gait cycle.
CYCLE_SAMPLES = 101


@dataclass(frozen=True)
class GaitMarkers:
    """Marker names the gait report uses: per side a heel and a toe marker, and the pelvis markers whose
    mean is the pelvis centre."""

    heel: Mapping[str, str]
    toe: Mapping[str, str]
    pelvis: tuple[str, ...]

    def names(self) -> list[str]:
        return [*self.heel.values(), *self.toe.values(), *self.pelvis]


def _filled(values: np.ndarray, time_s: np.ndarray) -> np.ndarray:
    """(F,) values with NaN gaps linearly interpolated (ends held)."""
    ok = np.isfinite(values)
    if ok.sum() < 2:
        return np.full_like(values, np.nan)
    return np.interp(time_s, time_s[ok], values[ok])


@dataclass(frozen=True)
class GaitEvents:
    """Heel strikes and toe offs per side (seconds), the walking direction (unit, world frame) and speed."""

    heel_strike_s: Mapping[str, tuple[float, ...]]
    toe_off_s: Mapping[str, tuple[float, ...]]
    direction: np.ndarray
    pelvis_speed_m_s: float

    def to_dict(self) -> dict:
        return {side: {"heel_strike_s": [round(t, 6) for t in self.heel_strike_s[side]],
                       "toe_off_s": [round(t, 6) for t in self.toe_off_s[side]]} for side in SIDES} | {
            "method": "Zeni et al. 2008 (coordinate method)",
            "direction": [round(float(v), 6) for v in self.direction],
            "pelvis_speed_m_s": round(self.pelvis_speed_m_s, 6)}


def _relative(markers: Trajectories, name: str, centre: np.ndarray, direction: np.ndarray) -> np.ndarray:
    return _filled((markers.marker(name) - centre) @ direction, markers.time_s)


def gait_events(markers: Trajectories, names: GaitMarkers, *, min_stride_s: float = 0.7) -> GaitEvents:
    """Zeni et al.'s heel strikes and toe offs.

    Args:
        markers: (F, K, 3) metres, Z up.
        names: the heel, toe and pelvis markers.
        min_stride_s: shortest time between two events of one kind on one foot (peaks closer are merged).

    Returns:
        The events; a side without a clear peak has none. Peaks on the trial's first or last frame are
        dropped (they are the ends of the data, not events).
    """
    time_s = markers.time_s
    centre = np.nanmean(markers.select(names.pelvis).points, axis=1)
    centre = np.stack([_filled(centre[:, a], time_s) for a in range(3)], axis=1)
    horizontal = (centre[-1] - centre[0]) * np.array([1.0, 1.0, 0.0])
    duration = float(time_s[-1] - time_s[0])
    distance = float(np.linalg.norm(horizontal))
    direction = horizontal / distance if distance > 0 else np.array([1.0, 0.0, 0.0])
    spacing = max(1, int(min_stride_s * markers.frame_rate * 0.8))
    strikes, offs = {}, {}
    for side in SIDES:
        for out, name, sign in ((strikes, names.heel[side], 1.0), (offs, names.toe[side], -1.0)):
            signal = sign * _relative(markers, name, centre, direction)
            if not np.isfinite(signal).all():
                out[side] = ()
                continue
            peaks, _ = find_peaks(signal, distance=spacing, prominence=0.05)
            peaks = peaks[(peaks > 0) & (peaks < len(signal) - 1)]
            out[side] = tuple(float(time_s[p]) for p in peaks)
    return GaitEvents(strikes, offs, direction, distance / duration if duration > 0 else 0.0)


def _stats(values: Sequence[float]) -> dict | None:
    if not values:
        return None
    return {"mean": round(float(np.mean(values)), 6), "sd": round(float(np.std(values)), 6), "n": len(values)}


def _at(t: float, time_s: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    """(3,) position at time ``t`` from (F, 3) samples, linearly interpolated."""
    return np.array([np.interp(t, time_s, xyz[:, k]) for k in range(3)])


def spatiotemporal(markers: Trajectories, names: GaitMarkers, events: GaitEvents) -> dict:
    """Cadence, speed, stride and step length, stride time and stance share per side (mean, sd, n of the
    complete cycles), as defined in this module's docstring; ``None`` for a side without a complete cycle."""
    time_s = markers.time_s
    heel = {side: np.stack([_filled(markers.marker(names.heel[side])[:, a], time_s) for a in range(3)], axis=1)
            for side in SIDES}
    result = {}
    for side in SIDES:
        other = SIDES[1 - SIDES.index(side)]
        strikes = events.heel_strike_s[side]
        stride_t, stride_l, stance, step_l = [], [], [], []
        for start, end in zip(strikes[:-1], strikes[1:], strict=True):
            stride_t.append(end - start)
            a, b = _at(start, time_s, heel[side]), _at(end, time_s, heel[side])
            stride_l.append(float(abs((b - a) @ events.direction)))
            offs = [t for t in events.toe_off_s[side] if start < t < end]
            if offs:
                stance.append((offs[0] - start) / (end - start) * 100.0)
        for t in strikes:
            step_l.append(float((_at(t, time_s, heel[side]) - _at(t, time_s, heel[other])) @ events.direction))
        result[side] = {
            "cycles": len(stride_t),
            "stride_time_s": _stats(stride_t),
            "cadence_steps_per_min": _stats([120.0 / t for t in stride_t]),
            "speed_m_s": _stats([length / t for length, t in zip(stride_l, stride_t, strict=True)]),
            "stride_length_m": _stats(stride_l),
            "step_length_m": _stats(step_l),
            "stance_share_percent": _stats(stance),
        }
    return result


def normalise_cycles(time_s: np.ndarray, values: np.ndarray, strikes_s: Sequence[float]) -> np.ndarray:
    """(N, 101) ``values`` over each complete cycle between consecutive heel strikes, resampled linearly
    at 0, 1, …, 100 % of the cycle; cycles with a missing value are dropped.

    Args:
        time_s: (F,) seconds; values: (F,) any unit (NaN where missing).
    """
    cycles = []
    for start, end in zip(strikes_s[:-1], strikes_s[1:], strict=False):
        t = np.linspace(start, end, CYCLE_SAMPLES)
        inside = (time_s >= start) & (time_s <= end)
        if inside.sum() < 2 or not np.isfinite(values[inside]).all():
            continue
        cycles.append(np.interp(t, time_s, values))
    return np.array(cycles).reshape(-1, CYCLE_SAMPLES)


def curve_summary(cycles: np.ndarray) -> dict | None:
    """``mean_deg``, ``sd_deg`` (101 values each) and ``cycles`` (count) of (N, 101) cycles; ``None`` if N = 0."""
    if len(cycles) == 0:
        return None
    return {"mean_deg": [round(float(v), 4) for v in cycles.mean(axis=0)],
            "sd_deg": [round(float(v), 4) for v in cycles.std(axis=0)], "cycles": int(len(cycles))}
