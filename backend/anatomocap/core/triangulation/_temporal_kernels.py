"""Compiled kernels of the temporal model (numba; a call runs on one thread, without the GIL); see
``temporal.py``.

Layout as in ``_kernels.py``: ``centers`` (C, 3), ``directions`` (C, F, K, 3), ``weights`` (C, F, K), float64;
a ray is used when its direction is finite and non-zero and its weight is > 0.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from anatomocap.core.triangulation.weighted import RELATIVE_DETERMINANT_MIN


@njit(cache=True, error_model="numpy", nogil=True)
def gated_triangulation(centers, directions, weights, predicted, gate_rad, out_points, out_mask, out_count):
    """Eq. 2 with the rays of each frame and marker whose angle from the predicted point is below the gate.

    Args:
        predicted: (F, K, 3) metres, NaN where there is no prediction (no estimate then).
        gate_rad: a ray is an inlier when (perpendicular distance of the prediction) / (its range) < this.
        out_points (F, K, 3), out_mask (F, K) uint32, out_count (F, K) int32: written where at least two
            inliers give a non-singular system; left untouched elsewhere. Ray weight: confidence² / range².
    """
    n_cameras = centers.shape[0]
    n_frames, n_markers = predicted.shape[0], predicted.shape[1]
    for f in range(n_frames):
        for k in range(n_markers):
            px = predicted[f, k, 0]
            py = predicted[f, k, 1]
            pz = predicted[f, k, 2]
            if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)):
                continue
            a = b = c = d = e = g = r0 = r1 = r2 = 0.0
            mask = 0
            count = 0
            for cam in range(n_cameras):
                w = weights[cam, f, k]
                ux = directions[cam, f, k, 0]
                uy = directions[cam, f, k, 1]
                uz = directions[cam, f, k, 2]
                if not (w > 0.0) or not (math.isfinite(ux) and math.isfinite(uy) and math.isfinite(uz)):
                    continue
                norm = math.sqrt(ux * ux + uy * uy + uz * uz)
                if not (norm > 0.0):
                    continue
                ux /= norm
                uy /= norm
                uz /= norm
                cx = centers[cam, 0]
                cy = centers[cam, 1]
                cz = centers[cam, 2]
                vx = px - cx
                vy = py - cy
                vz = pz - cz
                t = vx * ux + vy * uy + vz * uz
                qx = vx - t * ux
                qy = vy - t * uy
                qz = vz - t * uz
                range2 = vx * vx + vy * vy + vz * vz
                if not (range2 > 0.0) or qx * qx + qy * qy + qz * qz >= gate_rad * gate_rad * range2:
                    continue
                wr = w * w / range2
                along = ux * cx + uy * cy + uz * cz
                a += wr * (1.0 - ux * ux)
                b -= wr * ux * uy
                c -= wr * ux * uz
                d += wr * (1.0 - uy * uy)
                e -= wr * uy * uz
                g += wr * (1.0 - uz * uz)
                r0 += wr * (cx - ux * along)
                r1 += wr * (cy - uy * along)
                r2 += wr * (cz - uz * along)
                mask |= 1 << cam
                count += 1
            if count < 2:
                continue
            c00 = d * g - e * e
            c01 = c * e - b * g
            c02 = b * e - c * d
            det = a * c00 + b * c01 + c * c02
            scale = (a + d + g) / 3.0
            if not (det > RELATIVE_DETERMINANT_MIN * scale * scale * scale) or not math.isfinite(det):
                continue
            c11 = a * g - c * c
            c12 = b * c - a * e
            c22 = a * d - b * b
            out_points[f, k, 0] = (c00 * r0 + c01 * r1 + c02 * r2) / det
            out_points[f, k, 1] = (c01 * r0 + c11 * r1 + c12 * r2) / det
            out_points[f, k, 2] = (c02 * r0 + c12 * r1 + c22 * r2) / det
            out_mask[f, k] = mask
            out_count[f, k] = count


@njit(cache=True, error_model="numpy", nogil=True)
def max_ray_distance(centers, directions, points, camera_mask, out):
    """(F, K) largest perpendicular distance from each point to the rays of its camera mask, metres.

    ``out`` is written where the point is finite and the mask is not empty; left untouched elsewhere.
    """
    n_cameras = centers.shape[0]
    for f in range(points.shape[0]):
        for k in range(points.shape[1]):
            mask = camera_mask[f, k]
            px = points[f, k, 0]
            py = points[f, k, 1]
            pz = points[f, k, 2]
            if mask == 0 or not (math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)):
                continue
            worst = 0.0
            for cam in range(n_cameras):
                if not (mask >> cam) & 1:
                    continue
                ux = directions[cam, f, k, 0]
                uy = directions[cam, f, k, 1]
                uz = directions[cam, f, k, 2]
                norm = math.sqrt(ux * ux + uy * uy + uz * uz)
                ux /= norm
                uy /= norm
                uz /= norm
                vx = px - centers[cam, 0]
                vy = py - centers[cam, 1]
                vz = pz - centers[cam, 2]
                t = vx * ux + vy * uy + vz * uz
                qx = vx - t * ux
                qy = vy - t * uy
                qz = vz - t * uz
                d2 = qx * qx + qy * qy + qz * qz
                if d2 > worst:
                    worst = d2
            out[f, k] = math.sqrt(worst)


@njit(cache=True, error_model="numpy")
def solve_banded_spd(band, rhs, lower, out):
    """Solve ``A x = rhs`` for a symmetric positive definite A of half-bandwidth 3 by Cholesky (A = L Lᵀ).

    Args:
        band: (4, n) A in LAPACK's upper form: ``band[3 + i - j, j] = A[i, j]`` for i ≤ j ≤ i + 3
            (``scipy.linalg.solveh_banded``'s layout).
        rhs: (n, m) right-hand sides.
        lower: (n + 3, 4) work array: row i + 3 holds ``L[i, i - q]`` in column q (three rows of padding).
        out: (n, m) the solutions.

    Returns:
        False (``out`` not meaningful) when A is not positive definite.
    """
    n = band.shape[1]
    for q in range(4):
        for i in range(3):
            lower[i, q] = 1.0 if q == 0 else 0.0
    for i in range(n):
        r = i + 3
        a3 = band[0, i] if i >= 3 else 0.0
        a2 = band[1, i] if i >= 2 else 0.0
        a1 = band[2, i] if i >= 1 else 0.0
        l3 = a3 / lower[r - 3, 0]
        l2 = (a2 - l3 * lower[r - 2, 1]) / lower[r - 2, 0]
        l1 = (a1 - l3 * lower[r - 1, 2] - l2 * lower[r - 1, 1]) / lower[r - 1, 0]
        pivot = band[3, i] - l3 * l3 - l2 * l2 - l1 * l1
        if not (pivot > 0.0):
            return False
        lower[r, 0] = math.sqrt(pivot)
        lower[r, 1] = l1
        lower[r, 2] = l2
        lower[r, 3] = l3
    m = rhs.shape[1]
    for col in range(m):
        z1 = z2 = z3 = 0.0
        for i in range(n):
            r = i + 3
            z = (rhs[i, col] - lower[r, 1] * z1 - lower[r, 2] * z2 - lower[r, 3] * z3) / lower[r, 0]
            out[i, col] = z
            z3 = z2
            z2 = z1
            z1 = z
        x1 = x2 = x3 = 0.0
        for i in range(n - 1, -1, -1):
            r = i + 3
            value = out[i, col]
            if i + 1 < n:
                value -= lower[r + 1, 1] * x1
            if i + 2 < n:
                value -= lower[r + 2, 2] * x2
            if i + 3 < n:
                value -= lower[r + 3, 3] * x3
            x = value / lower[r, 0]
            out[i, col] = x
            x3 = x2
            x2 = x1
            x1 = x
    return True


@njit(cache=True, error_model="numpy", nogil=True)
def robust_smooth_kernel(y, known, penalty, huber_m, iterations, out):
    """Huber-reweighted Whittaker smoothing: ``(W + λ DᵀD) x = W y``, W from the residuals of the last pass.

    Args:
        y: (n, 3) samples (any value where not known); known: (n,) bool.
        penalty: (4, n) λ DᵀD in upper banded form (third differences: half-bandwidth 3).
        out: (n, 3) the smoothed samples.

    Returns:
        False when a system was not positive definite (too few known samples).
    """
    n = y.shape[0]
    p = penalty.shape[0] - 1
    band = np.empty_like(penalty)
    lower = np.empty((n + 3, 4))
    rhs = np.empty((n, 3))
    weights = np.empty(n)
    for i in range(n):
        weights[i] = 1.0 if known[i] else 0.0
    for _ in range(iterations):
        band[:, :] = penalty
        for i in range(n):
            band[p, i] += weights[i]
            for axis in range(3):
                rhs[i, axis] = weights[i] * y[i, axis] if known[i] else 0.0
        if not solve_banded_spd(band, rhs, lower, out):
            return False
        for i in range(n):
            if known[i]:
                dx = y[i, 0] - out[i, 0]
                dy = y[i, 1] - out[i, 1]
                dz = y[i, 2] - out[i, 2]
                residual = math.sqrt(dx * dx + dy * dy + dz * dz)
                weights[i] = 1.0 if residual <= huber_m else huber_m / residual
    return True
