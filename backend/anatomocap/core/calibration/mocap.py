"""Mocap-assisted calibration (paper §III-A; ALGORITHMS.md §6; the authors' MCalib, Sensors 2024).

A marker waved through the volume is seen by the video cameras as a blob (``blobs``) and by the marker-based
system in 3D. Video frame k is exposed around ``t_k = k·T + trigger delay + exposure / 2`` (``core.timing``);
the mocap trajectory, linearly interpolated to ``t_k``, pairs each blob centre with a 3D point. Per camera:

1. intrinsic guess: a given matrix, or each nominal focal length of ``focal_guesses`` (× image width) with
   the principal point at the image centre and no distortion;
2. ``cv2.solvePnPRansac`` for the pose, then focal length and pose refined on the RANSAC inliers; the guess
   with the lowest robust cost is kept;
3. robust refinement of (fx, fy, cx, cy, distortion, rotation, translation[, time offset]) by reprojection-
   error minimisation (``scipy.optimize.least_squares``, soft-L1 loss by default) with iterative outlier
   rejection (a residual above ``outlier_sigmas`` robust standard deviations — 1.4826 · median — and above
   ``min_outlier_px`` is dropped; the rounds repeat on all correspondences until the inliers settle).

The time offset (``fit_time_offset``) is this project's addition: each camera gets a small offset δ of its
exposure against the nominal ``t_k``, fitted with the 3D point moved along the mocap velocity, P(t_k + δ)
≈ P(t_k) + δ·V(t_k), and the pairing is then redone at t_k + δ (twice, so the first-order model is exact at
convergence). On the MCalib record the per-camera offsets are 0.03–1.2 ms, and modelling them lowers the
reprojection RMS of the worst camera from 0.67 px to 0.16 px (docs/benchmarks.md). The mocap frame stays
the world frame throughout: the 3D points are fixed, so no gauge is chosen and the result is in the mocap
system's axes and metres.

Degenerate input is refused, never fitted badly: a camera that never saw the wand, fewer correspondences
than ``min_correspondences``, too few inliers, or a final RMS above ``max_rms_px`` raise ``CalibrationFailed``
naming the camera and the frames.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace

import cv2
import numpy as np
from scipy.optimize import least_squares

from anatomocap.core.calibration.blobs import (
    BLOB_FOUND,
    BLOB_TOO_LARGE,
    NO_BLOB,
    SEVERAL_BLOBS,
    BlobDetections,
)
from anatomocap.core.calibration.frames import describe_frames, frame_ranges
from anatomocap.core.camera import Camera, Rig
from anatomocap.core.errors import AnatomocapError, CalibrationFailed, InvalidConfig
from anatomocap.core.timing import mid_exposure_times, resample
from anatomocap.core.trajectories import Trajectories

#: Distortion models: name → the OpenCV coefficients (k1, k2, p1, p2, k3, k4, k5, k6 = indices 0…7) that are
#: fitted; the others stay 0. A model writes four coefficients, five with k3, eight with any of k4…k6
#: (OpenCV's rational model: radial factor (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)).
DISTORTION_MODELS = {"k1k2p1p2": (0, 1, 2, 3), "k1k2p1p2k3": (0, 1, 2, 3, 4), "k1k4": (0, 5),
                     "k1p1p2k4": (0, 2, 3, 5)}


def _n_coefficients(model: str) -> int:
    free = DISTORTION_MODELS[model]
    return 8 if max(free, default=0) >= 5 else 5 if 4 in free else 4


def _fitted(n_params: int, model: str) -> np.ndarray:
    """(n_params,) bool: every parameter but the distortion coefficients the model keeps at 0."""
    free = np.ones(n_params, dtype=bool)
    free[4:4 + _n_coefficients(model)] = False
    free[[4 + i for i in DISTORTION_MODELS[model]]] = True
    return free

#: Robust losses of ``scipy.optimize.least_squares`` that may be chosen.
LOSSES = ("linear", "soft_l1", "huber", "cauchy")


@dataclass(frozen=True)
class MocapCalibrationConfig:
    """Parameters of the per-camera fit (see the module docstring).

    Attributes:
        focal_guesses: nominal focal lengths tried for the initial PnP, as multiples of the image width.
        distortion: a key of ``DISTORTION_MODELS``.
        loss, loss_scale_px: robust loss of the refinement and its scale (residuals beyond it count less).
        outlier_sigmas, min_outlier_px: rejection threshold,
            ``max(outlier_sigmas · σ_robust, min_outlier_px)``.
        rejection_rounds: refit-and-reject rounds (0: no rejection).
        fit_time_offset: fit a per-camera exposure time offset (needs the mocap velocity).
        max_time_offset_s: bound of that offset, seconds.
        pnp_threshold_px: RANSAC inlier threshold of the initial PnP (generous: distortion is not yet known).
        min_correspondences: fewer 2D–3D pairs in a camera's fit frames is an error.
        min_inlier_share: fewer inliers than this share of the pairs is an error.
        max_rms_px: a final inlier RMS above this is an error, not a calibration.
        lens_candidates: when not empty, each camera's distortion model is chosen among these (simplest
            first) by spatially held-out error instead of ``distortion`` (``choose_distortion``).
        holdout_inner_share: the spatial hold-out fits on this share of a camera's points nearest the image
            centre and tests on the rest.
        simpler_within: a simpler candidate is kept when its held-out error is within this fraction of the
            best one's.
        holdout_max_points: the spatial hold-out uses at most this many of a camera's points (evenly spaced
            in time), to keep the choice cheap.
    """

    focal_guesses: tuple[float, ...] = (0.6, 0.8, 1.0, 1.3)
    distortion: str = "k1k2p1p2k3"
    loss: str = "soft_l1"
    loss_scale_px: float = 1.0
    outlier_sigmas: float = 5.0
    min_outlier_px: float = 1.0
    rejection_rounds: int = 4
    fit_time_offset: bool = True
    max_time_offset_s: float = 0.005
    pnp_threshold_px: float = 20.0
    min_correspondences: int = 50
    min_inlier_share: float = 0.8
    max_rms_px: float = 2.0
    lens_candidates: tuple[str, ...] = ()
    holdout_inner_share: float = 0.7
    simpler_within: float = 0.05
    holdout_max_points: int = 800

    def __post_init__(self) -> None:
        for model in (self.distortion, *self.lens_candidates):
            if model not in DISTORTION_MODELS:
                raise InvalidConfig(f"unknown distortion model {model!r}; use one of "
                                    f"{sorted(DISTORTION_MODELS)}", field="distortion", value=model)
        if not 0 < self.holdout_inner_share < 1 or self.simpler_within < 0 or self.holdout_max_points < 100:
            raise InvalidConfig("holdout_inner_share must lie in (0, 1), simpler_within be >= 0 and "
                                "holdout_max_points >= 100",
                                field="holdout_inner_share")
        if self.loss not in LOSSES:
            raise InvalidConfig(f"unknown loss {self.loss!r}; use one of {list(LOSSES)}", field="loss")
        if not self.focal_guesses or min(self.focal_guesses) <= 0:
            raise InvalidConfig("focal_guesses must be positive multiples of the image width",
                                field="focal_guesses")
        for name in ("loss_scale_px", "outlier_sigmas", "min_outlier_px", "max_time_offset_s",
                     "pnp_threshold_px", "max_rms_px"):
            if not getattr(self, name) > 0:
                raise InvalidConfig(f"{name} must be positive, got {getattr(self, name)}", field=name)
        if self.rejection_rounds < 0 or self.min_correspondences < 6:
            raise InvalidConfig("rejection_rounds must be >= 0 and min_correspondences >= 6 (PnP needs 6)",
                                field="min_correspondences")
        if not 0 < self.min_inlier_share <= 1:
            raise InvalidConfig("min_inlier_share must lie in (0, 1]", field="min_inlier_share")

    def to_dict(self) -> dict:
        values = asdict(self)
        values["focal_guesses"] = list(self.focal_guesses)
        values["lens_candidates"] = list(self.lens_candidates)
        return values


#: Named presets. ``plain``: the textbook fit (least squares, k1 k2 p1 p2, no rejection, nominal timing) — the
#: baseline; ``paper``: the paper's robust fit (soft-L1, outlier rejection, k1 k2 p1 p2); ``default``: the
#: robust fit plus per-camera exposure time offsets and, per camera, the lens model that extrapolates best
#: (spatially held out, simplest first, no radial fold inside the image) among the bounded rational k1 k4, k1
#: p1 p2 k4 and the polynomial k1 k2 p1 p2 [k3]. On the MCalib record the polynomial models fitted on the central
#: part of the images are off by 2.4–9 mm outside it, the rational k1 k4 by 0.8 mm (docs/benchmarks.md).
PRESETS = {
    "default": MocapCalibrationConfig(distortion="k1k4",
                                      lens_candidates=("k1k4", "k1p1p2k4", "k1k2p1p2", "k1k2p1p2k3")),
    "paper": MocapCalibrationConfig(distortion="k1k2p1p2", fit_time_offset=False),
    "plain": MocapCalibrationConfig(distortion="k1k2p1p2", fit_time_offset=False, loss="linear",
                                    rejection_rounds=0, min_inlier_share=1.0),
}


@dataclass(frozen=True, eq=False)
class WandRecording:
    """A wand (single marker) recording: its blob centre per video frame and camera, and its mocap trajectory.

    Attributes:
        camera_names: C names, unique.
        image_sizes_px: C image sizes (width, height).
        centroids_px: (F, C, 2) blob centres, NaN where the camera did not see the marker.
        mocap_points_world: (M, 3) marker positions in the mocap frame, metres; NaN where not tracked.
        mocap_time_s: (M,) sample times, seconds, on the clock where video frame 0's trigger is at 0 s;
            strictly increasing.
        frame_period_s: video trigger period T, seconds.
        trigger_delay_s: trigger pulse to exposure start, seconds.
        exposure_s: exposure time, seconds.
        metadata: provenance (source files, ...).

    Raises:
        CalibrationFailed: shapes that do not match, duplicate names, bad times.
    """

    camera_names: tuple[str, ...]
    image_sizes_px: tuple[tuple[int, int], ...]
    centroids_px: np.ndarray
    mocap_points_world: np.ndarray
    mocap_time_s: np.ndarray
    frame_period_s: float
    trigger_delay_s: float = 0.0
    exposure_s: float = 0.0
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = tuple(str(n) for n in self.camera_names)
        centroids = np.asarray(self.centroids_px, dtype=np.float64)
        if centroids.ndim != 3 or centroids.shape[1:] != (len(names), 2):
            raise CalibrationFailed(f"centroids must be (frames, {len(names)} cameras, 2), got "
                                    f"{centroids.shape}", field="centroids_px", shape=list(centroids.shape))
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise CalibrationFailed(f"duplicate camera names: {duplicates}", cameras=list(names))
        sizes = np.asarray(self.image_sizes_px, dtype=np.int64).reshape(-1, 2)
        if sizes.shape[0] == 1:
            sizes = np.repeat(sizes, len(names), axis=0)
        if sizes.shape != (len(names), 2) or (sizes <= 0).any():
            raise CalibrationFailed(f"need one positive image size per camera, got {sizes.tolist()}",
                                    field="image_size_px")
        points = np.asarray(self.mocap_points_world, dtype=np.float64)
        times = np.asarray(self.mocap_time_s, dtype=np.float64).reshape(-1)
        if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] != times.size or times.size < 2:
            raise CalibrationFailed(f"mocap trajectory must be (M >= 2, 3) with M times, got {points.shape} "
                                    f"and {times.size} times", field="mocap_marker", shape=list(points.shape))
        if not np.all(np.isfinite(times)) or not np.all(np.diff(times) > 0):
            raise CalibrationFailed("mocap sample times must be finite and strictly increasing",
                                    field="mocap_time_s")
        mid_exposure_times(0, self.frame_period_s, self.trigger_delay_s, self.exposure_s)  # validates timing
        object.__setattr__(self, "camera_names", names)
        object.__setattr__(self, "image_sizes_px", tuple((int(w), int(h)) for w, h in sizes))
        object.__setattr__(self, "centroids_px", centroids)
        object.__setattr__(self, "mocap_points_world", points)
        object.__setattr__(self, "mocap_time_s", times)
        for name in ("frame_period_s", "trigger_delay_s", "exposure_s"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @property
    def n_frames(self) -> int:
        return int(self.centroids_px.shape[0])

    @property
    def n_cameras(self) -> int:
        return len(self.camera_names)

    @property
    def frame_times_s(self) -> np.ndarray:
        """(F,) nominal mid-exposure time of each video frame, seconds."""
        return mid_exposure_times(self.n_frames, self.frame_period_s, self.trigger_delay_s, self.exposure_s)

    @property
    def mocap_period_s(self) -> float:
        return float(np.median(np.diff(self.mocap_time_s)))

    def mocap_at(self, times_s: np.ndarray) -> np.ndarray:
        """(N, 3) marker positions linearly interpolated to ``times_s`` (``core.timing.resample``); NaN
        outside the recording or next to a missing sample."""
        source = Trajectories(self.mocap_points_world[:, None, :], ("wand",), 1.0 / self.mocap_period_s,
                              self.mocap_time_s)
        return resample(source, np.asarray(times_s, dtype=np.float64)).points[:, 0, :]

    def mocap_velocity_at(self, times_s: np.ndarray) -> np.ndarray:
        """(N, 3) velocity of the interpolated trajectory, m/s: central difference over ± one mocap sample."""
        h = self.mocap_period_s
        times_s = np.asarray(times_s, dtype=np.float64)
        return (self.mocap_at(times_s + h) - self.mocap_at(times_s - h)) / (2 * h)

    def seen(self) -> np.ndarray:
        """(F, C) bool: the camera has a blob centre in the frame."""
        return np.isfinite(self.centroids_px).all(axis=2)


@dataclass(frozen=True, eq=False)
class CameraFit:
    """One camera's mocap-assisted fit.

    Attributes:
        camera: the calibrated camera (mocap frame, metres).
        time_offset_s: fitted exposure offset against the nominal mid-exposure time (0 when not fitted).
        rms_px: reprojection RMS of the inliers, pixels.
        frames: (N,) video frames of the correspondences used.
        residuals_px: (N,) reprojection error of each, pixels (with the fitted time offset).
        inliers: (N,) bool, kept by the outlier rejection.
        focal_guess_px: the initial focal length that won.
        distortion_model: the key of ``DISTORTION_MODELS`` fitted.
        holdout_px: {candidate model: mean reprojection error on the spatially held-out points, px} when the
            model was chosen (``choose_distortion``), else empty.
    """

    camera: Camera
    time_offset_s: float
    rms_px: float
    frames: np.ndarray
    residuals_px: np.ndarray
    inliers: np.ndarray
    focal_guess_px: float
    distortion_model: str = ""
    holdout_px: dict = field(default_factory=dict)

    @property
    def n_correspondences(self) -> int:
        return int(self.frames.size)

    @property
    def n_inliers(self) -> int:
        return int(self.inliers.sum())

    def summary(self) -> dict:
        k = self.camera.matrix
        return {"camera": self.camera.name, "fx_px": float(k[0, 0]), "fy_px": float(k[1, 1]),
                "cx_px": float(k[0, 2]), "cy_px": float(k[1, 2]),
                "distortion": self.camera.distortion.tolist(), "time_offset_s": self.time_offset_s,
                "rms_px": self.rms_px, "distortion_model": self.distortion_model,
                "spatial_holdout_px": dict(self.holdout_px),
                "n_correspondences": self.n_correspondences, "n_inliers": self.n_inliers}


@dataclass(frozen=True, eq=False)
class MocapCalibration:
    """The rig from a mocap-assisted calibration, with each camera's fit.

    Attributes:
        rig: C cameras in the recording's order, mocap frame, metres.
        fits: C ``CameraFit``.
        config: the parameters used.
        fit_frames: (F,) bool, the frames the fit could use (the held-out ones are False).
    """

    rig: Rig
    fits: tuple[CameraFit, ...]
    config: MocapCalibrationConfig
    fit_frames: np.ndarray

    @property
    def time_offsets_s(self) -> dict[str, float]:
        return {fit.camera.name: fit.time_offset_s for fit in self.fits}

    @property
    def mean_time_offset_s(self) -> float:
        """Mean of the cameras' time offsets: when the rig's triangulated points are to be compared with the
        mocap, this is the rig's exposure time against the nominal mid-exposure model."""
        return float(np.mean([fit.time_offset_s for fit in self.fits]))

    def metadata(self, preset: str | None = None) -> dict:
        """Provenance for the calibration file's ``[metadata]`` table (JSON/TOML-serialisable)."""
        return {
            "method": "mocap-assisted",
            **({"preset": preset} if preset else {}),
            "world": "mocap frame, metres",
            "error": float(np.sqrt(np.mean([fit.rms_px ** 2 for fit in self.fits]))),
            "fit_frames": [list(r) for r in frame_ranges(self.fit_frames)],
            "time_offsets_s": self.time_offsets_s,
            "rms_px": {fit.camera.name: fit.rms_px for fit in self.fits},
            "distortion_models": {fit.camera.name: fit.distortion_model for fit in self.fits},
            "config": self.config.to_dict(),
        }


def _unpack(params: np.ndarray, n_dist: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    matrix = np.array([[params[0], 0.0, params[2]], [0.0, params[1], params[3]], [0.0, 0.0, 1.0]])
    distortion = params[4:4 + n_dist]
    rvec = params[4 + n_dist:7 + n_dist]
    tvec = params[7 + n_dist:10 + n_dist]
    offset = float(params[10 + n_dist]) if params.size > 10 + n_dist else 0.0
    return matrix, distortion, rvec, tvec, offset


def _project(params: np.ndarray, n_dist: int, points: np.ndarray, velocity: np.ndarray | None) -> np.ndarray:
    matrix, distortion, rvec, tvec, offset = _unpack(params, n_dist)
    moved = points if velocity is None else points + offset * velocity
    return cv2.projectPoints(moved.reshape(-1, 1, 3), rvec, tvec, matrix, distortion)[0].reshape(-1, 2)


def _solve(params: np.ndarray, n_dist: int, points: np.ndarray, pixels: np.ndarray,
           velocity: np.ndarray | None, config: MocapCalibrationConfig,
           free: np.ndarray | None = None) -> np.ndarray:
    """Least-squares refinement of the parameters marked ``free`` (by default all those of
    ``config.distortion``)."""
    free = _fitted(params.size, config.distortion) if free is None else free
    lower = np.full(params.size, -np.inf)
    upper = np.full(params.size, np.inf)
    if velocity is not None:
        lower[-1], upper[-1] = -config.max_time_offset_s, config.max_time_offset_s
    lower[:2] = 1.0

    def residual(x: np.ndarray) -> np.ndarray:
        full = params.copy()
        full[free] = x
        return (_project(full, n_dist, points, velocity) - pixels).ravel()

    start = np.clip(params[free], lower[free] + 1e-12, upper[free] - 1e-12)
    result = least_squares(residual, start, bounds=(lower[free], upper[free]), loss=config.loss,
                           f_scale=config.loss_scale_px, x_scale="jac", method="trf")
    out = params.copy()
    out[free] = result.x
    return out


def _initial_params(points: np.ndarray, pixels: np.ndarray, size_px: tuple[int, int], n_dist: int,
                    config: MocapCalibrationConfig, matrix: np.ndarray | None) -> tuple[np.ndarray, float]:
    """PnP from each intrinsic guess, focal length and pose refined on the RANSAC inliers; the best guess."""
    width, height = size_px
    if matrix is not None:
        guesses = [np.asarray(matrix, dtype=np.float64)]
    else:
        guesses = [np.array([[g * width, 0.0, (width - 1) / 2], [0.0, g * width, (height - 1) / 2],
                             [0.0, 0.0, 1.0]]) for g in config.focal_guesses]
    best: tuple[float, np.ndarray, float] | None = None
    for guess in guesses:
        ok, rvec, tvec, inliers = cv2.solvePnPRansac(
            points.reshape(-1, 1, 3), pixels.reshape(-1, 1, 2), guess, None, iterationsCount=200,
            reprojectionError=config.pnp_threshold_px, confidence=0.999, flags=cv2.SOLVEPNP_EPNP)
        if not ok or inliers is None or inliers.size < 6:
            continue
        inliers = inliers.ravel()
        params = np.r_[guess[0, 0], guess[1, 1], guess[0, 2], guess[1, 2], np.zeros(n_dist), rvec.ravel(),
                       tvec.ravel()]
        free = np.ones(params.size, dtype=bool)
        free[2:4 + n_dist] = False  # focal length and pose first; distortion and centre in the full fit
        params = _solve(params, n_dist, points[inliers], pixels[inliers], None, config, free)
        error = np.linalg.norm(_project(params, n_dist, points, None) - pixels, axis=1)
        cost = float(np.mean(np.minimum(error, config.pnp_threshold_px) ** 2))
        if best is None or cost < best[0]:
            best = (cost, params, float(guess[0, 0]))
    if best is None:
        raise CalibrationFailed("PnP found no pose from any intrinsic guess", field="pnp")
    return best[1], best[2]


def inlier_mask(errors_px: np.ndarray, sigmas: float = 5.0, floor_px: float = 1.0) -> np.ndarray:
    """(N,) bool: reprojection errors within ``max(sigmas · 1.4826 · median, floor_px)`` (1.4826 · median
    is the standard deviation of Gaussian errors, robustly); all False for no error."""
    errors = np.asarray(errors_px, dtype=np.float64)
    if errors.size == 0:
        return np.zeros(0, dtype=bool)
    return errors <= max(sigmas * 1.4826 * float(np.median(errors)), floor_px)


def fit_camera(points_world: np.ndarray, points_px: np.ndarray, size_px: tuple[int, int], name: str,
               config: MocapCalibrationConfig = MocapCalibrationConfig(), *,
               velocity_world: np.ndarray | None = None, frames: np.ndarray | None = None,
               initial: Camera | None = None, initial_matrix: np.ndarray | None = None) -> CameraFit:
    """Calibrate one camera from 2D–3D correspondences (steps 1–3 of the module docstring).

    Args:
        points_world: (N, 3) marker positions at the frames' nominal mid-exposure times, metres.
        points_px: (N, 2) blob centres, pixels.
        size_px: image (width, height).
        name: camera name.
        config: fit parameters.
        velocity_world: (N, 3) marker velocity, m/s; required when ``config.fit_time_offset``.
        frames: (N,) video frame of each pair (for messages and the result); default ``arange(N)``.
        initial: start from this camera instead of PnP (its distortion is padded or cut to the model).
        initial_matrix: (3, 3) intrinsic guess for PnP instead of ``config.focal_guesses``.

    Returns:
        ``CameraFit``.

    Raises:
        CalibrationFailed: fewer than ``min_correspondences`` finite pairs, PnP failure, too few inliers, an
            RMS above ``max_rms_px``, or a camera model OpenCV cannot accept.
        InvalidConfig: ``fit_time_offset`` without a velocity.
    """
    points = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
    pixels = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
    frames = np.arange(points.shape[0]) if frames is None else np.asarray(frames).reshape(-1)
    velocity = None
    if config.fit_time_offset:
        if velocity_world is None:
            raise InvalidConfig("fitting a time offset needs the marker velocity", field="velocity_world")
        velocity = np.asarray(velocity_world, dtype=np.float64).reshape(-1, 3)
    finite = np.isfinite(points).all(axis=1) & np.isfinite(pixels).all(axis=1)
    if velocity is not None:
        finite &= np.isfinite(velocity).all(axis=1)
    points, pixels, frames = points[finite], pixels[finite], frames[finite]
    velocity = None if velocity is None else velocity[finite]
    if points.shape[0] < config.min_correspondences:
        raise CalibrationFailed(
            f"camera {name!r}: {points.shape[0]} 2D-3D correspondences (frames {describe_frames(frames)}), "
            f"fewer than the {config.min_correspondences} needed", camera=name,
            n_correspondences=int(points.shape[0]), needed=config.min_correspondences,
            frames=[list(r) for r in frame_ranges(frames)])
    n_dist = _n_coefficients(config.distortion)
    try:
        if initial is not None:
            distortion = np.zeros(n_dist)
            distortion[:min(n_dist, initial.distortion.size)] = initial.distortion[:n_dist]
            distortion[~_fitted(4 + n_dist, config.distortion)[4:]] = 0.0
            k = initial.matrix
            params = np.r_[k[0, 0], k[1, 1], k[0, 2], k[1, 2], distortion, initial.rotation,
                           initial.translation]
            focal_guess = float(k[0, 0])
        else:
            params, focal_guess = _initial_params(points, pixels, size_px, n_dist, config, initial_matrix)
    except CalibrationFailed as exc:
        raise CalibrationFailed(f"camera {name!r}: {exc.detail} ({points.shape[0]} correspondences)",
                                camera=name, **exc.fields) from exc
    if velocity is not None:
        params = np.r_[params, 0.0]
    inliers = np.ones(points.shape[0], dtype=bool)
    for _ in range(config.rejection_rounds + 1):
        params = _solve(params, n_dist, points[inliers], pixels[inliers],
                        None if velocity is None else velocity[inliers], config)
        errors = np.linalg.norm(_project(params, n_dist, points, velocity) - pixels, axis=1)
        if config.rejection_rounds == 0:
            break
        updated = inlier_mask(errors, config.outlier_sigmas, config.min_outlier_px)
        if np.array_equal(updated, inliers):
            break
        inliers = updated
    matrix, distortion, rvec, tvec, offset = _unpack(params, n_dist)
    rms = float(np.sqrt(np.mean(errors[inliers] ** 2)))
    where = f"camera {name!r} ({points.shape[0]} correspondences, frames {describe_frames(frames)})"
    if inliers.mean() < config.min_inlier_share:
        raise CalibrationFailed(f"{where}: only {inliers.sum()} inliers ({inliers.mean():.0%}); the blob "
                                "centres and the mocap do not agree", camera=name,
                                n_inliers=int(inliers.sum()), n_correspondences=int(points.shape[0]))
    if not rms <= config.max_rms_px:
        raise CalibrationFailed(f"{where}: reprojection RMS {rms:.2f} px exceeds {config.max_rms_px} px; "
                                "refusing an untrustworthy calibration", camera=name, rms_px=rms,
                                limit_px=config.max_rms_px)
    try:
        camera = Camera(name=name, size_px=size_px, matrix=matrix, distortion=distortion, rotation=rvec,
                        translation=tvec)
    except AnatomocapError as exc:
        raise CalibrationFailed(f"{where}: the fit gave an invalid camera ({exc.detail})",
                                camera=name) from exc
    return CameraFit(camera=camera, time_offset_s=offset, rms_px=rms, frames=frames, residuals_px=errors,
                     inliers=inliers, focal_guess_px=focal_guess, distortion_model=config.distortion)


def radial_fold(camera: Camera, margin: float = 1.2) -> bool:
    """True when the camera's radial distortion folds inside its image: the distorted radius
    r·(1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶) stops growing with the undistorted radius r
    (normalised coordinates) before ``margin`` × the pinhole radius of the farthest image corner. A fold maps
    two directions to one pixel: the model is extrapolating wildly there."""
    k = np.zeros(8)
    k[:min(8, camera.distortion.size)] = camera.distortion[:8]
    width, height = camera.size_px
    matrix = camera.matrix
    corners = np.array([[0, 0], [width - 1, 0], [0, height - 1], [width - 1, height - 1]], dtype=np.float64)
    reach = np.max(np.hypot((corners[:, 0] - matrix[0, 2]) / matrix[0, 0],
                            (corners[:, 1] - matrix[1, 2]) / matrix[1, 1])) * margin
    r = np.linspace(0.0, reach, 512)
    r2 = r * r
    radial = (1 + k[0] * r2 + k[1] * r2 ** 2 + k[4] * r2 ** 3) / (1 + k[5] * r2 + k[6] * r2 ** 2 + k[7] * r2 ** 3)
    return bool(np.any(np.diff(r * radial) <= 0) or np.any(radial <= 0))


def choose_distortion(points_world: np.ndarray, points_px: np.ndarray, size_px: tuple[int, int], name: str,
                      config: MocapCalibrationConfig, velocity_world: np.ndarray | None = None,
                      initial_matrix: np.ndarray | None = None) -> tuple[str, dict[str, float]]:
    """The lens model of ``config.lens_candidates`` that extrapolates best for one camera.

    Each candidate is fitted (``fit_camera``) on the ``holdout_inner_share`` of the points nearest the image
    centre and scored by its mean reprojection error on the others (at its fitted time offset); candidates
    whose fit folds inside the image (``radial_fold``) or fails are out. The first candidate (simplest first)
    within ``simpler_within`` of the best score wins; when every candidate is out, ``config.distortion``.

    Returns:
        ``(model, {candidate: held-out mean error px, NaN when out})``.
    """
    pixels = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
    points_world = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
    step = max(1, int(np.ceil(pixels.shape[0] / config.holdout_max_points)))
    pixels, points_world = pixels[::step], points_world[::step]
    if velocity_world is not None:
        velocity_world = np.asarray(velocity_world, dtype=np.float64).reshape(-1, 3)[::step]
    centre = (np.asarray(size_px, dtype=np.float64) - 1) / 2
    radius = np.linalg.norm((pixels - centre) / centre, axis=1)
    inner = radius <= np.quantile(radius, config.holdout_inner_share)
    scores: dict[str, float] = {}
    for model in config.lens_candidates:
        trial = replace(config, distortion=model, lens_candidates=())
        try:
            fit = fit_camera(points_world[inner], pixels[inner], size_px, name, trial,
                             velocity_world=None if velocity_world is None else velocity_world[inner],
                             initial_matrix=initial_matrix)
        except CalibrationFailed:
            scores[model] = float("nan")
            continue
        moved = points_world[~inner]
        if velocity_world is not None:
            moved = moved + fit.time_offset_s * velocity_world[~inner]
        errors = np.linalg.norm(fit.camera.project(moved) - pixels[~inner], axis=1)
        scores[model] = float("nan") if radial_fold(fit.camera) else float(np.nanmean(errors))
    valid = {m: v for m, v in scores.items() if np.isfinite(v)}
    if not valid:
        return config.distortion, scores
    best = min(valid.values())
    return next(m for m in config.lens_candidates if valid.get(m, np.inf) <= best * (1 + config.simpler_within)), \
        scores


def calibrate_mocap(recording: WandRecording, config: MocapCalibrationConfig = MocapCalibrationConfig(),
                    fit_frames: np.ndarray | None = None,
                    initial_matrices: Mapping[str, np.ndarray] | None = None) -> MocapCalibration:
    """Mocap-assisted calibration of every camera of a wand recording.

    Args:
        recording: blob centres and mocap trajectory.
        config: fit parameters (``PRESETS``).
        fit_frames: (F,) bool, frames the fit may use (default all); the others are held out.
        initial_matrices: {camera name: (3, 3) intrinsic guess}; others use ``config.focal_guesses``.

    Returns:
        ``MocapCalibration`` whose rig is in the mocap frame, metres.

    Raises:
        CalibrationFailed: a camera that never saw the wand (naming it), or ``fit_camera``'s cases.
        InvalidConfig: ``fit_frames`` of the wrong length.
    """
    n_frames = recording.n_frames
    fit = (np.ones(n_frames, dtype=bool) if fit_frames is None
           else np.asarray(fit_frames, dtype=bool).reshape(-1))
    if fit.size != n_frames:
        raise InvalidConfig(f"fit_frames has {fit.size} entries for {n_frames} frames", field="fit_frames")
    seen = recording.seen()
    never = [name for name, column in zip(recording.camera_names, seen.T, strict=True) if not column.any()]
    if never:
        raise CalibrationFailed(f"camera(s) {never} never saw the wand in any of the {n_frames} frames",
                                cameras=never, frames=[[0, n_frames - 1]])
    unseen_in_fit = [name for name, column in zip(recording.camera_names, seen.T, strict=True)
                     if not (column & fit).any()]
    if unseen_in_fit:
        raise CalibrationFailed(f"camera(s) {unseen_in_fit} never saw the wand in the fit frames "
                                f"({describe_frames(fit)})", cameras=unseen_in_fit,
                                frames=[list(r) for r in frame_ranges(fit)])
    times = recording.frame_times_s
    fits = []
    for index, name in enumerate(recording.camera_names):
        frames = np.flatnonzero(fit & seen[:, index])
        pixels = recording.centroids_px[frames, index]
        matrix = None if initial_matrices is None else initial_matrices.get(name)
        points, velocity = recording.mocap_at(times[frames]), recording.mocap_velocity_at(times[frames])
        size = recording.image_sizes_px[index]
        camera_config, scores = config, {}
        if config.lens_candidates:
            usable = np.isfinite(points).all(axis=1) & np.isfinite(velocity).all(axis=1)
            model, scores = choose_distortion(points[usable], pixels[usable], size, name, config,
                                              velocity[usable] if config.fit_time_offset else None, matrix)
            camera_config = replace(config, distortion=model, lens_candidates=())
        result = fit_camera(points, pixels, size, name, camera_config, velocity_world=velocity, frames=frames,
                            initial_matrix=matrix)
        if config.fit_time_offset:
            # Pair again at the fitted time, so that the first-order motion model is exact at convergence.
            at = times[frames] + result.time_offset_s
            again = fit_camera(recording.mocap_at(at), pixels, size, name, camera_config,
                               velocity_world=recording.mocap_velocity_at(at), frames=frames,
                               initial=result.camera)
            result = replace(again, time_offset_s=result.time_offset_s + again.time_offset_s,
                             focal_guess_px=result.focal_guess_px)
        fits.append(replace(result, holdout_px=scores))
    return MocapCalibration(rig=Rig(tuple(f.camera for f in fits)), fits=tuple(fits), config=config,
                            fit_frames=fit)


def preset(name: str) -> MocapCalibrationConfig:
    """The named preset.

    Raises:
        InvalidConfig: an unknown name.
    """
    if name not in PRESETS:
        raise InvalidConfig(f"unknown calibration preset {name!r}; known: {sorted(PRESETS)}", field="preset",
                            value=name)
    return PRESETS[name]


def correspondences(recording: WandRecording, camera: str, frames: Sequence[int] | np.ndarray,
                    time_offset_s: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 2D–3D pairs of one camera in the given frames, at the mid-exposure time plus ``time_offset_s``.

    Returns:
        ``(frames (N,), points_world (N, 3), points_px (N, 2))`` for the frames where both are finite.
    """
    index = recording.camera_names.index(camera)
    frames = np.asarray(frames, dtype=np.int64).reshape(-1)
    points = recording.mocap_at(recording.frame_times_s[frames] + time_offset_s)
    pixels = recording.centroids_px[frames, index]
    ok = np.isfinite(points).all(axis=1) & np.isfinite(pixels).all(axis=1)
    return frames[ok], points[ok], pixels[ok]


def recording_from_blobs(detections: Sequence[BlobDetections], image_sizes_px: Sequence[tuple[int, int]],
                         mocap_points_world: np.ndarray, mocap_time_s: np.ndarray, frame_period_s: float,
                         trigger_delay_s: float = 0.0, exposure_s: float = 0.0, *, min_frames: int = 50,
                         metadata: dict | None = None) -> WandRecording:
    """A wand recording from each camera's blob detections and the mocap trajectory.

    Args:
        detections: C ``BlobDetections`` (their ``camera`` names the cameras), F frames each.
        image_sizes_px: C image sizes (width, height).
        mocap_points_world, mocap_time_s, frame_period_s, trigger_delay_s, exposure_s: as ``WandRecording``.
        min_frames: a camera with fewer single-blob frames is an error.
        metadata: provenance.

    Raises:
        CalibrationFailed: cameras with different frame counts (naming them and their counts); a camera with
            fewer than ``min_frames`` single-blob frames (naming it, with its frames without a blob and with
            several).
    """
    counts = {d.camera: d.n_frames for d in detections}
    if len(set(counts.values())) > 1:
        raise CalibrationFailed(f"the videos have different frame counts {counts}: frame k of every camera "
                                "must be exposed together (hardware-triggered, same length)",
                                frame_counts=counts)
    for d in detections:
        found = int(np.sum(d.reasons == BLOB_FOUND))
        if found < min_frames:
            none, several = d.frames_with(NO_BLOB), d.frames_with(SEVERAL_BLOBS)
            large = d.frames_with(BLOB_TOO_LARGE)
            raise CalibrationFailed(
                f"camera {d.camera!r}: {found} of {d.n_frames} frames have exactly one blob (fewer than "
                f"{min_frames}); "
                f"no blob in {none.size} frames ({describe_frames(none)}), several in {several.size} "
                f"({describe_frames(several)}), too large in {large.size} ({describe_frames(large)})",
                camera=d.camera, n_frames=d.n_frames, single_blob_frames=found, needed=min_frames,
                no_blob_frames=[list(r) for r in frame_ranges(none)],
                several_blob_frames=[list(r) for r in frame_ranges(several)],
                too_large_frames=[list(r) for r in frame_ranges(large)])
    centroids = np.stack([d.centroids_px for d in detections], axis=1)
    return WandRecording(camera_names=tuple(d.camera for d in detections),
                         image_sizes_px=tuple(image_sizes_px), centroids_px=centroids,
                         mocap_points_world=mocap_points_world, mocap_time_s=mocap_time_s,
                         frame_period_s=frame_period_s, trigger_delay_s=trigger_delay_s,
                         exposure_s=exposure_s, metadata=dict(metadata or {}))
