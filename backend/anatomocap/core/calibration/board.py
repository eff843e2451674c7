"""Checkerboard and ChArUco boards: corner detection, intrinsics, and extrinsics from a board on the floor
(ALGORITHMS.md §6, for labs without a marker-based system).

- Checkerboard corners: ``cv2.findChessboardCornersSB`` (the sector-based detector, exhaustive search) on a
  copy scaled so its longer side is at most ``search_side_px``, then ``cv2.cornerSubPix`` at full resolution
  with a window of about an eighth of the corner spacing. The classic ``cv2.findChessboardCorners`` is the
  fallback. (On the full 1088×1920 Pose2Sim images the exhaustive search is 8× slower and, on a board cut by
  the image border, returns a different bogus grid from run to run; on the scaled copy it is repeatable.)
  Corners run row by row, x fastest, so corner i is at ``(i mod columns, i div columns) · square``.
- ChArUco corners: ``cv2.aruco.CharucoDetector.detectBoard`` (OpenCV ≥ 4.7 API, OpenCV 5 here); only the
  corners it interpolates are returned, with their ids, so partly hidden boards still count.
- Intrinsics: ``cv2.calibrateCameraExtended`` over all views with the board, then views are dropped one at a
  time — the one whose removal lowers the RMS most — while the RMS exceeds ``max_rms_px`` or some view's RMS
  exceeds both ``max_view_rms_px`` and three times the median view RMS (a misdetected grid, a blurred frame),
  never below ``min_views``.
- Floor extrinsics: each camera's ``cv2.solvePnP`` (IPPE, then Levenberg–Marquardt) of one image of the same
  board lying on the floor; the world is that board: origin at corner 0, X along the first row of corners,
  Z up toward the cameras (the board's frame turned by π about X if the cameras would be below it).

Board frame: z = 0 plane, metres.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from anatomocap.core.camera import Camera, Rig
from anatomocap.core.config import CheckedConfig, choice, integer, number
from anatomocap.core.errors import AnatomocapError, CalibrationFailed, InvalidConfig

BOARD_KINDS = ("checkerboard", "charuco")

#: Distortion models for board intrinsics: name → calibrateCamera flags.
INTRINSIC_MODELS = {
    "k1k2p1p2": cv2.CALIB_FIX_K3,
    "k1k2p1p2k3": 0,
    "k1k2": cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST,
}

_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 100, 1e-4)


@dataclass(frozen=True)
class BoardSpec:
    """A calibration board.

    Attributes:
        kind: ``checkerboard`` or ``charuco``.
        size: checkerboard: inner corners (across, down), e.g. (4, 7); ChArUco: squares (across, down).
        square_m: square edge, metres.
        marker_m: ChArUco marker edge, metres.
        dictionary: ChArUco ArUco dictionary, a ``cv2.aruco.DICT_*`` name.
        legacy_pattern: ChArUco boards made by OpenCV < 4.6 or calib.io with an even number of rows.
    """

    kind: str
    size: tuple[int, int]
    square_m: float
    marker_m: float | None = None
    dictionary: str = "DICT_4X4_50"
    legacy_pattern: bool = False

    def __post_init__(self) -> None:
        if self.kind not in BOARD_KINDS:
            raise InvalidConfig(f"unknown board kind {self.kind!r}; use one of {list(BOARD_KINDS)}",
                                field="kind")
        size = tuple(int(v) for v in self.size)
        minimum = 2 if self.kind == "checkerboard" else 3
        if len(size) != 2 or min(size) < minimum:
            raise InvalidConfig(f"board size {self.size} too small (at least {minimum} x {minimum})",
                                field="size")
        object.__setattr__(self, "size", size)
        if not self.square_m > 0:
            raise InvalidConfig(f"square size must be positive, got {self.square_m}", field="square_m")
        if self.kind == "charuco":
            if self.marker_m is None or not 0 < self.marker_m < self.square_m:
                raise InvalidConfig("a ChArUco board needs 0 < marker_m < square_m", field="marker_m")
            if not hasattr(cv2.aruco, self.dictionary):
                raise InvalidConfig(f"unknown ArUco dictionary {self.dictionary!r}", field="dictionary")

    @classmethod
    def checkerboard(cls, inner_corners: tuple[int, int], square_m: float) -> BoardSpec:
        return cls("checkerboard", inner_corners, square_m)

    @classmethod
    def charuco(cls, squares: tuple[int, int], square_m: float, marker_m: float,
                dictionary: str = "DICT_4X4_50", legacy_pattern: bool = False) -> BoardSpec:
        return cls("charuco", squares, square_m, marker_m, dictionary, legacy_pattern)

    def charuco_board(self) -> cv2.aruco.CharucoBoard:
        """The OpenCV board object (ChArUco only)."""
        board = cv2.aruco.CharucoBoard(self.size, self.square_m, self.marker_m,
                                       cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary)))
        board.setLegacyPattern(self.legacy_pattern)
        return board

    def object_points(self) -> np.ndarray:
        """(N, 3) every corner on the board, metres, z = 0, in id order."""
        if self.kind == "charuco":
            return np.asarray(self.charuco_board().getChessboardCorners(), dtype=np.float64).reshape(-1, 3)
        across, down = self.size
        grid = np.stack(np.meshgrid(np.arange(across), np.arange(down)), axis=-1).reshape(-1, 2)
        return np.c_[grid * self.square_m, np.zeros(across * down)]

    @property
    def n_corners(self) -> int:
        across, down = self.size
        return across * down if self.kind == "checkerboard" else (across - 1) * (down - 1)

    def describe(self) -> str:
        if self.kind == "checkerboard":
            return (f"checkerboard {self.size[0]}x{self.size[1]} inner corners, "
                    f"{self.square_m * 1000:g} mm squares")
        return (f"ChArUco {self.size[0]}x{self.size[1]} squares, {self.square_m * 1000:g} mm squares, "
                f"{self.marker_m * 1000:g} mm {self.dictionary} markers")


@dataclass(frozen=True, eq=False)
class BoardView:
    """The corners found in one image.

    Attributes:
        ids: (N,) corner ids (indices into ``BoardSpec.object_points``).
        corners_px: (N, 2) pixels.
    """

    ids: np.ndarray
    corners_px: np.ndarray

    def object_points(self, spec: BoardSpec) -> np.ndarray:
        """(N, 3) board coordinates of these corners, metres."""
        return spec.object_points()[self.ids]


@dataclass(frozen=True)
class BoardDetectionConfig:
    """Corner detection parameters (module docstring).

    Attributes:
        search_side_px: the checkerboard search runs on a copy whose longer side is at most this (the corners
            are then refined at full resolution).
        min_charuco_corners: fewer interpolated ChArUco corners count as not found.
    """

    search_side_px: int = 1000
    min_charuco_corners: int = 6

    def __post_init__(self) -> None:
        if self.search_side_px < 100 or self.min_charuco_corners < 4:
            raise InvalidConfig("search_side_px must be >= 100 and min_charuco_corners >= 4",
                                field="search_side_px")


def _grey(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.ndim == 3:
        image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if image.dtype != np.uint8:
        image = cv2.normalize(image, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    return image


def _checkerboard(image: np.ndarray, spec: BoardSpec, config: BoardDetectionConfig) -> np.ndarray | None:
    height, width = image.shape
    scale = min(1.0, config.search_side_px / max(width, height))
    small = image if scale == 1.0 else cv2.resize(image, None, fx=scale, fy=scale,
                                                  interpolation=cv2.INTER_AREA)
    found, corners = cv2.findChessboardCornersSB(small, spec.size, flags=cv2.CALIB_CB_EXHAUSTIVE)
    if not found:
        found, corners = cv2.findChessboardCorners(
            small, spec.size, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
        if not found:
            return None
    corners = (corners.reshape(-1, 2) + 0.5) / scale - 0.5
    grid = corners.reshape(spec.size[1], spec.size[0], 2)
    spacing = min(np.linalg.norm(np.diff(grid, axis=0), axis=2).min(),
                  np.linalg.norm(np.diff(grid, axis=1), axis=2).min())
    half = int(np.clip(round(spacing / 8), 3, 15))
    refined = cv2.cornerSubPix(image, corners.astype(np.float32).reshape(-1, 1, 2), (half, half), (-1, -1),
                               _SUBPIX_CRITERIA)
    return refined.reshape(-1, 2).astype(np.float64)


def detect_board(image: np.ndarray, spec: BoardSpec, config: BoardDetectionConfig = BoardDetectionConfig()
                 ) -> BoardView | None:
    """The board's corners in one image, or None where the board is not found.

    Args:
        image: (H, W) grey or (H, W, 3) BGR image.
        spec: the board.
        config: detection parameters.

    Returns:
        ``BoardView`` (every corner for a checkerboard; the interpolated ones for ChArUco), or None.
    """
    image = _grey(image)
    if spec.kind == "checkerboard":
        corners = _checkerboard(image, spec, config)
        return None if corners is None else BoardView(ids=np.arange(spec.n_corners), corners_px=corners)
    detector = cv2.aruco.CharucoDetector(spec.charuco_board())
    corners, ids, _, _ = detector.detectBoard(image)
    if corners is None or ids is None or len(ids) < config.min_charuco_corners:
        return None
    return BoardView(ids=np.asarray(ids, dtype=np.int64).reshape(-1),
                     corners_px=np.asarray(corners, dtype=np.float64).reshape(-1, 2))


@dataclass(frozen=True)
class IntrinsicsConfig(CheckedConfig, what="board intrinsics"):
    """Parameters of the board intrinsics (module docstring).

    Attributes:
        distortion: a key of ``INTRINSIC_MODELS``.
        min_views: fewer usable views is an error.
        max_view_rms_px: a view above this and above 3 × the median view RMS is dropped.
        max_rms_px: a final RMS above this is an error.
    """

    distortion: str = choice("k1k2p1p2", sorted(INTRINSIC_MODELS))
    min_views: int = integer(3, at_least=2)
    max_view_rms_px: float = number(1.0, above=0)
    max_rms_px: float = number(1.0, above=0)


@dataclass(frozen=True, eq=False)
class IntrinsicsFit:
    """Intrinsics of one camera from board views.

    Attributes:
        camera: name.
        size_px: image (width, height).
        matrix: (3, 3) pixels.
        distortion: (5,) OpenCV (k1, k2, p1, p2, k3).
        rms_px: reprojection RMS over the used views.
        view_rms_px: {view index: RMS} of the used views.
        used_views, rejected_views, missing_views: view indices (board found and used / found but dropped /
            not found).
        board_from_view: {view index: (rvec (3,), tvec (3,))}, ``cam_from_board`` of each used view.
    """

    camera: str
    size_px: tuple[int, int]
    matrix: np.ndarray
    distortion: np.ndarray
    rms_px: float
    view_rms_px: dict[int, float]
    used_views: tuple[int, ...]
    rejected_views: tuple[int, ...]
    missing_views: tuple[int, ...]
    board_from_view: dict[int, tuple[np.ndarray, np.ndarray]]

    def camera_at_origin(self) -> Camera:
        """This camera with the identity pose (intrinsics only)."""
        return Camera(name=self.camera, size_px=self.size_px, matrix=self.matrix, distortion=self.distortion,
                      rotation=np.zeros(3), translation=np.zeros(3))

    def summary(self) -> dict:
        k = self.matrix
        return {"camera": self.camera, "fx_px": float(k[0, 0]), "fy_px": float(k[1, 1]),
                "cx_px": float(k[0, 2]), "cy_px": float(k[1, 2]), "distortion": self.distortion.tolist(),
                "rms_px": self.rms_px,
                "used_views": list(self.used_views), "rejected_views": list(self.rejected_views),
                "missing_views": list(self.missing_views)}


def _calibrate(views: dict[int, BoardView], spec: BoardSpec, size_px: tuple[int, int], flags: int):
    indices = sorted(views)
    objects = [views[i].object_points(spec).astype(np.float32) for i in indices]
    images = [views[i].corners_px.astype(np.float32) for i in indices]
    rms, matrix, distortion, rvecs, tvecs, _, _, per_view = cv2.calibrateCameraExtended(
        objects, images, size_px, None, None, flags=flags)
    view_rms = dict(zip(indices, per_view.reshape(-1).tolist(), strict=True))
    poses = {i: (r.reshape(3), t.reshape(3)) for i, r, t in zip(indices, rvecs, tvecs, strict=True)}
    return float(rms), matrix, distortion.reshape(-1), view_rms, poses


def calibrate_intrinsics(views: Sequence[BoardView | None], spec: BoardSpec, size_px: tuple[int, int],
                         camera: str = "", config: IntrinsicsConfig = IntrinsicsConfig()) -> IntrinsicsFit:
    """Intrinsics from board views of one camera (module docstring).

    Args:
        views: V views in image order, None where the board was not found.
        spec: the board.
        size_px: image (width, height).
        camera: camera name for messages.
        config: model and rejection parameters.

    Returns:
        ``IntrinsicsFit``.

    Raises:
        CalibrationFailed: the board never found; fewer than ``min_views`` usable views (naming the views
            where it was missing or dropped); a final RMS above ``max_rms_px``.
    """
    missing = tuple(i for i, view in enumerate(views) if view is None)
    found = {i: view for i, view in enumerate(views) if view is not None and view.ids.size >= 4}
    if not found:
        raise CalibrationFailed(f"camera {camera!r}: the board ({spec.describe()}) was never found in its "
                                f"{len(views)} images", camera=camera, n_images=len(views),
                                views=list(missing))
    if len(found) < config.min_views:
        raise CalibrationFailed(f"camera {camera!r}: the board was found in {len(found)} of {len(views)} "
                                f"images (views {sorted(found)}); at least {config.min_views} are needed",
                                camera=camera, found_views=sorted(found), missing_views=list(missing),
                                needed=config.min_views)
    flags = INTRINSIC_MODELS[config.distortion]
    width, height = (int(v) for v in size_px)
    rejected: list[int] = []
    rms, matrix, distortion, per_view, poses = _calibrate(found, spec, (width, height), flags)
    while len(found) > config.min_views:
        worst = max(per_view, key=per_view.get)
        if rms <= config.max_rms_px and \
                per_view[worst] <= max(config.max_view_rms_px, 3 * float(np.median(list(per_view.values())))):
            break
        trials = {i: _calibrate({j: v for j, v in found.items() if j != i}, spec, (width, height), flags)
                  for i in found}
        drop = min(trials, key=lambda i: trials[i][0])
        rejected.append(drop)
        del found[drop]
        rms, matrix, distortion, per_view, poses = trials[drop]
    if not rms <= config.max_rms_px:
        raise CalibrationFailed(f"camera {camera!r}: board reprojection RMS {rms:.2f} px over views "
                                f"{sorted(found)} exceeds {config.max_rms_px} px (rejected views {rejected})",
                                camera=camera, rms_px=rms, used_views=sorted(found), rejected_views=rejected)
    return IntrinsicsFit(camera=camera, size_px=(width, height), matrix=matrix, distortion=distortion,
                         rms_px=rms, view_rms_px=per_view, used_views=tuple(sorted(found)),
                         rejected_views=tuple(sorted(rejected)), missing_views=missing, board_from_view=poses)


def board_pose(camera: Camera, view: BoardView, spec: BoardSpec) -> tuple[np.ndarray, np.ndarray, float]:
    """``cam_from_board`` of one view by PnP (IPPE, then Levenberg–Marquardt).

    Returns:
        ``(rvec (3,), tvec (3,) metres, rms_px)``.

    Raises:
        CalibrationFailed: fewer than 4 corners or PnP failure.
    """
    objects = view.object_points(spec)
    if objects.shape[0] < 4:
        raise CalibrationFailed(f"camera {camera.name!r}: only {objects.shape[0]} board corners",
                                camera=camera.name)
    ok, rvec, tvec = cv2.solvePnP(objects, view.corners_px, camera.matrix, camera.distortion,
                                  flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise CalibrationFailed(f"camera {camera.name!r}: no board pose found", camera=camera.name)
    rvec, tvec = cv2.solvePnPRefineLM(objects, view.corners_px, camera.matrix, camera.distortion, rvec, tvec)
    projected = cv2.projectPoints(objects, rvec, tvec, camera.matrix, camera.distortion)[0].reshape(-1, 2)
    rms = float(np.sqrt(np.mean(np.sum((projected - view.corners_px) ** 2, axis=1))))
    return rvec.reshape(3), tvec.reshape(3), rms


#: Board frame → world when the cameras would be below the board: a turn by π about X (y and z flip).
_FLIP = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True, eq=False)
class FloorExtrinsics:
    """Result of ``floor_extrinsics``.

    Attributes:
        rig: the cameras in the floor board's world, metres.
        rms_px: {camera: PnP reprojection RMS of the floor board, px}.
        world_from_board: (3, 3) the board frame's axes in the world (identity or the turn by π about X).
    """

    rig: Rig
    rms_px: dict[str, float]
    world_from_board: np.ndarray

    def corners_world(self, spec: BoardSpec) -> np.ndarray:
        """(N, 3) the floor board's corners in the world, metres."""
        return spec.object_points() @ self.world_from_board.T


def floor_extrinsics(cameras: Sequence[Camera], views: Sequence[BoardView | None], spec: BoardSpec
                     ) -> FloorExtrinsics:
    """Extrinsics from one image per camera of the same board lying on the floor (module docstring).

    Args:
        cameras: C cameras with their intrinsics (their poses are ignored).
        views: C views of the floor board, one per camera, None where it was not found.
        spec: the board.

    Returns:
        ``FloorExtrinsics``.

    Raises:
        CalibrationFailed: a camera that did not find the board (naming it), or a PnP failure.
    """
    if len(cameras) != len(views):
        raise CalibrationFailed(f"{len(cameras)} cameras but {len(views)} floor-board images",
                                cameras=[c.name for c in cameras])
    missing = [c.name for c, v in zip(cameras, views, strict=True) if v is None]
    if missing:
        raise CalibrationFailed(f"the floor board ({spec.describe()}) was not found in the image of "
                                f"camera(s) {missing}: every camera must see the same board on the floor",
                                cameras=missing)
    poses, rms = [], {}
    for camera, view in zip(cameras, views, strict=True):
        rvec, tvec, error = board_pose(camera, view, spec)
        poses.append((cv2.Rodrigues(rvec)[0], tvec))
        rms[camera.name] = error
    centres_z = [(-rotation.T @ t)[2] for rotation, t in poses]
    flip = _FLIP if np.median(centres_z) < 0 else np.eye(3)
    rig_cameras = []
    for camera, (rotation, t) in zip(cameras, poses, strict=True):
        cam_from_world = rotation @ flip.T
        try:
            rig_cameras.append(Camera(name=camera.name, size_px=camera.size_px, matrix=camera.matrix,
                                      distortion=camera.distortion,
                                      rotation=cv2.Rodrigues(cam_from_world)[0].reshape(3), translation=t))
        except AnatomocapError as exc:
            raise CalibrationFailed(f"camera {camera.name!r}: {exc.detail}", camera=camera.name) from exc
    return FloorExtrinsics(rig=Rig(tuple(rig_cameras)), rms_px=rms, world_from_board=flip)
