"""The live synchronisation check of a hardware-triggered recording.

Every camera exposes frame k together, so across cameras the same trigger index must exist everywhere and
carry the same capture time. Per camera C the recorder keeps the trigger indices (F_c,) and the capture
timestamps (F_c,) in seconds of one clock. The check reports, per camera, the frame count and the frames
missing (index ranges absent from it but present in another camera, or in the gaps of its own run),
repeated indices, and timestamp steps longer than 1.5 frame periods; across cameras, at each shared index,
the skew max(t) − min(t) against the tolerance, with the frames over it and the camera farthest from the
median. ``ok`` is true only with equal frame counts, nothing missing or repeated and every skew within the
tolerance; ``problems`` says what is wrong in words, naming the camera and frames.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

#: A step between consecutive timestamps of one camera longer than this many frame periods is a gap.
GAP_PERIODS = 1.5
#: Frames listed per kind of fault (counts are always complete).
LISTED = 50


def _ranges(values: np.ndarray) -> list[list[int]]:
    """Sorted integers as [first, last] runs (inclusive)."""
    if values.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(values) != 1)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [values.size - 1]])
    return [[int(values[s]), int(values[e])] for s, e in zip(starts, ends, strict=True)]


def _describe(ranges: list[list[int]]) -> str:
    return ", ".join(f"{a}" if a == b else f"{a}–{b}" for a, b in ranges[:10]) + (" …" if len(ranges) > 10 else "")


def check_sync(frames: Mapping[str, tuple[np.ndarray, np.ndarray]], frame_rate: float,
               tolerance_s: float) -> dict[str, Any]:
    """The synchronisation report of one recording.

    Args:
        frames: camera name → (trigger indices (F_c,) int, capture timestamps (F_c,) s), in arrival order.
        frame_rate: the trigger's rate, Hz.
        tolerance_s: largest skew between cameras at the same index.

    Returns:
        JSON-ready dict: ``ok``, ``frame_rate``, ``tolerance_s``, ``frame_counts`` {camera: F_c},
        ``cameras`` {camera: {n_frames, first_index, last_index, missing [[a, b]…], n_missing, repeated,
        gaps [[index_before, index_after, seconds]…]}}, ``max_skew_s``, ``skewed_frames`` [{index, skew_s,
        camera}…], ``n_skewed``, ``problems`` [str].
    """
    indices = {name: np.asarray(i, dtype=np.int64) for name, (i, _) in frames.items()}
    stamps = {name: np.asarray(t, dtype=np.float64) for name, (_, t) in frames.items()}
    present = [i for i in indices.values() if i.size]
    union = np.unique(np.concatenate(present)) if present else np.zeros(0, np.int64)
    span = np.arange(union[0], union[-1] + 1) if union.size else union
    cameras: dict[str, Any] = {}
    problems: list[str] = []
    period = 1.0 / frame_rate
    for name, index in indices.items():
        unique, counts = np.unique(index, return_counts=True)
        missing = _ranges(np.setdiff1d(span, unique))
        repeated = unique[counts > 1]
        steps = np.diff(stamps[name])
        gap_at = np.flatnonzero(steps > GAP_PERIODS * period)
        gaps = [[int(index[g]), int(index[g + 1]), float(steps[g])] for g in gap_at[:LISTED]]
        n_missing = int(sum(b - a + 1 for a, b in missing))
        cameras[name] = {"n_frames": int(index.size), "first_index": int(index[0]) if index.size else None,
                         "last_index": int(index[-1]) if index.size else None, "missing": missing[:LISTED],
                         "n_missing": n_missing, "repeated": repeated[:LISTED].tolist(), "gaps": gaps}
        if n_missing:
            problems.append(f"camera {name} dropped {n_missing} frame(s): {_describe(missing)}")
        if repeated.size:
            problems.append(f"camera {name} repeated frame(s) {repeated[:10].tolist()}")
        if gap_at.size:
            problems.append(f"camera {name} has {gap_at.size} timestamp gap(s) over {GAP_PERIODS} frame periods, "
                            f"first after frame {gaps[0][0]} ({gaps[0][2] * 1000:.1f} ms)")
    shared = union
    for index in indices.values():
        shared = np.intersect1d(shared, index)
    skewed: list[dict[str, Any]] = []
    max_skew = None
    n_skewed = 0
    if shared.size and len(indices) > 1:
        names = list(indices)
        table = np.stack([_at(indices[n], stamps[n], shared) for n in names])
        skew = table.max(axis=0) - table.min(axis=0)
        max_skew = float(skew.max())
        over = np.flatnonzero(skew > tolerance_s)
        n_skewed = int(over.size)
        median = np.median(table, axis=0)
        for column in over[:LISTED]:
            worst = int(np.argmax(np.abs(table[:, column] - median[column])))
            skewed.append({"index": int(shared[column]), "skew_s": float(skew[column]), "camera": names[worst]})
        if n_skewed:
            first = skewed[0]
            problems.append(f"{n_skewed} frame(s) skewed over {tolerance_s * 1000:g} ms between cameras, first "
                            f"frame {first['index']} ({first['skew_s'] * 1000:.2f} ms, camera {first['camera']})")
    counts = {name: int(i.size) for name, i in indices.items()}
    if len(set(counts.values())) > 1:
        problems.append("frame counts differ: " + ", ".join(f"{n} {c}" for n, c in counts.items()))
    return {"ok": not problems, "frame_rate": float(frame_rate), "tolerance_s": float(tolerance_s),
            "frame_counts": counts, "cameras": cameras, "max_skew_s": max_skew, "skewed_frames": skewed,
            "n_skewed": n_skewed, "problems": problems}


def _at(index: np.ndarray, stamps: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """The timestamps of the first frame of each ``wanted`` index (all present in ``index``)."""
    order = np.argsort(index, kind="stable")
    return stamps[order[np.searchsorted(index[order], wanted)]]
