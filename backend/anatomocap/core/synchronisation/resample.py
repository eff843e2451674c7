"""Every camera's 2D tracks resampled to the reference camera's frame times (docs/synchronisation.md).

Reference frame n is at ``t_n = n / rate_ref``; camera c is read at its fractional frame ``(t_n − offset_c)
· rate_c``. Positions between two detected frames are blended linearly, their confidence the lower of the
two (a blend with a doubtful neighbour is as doubtful); a position within ``ON_FRAME`` of a detected frame
whose neighbour is missing takes that frame; otherwise the keypoint is missing: no gap is bridged. Reference
frames outside the span that every camera covers are dropped, and reported per camera (its own frames
before and after the span).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from anatomocap.core.detections import Detections
from anatomocap.core.errors import SynchronisationFailed
from anatomocap.core.synchronisation.estimate import SyncResult
from anatomocap.core.synchronisation.tracks import CameraTrack, frame_positions

#: Fractional frames within which a position counts as on a frame (its neighbour then is not needed).
ON_FRAME = 0.1


@dataclass(frozen=True)
class SyncSpan:
    """The reference frames all cameras cover.

    Attributes:
        first_frame, last_frame: reference frames kept (inclusive).
        start_s, end_s: their times on the reference clock, seconds.
        dropped_frames: {camera: [its own frames before the span, after it]}: frames that no kept reference
            frame reads.
    """

    first_frame: int
    last_frame: int
    start_s: float
    end_s: float
    dropped_frames: dict[str, list[int]]

    def to_dict(self) -> dict:
        return {"first_frame": self.first_frame, "last_frame": self.last_frame, "start_s": self.start_s,
                "end_s": self.end_s, "dropped_frames": self.dropped_frames}


def _resample_track(keypoints: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """(F, K, 3) keypoints at fractional frame positions (N,) → (N, K, 3) (module docstring)."""
    n_frames = keypoints.shape[0]
    left = np.clip(np.floor(positions + 1e-9).astype(int), 0, n_frames - 1)
    right = np.minimum(left + 1, n_frames - 1)
    w = np.clip(positions - left, 0.0, 1.0)[:, None]
    a, b = keypoints[left], keypoints[right]
    seen_a, seen_b = np.isfinite(a[..., 0]), np.isfinite(b[..., 0])
    out = np.full(a.shape, np.nan, dtype=np.float64)
    both = seen_a & seen_b
    xy = (1 - w[..., None]) * a[..., :2] + w[..., None] * b[..., :2]
    out[..., :2] = np.where(both[..., None], xy, np.nan)
    out[..., 2] = np.where(both, np.minimum(a[..., 2], b[..., 2]), np.nan)
    near_a = seen_a & ~both & (w <= ON_FRAME)
    near_b = seen_b & ~both & (w >= 1 - ON_FRAME)
    out[near_a] = a[near_a]
    out[near_b] = b[near_b]
    out[~np.isfinite(out[..., 0]), 2] = 0.0
    return out


def resample_to_reference(tracks: Sequence[CameraTrack], sync: SyncResult, keypoint_names: Sequence[str],
                          metadata: dict | None = None) -> tuple[Detections, SyncSpan]:
    """The tracks on the reference camera's frames, cut to the span every camera covers.

    Args:
        tracks: C cameras' tracks (each at its own length and rate; the rates used are ``sync.frame_rates``).
        sync: the offsets (:func:`~anatomocap.core.synchronisation.estimate.synchronise` or a SYNC.json).
        keypoint_names: K names; metadata: the detections' provenance, kept.

    Returns:
        (Detections (C, F_span, K, 3) at the reference's frame rate, its ``metadata["synchronisation"]`` the
        SYNC.json document and the span; the span).

    Raises:
        SynchronisationFailed: no camera named ``sync.reference`` among the tracks, or no frame all cameras
            cover (``camera``: the one that ends before another starts).
    """
    names = [t.name for t in tracks]
    if sync.reference not in names:
        raise SynchronisationFailed(f"reference camera {sync.reference!r} is not one of {names}",
                                    reason="invalid", camera=sync.reference)
    reference = tracks[names.index(sync.reference)]
    rate_ref = sync.frame_rates.get(reference.name, reference.frame_rate)
    times = np.arange(reference.n_frames) / rate_ref
    positions = {t.name: frame_positions(times, sync.offsets_s[t.name], sync.frame_rates.get(t.name, t.frame_rate))
                 for t in tracks}
    covered = np.ones(times.size, bool)
    for t in tracks:
        covered &= (positions[t.name] >= -1e-6) & (positions[t.name] <= t.n_frames - 1 + 1e-6)
    if not covered.any():
        starts = {t.name: sync.offsets_s[t.name] for t in tracks}
        latest = max(starts, key=starts.get)
        raise SynchronisationFailed(f"no frame is covered by every camera: camera {latest!r} starts "
                                    f"{starts[latest]:+.3f} s after the reference, after another camera ends",
                                    reason="no-common-span", camera=latest)
    kept = np.flatnonzero(covered)
    first, last = int(kept[0]), int(kept[-1])
    keypoints = np.stack([_resample_track(np.asarray(t.keypoints, dtype=np.float64), positions[t.name][kept])
                          for t in tracks])
    dropped = {}
    for t in tracks:
        inside = positions[t.name][kept]
        before = int(np.floor(inside[0] + 1e-6))  # frames wholly before the first one read
        after = int(t.n_frames - 1 - np.ceil(inside[-1] - 1e-6))
        dropped[t.name] = [max(before, 0), max(after, 0)]
    span = SyncSpan(first, last, float(times[first]), float(times[last]), dropped)
    metadata = {key: value for key, value in (metadata or {}).items() if key not in ("frame_counts", "frame_rates")}
    metadata["synchronisation"] = {**sync.to_json(), "span": span.to_dict()}
    return Detections(keypoints.astype(np.float32), tuple(names), tuple(keypoint_names), rate_ref, metadata), span
