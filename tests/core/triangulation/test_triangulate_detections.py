"""triangulate_detections: from a calibrated rig and 2D detections to 3D points (round trips)."""

import cv2
import numpy as np
import pytest

from anatomocap.core.camera import Camera, Rig
from anatomocap.core.detections import Detections
from anatomocap.core.errors import InvalidConfig, InvalidDetections
from anatomocap.core.triangulation import triangulate_detections
from anatomocap.io.calibration_toml import read_calibration_toml

POSE2SIM_CALIB = "video/pose2sim-demo/calibration/Calib_qualisys.toml"


def look_at(name, center, target=(0.0, 0.0, 1.0)):
    center = np.asarray(center, dtype=float)
    forward = np.asarray(target) - center
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    rotation = np.stack([right, np.cross(forward, right), forward])
    return Camera(name, (1920, 1200), [[1500, 0, 959.5], [0, 1500, 599.5], [0, 0, 1]], [-0.1, 0.02, 0, 0, 0],
                  cv2.Rodrigues(rotation)[0].ravel(), -rotation @ center)


def synthetic_rig():
    angles = np.deg2rad([0, 80, 170, 260])
    return Rig(tuple(look_at(f"cam{i}", [4 * np.cos(a), 4 * np.sin(a), 1.7]) for i, a in enumerate(angles)))


def detections_of(rig, points, rng, camera_order=None):
    """Noise-free detections of ``points`` (F, K, 3), confidence in [0.5, 1], NaN where outside the image."""
    order = list(camera_order or rig.names)
    keypoints = np.empty((len(order), *points.shape[:2], 3), dtype=np.float32)
    for c, name in enumerate(order):
        camera = rig[name]
        pixels = camera.project(points.reshape(-1, 3)).reshape(*points.shape[:2], 2)
        inside = ((pixels >= 0) & (pixels <= np.array(camera.size_px) - 1)).all(axis=-1)
        pixels[~inside] = np.nan
        keypoints[c, ..., :2] = pixels
        keypoints[c, ..., 2] = rng.uniform(0.5, 1.0, points.shape[:2])
    names = tuple(f"m{k}" for k in range(points.shape[1]))
    return Detections(keypoints, tuple(order), names, 50.0)


@pytest.mark.parametrize("method", ["strategic", "weighted"])
def test_round_trip_through_a_synthetic_rig(method):
    rng = np.random.default_rng(0)
    rig = synthetic_rig()
    points = rng.uniform(-0.5, 0.5, (20, 5, 3)) + [0, 0, 1]
    detections = detections_of(rig, points, rng, camera_order=["cam2", "cam0", "cam3", "cam1"])
    result = triangulate_detections(rig, detections, method)
    np.testing.assert_allclose(result.points_world, points, atol=2e-5)
    assert result.method == method
    if method == "weighted":
        assert (result.camera_mask == 0b1111).all() and (result.ray_count == 4).all()


def test_camera_bits_follow_the_rig_when_a_camera_has_no_detections():
    rng = np.random.default_rng(1)
    rig = synthetic_rig()
    points = rng.uniform(-0.5, 0.5, (6, 3, 3)) + [0, 0, 1]
    detections = detections_of(rig, points, rng, camera_order=["cam3", "cam0", "cam2"])
    result = triangulate_detections(rig, detections, "weighted")
    assert (result.camera_mask == 0b1101).all()
    np.testing.assert_allclose(result.points_world, points, atol=2e-5)
    # an undetected keypoint (NaN x/y) is ignored whatever its confidence
    keypoints = detections.keypoints.copy()
    keypoints[2, 0, 0, :2] = np.nan
    missing = Detections(keypoints, detections.camera_names, detections.keypoint_names, 50.0)
    again = triangulate_detections(rig, missing, "weighted")
    assert again.camera_mask[0, 0] == 0b1001 and again.ray_count[0, 0] == 2


def test_detections_in_the_rigs_order_are_not_copied_others_are_reordered():
    rng = np.random.default_rng(3)
    rig = synthetic_rig()
    points = rng.uniform(-0.5, 0.5, (3, 2, 3)) + [0, 0, 1]
    ordered = detections_of(rig, points, rng)
    assert ordered.for_rig(rig) is ordered                                  # validated once, immutable
    shuffled = detections_of(rig, points, rng, camera_order=["cam2", "cam0", "cam3", "cam1"])
    again = shuffled.for_rig(rig)
    assert again.camera_names == rig.names
    np.testing.assert_array_equal(again.keypoints[0], shuffled.keypoints[1])   # cam0


def test_unknown_method_and_foreign_cameras_are_typed_errors():
    rng = np.random.default_rng(2)
    rig = synthetic_rig()
    detections = detections_of(rig, np.zeros((2, 1, 3)) + [0, 0, 1], rng)
    with pytest.raises(InvalidConfig) as caught:
        triangulate_detections(rig, detections, "dlt")
    assert caught.value.fields["field"] == "method"
    with pytest.raises(InvalidDetections):
        triangulate_detections(rig.subset(["cam0", "cam1"]), detections)


def test_round_trip_through_the_real_pose2sim_calibration(shared_data):
    rig = read_calibration_toml(shared_data / POSE2SIM_CALIB)
    rng = np.random.default_rng(3)
    points = rng.uniform([-0.4, -0.4, 0.2], [0.4, 0.4, 1.6], (30, 4, 3))
    detections = detections_of(rig, points, rng)
    seen = np.isfinite(detections.keypoints[..., 0]).sum(axis=0)
    assert (seen >= 2).all()
    for method in ("strategic", "weighted"):
        result = triangulate_detections(rig, detections, method)
        np.testing.assert_allclose(result.points_world, points, atol=1e-4)
