"""The gap and segment policy: the augmenter is never fed NaN.

OpenCap's LSTM is causal and sequence-to-sequence (ALGORITHMS.md §8): every output frame depends on all
earlier input frames, and a NaN input poisons the rest of the sequence. So, per model:

1. each input keypoint's interior gaps of at most ``max_gap_s`` are filled by linear interpolation in time
   (0.15 s by default, about Pose2Sim's ``interp_if_gap_smaller_than = 10`` frames at its demo's 60 fps);
   gaps at the start or end of the trial are never extrapolated;
2. a frame is usable when every input keypoint is finite after step 1; maximal runs of usable frames are the
   segments, each run through the model on its own (its LSTM state starts afresh);
3. segments shorter than ``min_segment_s`` (0.1 s) are dropped: their output is blank;
4. the output is blank (NaN) in every frame outside the segments, i.e. wherever the input was missing beyond
   the limit.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from anatomocap.core.errors import InvalidConfig


@dataclass(frozen=True)
class SegmentPolicy:
    """Gap filling and segmentation (module docstring).

    Attributes:
        max_gap_s: longest interior gap filled by linear interpolation, seconds (0.15).
        min_segment_s: shortest segment run through the model, seconds (0.1).

    Raises:
        InvalidConfig: a negative or non-finite value.
    """

    max_gap_s: float = 0.15
    min_segment_s: float = 0.1

    def __post_init__(self) -> None:
        for name in ("max_gap_s", "min_segment_s"):
            value = float(getattr(self, name))
            if not np.isfinite(value) or value < 0:
                raise InvalidConfig(f"segment policy: {name} must be >= 0 s, got {value}", field=name, value=value)
            object.__setattr__(self, name, value)

    def to_dict(self) -> dict:
        return asdict(self)


def fill_short_gaps(values: np.ndarray, time_s: np.ndarray, max_gap_s: float) -> np.ndarray:
    """Linearly interpolate interior NaN runs no longer than ``max_gap_s``.

    Args:
        values: (F, D) samples; a row is missing when any of its values is NaN.
        time_s: (F,) strictly increasing times, seconds.
        max_gap_s: longest gap filled: the time from the last sample before it to the first after it, minus
            one sample period, i.e. the missing stretch's own duration.

    Returns:
        (F, D) copy with the short interior gaps filled; longer and edge gaps stay NaN.
    """
    out = np.array(values, dtype=np.float64)
    valid = np.isfinite(out).all(axis=1)
    out[~valid] = np.nan
    index = np.flatnonzero(valid)
    if index.size < 2:
        return out
    period = float(np.median(np.diff(time_s))) if time_s.size > 1 else 0.0
    for before, after in zip(index[:-1], index[1:], strict=True):
        if after - before > 1 and time_s[after] - time_s[before] - period <= max_gap_s + 1e-9:
            span = slice(before + 1, after)
            weight = ((time_s[span] - time_s[before]) / (time_s[after] - time_s[before]))[:, None]
            out[span] = (1 - weight) * out[before] + weight * out[after]
    return out


def segments(usable: np.ndarray, time_s: np.ndarray, min_segment_s: float) -> list[slice]:
    """Maximal runs of usable frames lasting at least ``min_segment_s`` (first to last sample time)."""
    usable = np.asarray(usable, dtype=bool)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], usable.astype(np.int8), [0]])))
    runs = [slice(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]
    return [run for run in runs if time_s[run.stop - 1] - time_s[run.start] + 1e-9 >= min_segment_s]
