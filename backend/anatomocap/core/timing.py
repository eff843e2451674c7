"""Time alignment of video frames and marker-based samples (ALGORITHMS.md §5, paper §III-B.1).

A hardware-triggered video frame k is exposed from ``k·T + delay`` to ``k·T + delay + exposure``; the paper
interpolates the 200 Hz mocap trajectories linearly from the two nearest samples to the middle of that
exposure before projecting them into the image.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from anatomocap.core.errors import InvalidConfig, InvalidTrajectories
from anatomocap.core.trajectories import Trajectories

#: Relative tolerance (of one sample interval) within which a query time counts as lying on a sample.
_ON_SAMPLE = 1e-9


def mid_exposure_times(n_frames: int, frame_period_s: float, trigger_delay_s: float = 0.0,
                       exposure_s: float = 0.0) -> np.ndarray:
    """Mid-exposure time of each video frame, ``t_k = k·T + delay + exposure / 2``.

    Args:
        n_frames: F, number of video frames (>= 0).
        frame_period_s: T, the trigger period in seconds (> 0), e.g. 0.02 at 50 fps.
        trigger_delay_s: time from the trigger pulse to the start of the exposure, seconds (>= 0).
        exposure_s: exposure time, seconds (>= 0); the paper uses 3.888 ms for people, 0.996 ms for the wand.

    Returns:
        (F,) seconds from the first trigger pulse.

    Raises:
        InvalidConfig: a negative frame count, a non-positive period, a negative delay or exposure.
    """
    if int(n_frames) != n_frames or n_frames < 0:
        raise InvalidConfig(f"n_frames must be a non-negative integer, got {n_frames}", field="n_frames")
    for name, value, positive in (("frame_period_s", frame_period_s, True),
                                  ("trigger_delay_s", trigger_delay_s, False), ("exposure_s", exposure_s, False)):
        value = float(value)
        if not np.isfinite(value) or value < 0 or (positive and value == 0):
            raise InvalidConfig(f"{name} must be {'positive' if positive else 'non-negative'}, got {value}",
                                field=name, value=value)
    return np.arange(int(n_frames)) * float(frame_period_s) + float(trigger_delay_s) + 0.5 * float(exposure_s)


def rig_exposure_offset_s(time_offsets_s: Mapping[str, float], camera_names: Sequence[str]) -> float:
    """The rig's exposure time against the nominal mid-exposure model: the mean of its cameras' fitted
    offsets (mocap-assisted calibration, ``core.calibration.mocap``), 0 for a camera without one.

    A point triangulated from several cameras is best compared with a reference at this time: on the MCalib
    wand record the held-out 3D error is 0.54 mm at it and 1.14 mm at the nominal time (docs/benchmarks.md).

    Args:
        time_offsets_s: {camera name: offset, seconds}, e.g. a calibration file's ``time_offsets_s``.
        camera_names: the trial's cameras.

    Raises:
        InvalidConfig: a non-finite offset.
    """
    offsets = [float(time_offsets_s.get(name, 0.0)) for name in camera_names]
    if not all(np.isfinite(offsets)):
        raise InvalidConfig(f"exposure offsets must be finite, got {dict(time_offsets_s)}",
                            field="time_offsets_s")
    return float(np.mean(offsets)) if offsets else 0.0


def resample(trajectories: Trajectories, times_s: np.ndarray, *, frame_rate: float | None = None) -> Trajectories:
    """Linearly interpolate every marker to other times (paper §III-B.1).

    Each query time takes the two samples that enclose it, ``t_i <= t < t_{i+1}``, and blends them. A time
    that falls on a sample (within 1e-9 of the interval) takes that sample alone. No extrapolation and no
    gap filling: a time before the first or after the last sample, or whose enclosing samples include a
    missing (NaN) one, gives NaN for that marker.

    Args:
        trajectories: F source samples at strictly increasing ``time_s``.
        times_s: (N,) query times in seconds, on the clock of ``trajectories.time_s``; any order.
        frame_rate: nominal rate of the result; by default 1 / (median spacing of ``times_s``), or the
            source rate when fewer than two times are given.

    Returns:
        Trajectories with N frames, the same markers and metadata, and ``time_s = times_s``.

    Raises:
        InvalidTrajectories: source times not strictly increasing, or non-finite query times.
    """
    times_s = np.asarray(times_s, dtype=np.float64).reshape(-1)
    source_s = trajectories.time_s
    if not np.all(np.isfinite(times_s)):
        raise InvalidTrajectories("query times contain NaN or infinity")
    if source_s.size > 1 and not np.all(np.diff(source_s) > 0):
        first = int(np.argmax(np.diff(source_s) <= 0))
        raise InvalidTrajectories(f"sample times are not strictly increasing at frame {first + 1}",
                                  frame=first + 1)
    if frame_rate is None:
        spacing = np.median(np.diff(np.sort(times_s))) if times_s.size > 1 else 0.0
        frame_rate = 1.0 / spacing if spacing > 0 else trajectories.frame_rate
    n_markers = len(trajectories.names)
    points = np.full((times_s.size, n_markers, 3), np.nan)
    if source_s.size == 1:
        points[times_s == source_s[0]] = trajectories.points[0]
    elif source_s.size > 1:
        left = np.clip(np.searchsorted(source_s, times_s, side="right") - 1, 0, source_s.size - 2)
        weight = (times_s - source_s[left]) / (source_s[left + 1] - source_s[left])
        inside = (weight >= -_ON_SAMPLE) & (weight <= 1 + _ON_SAMPLE)
        on_left = np.abs(weight) <= _ON_SAMPLE
        on_right = np.abs(weight - 1) <= _ON_SAMPLE
        p0 = trajectories.points[left]
        p1 = trajectories.points[left + 1]
        w = weight[:, None, None]
        blended = p0 + w * (p1 - p0)
        blended = np.where(on_left[:, None, None], p0, np.where(on_right[:, None, None], p1, blended))
        points[inside] = blended[inside]
    return Trajectories(points, trajectories.names, frame_rate, times_s, dict(trajectories.metadata))
