"""Board calibration: corners on rendered boards, intrinsics round trips, floor extrinsics, typed errors, and
the Pose2Sim checkerboard images against their Qualisys calibration."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from anatomocap.core.calibration.board import (
    BoardSpec,
    BoardView,
    calibrate_intrinsics,
    detect_board,
    floor_extrinsics,
)
from anatomocap.core.calibration.synthetic import render_board_image, simulate_board_views
from anatomocap.core.camera import Camera
from anatomocap.core.errors import CalibrationFailed, InvalidConfig
from anatomocap.core.synthetic.rig import ring_rig

PINHOLE = Camera("cam", (800, 600), np.array([[700.0, 0, 399.5], [0, 700.0, 299.5], [0, 0, 1]]), np.zeros(5),
                 np.zeros(3), np.zeros(3))
CHECKER = BoardSpec.checkerboard((6, 9), 0.03)
CHARUCO = BoardSpec.charuco((6, 8), 0.03, 0.022)


def poses(n, seed=0):
    """Board poses in front of PINHOLE, tilted up to ~35°."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        rotation = cv2.Rodrigues(rng.uniform(-0.6, 0.6, 3) * [1, 1, 0.5])[0]
        t = np.r_[rng.uniform(-0.12, 0.0), rng.uniform(-0.15, -0.05), rng.uniform(0.5, 0.8)]
        out.append((rotation, t))
    return out


def truth_px(spec, pose):
    rotation, t = pose
    return PINHOLE.project(spec.object_points() @ rotation.T + t)


@pytest.mark.parametrize("spec", [CHECKER, CHARUCO], ids=["checkerboard", "charuco"])
def test_corners_of_rendered_boards(spec):
    for pose in poses(3):
        view = detect_board(render_board_image(PINHOLE, pose, spec), spec)
        truth = truth_px(spec, pose)
        assert view.ids.size == spec.n_corners
        error = np.linalg.norm(view.corners_px - truth[view.ids], axis=1)
        if spec.kind == "checkerboard":
            # A checkerboard may be read from either end: the reversed order is the same board turned by π.
            error = min(error, np.linalg.norm(view.corners_px - truth[::-1], axis=1), key=np.max)
        assert np.sqrt(np.mean(error ** 2)) < 0.12 and np.max(error) < 0.4


def test_charuco_corners_of_a_partly_hidden_board():
    pose = poses(1, seed=4)[0]
    image = render_board_image(PINHOLE, pose, CHARUCO)
    truth = truth_px(CHARUCO, pose)
    image[:, :int(np.median(truth[:, 0]))] = 90  # hide the left half
    view = detect_board(image, CHARUCO)
    assert 6 <= view.ids.size < CHARUCO.n_corners
    assert np.linalg.norm(view.corners_px - truth[view.ids], axis=1).max() < 0.4


def test_no_board_in_a_blank_image():
    blank = np.full((600, 800), 90, np.uint8)
    assert detect_board(blank, CHECKER) is None and detect_board(blank, CHARUCO) is None


def test_intrinsics_from_rendered_views():
    views = [detect_board(render_board_image(PINHOLE, pose, CHECKER), CHECKER) for pose in poses(8, seed=1)]
    fit = calibrate_intrinsics(views, CHECKER, PINHOLE.size_px, "cam")
    assert abs(fit.matrix[0, 0] / 700 - 1) < 0.005 and abs(fit.matrix[1, 1] / 700 - 1) < 0.005
    assert np.abs(fit.matrix[:2, 2] - [399.5, 299.5]).max() < 2.0
    assert fit.rms_px < 0.1 and len(fit.used_views) == 8


def test_intrinsics_round_trip_with_distortion_drops_a_misread_view():
    rig = ring_rig(2, 2.0, 1.2, (1280, 800), 900.0, target_world=(0.0, 0.0, 1.1),
                   distortion=(-0.2, 0.05, 0.0005, -0.0003, 0.0))
    views, _ = simulate_board_views(rig, BoardSpec.checkerboard((7, 10), 0.05), np.random.default_rng(2),
                                    n_views=60, noise_px=0.2, spread_m=(0.5, 0.5, 0.3))
    mine = [v for v in views[0] if v is not None][:15]
    assert len(mine) == 15
    misread = mine[4].corners_px.copy()
    misread[:14, 0] += 6.0  # two rows of corners read 6 px off (a board cut by the image edge, say)
    mine[4] = BoardView(mine[4].ids, misread)
    fit = calibrate_intrinsics(mine, BoardSpec.checkerboard((7, 10), 0.05), (1280, 800), "cam01")
    truth = rig.cameras[0]
    assert fit.rejected_views == (4,)
    assert abs(fit.matrix[0, 0] / truth.matrix[0, 0] - 1) < 0.005
    assert np.abs(fit.matrix[:2, 2] - truth.matrix[:2, 2]).max() < 3.0
    np.testing.assert_allclose(fit.distortion[:2], truth.distortion[:2], atol=0.02)
    assert 0.2 < fit.rms_px < 0.35  # 0.2 px per coordinate


def test_board_never_found_or_too_rarely():
    with pytest.raises(CalibrationFailed, match="cam02.*never found in its 5 images") as info:
        calibrate_intrinsics([None] * 5, CHECKER, (800, 600), "cam02")
    assert info.value.fields["camera"] == "cam02"
    view = BoardView(np.arange(CHECKER.n_corners), np.zeros((CHECKER.n_corners, 2)))
    with pytest.raises(CalibrationFailed, match="found in 2 of 4 images \\(views \\[1, 3\\]\\)"):
        calibrate_intrinsics([None, view, None, view], CHECKER, (800, 600), "cam02")
    with pytest.raises(InvalidConfig):
        BoardSpec.charuco((5, 7), 0.04, 0.05)


@pytest.mark.parametrize("flipped", [False, True])
def test_floor_board_defines_a_z_up_world(flipped):
    rig = ring_rig(4, 3.0, 1.7, (1280, 800), 900.0, target_world=(0.0, 0.0, 0.0))
    spec = BoardSpec.checkerboard((7, 10), 0.08)
    # The board lies on the floor at the world origin, either face of it up.
    world_from_board = np.diag([1.0, -1.0, -1.0]) if flipped else np.eye(3)
    corners = spec.object_points() @ world_from_board.T
    rng = np.random.default_rng(0)
    noise = rng.normal(0, 0.1, (len(rig), spec.n_corners, 2))
    views = [BoardView(np.arange(spec.n_corners), c.project(corners) + n)
             for c, n in zip(rig, noise, strict=True)]
    intrinsics = [Camera(c.name, c.size_px, c.matrix, c.distortion, np.zeros(3), np.zeros(3)) for c in rig]
    floor = floor_extrinsics(intrinsics, views, spec)
    np.testing.assert_allclose(floor.world_from_board, world_from_board)
    for truth, found in zip(rig, floor.rig, strict=True):
        assert np.linalg.norm(found.center_world - truth.center_world) < 0.01
        relative = found.cam_from_world_rotation @ truth.cam_from_world_rotation.T
        assert np.degrees(np.linalg.norm(cv2.Rodrigues(relative)[0])) < 0.1
    np.testing.assert_allclose(floor.corners_world(spec), corners, atol=1e-12)
    with pytest.raises(CalibrationFailed, match="not found in the image of camera\\(s\\) \\['cam03'\\]"):
        floor_extrinsics(intrinsics, [views[0], views[1], None, views[3]], spec)


@pytest.mark.realdata
def test_pose2sim_checkerboard_intrinsics_agree_with_qualisys(shared_data):
    """Tolerance: focal length within 2 %, principal point within 5 % of the image width (cx) / height
    (cy)."""
    from anatomocap.io.calibration_inputs import camera_media, iter_frames
    from anatomocap.io.calibration_toml import read_calibration_toml

    folder = shared_data / "video/pose2sim-demo/calibration"
    qualisys = read_calibration_toml(folder / "Calib_qualisys.toml")
    spec = BoardSpec.checkerboard((4, 7), 0.060)
    media = camera_media(folder / "intrinsics")
    assert len(media) == 4
    for source, reference in zip(media.values(), qualisys, strict=True):
        frames = list(iter_frames(source))
        height, width = frames[0].shape
        assert (width, height) == reference.size_px == (1088, 1920)  # portrait, as the Qualisys calibration
        views = [detect_board(f, spec) for f in frames]
        fit = calibrate_intrinsics(views, spec, (width, height), reference.name)
        k, q = fit.matrix, reference.matrix
        assert len(fit.used_views) >= 5 and fit.rms_px < 0.5
        assert abs(k[0, 0] / q[0, 0] - 1) < 0.02 and abs(k[1, 1] / q[1, 1] - 1) < 0.02
        assert abs(k[0, 2] - q[0, 2]) < 0.05 * width and abs(k[1, 2] - q[1, 2]) < 0.05 * height
