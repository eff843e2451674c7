"""Moving-board bundle adjustment: round trip on a simulated ring rig, and the typed errors."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from anatomocap.core.calibration.board import BoardSpec
from anatomocap.core.calibration.bundle import BundleConfig, bundle_adjust_board
from anatomocap.core.calibration.synthetic import simulate_board_views
from anatomocap.core.camera import Camera
from anatomocap.core.errors import CalibrationFailed
from anatomocap.core.synthetic.rig import ring_rig

SPEC = BoardSpec.checkerboard((5, 8), 0.08)


@pytest.fixture(scope="module")
def scene():
    rig = ring_rig(4, 3.0, 1.7, (1920, 1200), 1500.0, distortion=(-0.1, 0.02, 0.0, 0.0, 0.0))
    views, poses = simulate_board_views(rig, SPEC, np.random.default_rng(0), n_views=60, noise_px=0.2)
    return rig, views, poses


def at_origin(rig, focal_scale=1.0):
    """The cameras' intrinsics (focal lengths scaled) with the identity pose."""
    cameras = []
    for c in rig:
        matrix = c.matrix.copy()
        matrix[[0, 1], [0, 1]] *= focal_scale
        cameras.append(Camera(c.name, c.size_px, matrix, c.distortion, np.zeros(3), np.zeros(3)))
    return cameras


def in_board_frame(camera, pose):
    """The true camera's centre and rotation in the frame of the board at ``pose`` (world_from_board)."""
    rotation, t = pose
    cam_from_board = camera.cam_from_world_rotation @ rotation
    centre = rotation.T @ (camera.center_world - t)
    return centre, cam_from_board


def test_round_trip_recovers_the_rig_in_the_world_boards_frame(scene):
    rig, views, poses = scene
    bundle = bundle_adjust_board(at_origin(rig), views, SPEC)
    seen = [sum(v is not None for v in row) for row in views]
    assert min(seen) >= 10
    assert bundle.world_view == int(np.argmax([sum(row[v] is not None for row in views) for v in range(60)]))
    for truth, found in zip(rig, bundle.rig, strict=True):
        centre, rotation = in_board_frame(truth, poses[bundle.world_view])
        assert np.linalg.norm(found.center_world - centre) < 0.01  # 1 cm (the world is one noisy board)
        error = np.linalg.norm(cv2.Rodrigues(found.cam_from_world_rotation @ rotation.T)[0])
        assert np.degrees(error) < 0.2
        assert 0.22 < bundle.rms_px[truth.name] < 0.35  # 0.2 px per coordinate: 0.28 px RMS
    # Relative geometry does not depend on the gauge: distances between camera centres.
    true_distance = np.linalg.norm(rig.cameras[0].center_world - rig.cameras[2].center_world)
    found_distance = np.linalg.norm(bundle.rig.cameras[0].center_world - bundle.rig.cameras[2].center_world)
    assert found_distance == pytest.approx(true_distance, abs=0.005)
    assert bundle.corners_world(SPEC).shape == (len(bundle.world_from_board) * SPEC.n_corners, 3)


def test_wrong_intrinsics_show_in_the_rms_and_can_be_refused(scene):
    rig, views, _ = scene
    wrong = bundle_adjust_board(at_origin(rig, 1.03), views, SPEC)  # focal lengths 3 % too long
    assert min(wrong.rms_px.values()) > 0.35
    with pytest.raises(CalibrationFailed, match="reprojection RMS") as info:
        bundle_adjust_board(at_origin(rig, 1.03), views, SPEC, BundleConfig(max_rms_px=0.35))
    assert set(info.value.fields["rms_px"]) == set(rig.names)


def test_cameras_without_a_shared_view_or_frames_are_named(scene):
    rig, views, _ = scene
    with pytest.raises(CalibrationFailed, match="different numbers of frames.*'cam02': 59"):
        bundle_adjust_board(at_origin(rig), [views[0], views[1][:59], views[2], views[3]], SPEC)
    blind = [list(row) for row in views]
    blind[3] = [None] * 60
    with pytest.raises(CalibrationFailed, match="\\['cam04'\\] never found the board"):
        bundle_adjust_board(at_origin(rig), blind, SPEC)
    # cam04 sees the board only in frames no other camera sees.
    alone = [list(row) for row in views]
    for v in range(60):
        if alone[3][v] is not None:
            for c in range(3):
                alone[c][v] = None
        elif any(alone[c][v] is not None for c in range(3)):
            alone[3][v] = None
    assert any(v is not None for v in alone[3])
    with pytest.raises(CalibrationFailed, match="\\['cam04'\\] share no board frame"):
        bundle_adjust_board(at_origin(rig), alone, SPEC)
