"""Time offsets of cameras that were not started together, from the person's own motion (docs/synchronisation.md,
ALGORITHMS.md §10).

1. Coarse: each camera's offset at whole frames within ± ``max_offset_s``, the one that minimises the
   calibrated rays' closest-approach distances to the cameras placed so far (the reference first); every
   second lag is tried (OpenCap's integer scan, made exhaustive), then every lag within two of the three best,
   on at most ``coarse_frames`` frames. The ray geometry, unlike the keypoint speeds Pose2Sim and OpenCap
   cross-correlate, has a single minimum for periodic gait (a stride later the person is a stride further
   on) and does not care which side a keypoint is labelled in one frame. A still person
   (:func:`motion_range_px`) is refused at once.
2. Sub-frame: the offsets that minimise the calibrated rays' closest-approach distances between every pair of
   cameras, the 2D tracks interpolated in time (the "software genlock" of Ariel Performance; Albl et al.,
   CVPR 2017 model x(t + β) ≈ x(t) + β·v); one camera at a time against the others, in sweeps of finer scans,
   the minimum refined by a parabola through its neighbours.
3. Checks: a camera's clock that drifts against the reference's (59.94 against 60 fps, or a clock that runs
   fast) is seen as different offsets in the trial's two halves; it is handled by fitting the camera's rate
   (its time ``a·n + b``; :func:`_fit_drifts`) and reported. Each camera's ``confidence`` is the share of its
   ray distance that one frame of misalignment adds (0: the offset is not seen in the data; 1: sharp). The
   offsets of every pair of cameras alone are compared with the joint solution: a camera whose pairs disagree
   is named.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import gaussian_filter1d

from anatomocap.core.errors import InvalidConfig, SynchronisationFailed
from anatomocap.core.synchronisation.tracks import CameraTrack, frame_positions, interpolate_in_time, track_rays

METHOD = ("minimum ray distance of the 2D tracks: whole frames (coarse), then time-interpolated tracks (sub-frame); "
          "docs/synchronisation.md")


@dataclass(frozen=True)
class SyncConfig:
    """Parameters of :func:`synchronise`.

    Attributes:
        max_offset_s: the search limit: offsets beyond ± this are refused (Pose2Sim and OpenCap: 2 s).
        min_confidence: keypoints less confident than this are ignored (OpenCap: 0.3).
        coarse_frames: at most this many reference frames, evenly spread, enter the coarse scan.
        track_smoothing_frames: σ of the rays' low-pass in time (:func:`smoothed_rays`), frames; 0: none.
        remove_bias: in the sub-frame steps, measure each pair's signed ray distance for each keypoint from
            its median over the frames: a detector's constant per-view bias (MediaPipe's hips, say) then adds
            nothing, and does not pull the offset.
        refine_windows_frames: the half-widths of the sub-frame scans, one sweep each, frames.
        refine_steps: scan points each side of the current offset in a sweep.
        ray_distance_cap_m: a pair of rays further apart than this counts as this (outliers, swaps), metres.
        min_ray_angle_deg: pairs of rays closer to parallel than this are left out (no depth).
        max_cost_frames: at most this many reference frames, evenly spread, enter a ray-distance cost.
        min_seen_share: a camera must see this share of the keypoints in ``min_seen_frames`` frames.
        min_seen_frames: see ``min_seen_share``.
        min_motion_px: the motion (:func:`motion_range_px`) below which a camera has too little, pixels.
        min_contrast: the ``confidence`` below which an offset is refused (too little motion to see it).
        min_overlap_s: the time all cameras must share, seconds.
        drift_limit_frames: the change of offset between the trial's halves above which a camera's clock is
            taken to drift and its rate is fitted, frames.
        max_drift: the relative rate difference beyond which a drift is refused (0.01: 60 against 59.4 fps).
        contradiction_frames: a pair of cameras whose own offset differs from the joint solution by more than
            this contradicts it, frames: a gross contradiction (a camera at the wrong whole-frame lag, a camera
            mislabelled); on the real pose2sim demo MediaPipe's pairs disagree by up to a frame.
    """

    max_offset_s: float = 2.0
    min_confidence: float = 0.3
    coarse_frames: int = 200
    track_smoothing_frames: float = 1.5
    remove_bias: bool = True
    refine_windows_frames: tuple[float, ...] = (1.5, 0.4, 0.1)
    refine_steps: int = 4
    ray_distance_cap_m: float = 0.05
    min_ray_angle_deg: float = 5.0
    max_cost_frames: int = 900
    min_seen_share: float = 0.3
    min_seen_frames: int = 10
    min_motion_px: float = 20.0
    min_contrast: float = 0.02
    min_overlap_s: float = 1.0
    drift_limit_frames: float = 0.3
    max_drift: float = 0.01
    contradiction_frames: float = 1.5

    def __post_init__(self) -> None:
        positive = ("max_offset_s", "ray_distance_cap_m", "min_overlap_s",
                    "drift_limit_frames", "max_drift", "contradiction_frames")
        for name in positive:
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InvalidConfig(f"synchronisation {name} must be positive, got {value}", field=name)
        if not self.refine_windows_frames or min(self.refine_windows_frames) <= 0:
            raise InvalidConfig("synchronisation refine_windows_frames must be positive", field="refine_windows_frames")
        for name in ("coarse_frames", "refine_steps", "max_cost_frames", "min_seen_frames"):
            if int(getattr(self, name)) < 1:
                raise InvalidConfig(f"synchronisation {name} must be at least 1", field=name)


@dataclass(frozen=True)
class SyncResult:
    """Cameras' time offsets (the SYNC.json document of ``anatomocap sync``).

    Attributes:
        reference: the camera whose clock the others are on.
        offsets_s: {camera: exposure time of its frame 0 minus the reference's frame 0, seconds} (positive: the
            camera started later); the reference's is 0.
        confidence: {camera: 0…1}, see the module's step 3 (1 for the reference; 1 where a SYNC.json gives none).
        frame_rates: {camera: frames per second} on the reference clock (a drifting camera's fitted rate).
        method: how the offsets were found.
        warnings: what the checks noticed without refusing (not part of SYNC.json).
    """

    reference: str
    offsets_s: dict[str, float]
    confidence: dict[str, float]
    frame_rates: dict[str, float]
    method: str = METHOD
    warnings: tuple[str, ...] = field(default=())

    def to_json(self) -> dict:
        """The SYNC.json document: ``reference``, ``offsets_s``, ``confidence``, ``frame_rates``, ``method``."""
        return {"reference": self.reference, "offsets_s": dict(self.offsets_s), "confidence": dict(self.confidence),
                "frame_rates": dict(self.frame_rates), "method": self.method}

    @classmethod
    def from_json(cls, document: dict, cameras: Sequence[str], *, max_offset_s: float | None = None) -> SyncResult:
        """A SYNC.json document, checked against the trial's cameras.

        Raises:
            SynchronisationFailed: missing keys, a camera without an offset or rate, a non-numeric or
                non-finite value, a reference whose offset is not 0, an offset beyond ``max_offset_s``.
        """
        if not isinstance(document, dict):
            raise SynchronisationFailed("the synchronisation document must be a JSON object", reason="invalid")
        missing = [k for k in ("reference", "offsets_s", "frame_rates") if k not in document]
        if missing:
            raise SynchronisationFailed(f"the synchronisation document lacks {missing}", reason="invalid",
                                        missing=missing)
        reference = document["reference"]
        if reference not in cameras:
            raise SynchronisationFailed(f"reference camera {reference!r} is not one of the trial's cameras "
                                        f"{list(cameras)}", reason="invalid", camera=str(reference))
        values = {}
        for key in ("offsets_s", "frame_rates", "confidence"):
            given = document.get(key, {} if key == "confidence" else None)
            if not isinstance(given, dict):
                raise SynchronisationFailed(f"{key} must map camera names to numbers", reason="invalid", field=key)
            table = {}
            for camera in cameras:
                value = given.get(camera, 1.0 if key == "confidence" else None)
                if not isinstance(value, int | float) or isinstance(value, bool) or not np.isfinite(value):
                    raise SynchronisationFailed(f"camera {camera!r}: {key} is {value!r}, not a finite number",
                                                reason="invalid", camera=camera, field=key)
                table[camera] = float(value)
            values[key] = table
        if values["offsets_s"][reference] != 0.0:
            raise SynchronisationFailed(f"the reference camera {reference!r} must have offset 0, not "
                                        f"{values['offsets_s'][reference]}", reason="invalid", camera=reference)
        for camera, rate in values["frame_rates"].items():
            if rate <= 0:
                raise SynchronisationFailed(f"camera {camera!r}: frame rate {rate} must be positive",
                                            reason="invalid", camera=camera)
        if max_offset_s is not None:
            for camera, offset in values["offsets_s"].items():
                if abs(offset) > max_offset_s:
                    raise SynchronisationFailed(
                        f"camera {camera!r}: offset {offset:+.3f} s is beyond the limit of ± {max_offset_s} s",
                        reason="beyond-limit", camera=camera, offset_s=offset, limit_s=max_offset_s)
        return cls(reference, values["offsets_s"], values["confidence"], values["frame_rates"],
                   str(document.get("method", "given")))


def smoothed_rays(rays: np.ndarray, sigma_frames: float) -> np.ndarray:
    """Rays with confidence (F, K, 4) low-passed in time: a median of three frames (a one-frame outlier goes),
    then a confidence-weighted Gaussian of σ ``sigma_frames`` over the frames seen (normalised convolution),
    renormalised; missing frames stay missing. Without it, blending two frames' independent noise lowers the
    ray distances at half-frame offsets and pulls the sub-frame optimum there; the filters are symmetric, so
    they shift no time."""
    seen = np.isfinite(rays[..., 0])
    if sigma_frames <= 0 or rays.shape[0] < 3:
        return rays
    padded = np.concatenate([rays[:1], rays, rays[-1:]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all three frames missing: NaN, as wanted
        median = np.nanmedian(np.stack([padded[:-2], padded[1:-1], padded[2:]]), axis=0)
    median[~seen] = np.nan
    weight = np.where(seen, np.nan_to_num(rays[..., 3]), 0.0)
    values = np.nan_to_num(median[..., :3]) * weight[..., None]
    total = gaussian_filter1d(weight, sigma_frames, axis=0, mode="nearest")
    smooth = gaussian_filter1d(values, sigma_frames, axis=0, mode="nearest")
    out = np.array(rays)
    with np.errstate(invalid="ignore", divide="ignore"):
        direction = smooth / total[..., None]
        out[..., :3] = direction / np.linalg.norm(direction, axis=-1, keepdims=True)
    out[~seen] = np.nan
    return out


class _Geometry:
    """Every camera's rays (precomputed) and the ray-distance cost of a set of offsets and rates."""

    def __init__(self, tracks: list[CameraTrack], config: SyncConfig) -> None:
        self.tracks = tracks
        self.config = config
        # (F_c, K, 4): the unit ray and the detection's confidence, interpolated in time together
        self.rays = [smoothed_rays(np.concatenate([track_rays(t, config.min_confidence), t.keypoints[..., 2:3]],
                                                  axis=-1), config.track_smoothing_frames) for t in tracks]
        self.centers = np.stack([t.camera.center_world for t in tracks])
        self.min_sin = np.sin(np.radians(config.min_ray_angle_deg))

    def span(self, cameras: Sequence[int], offsets: np.ndarray, rates: np.ndarray, slack_s: float = 0.0
             ) -> tuple[float, float]:
        """Reference-clock times covered by all these cameras, shrunk by ``slack_s`` at both ends."""
        start = max(offsets[c] for c in cameras) + slack_s
        end = min(offsets[c] + (self.tracks[c].n_frames - 1) / rates[c] for c in cameras) - slack_s
        return start, end

    def times(self, start: float, end: float, reference_rate: float, most: int | None = None) -> np.ndarray:
        """At most ``most`` (default ``max_cost_frames``) reference-frame times in [start, end]."""
        most = most or self.config.max_cost_frames
        if end <= start:
            return np.empty(0)
        grid = np.arange(np.ceil(start * reference_rate - 1e-9), np.floor(end * reference_rate + 1e-9) + 1)
        if grid.size > most:
            grid = grid[np.linspace(0, grid.size - 1, most).round().astype(int)]
        return grid / reference_rate

    def coarse_scan(self, camera: int, others: Sequence[int], offsets: np.ndarray, rates: np.ndarray,
                    lags_s: np.ndarray, reference_rate: float) -> np.ndarray:
        """The cost of each whole-frame lag of one camera against the others at their offsets, (L,): the
        others' common span, the camera's rays missing outside its own frames; inf where under
        ``min_overlap_s`` of it overlaps the camera or no pair counts. No bias is removed here: over a short
        overlap the medians would absorb the misalignment itself."""
        start, end = self.span(list(others), offsets, rates)
        times = self.times(start, end, reference_rate, self.config.coarse_frames)
        out = np.full(lags_s.shape, np.inf)
        if times.size < 2:
            return out
        spacing = (times[-1] - times[0]) / (times.size - 1)
        others_rays = np.stack([self.rays_at(j, times, offsets[j], rates[j]) for j in others])
        frames = self.tracks[camera].n_frames
        for i, lag in enumerate(lags_s):
            positions = frame_positions(times, lag, rates[camera])
            overlap = ((positions >= 0) & (positions <= frames - 1)).sum() * spacing
            if overlap >= self.config.min_overlap_s:
                out[i] = self.cost(camera, self.rays_at(camera, times, lag, rates[camera]), others, others_rays,
                                   remove_bias=False)[0]
        return out

    def rays_at(self, camera: int, times_s: np.ndarray, offset_s: float, rate: float) -> np.ndarray:
        """(N, K, 4) unit rays of a camera at reference-clock times and their confidence (NaN where not seen
        around then)."""
        rays = interpolate_in_time(self.rays[camera], frame_positions(times_s, offset_s, rate))
        direction = rays[..., :3]
        direction /= np.sqrt(np.einsum("...d,...d->...", direction, direction))[..., None]
        return rays

    def cost(self, camera: int, camera_rays: np.ndarray, others: Sequence[int], others_rays: np.ndarray,
             remove_bias: bool = True) -> tuple[float, int]:
        """(confidence-weighted mean capped closest-approach distance in metres, pairs counted) of a camera's
        rays (N, K, 4) against the other cameras' rays (J, N, K, 4) at the same times; (inf, 0) without any
        pair. A pair's weight is the product of its two detections' confidences; ``remove_bias`` (and the
        config's) measures each pair's signed distance for each keypoint from its median over the frames."""
        ax, ay, az, a_conf = (camera_rays[None, ..., i] for i in range(4))
        bx, by, bz, b_conf = (others_rays[..., i] for i in range(4))
        nx, ny, nz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx  # the common normal, unnormalised
        baseline = (self.centers[list(others)] - self.centers[camera])[:, None, None, :]
        length = np.sqrt(nx * nx + ny * ny + nz * nz)
        with np.errstate(invalid="ignore", divide="ignore"):
            distance = (nx * baseline[..., 0] + ny * baseline[..., 1] + nz * baseline[..., 2]) / length
        valid = length > self.min_sin  # False where NaN
        count = int(valid.sum())
        if count == 0:
            return np.inf, 0
        if remove_bias and self.config.remove_bias:
            distance = distance - _median_over_frames(np.where(valid, distance, np.nan))
        distance = np.abs(distance)
        weight = (a_conf * b_conf)[valid]
        capped = np.minimum(distance[valid], self.config.ray_distance_cap_m)
        return float((weight * capped).sum() / max(weight.sum(), 1e-12)), count

    def scan(self, camera: int, others: Sequence[int], offsets: np.ndarray, rates: np.ndarray,
             candidates_s: np.ndarray, reference_rate: float, window: tuple[float, float] | None = None
             ) -> np.ndarray:
        """The cost of each candidate offset of one camera, the others at their offsets, (S,) (inf where
        no pair); ``window`` limits the reference-clock times used."""
        lo, hi = float(candidates_s.min()), float(candidates_s.max())
        start, end = self.span(list(others), offsets, rates)
        rate = rates[camera]
        start = max(start, hi)
        end = min(end, lo + (self.tracks[camera].n_frames - 1) / rate)
        if window is not None:
            start, end = max(start, window[0]), min(end, window[1])
        times = self.times(start, end, reference_rate)
        if times.size < 2:
            return np.full(candidates_s.shape, np.inf)
        others_rays = np.stack([self.rays_at(j, times, offsets[j], rates[j]) for j in others])
        return np.array([self.cost(camera, self.rays_at(camera, times, float(o), rate), others, others_rays)[0]
                         for o in candidates_s])


#: A fitted camera is fitted again while its halves' offsets still differ by more than this, frames.
REFIT_FRAMES = 0.1


def _median_over_frames(values: np.ndarray) -> np.ndarray:
    """The median over axis 1 of (J, N, K) values ignoring NaN, (J, 1, K) (the lower middle value of an even
    count; NaN where none): one sort, as ``np.nanmedian`` is slow along a middle axis."""
    ordered = np.sort(values, axis=1)  # NaN last
    count = np.isfinite(values).sum(axis=1, keepdims=True)
    middle = np.take_along_axis(ordered, np.maximum(count - 1, 0) // 2, axis=1)
    return np.where(count > 0, middle, np.nan)


def _parabola_minimum(positions: np.ndarray, costs: np.ndarray) -> float:
    """The position of the minimum, refined by a parabola through it and its neighbours on an even grid."""
    i = int(np.argmin(costs))
    if 0 < i < len(costs) - 1 and np.isfinite(costs[i - 1:i + 2]).all():
        a, b, c = costs[i - 1:i + 2]
        curvature = a - 2 * b + c
        if curvature > 0:
            step = positions[1] - positions[0]
            return float(positions[i] + 0.5 * step * (a - c) / curvature)
    return float(positions[i])


def motion_range_px(track: CameraTrack, config: SyncConfig) -> float:
    """How far a camera sees the person move: the median over keypoints of the distance between the 5th and
    95th percentiles of its x and y over the trial, pixels (detections under ``min_confidence`` left out;
    0 without any keypoint seen in ``min_seen_frames`` frames). A still person's detector noise gives a few
    pixels; a step, hundreds."""
    xy = np.array(track.keypoints[..., :2], dtype=np.float64)
    xy[~(track.keypoints[..., 2] >= config.min_confidence)] = np.nan
    enough = np.isfinite(xy[..., 0]).sum(axis=0) >= config.min_seen_frames
    if not enough.any():
        return 0.0
    low, high = np.nanpercentile(xy[:, enough], [5, 95], axis=0)
    return float(np.median(np.linalg.norm(high - low, axis=-1)))


def _fail(detail: str, reason: str, camera: str, **fields) -> SynchronisationFailed:
    return SynchronisationFailed(detail, reason=reason, camera=camera, **fields)


def _check_seen(tracks: list[CameraTrack], config: SyncConfig) -> None:
    for track in tracks:
        seen = (np.isfinite(track.keypoints[..., 0]) & (track.keypoints[..., 2] >= config.min_confidence))
        frames = int((seen.mean(axis=1) >= config.min_seen_share).sum())
        if frames < config.min_seen_frames:
            raise _fail(f"camera {track.name!r} sees the person in only {frames} of its {track.n_frames} frames "
                        f"(at least {config.min_seen_frames} needed): it cannot be synchronised", "not-seen",
                        track.name, frames_seen=frames)


def synchronise(tracks: Sequence[CameraTrack], config: SyncConfig | None = None, *,
                reference: str | None = None) -> SyncResult:
    """Each camera's time offset against a reference camera, from the person's motion (module docstring).

    Args:
        tracks: C ≥ 2 cameras' tracks (:func:`~anatomocap.core.synchronisation.tracks.camera_tracks`), each at
            its own frame rate and length.
        config: the parameters, default ``SyncConfig()``.
        reference: the reference camera, default the first.

    Returns:
        The offsets, confidences and (fitted) frame rates; ``warnings`` for drifts that were fitted.

    Raises:
        SynchronisationFailed: naming the camera (``camera``) and the ``reason``: ``not-seen`` (the person is in
            too few of its frames), ``too-little-motion`` (a still person: the offset is not in the data),
            ``beyond-limit`` (the best lag is at the ± ``max_offset_s`` edge, or too little time overlaps),
            ``drift`` (a clock drifting more than ``max_drift``), ``contradictory`` (its pairs' own offsets
            disagree with the joint solution).
        InvalidConfig: fewer than two cameras, an unknown reference, different keypoint sets.
    """
    config = config or SyncConfig()
    tracks = list(tracks)
    if len(tracks) < 2:
        raise InvalidConfig("synchronisation needs at least two cameras", field="cameras")
    names = [t.name for t in tracks]
    if len({t.keypoints.shape[1] for t in tracks}) != 1:
        raise InvalidConfig("every camera must have the same keypoints", field="keypoints")
    reference = names[0] if reference is None else reference
    if reference not in names:
        raise InvalidConfig(f"reference camera {reference!r} is not one of {names}", field="reference")
    ref = names.index(reference)
    _check_seen(tracks, config)
    for track in tracks:
        moved = motion_range_px(track, config)
        if moved < config.min_motion_px:
            raise _fail(f"camera {track.name!r}: too little motion to synchronise (the keypoints move over "
                        f"{moved:.1f} px, at least {config.min_motion_px} needed); a still trial cannot be "
                        "synchronised from itself: reuse the offsets of a dynamic trial recorded while the cameras "
                        "kept running (anatomocap triangulate --sync THAT.json)", "too-little-motion", track.name,
                        motion_px=moved)
    reference_rate = tracks[ref].frame_rate
    rates = np.array([t.frame_rate for t in tracks])
    offsets = np.zeros(len(tracks))
    geometry = _Geometry(tracks, config)
    step_s = 1.0 / reference_rate
    lags = np.arange(-np.floor(config.max_offset_s / step_s), np.floor(config.max_offset_s / step_s) + 1) * step_s
    placed, waiting = [ref], [c for c in range(len(tracks)) if c != ref]
    while waiting:
        progress = False
        for c in list(waiting):
            costs = np.full(lags.shape, np.inf)
            costs[::2] = geometry.coarse_scan(c, placed, offsets, rates, lags[::2], reference_rate)
            if not np.isfinite(costs).any():
                continue  # no pair with the cameras placed so far (rays nearly parallel): try after the others
            near = np.unique(np.clip(np.argsort(costs)[:3, None] + np.arange(-2, 3), 0, lags.size - 1))
            costs[near] = geometry.coarse_scan(c, placed, offsets, rates, lags[near], reference_rate)
            best = float(lags[int(np.argmin(costs))])
            if abs(best) > config.max_offset_s - 1.5 * step_s:
                raise _fail(f"camera {names[c]!r}: the best offset {best:+.3f} s is at the search limit of "
                            f"± {config.max_offset_s} s; the true offset may be beyond it", "beyond-limit", names[c],
                            offset_s=best, limit_s=config.max_offset_s)
            offsets[c] = best
            placed.append(c)
            waiting.remove(c)
            progress = True
        if not progress:
            raise _fail(f"camera {names[waiting[0]]!r}: its rays never meet the other cameras' for "
                        f"{config.min_overlap_s} s at any offset within ± {config.max_offset_s} s",
                        "beyond-limit", names[waiting[0]], limit_s=config.max_offset_s)
    _refine(geometry, offsets, rates, ref, reference_rate, config)
    for c, value in enumerate(_contrast(geometry, offsets, rates, ref, reference_rate)):
        if c != ref and value < config.min_contrast:
            raise _fail(f"camera {names[c]!r}: too little motion to synchronise (one frame of misalignment changes "
                        f"the ray distances by {value:.1%}, at least {config.min_contrast:.0%} needed)",
                        "too-little-motion", names[c], confidence=float(value))
    notes = _fit_drifts(geometry, offsets, rates, ref, reference_rate, config, names)
    confidence = _contrast(geometry, offsets, rates, ref, reference_rate)
    _check_pairs(geometry, offsets, rates, ref, reference_rate, config, names)
    for c in range(len(tracks)):
        if abs(offsets[c]) > config.max_offset_s:
            raise _fail(f"camera {names[c]!r}: offset {offsets[c]:+.3f} s is beyond the limit of "
                        f"± {config.max_offset_s} s", "beyond-limit", names[c], offset_s=float(offsets[c]),
                        limit_s=config.max_offset_s)
    return SyncResult(reference, {n: float(o) for n, o in zip(names, offsets, strict=True)},
                      {n: float(v) for n, v in zip(names, confidence, strict=True)},
                      {n: float(r) for n, r in zip(names, rates, strict=True)}, METHOD, tuple(notes))


def _refine(geometry: _Geometry, offsets: np.ndarray, rates: np.ndarray, ref: int, reference_rate: float,
            config: SyncConfig, window: tuple[float, float] | None = None, cameras: Sequence[int] | None = None
            ) -> None:
    """Sub-frame offsets in place: sweeps of scans, one camera at a time against all the others, the
    reference included (the others may all be off together: moving the reference is how one scan moves them
    all), the offsets put back on the reference's clock after each sweep."""
    everyone = range(len(offsets))
    for half_width in config.refine_windows_frames:
        for c in (cameras if cameras is not None else everyone):
            grid = offsets[c] + np.linspace(-half_width, half_width, 2 * config.refine_steps + 1) / rates[c]
            costs = geometry.scan(c, [j for j in everyone if j != c], offsets, rates, grid, reference_rate, window)
            if np.isfinite(costs).any():
                offsets[c] = _parabola_minimum(grid, costs)
        offsets -= offsets[ref]


def _fit_drifts(geometry: _Geometry, offsets: np.ndarray, rates: np.ndarray, ref: int, reference_rate: float,
                config: SyncConfig, names: list[str]) -> list[str]:
    """Fit the rates of the cameras whose offsets differ between the trial's halves (in place); warnings.

    The camera whose halves differ most is fitted first (a drifting camera pulls the others' halves), then the
    halves are measured again; a fitted camera is refitted while its halves still differ by over
    :data:`REFIT_FRAMES` (the first fit rests on two half-trial offsets)."""
    start, end = geometry.span(range(len(offsets)), offsets, rates)
    if end - start < 2 * config.min_overlap_s:
        return []
    middle = 0.5 * (start + end)
    t1, t2 = 0.5 * (start + middle), 0.5 * (middle + end)
    file_rates = rates.copy()
    fitted: set[int] = set()
    for _ in range(2 * len(offsets)):
        worst, excess, worst_halves = None, 0.0, (0.0, 0.0)
        for c in range(len(offsets)):
            if c == ref:
                continue
            halves = []
            for window in ((start, middle), (middle, end)):
                trial = offsets.copy()
                _refine(geometry, trial, rates, ref, reference_rate, config, window, cameras=[c])
                halves.append(trial[c])
            limit = REFIT_FRAMES if c in fitted else config.drift_limit_frames
            over = abs(halves[1] - halves[0]) * rates[c] - limit
            if over > excess:
                worst, excess, worst_halves = c, over, tuple(halves)
        if worst is None:
            break
        c, (h1, h2) = worst, worst_halves
        # each half's offset h_i holds at its mid-time t_i; with frames (1 + drift) / r long,
        # h_i ≈ o + drift·(t_i − o); on this clock the camera's rate is r / (1 + drift)
        drift = (h2 - h1) / (t2 - t1)
        new_rate = rates[c] / (1.0 + drift)
        total = file_rates[c] / new_rate - 1.0
        if abs(total) > config.max_drift:
            raise _fail(f"camera {names[c]!r}: its clock drifts {total * 1000:+.1f} ms per second against the "
                        f"reference's, beyond the limit of {config.max_drift * 1000:.0f} ms/s: check its frame "
                        "rate, and whether it dropped frames",
                        "drift", names[c], drift_s_per_s=float(total))
        mean = 0.5 * (h1 + h2)
        offsets[c] = mean - (0.5 * (t1 + t2) - mean) * drift
        rates[c] = new_rate
        fitted.add(c)
        _refine(geometry, offsets, rates, ref, reference_rate, config, cameras=[c])
    return [f"camera {names[c]!r}: its clock drifts {(file_rates[c] / rates[c] - 1) * 1000:+.2f} ms per second "
            f"against the reference's ({file_rates[c]:.3f} fps in its file, {rates[c]:.3f} fps on the reference "
            "clock); its rate was fitted" for c in sorted(fitted)]


def _contrast(geometry: _Geometry, offsets: np.ndarray, rates: np.ndarray, ref: int, reference_rate: float
              ) -> np.ndarray:
    """Each camera's confidence: 1 − cost(offset) / mean cost(offset ± 1 frame), clipped to [0, 1]."""
    out = np.ones(len(offsets))
    for c in range(len(offsets)):
        if c == ref:
            continue
        grid = offsets[c] + np.array([-1.0, 0.0, 1.0]) / rates[c]
        costs = geometry.scan(c, [j for j in range(len(offsets)) if j != c], offsets, rates, grid, reference_rate)
        out[c] = np.clip(1.0 - costs[1] / (0.5 * (costs[0] + costs[2])), 0.0, 1.0) if np.isfinite(costs).all() else 0
    return out


def _check_pairs(geometry: _Geometry, offsets: np.ndarray, rates: np.ndarray, ref: int, reference_rate: float,
                 config: SyncConfig, names: list[str]) -> None:
    """Each pair of cameras alone: its own best relative offset against the joint solution's; a camera whose
    pairs (those with a clear minimum) mostly disagree is refused."""
    n = len(offsets)
    disagree = np.zeros(n, int)
    judged = np.zeros(n, int)
    pairs = []
    for a in range(n):
        for b in range(a + 1, n):
            grid = offsets[b] + np.linspace(-2.0, 2.0, 17) / rates[b]
            costs = geometry.scan(b, [a], offsets, rates, grid, reference_rate)
            if not np.isfinite(costs).all():
                continue
            outer = 0.5 * (costs[4] + costs[12])  # ± 1 frame
            if not outer > 0 or 1.0 - costs[8] / outer < config.min_contrast:
                continue  # this pair alone does not see the offset (rays nearly parallel, little motion)
            own = _parabola_minimum(grid, costs)
            judged[[a, b]] += 1
            if abs(own - offsets[b]) * rates[b] > config.contradiction_frames:
                disagree[[a, b]] += 1
                pairs.append([names[a], names[b], float(own - offsets[b])])
    for c in np.argsort(-disagree):
        if judged[c] >= 2 and disagree[c] * 2 > judged[c]:
            raise _fail(f"camera {names[c]!r}: its offset contradicts the other cameras' ({disagree[c]} of its "
                        f"{judged[c]} camera pairs would put it elsewhere)", "contradictory", names[c],
                        pairs=pairs)
