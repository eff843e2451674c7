"""Extrinsics from a board moved through the volume: bundle adjustment over all cameras and board poses
(anipose-style; ALGORITHMS.md §6).

Every camera films the same board at the same (synchronised) frames. Initialisation: each view's
``cam_from_board`` by PnP (``board.board_pose``); the *world view* (given, or the frame seen by the most
cameras, the earliest on a tie) fixes the world as that board's frame; cameras and board poses are then
chained outward — a camera that sees a placed board is placed, a board seen by a placed camera is placed —
taking at each step the view with the most corners. Refinement: ``scipy.optimize.least_squares`` over every
camera's ``cam_from_world`` and every other board pose (intrinsics stay those of the board intrinsics
step; refining them here took hundreds of iterations on a 4-camera test, so it is not offered), minimising
the corners' reprojection error with a robust loss; the Jacobian's sparsity (each corner depends on one camera
and one board pose) is given, so hundreds of frames stay cheap. Only frames seen by at least two cameras take
part (one camera alone says nothing about the others).

Gauge: the world view's board pose is the identity — origin at its corner 0, z normal to the board. Put the
board on the floor in that frame (or use ``board.floor_extrinsics``) for a Z-up world.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import coo_matrix
from scipy.spatial.transform import Rotation

from anatomocap.core.calibration.board import BoardSpec, BoardView, board_pose
from anatomocap.core.calibration.mocap import LOSSES
from anatomocap.core.camera import Camera, Rig
from anatomocap.core.config import CheckedConfig, choice, number
from anatomocap.core.errors import AnatomocapError, CalibrationFailed


@dataclass(frozen=True)
class BundleConfig(CheckedConfig, what="board bundle adjustment"):
    """Parameters of the board bundle adjustment.

    Attributes:
        loss, loss_scale_px: robust loss and its scale, pixels.
        max_view_rms_px: a single-view PnP worse than this is left out (a misdetected board).
        max_rms_px: a camera whose final RMS exceeds this is an error.
    """

    loss: str = choice("soft_l1", LOSSES)
    loss_scale_px: float = number(1.0, above=0)
    max_view_rms_px: float = number(3.0, above=0)
    max_rms_px: float = number(2.0, above=0)


@dataclass(frozen=True, eq=False)
class BoardBundle:
    """Result of the board bundle adjustment.

    Attributes:
        rig: the cameras, world = the board in ``world_view``, metres.
        world_from_board: {frame: (rvec (3,), tvec (3,))} of each frame that took part.
        world_view: the frame that defines the world.
        rms_px: {camera: reprojection RMS px}.
        n_views: {camera: frames of it that took part}.
    """

    rig: Rig
    world_from_board: dict[int, tuple[np.ndarray, np.ndarray]]
    world_view: int
    rms_px: dict[str, float]
    n_views: dict[str, int]

    def corners_world(self, spec: BoardSpec) -> np.ndarray:
        """(V·N, 3) every board corner of every frame that took part, world metres (for coverage)."""
        objects = spec.object_points()
        return np.concatenate([objects @ cv2.Rodrigues(r)[0].T + t
                               for r, t in self.world_from_board.values()])


def _compose(rotation_a, t_a, rotation_b, t_b):
    """(a ∘ b): x ↦ R_a (R_b x + t_b) + t_a."""
    return rotation_a @ rotation_b, rotation_a @ t_b + t_a


def _invert(rotation, t):
    return rotation.T, -rotation.T @ t


def _initial_poses(cameras, poses, n_views, world_view):
    """Chain cameras and boards outward from the world view (module docstring)."""
    n_cameras = len(cameras)
    cam_from_world: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    world_from_board: dict[int, tuple[np.ndarray, np.ndarray]] = {world_view: (np.eye(3), np.zeros(3))}
    progress = True
    while progress:
        progress = False
        for c in range(n_cameras):
            if c in cam_from_world:
                continue
            known = [(poses[c][v][2], v) for v in range(n_views)
                     if poses[c][v] is not None and v in world_from_board]
            if known:
                v = max(known)[1]
                rotation, t = poses[c][v][:2]
                cam_from_world[c] = _compose(rotation, t, *_invert(*world_from_board[v]))
                progress = True
        for v in range(n_views):
            if v in world_from_board:
                continue
            known = [(poses[c][v][2], c) for c in range(n_cameras)
                     if poses[c][v] is not None and c in cam_from_world]
            if known:
                c = max(known)[1]
                world_from_board[v] = _compose(*_invert(*cam_from_world[c]), *poses[c][v][:2])
                progress = True
    return cam_from_world, world_from_board


def bundle_adjust_board(cameras: Sequence[Camera], views: Sequence[Sequence[BoardView | None]],
                        spec: BoardSpec, config: BundleConfig = BundleConfig(),
                        world_view: int | None = None) -> BoardBundle:
    """Extrinsics of C cameras from a board seen at V synchronised frames.

    Args:
        cameras: C cameras with their intrinsics (poses ignored).
        views: C sequences of V views (the same frames for every camera), None where the board was not found.
        spec: the board.
        config: loss and limits.
        world_view: the frame whose board defines the world; default the frame seen by the most cameras.

    Returns:
        ``BoardBundle``.

    Raises:
        CalibrationFailed: a camera without views or with a different number of frames; a camera that never
            found the board, or shares no frame with the others; the world view not seen; a final RMS above
            ``max_rms_px``.
    """
    names = [c.name for c in cameras]
    if len(views) != len(cameras):
        raise CalibrationFailed(f"{len(cameras)} cameras but {len(views)} view sequences", cameras=names)
    counts = {name: len(v) for name, v in zip(names, views, strict=True)}
    if len(set(counts.values())) != 1:
        raise CalibrationFailed(f"the cameras have different numbers of frames: {counts}; board frames "
                                "must be synchronised", frame_counts=counts)
    n_views = next(iter(counts.values()))
    poses: list[list[tuple[np.ndarray, np.ndarray, int] | None]] = []
    for camera, sequence in zip(cameras, views, strict=True):
        row: list[tuple[np.ndarray, np.ndarray, int] | None] = []
        for view in sequence:
            entry = None
            if view is not None and view.ids.size >= 4:
                rvec, tvec, rms = board_pose(camera, view, spec)
                if rms <= config.max_view_rms_px:
                    entry = (cv2.Rodrigues(rvec)[0], tvec, int(view.ids.size))
            row.append(entry)
        poses.append(row)
    never = [name for name, row in zip(names, poses, strict=True) if all(p is None for p in row)]
    if never:
        raise CalibrationFailed(f"camera(s) {never} never found the board ({spec.describe()}) in the "
                                f"{n_views} frames", cameras=never, n_frames=n_views)
    seen_by = np.array([[poses[c][v] is not None for c in range(len(cameras))] for v in range(n_views)])
    if world_view is None:
        world_view = int(np.argmax(seen_by.sum(axis=1)))
    elif not 0 <= world_view < n_views or not seen_by[world_view].any():
        raise CalibrationFailed(f"the world frame {world_view} shows no board", field="world_view",
                                frames=[world_view])
    cam_from_world, world_from_board = _initial_poses(cameras, poses, n_views, world_view)
    lonely = [names[c] for c in range(len(cameras)) if c not in cam_from_world]
    if lonely:
        raise CalibrationFailed(f"camera(s) {lonely} share no board frame, directly or through other "
                                f"cameras, with the cameras that saw the world frame {world_view}",
                                cameras=lonely)
    used = [v for v in sorted(world_from_board) if seen_by[v].sum() >= 2 or v == world_view]

    # Observations.
    objects = spec.object_points()
    obs_camera, obs_view, obs_points, obs_pixels = [], [], [], []
    for c, sequence in enumerate(views):
        for slot, v in enumerate(used):
            if poses[c][v] is None:
                continue
            view = sequence[v]
            obs_camera.append(np.full(view.ids.size, c))
            obs_view.append(np.full(view.ids.size, slot))
            obs_points.append(objects[view.ids])
            obs_pixels.append(view.corners_px)
    obs_camera = np.concatenate(obs_camera)
    obs_view = np.concatenate(obs_view)
    obs_points = np.concatenate(obs_points)
    obs_pixels = np.concatenate(obs_pixels)

    n_cameras = len(cameras)
    per_camera = 6
    world_slot = used.index(world_view)
    free_views = [slot for slot in range(len(used)) if slot != world_slot]
    view_column = {slot: n_cameras * per_camera + 6 * i for i, slot in enumerate(free_views)}

    start = []
    for c in range(n_cameras):
        rotation, t = cam_from_world[c]
        start += [*cv2.Rodrigues(rotation)[0].reshape(3), *t]
    for slot in free_views:
        rotation, t = world_from_board[used[slot]]
        start += [*cv2.Rodrigues(rotation)[0].reshape(3), *t]
    start = np.asarray(start, dtype=np.float64)

    def unpack(x):
        cams = x[:n_cameras * per_camera].reshape(n_cameras, per_camera)
        board_r = np.zeros((len(used), 3))
        board_t = np.zeros((len(used), 3))
        for slot in free_views:
            column = view_column[slot]
            board_r[slot], board_t[slot] = x[column:column + 3], x[column + 3:column + 6]
        return cams, board_r, board_t

    def residual(x):
        cams, board_r, board_t = unpack(x)
        points_world = Rotation.from_rotvec(board_r[obs_view]).apply(obs_points) + board_t[obs_view]
        points_cam = Rotation.from_rotvec(cams[obs_camera, :3]).apply(points_world) + cams[obs_camera, 3:6]
        out = np.empty_like(obs_pixels)
        for c, camera in enumerate(cameras):
            rows = obs_camera == c
            out[rows] = cv2.projectPoints(points_cam[rows].reshape(-1, 1, 3), np.zeros(3), np.zeros(3),
                                          camera.matrix, camera.distortion)[0].reshape(-1, 2)
        return (out - obs_pixels).ravel()

    # Residual row r belongs to corner r // 2: its camera's parameters and its board pose (none: world view).
    corner = np.arange(2 * obs_pixels.shape[0]) // 2
    camera_columns = obs_camera[corner, None] * per_camera + np.arange(per_camera)
    first_view_column = np.array([view_column.get(slot, -1) for slot in range(len(used))])[obs_view[corner]]
    has_view = first_view_column >= 0
    view_columns = first_view_column[has_view, None] + np.arange(6)
    rows = np.r_[np.repeat(np.arange(corner.size), per_camera), np.repeat(np.flatnonzero(has_view), 6)]
    columns = np.r_[camera_columns.ravel(), view_columns.ravel()]
    sparsity = coo_matrix((np.ones(rows.size, dtype=np.int8), (rows, columns)),
                          shape=(corner.size, start.size))
    result = least_squares(residual, start, jac_sparsity=sparsity.tocsr(), loss=config.loss,
                           f_scale=config.loss_scale_px, x_scale="jac", method="trf")
    cams, board_r, board_t = unpack(result.x)
    errors = np.linalg.norm(residual(result.x).reshape(-1, 2), axis=1)
    rig_cameras, rms, n_used = [], {}, {}
    for c, camera in enumerate(cameras):
        mine = obs_camera == c
        rms[camera.name] = float(np.sqrt(np.mean(errors[mine] ** 2)))
        n_used[camera.name] = int(np.unique(obs_view[mine]).size)
        try:
            rig_cameras.append(Camera(name=camera.name, size_px=camera.size_px, matrix=camera.matrix,
                                      distortion=camera.distortion, rotation=cams[c, :3],
                                      translation=cams[c, 3:6]))
        except AnatomocapError as exc:
            raise CalibrationFailed(f"camera {camera.name!r}: bundle adjustment gave an invalid camera "
                                    f"({exc.detail})", camera=camera.name) from exc
    bad = {name: value for name, value in rms.items() if not value <= config.max_rms_px}
    if bad:
        raise CalibrationFailed(f"board bundle adjustment: reprojection RMS {bad} px exceeds "
                                f"{config.max_rms_px} px", rms_px=bad, limit_px=config.max_rms_px)
    boards = {used[slot]: (board_r[slot].copy(), board_t[slot].copy()) for slot in range(len(used))}
    return BoardBundle(rig=Rig(tuple(rig_cameras)), world_from_board=boards, world_view=world_view,
                       rms_px=rms, n_views=n_used)
