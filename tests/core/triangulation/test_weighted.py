"""Weighted ray-distance triangulation (paper eq. 2) against hand calculations, OpenCV and scipy."""

import cv2
import numpy as np
import pytest
from scipy.optimize import minimize

from anatomocap.core.triangulation import RELATIVE_DETERMINANT_MIN, triangulate_rays


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def test_two_skew_rays_by_hand():
    # Ray 1 is the x axis; ray 2 the line x = 1, z = 1 along y. The common perpendicular joins (1, 0, 0) and
    # (1, 0, 1); minimising 3 z² + 1 (1 - z)² puts P at z = 1/4, 1/4 from ray 1 and 3/4 from ray 2.
    centers = np.array([[-2.0, 0.0, 0.0], [1.0, -5.0, 1.0]])
    directions = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    point, distance = triangulate_rays(centers, directions, np.array([3.0, 1.0]))
    np.testing.assert_allclose(point, [1.0, 0.0, 0.25], atol=1e-12)
    assert distance == pytest.approx(0.75, abs=1e-12)
    # equal weights: the midpoint, and a weight scale changes nothing
    point, distance = triangulate_rays(centers, directions, np.array([0.2, 0.2]))
    np.testing.assert_allclose(point, [1.0, 0.0, 0.5], atol=1e-12)
    assert distance == pytest.approx(0.5, abs=1e-12)


def test_matches_cv2_triangulate_points_for_two_noise_free_cameras():
    rng = np.random.default_rng(3)
    matrix = np.array([[1500.0, 0, 960], [0, 1500.0, 600], [0, 0, 1]])
    poses = [(np.array([0.1, -0.4, 0.05]), np.array([0.2, -0.1, 4.0])),
             (np.array([-0.2, 0.5, -0.1]), np.array([-0.3, 0.2, 3.5]))]
    points = rng.uniform(-0.8, 0.8, (20, 3))
    projections, pixels, centers, directions = [], [], [], []
    for rvec, tvec in poses:
        rotation = cv2.Rodrigues(rvec)[0]
        projections.append(matrix @ np.hstack([rotation, tvec[:, None]]))
        image = cv2.projectPoints(points, rvec, tvec, matrix, None)[0].reshape(-1, 2)
        pixels.append(image)
        normalised = cv2.undistortPoints(image.reshape(-1, 1, 2), matrix, None).reshape(-1, 2)
        directions.append(unit(np.hstack([normalised, np.ones((len(points), 1))]) @ rotation))  # rows: Rᵀ v
        centers.append(-rotation.T @ tvec)
    homogeneous = cv2.triangulatePoints(projections[0], projections[1], pixels[0].T, pixels[1].T)
    expected = (homogeneous[:3] / homogeneous[3]).T
    ours, distance = triangulate_rays(np.stack(centers), np.stack(directions, axis=1), np.ones((20, 2)))
    np.testing.assert_allclose(expected, points, atol=1e-6)
    np.testing.assert_allclose(ours, expected, atol=1e-6)
    assert np.all(distance < 1e-8)


def test_minimises_the_weighted_sum_of_squared_ray_distances():
    rng = np.random.default_rng(11)
    centers = rng.uniform(-4, 4, (5, 3))
    target = rng.normal(0, 0.2, 3)
    directions = unit(target + rng.normal(0, 0.05, (5, 3)) - centers)
    weights = rng.uniform(0.1, 1.0, 5)

    def cost(p):
        offset = p - centers
        residual = offset - directions * np.sum(offset * directions, axis=1, keepdims=True)
        return np.sum(weights * np.sum(residual**2, axis=1))

    best = minimize(cost, np.zeros(3), method="BFGS", options={"gtol": 1e-12}).x
    point, distance = triangulate_rays(centers, directions, weights)
    np.testing.assert_allclose(point, best, atol=1e-6)
    offset = point - centers
    residual = offset - directions * np.sum(offset * directions, axis=1, keepdims=True)
    assert distance == pytest.approx(np.linalg.norm(residual, axis=1).max(), rel=1e-12)


def test_ignored_rays_and_batches():
    rng = np.random.default_rng(5)
    centers = rng.uniform(-4, 4, (4, 3))
    directions = unit(rng.normal(0, 0.1, (6, 4, 3)) - centers)
    weights = rng.uniform(0.2, 1, (6, 4))
    points, distances = triangulate_rays(centers, directions, weights)       # centres broadcast
    for i in range(6):
        p, d = triangulate_rays(centers, directions[i], weights[i])
        np.testing.assert_allclose(points[i], p, rtol=1e-12)
        assert distances[i] == pytest.approx(d, rel=1e-12)
    # a NaN direction and a zero weight (on a wild ray) drop their rays: the same as the other two alone
    wild = directions[0].copy()
    wild[1] = np.nan
    wild[2] = unit([1.0, 2.0, 3.0])
    w = weights[0].copy()
    w[2] = 0.0
    p, d = triangulate_rays(centers, wild, w)
    p_two, d_two = triangulate_rays(centers[[0, 3]], directions[0][[0, 3]], weights[0][[0, 3]])
    assert np.isfinite(p_two).all()
    np.testing.assert_allclose(p, p_two, rtol=1e-12)
    assert d == pytest.approx(d_two, rel=1e-12)
    # a NaN weight drops ray 3 too: one ray left, no point
    w[3] = np.nan
    p, d = triangulate_rays(centers, wild, w)
    assert np.isnan(p).all() and np.isnan(d)


def test_parallel_and_near_parallel_rays_give_nan_not_an_exception():
    centers = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    for second in ([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]):                       # parallel, anti-parallel
        point, distance = triangulate_rays(centers, np.array([[1.0, 0.0, 0.0], second]), np.ones(2))
        assert np.isnan(point).all() and np.isnan(distance)
    # the threshold: 2 rays at angle θ have det/(trace/3)³ = (27/32) sin²θ
    limit = np.arcsin(np.sqrt(RELATIVE_DETERMINANT_MIN * 32 / 27))
    for angle, finite in ((3 * limit, True), (limit / 3, False)):
        directions = np.array([[1.0, 0.0, 0.0], [np.cos(angle), np.sin(angle), 0.0]])
        point, _ = triangulate_rays(centers, directions, np.ones(2))
        assert np.isfinite(point).all() == finite
    # rays meeting at (2, 0, 0) at a small but usable angle still triangulate correctly
    directions = unit(np.array([2.0, 0.0, 0.0]) - centers)
    point, distance = triangulate_rays(centers, directions, np.ones(2))
    np.testing.assert_allclose(point, [2.0, 0.0, 0.0], atol=1e-12)


def test_rejects_negative_weights_and_bad_shapes():
    centers = np.zeros((2, 3))
    with pytest.raises(ValueError, match="weights"):
        triangulate_rays(centers, np.eye(3)[:2], np.array([1.0, -0.5]))
    with pytest.raises(ValueError):
        triangulate_rays(centers, np.eye(3)[:2, :2], np.ones(2))
