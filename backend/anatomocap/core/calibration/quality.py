"""How good a calibration is, in numbers (ALGORITHMS.md §6): reprojection RMS, held-out 3D wand error,
and how much of the capture volume the wand or board covered.

Held-out 3D error: the wand's blob centres of frames the fit did not use are triangulated with the weighted
ray-distance triangulation (paper eq. 2, ``core.triangulation.triangulate_rays``, weights 1) of every camera
that saw it, and compared with the mocap position interpolated to the frames' mid-exposure time (plus an
optional time offset: the rig's fitted exposure offset, see ``mocap.MocapCalibration.mean_time_offset_s``).

Coverage of the capture volume: a voxel grid (``voxel_m``, 0.25 m by default) over a box; the *capture
volume* is the set of voxels whose centre lies in front of and inside the image of at least ``min_cameras``
cameras (all of them by default: the common view volume); the coverage is the share of those voxels that hold
at least one calibration sample (a wand position or a board corner). By default the box spans the camera
centres' bounding box horizontally and, vertically, the floor (z = 0) to 2 m or the highest camera if that is
higher (the space a standing person fills) — a Z-up world with the floor at z = 0, as in the mocap frame or a
floor board's frame; give the box explicitly for other worlds. A wand traces a curve, so even a careful
minute of waving covers a minority of 0.25 m voxels: compare the figure between calibrations of a rig.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anatomocap.core.calibration.coverage import LOW_COVERAGE_SHARE, ImageCoverage, image_coverage
from anatomocap.core.calibration.mocap import WandRecording, correspondences, inlier_mask
from anatomocap.core.camera import Camera, Rig
from anatomocap.core.errors import InvalidConfig
from anatomocap.core.synthetic.rig import inside_image
from anatomocap.core.triangulation import triangulate_rays


@dataclass(frozen=True)
class ErrorSummary:
    """Distribution of errors, millimetres."""

    count: int
    mean_mm: float
    median_mm: float
    p95_mm: float
    max_mm: float

    @classmethod
    def of(cls, errors_m: np.ndarray) -> ErrorSummary:
        """Summary of the finite errors (metres in, millimetres out); NaN figures when there are none."""
        errors = np.asarray(errors_m, dtype=np.float64).reshape(-1)
        errors = errors[np.isfinite(errors)] * 1000.0
        if errors.size == 0:
            return cls(0, float("nan"), float("nan"), float("nan"), float("nan"))
        return cls(int(errors.size), float(errors.mean()), float(np.median(errors)),
                   float(np.percentile(errors, 95)), float(errors.max()))

    def to_dict(self) -> dict:
        return {"count": self.count, "mean_mm": self.mean_mm, "median_mm": self.median_mm,
                "p95_mm": self.p95_mm, "max_mm": self.max_mm}


def reprojection_errors(camera: Camera, points_world: np.ndarray, points_px: np.ndarray) -> np.ndarray:
    """(N,) distance between the projection of ``points_world`` (N, 3) m and ``points_px`` (N, 2), pixels."""
    projected = camera.project(np.asarray(points_world, dtype=np.float64).reshape(-1, 3))
    return np.linalg.norm(projected - np.asarray(points_px, dtype=np.float64).reshape(-1, 2), axis=1)


def triangulate_wand(rig: Rig, centroids_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weighted ray-distance triangulation (eq. 2, weights 1) of one point per frame from every camera that
    saw it.

    Args:
        rig: C cameras, in the order of ``centroids_px``'s second axis.
        centroids_px: (F, C, 2) pixels, NaN where not seen.

    Returns:
        ``(points_world (F, 3), n_cameras (F,))``; NaN where fewer than two cameras saw the point.
    """
    centroids = np.asarray(centroids_px, dtype=np.float64)
    if centroids.ndim != 3 or centroids.shape[1] != len(rig) or centroids.shape[2] != 2:
        raise ValueError(f"expected (F, {len(rig)}, 2) centroids, got {centroids.shape}")
    directions = np.stack([camera.rays(centroids[:, c]) for c, camera in enumerate(rig)], axis=1)
    weights = np.isfinite(directions).all(axis=2).astype(np.float64)
    points, _ = triangulate_rays(rig.centers_world[None], np.nan_to_num(directions), weights)
    return points, weights.sum(axis=1).astype(np.int64)


@dataclass(frozen=True, eq=False)
class WandError:
    """3D error of the triangulated wand against the mocap.

    Attributes:
        frames: (N,) frames evaluated (seen by >= 2 cameras, mocap present).
        errors_m: (N,) Euclidean error, metres.
        n_cameras: (N,) cameras that saw the wand.
        time_offset_s: offset added to the nominal mid-exposure time for the reference.
        summary: the distribution in mm.
    """

    frames: np.ndarray
    errors_m: np.ndarray
    n_cameras: np.ndarray
    time_offset_s: float
    summary: ErrorSummary

    def to_dict(self) -> dict:
        return {**self.summary.to_dict(), "n_frames": int(self.frames.size),
                "time_offset_s": self.time_offset_s,
                "mean_cameras": float(self.n_cameras.mean()) if self.n_cameras.size else float("nan")}


def wand_error(rig: Rig, centroids_px: np.ndarray, reference_world: np.ndarray, frames: np.ndarray,
               time_offset_s: float = 0.0) -> WandError:
    """3D error of the triangulated wand in ``frames`` against ``reference_world``.

    Args:
        rig: C cameras, in the order of ``centroids_px``.
        centroids_px: (F, C, 2) blob centres.
        reference_world: (F, 3) mocap positions at the frames' mid-exposure times (+ ``time_offset_s``),
            metres.
        frames: (N,) frame indices (or an (F,) bool mask) to evaluate.
        time_offset_s: recorded in the result (the caller already applied it to ``reference_world``).

    Returns:
        ``WandError`` over the frames with a triangulated point and a reference.
    """
    frames = np.asarray(frames)
    frames = np.flatnonzero(frames) if frames.dtype == bool else frames.astype(np.int64).reshape(-1)
    points, n_cameras = triangulate_wand(rig, np.asarray(centroids_px)[frames])
    reference = np.asarray(reference_world, dtype=np.float64)[frames]
    errors = np.linalg.norm(points - reference, axis=1)
    ok = np.isfinite(errors)
    return WandError(frames=frames[ok], errors_m=errors[ok], n_cameras=n_cameras[ok],
                     time_offset_s=float(time_offset_s), summary=ErrorSummary.of(errors[ok]))


def default_capture_box(rig: Rig) -> tuple[np.ndarray, np.ndarray]:
    """The box of the coverage grid: camera centres' (x, y) bounding box, z from 0 (floor) to 2 m or the
    highest camera, whichever is higher.

    Assumes a Z-up world with the floor at z = 0 (the mocap frame; a floor board's frame).

    Raises:
        InvalidConfig: no camera above the floor (the world is not Z-up with the floor at 0).
    """
    centres = rig.centers_world
    top = float(centres[:, 2].max())
    if top <= 0:
        raise InvalidConfig("no camera is above z = 0: give the capture box explicitly (the default "
                            "assumes a Z-up world with the floor at z = 0)", field="box")
    return np.r_[centres[:, :2].min(axis=0), 0.0], np.r_[centres[:, :2].max(axis=0), max(top, 2.0)]


@dataclass(frozen=True, eq=False)
class Coverage:
    """How much of the capture volume the calibration samples reached (module docstring).

    Attributes:
        share: covered voxels / capture-volume voxels (NaN when the volume is empty).
        n_volume_voxels: voxels seen by >= ``min_cameras`` cameras.
        n_covered_voxels: of those, voxels holding a sample.
        voxel_m: voxel edge, metres.
        box_min_world, box_max_world: (3,) the grid's box, metres.
        min_cameras: cameras a voxel centre must be seen by.
        sample_box_min_world, sample_box_max_world: (3,) bounding box of the samples.
    """

    share: float
    n_volume_voxels: int
    n_covered_voxels: int
    voxel_m: float
    box_min_world: np.ndarray
    box_max_world: np.ndarray
    min_cameras: int
    sample_box_min_world: np.ndarray
    sample_box_max_world: np.ndarray

    def to_dict(self) -> dict:
        return {"share": self.share, "n_volume_voxels": self.n_volume_voxels,
                "n_covered_voxels": self.n_covered_voxels, "voxel_m": self.voxel_m,
                "box_min_m": self.box_min_world.tolist(), "box_max_m": self.box_max_world.tolist(),
                "min_cameras": self.min_cameras, "samples_min_m": self.sample_box_min_world.tolist(),
                "samples_max_m": self.sample_box_max_world.tolist(),
                "definition": "share of the voxels seen by >= min_cameras cameras that hold a calibration "
                              "sample"}


def volume_coverage(rig: Rig, samples_world: np.ndarray, voxel_m: float = 0.25,
                    box: tuple[np.ndarray, np.ndarray] | None = None,
                    min_cameras: int | None = None) -> Coverage:
    """Share of the capture volume that holds calibration samples (module docstring).

    Args:
        rig: C cameras.
        samples_world: (N, 3) wand positions or board corners, metres; NaN rows are ignored.
        voxel_m: voxel edge, metres (> 0).
        box: ``(min (3,), max (3,))`` of the grid; ``default_capture_box(rig)`` by default.
        min_cameras: a voxel belongs to the capture volume when this many cameras see its centre (default:
            all).

    Raises:
        InvalidConfig: a non-positive voxel, ``min_cameras`` outside 1…C, an empty box, or a grid of more than
            10⁷ voxels.
    """
    if not voxel_m > 0:
        raise InvalidConfig(f"voxel size must be positive, got {voxel_m}", field="voxel_m")
    min_cameras = len(rig) if min_cameras is None else int(min_cameras)
    if not 1 <= min_cameras <= len(rig):
        raise InvalidConfig(f"min_cameras must lie in 1…{len(rig)}, got {min_cameras}", field="min_cameras")
    low, high = (np.asarray(v, dtype=np.float64).reshape(3) for v in (box or default_capture_box(rig)))
    if not np.all(high > low):
        raise InvalidConfig(f"empty capture box {low.tolist()} – {high.tolist()}", field="box")
    shape = np.maximum(np.ceil((high - low) / voxel_m).astype(np.int64), 1)
    if int(np.prod(shape)) > 10_000_000:
        raise InvalidConfig(f"a {shape.tolist()} voxel grid is too fine; use a larger voxel", field="voxel_m")
    axes = [low[i] + (np.arange(shape[i]) + 0.5) * voxel_m for i in range(3)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    in_volume = inside_image(rig, centres).sum(axis=0) >= min_cameras
    samples = np.asarray(samples_world, dtype=np.float64).reshape(-1, 3)
    samples = samples[np.isfinite(samples).all(axis=1)]
    index = np.floor((samples - low) / voxel_m).astype(np.int64)
    inside = np.all((index >= 0) & (index < shape), axis=1)
    covered = np.zeros(centres.shape[0], dtype=bool)
    covered[np.ravel_multi_index(index[inside].T, shape)] = True
    n_volume = int(in_volume.sum())
    n_covered = int((covered & in_volume).sum())
    empty = np.full(3, np.nan)
    return Coverage(share=n_covered / n_volume if n_volume else float("nan"), n_volume_voxels=n_volume,
                    n_covered_voxels=n_covered, voxel_m=float(voxel_m), box_min_world=low, box_max_world=high,
                    min_cameras=int(min_cameras),
                    sample_box_min_world=samples.min(axis=0) if samples.size else empty,
                    sample_box_max_world=samples.max(axis=0) if samples.size else empty)


def _rms(errors_px: np.ndarray) -> float:
    return float(np.sqrt(np.mean(errors_px ** 2))) if errors_px.size else float("nan")


@dataclass(frozen=True)
class CameraQuality:
    """Per-camera figures of a report.

    Attributes:
        name: camera name.
        rms_px: reprojection RMS of the inliers on the fit's data (the wand's fit frames, or the board views).
        n_correspondences, n_inliers: 2D–3D pairs (wand frames or board corners) and inliers among them.
        held_out_rms_px: reprojection RMS of the inliers on held-out wand frames (NaN without).
        time_offset_s: the camera's exposure offset against the nominal mid-exposure time.
    """

    name: str
    rms_px: float
    n_correspondences: int
    n_inliers: int
    held_out_rms_px: float = float("nan")
    time_offset_s: float = 0.0


@dataclass(frozen=True, eq=False)
class CalibrationReport:
    """What a lab manager reviews before activating a calibration.

    Attributes:
        rig: the calibration.
        cameras: per-camera ``CameraQuality`` in the rig's order.
        coverage: the share of the capture volume the samples reached, or None.
        samples_world: (N, 3) the calibration samples (wand positions, board corners), metres.
        held_out: 3D wand error on held-out frames against the mocap at the nominal mid-exposure time.
        held_out_fitted_time: the same against the mocap at the rig's fitted exposure time (mean offset).
        notes: plain-language remarks (what was evaluated on what; low image coverage).
        metadata: provenance (method, preset, files).
        image_coverage: per camera, the image cells its calibration points covered (``core.calibration.
            coverage``); empty when the points are unknown (an imported file).
    """

    rig: Rig
    cameras: tuple[CameraQuality, ...]
    coverage: Coverage | None
    samples_world: np.ndarray
    held_out: WandError | None = None
    held_out_fitted_time: WandError | None = None
    notes: tuple[str, ...] = ()
    metadata: dict | None = None
    image_coverage: tuple[ImageCoverage, ...] = ()

    def to_dict(self) -> dict:
        cameras = []
        coverages = {c.camera: c for c in self.image_coverage}
        for camera, quality in zip(self.rig, self.cameras, strict=True):
            k = camera.matrix
            cameras.append({
                "name": camera.name, "size_px": list(camera.size_px), "fx_px": float(k[0, 0]),
                "fy_px": float(k[1, 1]), "cx_px": float(k[0, 2]), "cy_px": float(k[1, 2]),
                "distortion": camera.distortion.tolist(), "centre_m": camera.center_world.tolist(),
                "optical_axis": camera.cam_from_world_rotation[2].tolist(), "rms_px": quality.rms_px,
                "n_correspondences": quality.n_correspondences, "n_inliers": quality.n_inliers,
                "held_out_rms_px": quality.held_out_rms_px, "time_offset_s": quality.time_offset_s,
                "image_coverage": (coverages[camera.name].to_dict() if camera.name in coverages else None)})
        return {
            "cameras": cameras,
            "coverage": None if self.coverage is None else self.coverage.to_dict(),
            "held_out_3d_error": None if self.held_out is None else self.held_out.to_dict(),
            "held_out_3d_error_at_fitted_time": (None if self.held_out_fitted_time is None
                                                 else self.held_out_fitted_time.to_dict()),
            "notes": list(self.notes),
            "metadata": dict(self.metadata or {}),
        }


def coverage_notes(coverages: tuple[ImageCoverage, ...]) -> list[str]:
    """One warning per camera whose calibration points cover less than ``LOW_COVERAGE_SHARE`` of its image."""
    return [f"camera {c.camera}: the calibration points cover only {c.share:.0%} of the image (below "
            f"{LOW_COVERAGE_SHARE:.0%}); rays through the uncovered cells rely on extrapolated distortion"
            for c in coverages if c.low]


def wand_report(rig: Rig, recording: WandRecording, fit_frames: np.ndarray | None = None,
                time_offsets_s: dict[str, float] | None = None, metadata: dict | None = None,
                voxel_m: float = 0.25) -> CalibrationReport:
    """Report of a calibration against a wand recording (``mocap.WandRecording``).

    Args:
        rig: the calibration; every camera of the recording must be in it (matched by name).
        recording: blob centres and mocap trajectory.
        fit_frames: (F,) bool, the frames the calibration was fitted on; the others are held out. None: the
            fit frames are unknown and every frame is evaluated (say so in the notes).
        time_offsets_s: {camera: exposure offset} from the fit (0 for cameras not named).
        metadata: provenance.
        voxel_m: coverage voxel.

    Returns:
        ``CalibrationReport`` with per-camera RMS on fit and held-out frames, coverage of the fit frames' wand
        positions (capture volume and each image), and the held-out 3D error at the nominal and at the fitted
        exposure time.

    Raises:
        InvalidConfig: a recording camera missing from the rig, or ``fit_frames`` of the wrong length.
    """
    missing = [name for name in recording.camera_names if name not in rig.names]
    if missing:
        raise InvalidConfig(f"the calibration has no camera {missing} of the wand recording "
                            f"(calibration cameras: {list(rig.names)})", field="cameras", missing=missing)
    rig = rig.subset(recording.camera_names)
    offsets = {name: float((time_offsets_s or {}).get(name, 0.0)) for name in rig.names}
    notes = []
    if fit_frames is None:
        fit = np.ones(recording.n_frames, dtype=bool)
        held = fit
        notes.append("the calibration's fit frames are unknown: every frame is evaluated, so the '3D error' "
                     "includes the fit's own data")
    else:
        fit = np.asarray(fit_frames, dtype=bool).reshape(-1)
        if fit.size != recording.n_frames:
            raise InvalidConfig(f"fit_frames has {fit.size} entries for {recording.n_frames} frames",
                                field="fit_frames")
        held = ~fit
    times = recording.frame_times_s
    qualities = []
    for index, camera in enumerate(rig):
        seen = recording.seen()[:, index]
        figures = {}
        for label, frames in (("fit", np.flatnonzero(fit & seen)), ("held", np.flatnonzero(held & seen))):
            _, points, pixels = correspondences(recording, camera.name, frames, offsets[camera.name])
            errors = reprojection_errors(camera, points, pixels)
            figures[label] = (errors, inlier_mask(errors))
        errors, good = figures["fit"]
        qualities.append(CameraQuality(name=camera.name, rms_px=_rms(errors[good]),
                                       n_correspondences=int(errors.size), n_inliers=int(good.sum()),
                                       held_out_rms_px=_rms(figures["held"][0][figures["held"][1]]),
                                       time_offset_s=offsets[camera.name]))
    image = tuple(image_coverage(camera.name, camera.size_px, recording.centroids_px[fit, index])
                  for index, camera in enumerate(rig))
    notes += coverage_notes(image)
    samples = recording.mocap_at(times[fit & (recording.seen().sum(axis=1) >= 2)])
    samples = samples[np.isfinite(samples).all(axis=1)]
    coverage = volume_coverage(rig, samples, voxel_m) if rig.centers_world[:, 2].max() > 0 else None
    if coverage is None:
        notes.append("no coverage: the default capture box needs a Z-up world with the floor at z = 0")
    held_out = held_fitted = None
    if held.any():
        held_out = wand_error(rig, recording.centroids_px, recording.mocap_at(times), held, 0.0)
        mean_offset = float(np.mean(list(offsets.values())))
        if mean_offset != 0.0:
            held_fitted = wand_error(rig, recording.centroids_px, recording.mocap_at(times + mean_offset),
                                     held, mean_offset)
            notes.append(f"the cameras' fitted exposure offsets average {mean_offset * 1000:.3f} ms: the 3D "
                         "error is given against the mocap at the nominal mid-exposure time and at that time")
    else:
        notes.append("no held-out frames: no 3D error (fit on part of the recording to get one)")
    return CalibrationReport(rig=rig, cameras=tuple(qualities), coverage=coverage, samples_world=samples,
                             held_out=held_out, held_out_fitted_time=held_fitted, notes=tuple(notes),
                             metadata=dict(metadata or {}), image_coverage=image)


def board_report(rig: Rig, rms_px: dict[str, float], n_corners: dict[str, int],
                 corners_world: np.ndarray | None, metadata: dict | None = None, voxel_m: float = 0.25,
                 notes: tuple[str, ...] = (), corners_px: dict[str, np.ndarray] | None = None,
                 image: tuple[ImageCoverage, ...] = ()) -> CalibrationReport:
    """Report of a board calibration: per-camera RMS and corner counts, coverage of the board corners.

    Args:
        rig: the calibration.
        rms_px, n_corners: {camera: reprojection RMS px / corners used}.
        corners_world: (N, 3) board corners in the world (moving board or floor board), or None.
        metadata, voxel_m, notes: as ``wand_report``.
        corners_px: {camera: (N, 2) the intrinsic fit's corners, pixels}: each image's coverage.
        image: the cameras' image coverage when already known (e.g. read back from a calibration file);
            ignored for cameras in ``corners_px``.
    """
    qualities = tuple(CameraQuality(name=name, rms_px=float(rms_px.get(name, float("nan"))),
                                    n_correspondences=int(n_corners.get(name, 0)),
                                    n_inliers=int(n_corners.get(name, 0))) for name in rig.names)
    samples = np.zeros((0, 3)) if corners_world is None else np.asarray(corners_world, dtype=np.float64)
    coverage = None
    notes = list(notes)
    if samples.size and rig.centers_world[:, 2].max() > 0:
        coverage = volume_coverage(rig, samples, voxel_m)
    elif samples.size:
        notes.append("no coverage: the default capture box needs a Z-up world with the floor at z = 0")
    known = {c.camera: c for c in image}
    known.update({camera.name: image_coverage(camera.name, camera.size_px, corners_px[camera.name])
                  for camera in rig if camera.name in (corners_px or {})})
    image = tuple(known[name] for name in rig.names if name in known)
    notes += coverage_notes(image)
    return CalibrationReport(rig=rig, cameras=qualities, coverage=coverage, samples_world=samples,
                             notes=tuple(notes), metadata=dict(metadata or {}), image_coverage=image)
