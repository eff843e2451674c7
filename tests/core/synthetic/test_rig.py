import cv2
import numpy as np
import pytest

from anatomocap.core.errors import InvalidConfig, InvalidTrajectories
from anatomocap.core.synthetic.rig import fit_ring_rig, inside_image, look_at_rotation, ring_rig


def test_ring_rig_places_cameras_evenly_at_height_facing_the_target():
    target = np.array([0.5, -0.2, 0.9])
    rig = ring_rig(8, radius_m=5.0, target_world=target)
    centres = rig.centers_world
    assert rig.names == tuple(f"cam{i:02d}" for i in range(1, 9))
    np.testing.assert_allclose(centres[:, 2], 1.7, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(centres[:, :2] - target[:2], axis=1), 5.0, atol=1e-12)
    angles = np.unwrap(np.arctan2(centres[:, 1] - target[1], centres[:, 0] - target[0]))
    np.testing.assert_allclose(np.diff(angles), 2 * np.pi / 8, atol=1e-12)
    for camera in rig:
        # OpenCV's own projection of the target lands on the principal point ((w - 1)/2, (h - 1)/2).
        pixel = cv2.projectPoints(target.reshape(1, 1, 3), camera.rotation, camera.translation, camera.matrix,
                                  camera.distortion)[0].reshape(2)
        np.testing.assert_allclose(pixel, [959.5, 599.5], atol=1e-9)
        # Image rows are level: a vertical line through the target stays on the image's middle column,
        # and up in the world is up in the image.
        above, below = camera.project(np.array([target + [0, 0, 0.5], target - [0, 0, 0.5]]))
        assert above[0] == pytest.approx(959.5, abs=1e-9) and below[0] == pytest.approx(959.5, abs=1e-9)
        assert above[1] < 599.5 < below[1]
        assert camera.matrix[0, 0] == camera.matrix[1, 1] == 1500.0


def test_look_at_rotation_is_a_proper_rotation_with_optical_axis_on_the_target():
    centre, target = np.array([3.0, 4.0, 1.7]), np.array([0.0, 0.0, 1.0])
    rotation = look_at_rotation(centre, target)
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    np.testing.assert_allclose(rotation[2], (target - centre) / np.linalg.norm(target - centre), atol=1e-12)
    assert rotation[0, 2] == pytest.approx(0.0, abs=1e-12)  # x axis horizontal
    with pytest.raises(InvalidConfig):
        look_at_rotation(target, target)
    with pytest.raises(InvalidConfig):
        look_at_rotation(np.array([0.0, 0.0, 5.0]), target)


def test_ring_rig_distortion_and_names_and_invalid_input():
    rig = ring_rig(3, 4.0, names=["a", "b", "c"], distortion=(-0.1, 0.01, 0.0, 0.0, 0.0))
    assert rig.names == ("a", "b", "c")
    np.testing.assert_allclose(rig["a"].distortion, [-0.1, 0.01, 0, 0, 0])
    with pytest.raises(InvalidConfig):
        ring_rig(1)
    with pytest.raises(InvalidConfig):
        ring_rig(4, radius_m=0.0)
    with pytest.raises(InvalidConfig):
        ring_rig(4, names=["a", "b"])


def test_inside_image_respects_margin_and_the_back_of_the_camera():
    rig = ring_rig(2, 5.0, target_world=(0, 0, 1.0))
    camera_0 = rig.cameras[0]
    behind = camera_0.center_world + (camera_0.center_world - np.array([0, 0, 1.0]))
    inside = inside_image(rig, np.array([[0.0, 0.0, 1.0], behind, [np.nan] * 3]), margin_px=10)
    np.testing.assert_array_equal(inside, [[True, False, False], [True, True, False]])
    # The target projects to the image centre, 599.5 px from the top and bottom edges.
    assert inside_image(rig, np.array([0.0, 0.0, 1.0]), margin_px=599).all()
    assert not inside_image(rig, np.array([0.0, 0.0, 1.0]), margin_px=600).any()


def test_fit_ring_rig_is_the_smallest_ring_that_keeps_a_walk_in_view():
    rng = np.random.default_rng(2)
    # A crude walker: 40 points spread over a 0.5 x 0.4 x 1.7 m box travelling 4 m along +X.
    body = rng.uniform([-0.25, -0.2, 0.0], [0.25, 0.2, 1.7], size=(40, 3))
    path = np.linspace(-1.0, 3.0, 100)[:, None, None] * np.array([1.0, 0.0, 0.0])
    points = path + body
    rig = fit_ring_rig(points, margin_px=40)
    assert inside_image(rig, points, margin_px=40).all()
    centres = rig.centers_world
    target = 0.5 * (points.reshape(-1, 3).min(0) + points.reshape(-1, 3).max(0))
    centre_xy = target[:2]
    radius = np.linalg.norm(centres[0, :2] - centre_xy)
    np.testing.assert_allclose(np.linalg.norm(centres[:, :2] - centre_xy, axis=1), radius, atol=1e-9)
    # No camera stands on the walking line (X): camera 1 is half a spacing off it.
    angle = np.arctan2(centres[0, 1] - centre_xy[1], centres[0, 0] - centre_xy[0])
    assert angle == pytest.approx(np.pi / 8)
    for camera in rig:  # every camera looks at the middle of the motion's bounding box
        np.testing.assert_allclose(camera.project(target[None]), [[959.5, 599.5]], atol=1e-6)
    smaller = ring_rig(8, radius - 0.03, target_world=target, phase_rad=np.pi / 8)
    assert not inside_image(smaller, points, margin_px=40).all()


def test_fit_ring_rig_rejects_empty_and_unreachable_motions():
    with pytest.raises(InvalidTrajectories):
        fit_ring_rig(np.full((3, 2, 3), np.nan))
    # A point 30 m above the floor cannot be seen from 1.7 m with a 22° half field of view within 5 m.
    with pytest.raises(InvalidConfig):
        fit_ring_rig(np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 30.0]]]), max_radius_m=5.0)
