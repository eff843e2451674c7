"""Pinhole camera with OpenCV distortion, and a calibrated rig of such cameras.

Conventions (ALGORITHMS.md §1): extrinsics are ``cam_from_world`` (``x_cam = R x_world + t``), the camera
centre is ``C = -Rᵀ t``; pixels follow OpenCV, (x, y) with the origin at the centre of the top-left pixel;
lengths in metres.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from anatomocap.core.errors import InvalidCalibration

#: Undistortion iterates to convergence: OpenCV's default is a fixed 5 iterations (see its docs).
UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)

# Limits of a calibration, held by every camera and rig whatever file they come from (every reader builds
# them here, and the service's rigs take the same camera limit), so that no file can make the work that
# scales with them (camera maps, coverage, triangulation over camera subsets) unbounded.

#: Most cameras a rig may have: laboratory marker-less set-ups have 2 to about 30 video cameras; 64 leaves
#: room above the largest and is what the service's rigs allow (``PUT /rigs/{id}/cameras``).
MAX_RIG_CAMERAS = 64

#: Largest image side, pixels: twice the widest frame of standard video (8K UHD, 8192 × 4320, the largest
#: H.264/HEVC levels carry); a 16384 × 16384 frame is already 268 Mpx.
MAX_IMAGE_SIDE_PX = 16384

#: Largest magnitude of a distortion coefficient (dimensionless: they multiply powers of normalised image
#: coordinates). Real lenses are far below it: the shared Qualisys demo's |k| <= 0.14, fisheye k1..k4 are
#: below 1, and OpenCV's rational model, whose numerator and denominator nearly cancel, gives coefficients
#: of tens up to a few hundred. Beyond it the polynomial's terms no longer describe a lens (1e300 · r⁶
#: overflows to infinity for r > 1) and undistortion has nothing to converge to. This bounds the values only;
#: whether a model folds inside its image is ``core.calibration.mocap.radial_fold``'s question.
MAX_DISTORTION_COEFFICIENT = 1000.0


def camera_name_key(name: str) -> str:
    """A camera name without case and punctuation (``Cam_01`` → ``cam01``): how names that mean the same
    camera are recognised (:func:`matching_camera_name`)."""
    return re.sub(r"[^0-9a-z]", "", name.lower())


def matching_camera_name(name: str, names: Sequence[str]) -> str | None:
    """The camera of ``names`` that ``name`` means: the same name, else the only one that is the same without
    case and punctuation (``cam01`` ↔ ``cam_01``, ``CAM-01``); None for none, or for two or more such (then no
    guess is made). The one matcher for video names (``pipeline.detect.match_videos``), calibration files
    and wand recordings against a rig's cameras (``services.calibrations.camera_mapping``)."""
    if name in names:
        return name
    candidates = [candidate for candidate in names if camera_name_key(candidate) == camera_name_key(name)]
    return candidates[0] if len(candidates) == 1 else None


def check_camera_count(count: int) -> None:
    """Nothing if a rig may have ``count`` cameras (at most :data:`MAX_RIG_CAMERAS`); readers call it before
    building the cameras, the rig itself again.

    Raises:
        InvalidCalibration: more cameras than that (fields ``cameras``, ``max_cameras``).
    """
    if count > MAX_RIG_CAMERAS:
        raise InvalidCalibration(f"the calibration has {count} cameras; a rig has at most {MAX_RIG_CAMERAS}",
                                 cameras=count, max_cameras=MAX_RIG_CAMERAS)


def _as_float_array(value, shape: tuple[int, ...], what: str, camera: str) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != shape:
        raise InvalidCalibration(
            f"camera {camera!r}: {what} has shape {array.shape}, expected {shape}",
            camera=camera, field=what, shape=list(array.shape),
        )
    if not np.all(np.isfinite(array)):
        raise InvalidCalibration(f"camera {camera!r}: {what} contains NaN or infinity", camera=camera, field=what)
    return array


@dataclass(frozen=True, eq=False)
class Camera:
    """One calibrated camera.

    Attributes:
        name: camera name as used in calibration files and detections.
        size_px: image (width, height) in pixels.
        matrix: (3, 3) intrinsic matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] in pixels.
        distortion: OpenCV distortion (k1, k2, p1, p2[, k3, ...]) or, for fisheye, (k1, k2, k3, k4).
        rotation: (3,) Rodrigues vector of ``cam_from_world``.
        translation: (3,) translation of ``cam_from_world`` in metres.
        fisheye: OpenCV fisheye model instead of the pinhole + radial-tangential one.

    Raises:
        InvalidCalibration: non-finite values, wrong shapes, a singular intrinsic matrix or non-positive
            focal lengths, an image side outside 1 to :data:`MAX_IMAGE_SIDE_PX` px, or a distortion
            coefficient beyond ±:data:`MAX_DISTORTION_COEFFICIENT`.
    """

    name: str
    size_px: tuple[int, int]
    matrix: np.ndarray
    distortion: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    fisheye: bool = False
    _world_from_cam: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        name = str(self.name)
        object.__setattr__(self, "name", name)
        matrix = _as_float_array(self.matrix, (3, 3), "matrix", name)
        distortion = np.asarray(self.distortion, dtype=np.float64).reshape(-1)
        allowed = (4,) if self.fisheye else (0, 4, 5, 8, 12, 14)
        if distortion.size not in allowed or not np.all(np.isfinite(distortion)):
            raise InvalidCalibration(
                f"camera {name!r}: distortion must be {' or '.join(map(str, allowed))} finite values, "
                f"got {distortion.size}", camera=name, field="distortion",
            )
        if distortion.size and np.abs(distortion).max() > MAX_DISTORTION_COEFFICIENT:
            raise InvalidCalibration(
                f"camera {name!r}: distortion coefficient {np.abs(distortion).max():g} is beyond what a lens "
                f"gives; each must be within ±{MAX_DISTORTION_COEFFICIENT:g}", camera=name, field="distortion",
                max_abs=MAX_DISTORTION_COEFFICIENT,
            )
        rotation = _as_float_array(self.rotation, (3,), "rotation", name)
        translation = _as_float_array(self.translation, (3,), "translation", name)
        width, height = (int(round(float(v))) for v in _as_float_array(self.size_px, (2,), "size", name))
        if not (1 <= width <= MAX_IMAGE_SIDE_PX and 1 <= height <= MAX_IMAGE_SIDE_PX):
            raise InvalidCalibration(f"camera {name!r}: image size {width}x{height} px is not within 1 to "
                                     f"{MAX_IMAGE_SIDE_PX} px a side", camera=name, field="size",
                                     max_px=MAX_IMAGE_SIDE_PX)
        fx, fy = matrix[0, 0], matrix[1, 1]
        if fx <= 0 or fy <= 0 or abs(np.linalg.det(matrix)) < 1e-9 or not np.allclose(matrix[2], [0, 0, 1]):
            raise InvalidCalibration(
                f"camera {name!r}: intrinsic matrix is singular or not a camera matrix "
                f"(fx={fx:g}, fy={fy:g}, last row {matrix[2].tolist()})", camera=name, field="matrix",
            )
        for attr, value in (("matrix", matrix), ("distortion", distortion), ("rotation", rotation),
                            ("translation", translation)):
            value.setflags(write=False)
            object.__setattr__(self, attr, value)
        object.__setattr__(self, "size_px", (width, height))
        rot = cv2.Rodrigues(rotation)[0]
        rot.setflags(write=False)
        object.__setattr__(self, "_world_from_cam", rot.T)

    @property
    def cam_from_world_rotation(self) -> np.ndarray:
        """(3, 3) rotation matrix R of ``x_cam = R x_world + t``."""
        return self._world_from_cam.T

    @property
    def center_world(self) -> np.ndarray:
        """(3,) camera centre C = -Rᵀ t in the world frame, metres."""
        return -self._world_from_cam @ self.translation

    def project(self, points_world: np.ndarray) -> np.ndarray:
        """Project world points to distorted pixel coordinates.

        Args:
            points_world: (N, 3) metres.

        Returns:
            (N, 2) pixels; points behind the camera (z_cam <= 0) are NaN.
        """
        points = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
        out = np.full((points.shape[0], 2), np.nan)
        z_cam = points @ self.cam_from_world_rotation[2] + self.translation[2]
        ok = np.isfinite(points).all(axis=1) & (z_cam > 1e-9)
        if ok.any():
            obj = points[ok].reshape(-1, 1, 3)
            if self.fisheye:
                img = cv2.fisheye.projectPoints(obj, self.rotation, self.translation, self.matrix,
                                                self.distortion)[0]
            else:
                img = cv2.projectPoints(obj, self.rotation, self.translation, self.matrix, self.distortion)[0]
            out[ok] = img.reshape(-1, 2)
        return out

    def normalized(self, points_px: np.ndarray) -> np.ndarray:
        """Undistort pixels to normalised image coordinates (x/z, y/z), iterating to convergence.

        Args:
            points_px: (N, 2) pixels; NaN rows stay NaN.

        Returns:
            (N, 2) normalised coordinates.
        """
        pixels = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
        out = np.full_like(pixels, np.nan)
        ok = np.isfinite(pixels).all(axis=1)
        if ok.any():
            src = pixels[ok].reshape(-1, 1, 2)
            if self.fisheye:
                und = cv2.fisheye.undistortPoints(src, self.matrix, self.distortion,
                                                  criteria=UNDISTORT_CRITERIA)
            else:
                und = cv2.undistortPoints(src, self.matrix, self.distortion, criteria=UNDISTORT_CRITERIA)
            out[ok] = und.reshape(-1, 2)
        return out

    def rays(self, points_px: np.ndarray) -> np.ndarray:
        """Back-project pixels to unit ray directions in the world frame (paper §III-E).

        Args:
            points_px: (N, 2) pixels; NaN rows give NaN directions.

        Returns:
            (N, 3) unit vectors U; each ray is ``C + s U`` for s > 0 with C = ``center_world``.
        """
        xy = self.normalized(points_px)
        # R (x, y, 1) = x R[:, 0] + y R[:, 1] + R[:, 2], normalised in place: whole arrays, no per-point work
        direction_world = xy @ self._world_from_cam[:, :2].T
        direction_world += self._world_from_cam[:, 2]
        direction_world /= np.sqrt(np.einsum("ij,ij->i", direction_world, direction_world))[:, None]
        return direction_world


@dataclass(frozen=True, eq=False)
class Rig:
    """A set of calibrated cameras with unique names, in a fixed order.

    Raises:
        InvalidCalibration: fewer than two cameras or more than :data:`MAX_RIG_CAMERAS`, or duplicate names.
    """

    cameras: tuple[Camera, ...]

    def __post_init__(self) -> None:
        cameras = tuple(self.cameras)
        object.__setattr__(self, "cameras", cameras)
        check_camera_count(len(cameras))
        names = [c.name for c in cameras]
        if len(cameras) < 2:
            raise InvalidCalibration(
                f"a rig needs at least two cameras to triangulate, got {len(cameras)}", cameras=names
            )
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise InvalidCalibration(f"duplicate camera names: {duplicates}", cameras=names)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.cameras)

    @property
    def centers_world(self) -> np.ndarray:
        """(C, 3) camera centres, metres."""
        return np.stack([c.center_world for c in self.cameras])

    def __len__(self) -> int:
        return len(self.cameras)

    def __iter__(self) -> Iterator[Camera]:
        return iter(self.cameras)

    def __getitem__(self, name: str) -> Camera:
        for camera in self.cameras:
            if camera.name == name:
                return camera
        raise KeyError(name)

    def subset(self, names: Sequence[str]) -> Rig:
        """The rig restricted to ``names``, in that order."""
        return Rig(tuple(self[n] for n in names))

    def rays(self, keypoints_px: np.ndarray) -> np.ndarray:
        """Back-project every camera's keypoints.

        Args:
            keypoints_px: (C, ..., 2) pixels in the rig's camera order; NaN where not detected.

        Returns:
            (C, ..., 3) unit world directions (NaN where the input is NaN).
        """
        keypoints_px = np.asarray(keypoints_px, dtype=np.float64)
        if keypoints_px.shape[0] != len(self) or keypoints_px.shape[-1] != 2:
            raise ValueError(f"expected ({len(self)}, ..., 2) pixels, got {keypoints_px.shape}")
        out = np.empty(keypoints_px.shape[:-1] + (3,))
        for index, camera in enumerate(self.cameras):
            out[index] = camera.rays(keypoints_px[index].reshape(-1, 2)).reshape(keypoints_px.shape[1:-1] + (3,))
        return out
