"""Compiled kernels of the fast triangulation paths (numba; a call runs on one thread, without the GIL, so
that threads can triangulate markers side by side).

Layout of the inputs: ``centers`` (C, 3), ``directions`` (C, F, K, 3), ``weights`` (C, F, K), all float64.
A ray is used when its direction is finite and non-zero and its weight is > 0.

Per marker and frame, the strategic kernel
1. gathers the n used rays and their eq. 2 terms ``w Q`` (6 entries of a symmetric 3×3) and ``w Q C`` (3),
2. builds the sums of every subset by doubling, one ray at a time: ray b extends every subset of the rays
   before it, ``S[m + 2^b] = S[m] + term[b]`` for m < 2^b (from ``S[0] = 0``), in a (9, 2^n) layout so that
   each step is a loop over a contiguous slice that the compiler vectorises; the pair bounds (below) of every
   subset are built the same way,
3. walks the subsets in the canonical order (more rays first, then ascending bitmask), one ray count (level)
   at a time, and drops a subset whose maxRayDistance (the largest of its rays' distances) exceeds
   ``min(acceptance limit, best maxRayDistance of every larger subset)``. This applies the acceptance limit
   and the elimination rule of ALGORITHMS.md §3 at once (a subset beaten by a larger one is beaten by the
   best of them). A subset is skipped without solving when half the distance between two of its rays (taken
   as lines) already exceeds that threshold: no point can be nearer than that to both, so its maxRayDistance
   would too. The threshold changes only between levels, so each level first lists its subsets within the
   bound (without branches), then solves the listed ones side by side and takes their distances in loops
   over the listed subsets, which the compiler vectorises,
4. runs one Viterbi step against the previous frame's survivors (previous survivors outside, current ones
   inside: every current minimum is updated in place, again a vectorised loop) and appends the survivors'
   bitmasks and back-pointers to the marker's run store. At the end of a chunk of frames, the frames that no
   later frame can change (where the best paths to all current survivors have merged) are written and
   dropped from the store; at the end of a run the rest is backtracked from its cheapest survivor. Written
   points are re-triangulated from their bitmask, summing in the order of the subset sums (ascending
   camera), hence the same bits.
Ties go to the first candidate in canonical order, as in ``reference.py``. The small helpers are inlined
(numba ``inline="always"``) into the kernels.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from anatomocap.core.triangulation.weighted import RELATIVE_DETERMINANT_MIN


@njit(cache=True, error_model="numpy", inline="always")
def _ray_terms(centers, directions, weights, c, f, k, terms, rays, row):
    """Write ray (c, f, k)'s eq. 2 terms in ``terms[row]`` and (C, U) in ``rays[row]``; False if unused."""
    w = weights[c, f, k]
    ux = directions[c, f, k, 0]
    uy = directions[c, f, k, 1]
    uz = directions[c, f, k, 2]
    if not (w > 0.0) or not (math.isfinite(ux) and math.isfinite(uy) and math.isfinite(uz)):
        return False
    norm = math.sqrt(ux * ux + uy * uy + uz * uz)
    if not (norm > 0.0):
        return False
    ux /= norm
    uy /= norm
    uz /= norm
    cx = centers[c, 0]
    cy = centers[c, 1]
    cz = centers[c, 2]
    along = ux * cx + uy * cy + uz * cz
    terms[row, 0] = w * (1.0 - ux * ux)
    terms[row, 1] = -w * (ux * uy)
    terms[row, 2] = -w * (ux * uz)
    terms[row, 3] = w * (1.0 - uy * uy)
    terms[row, 4] = -w * (uy * uz)
    terms[row, 5] = w * (1.0 - uz * uz)
    terms[row, 6] = w * (cx - ux * along)
    terms[row, 7] = w * (cy - uy * along)
    terms[row, 8] = w * (cz - uz * along)
    rays[row, 0] = cx
    rays[row, 1] = cy
    rays[row, 2] = cz
    rays[row, 3] = ux
    rays[row, 4] = uy
    rays[row, 5] = uz
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _solve_parts(a, b, c, d, e, f, r0, r1, r2):
    """Closed-form solve of the symmetric system ``[[a b c] [b d e] [c e f]] x = r``, without branches.

    Returns ``(ok, x0, x1, x2)``; ok False when singular (then x is meaningless).
    """
    c00 = d * f - e * e
    c01 = c * e - b * f
    c02 = b * e - c * d
    det = a * c00 + b * c01 + c * c02
    scale = (a + d + f) / 3.0
    ok = (det > RELATIVE_DETERMINANT_MIN * scale * scale * scale) & math.isfinite(det)
    c11 = a * f - c * c
    c12 = b * c - a * e
    c22 = a * d - b * b
    return (ok, (c00 * r0 + c01 * r1 + c02 * r2) / det, (c01 * r0 + c11 * r1 + c12 * r2) / det,
            (c02 * r0 + c12 * r1 + c22 * r2) / det)


@njit(cache=True, error_model="numpy", inline="always")
def _solve(s):
    """Closed-form solve of the symmetric system held in ``s`` (9,); ok False when singular."""
    ok, x0, x1, x2 = _solve_parts(s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8])
    if not ok:
        return False, 0.0, 0.0, 0.0
    return True, x0, x1, x2


@njit(cache=True, error_model="numpy", inline="always")
def _ray_distance2(rays, i, px, py, pz):
    """Squared perpendicular distance from P to ray ``rays[i]`` (C, U)."""
    vx = px - rays[i, 0]
    vy = py - rays[i, 1]
    vz = pz - rays[i, 2]
    t = vx * rays[i, 3] + vy * rays[i, 4] + vz * rays[i, 5]
    rx = vx - t * rays[i, 3]
    ry = vy - t * rays[i, 4]
    rz = vz - t * rays[i, 5]
    return rx * rx + ry * ry + rz * rz


@njit(cache=True, error_model="numpy", inline="always")
def _pair_bound2(rays, i, j):
    """A lower bound of the squared maxRayDistance of any ray set holding rays i and j.

    Whatever the point, one of two lines is at least half their distance from it. The bound is lowered by
    a margin far above its rounding error so that a set it rejects is certainly beyond the threshold; rays
    within 1e-3 rad of parallel get no bound (0).
    """
    nx = rays[i, 4] * rays[j, 5] - rays[i, 5] * rays[j, 4]
    ny = rays[i, 5] * rays[j, 3] - rays[i, 3] * rays[j, 5]
    nz = rays[i, 3] * rays[j, 4] - rays[i, 4] * rays[j, 3]
    norm2 = nx * nx + ny * ny + nz * nz
    if norm2 < 1e-6:
        return 0.0
    gap = abs((rays[j, 0] - rays[i, 0]) * nx + (rays[j, 1] - rays[i, 1]) * ny
              + (rays[j, 2] - rays[i, 2]) * nz) / math.sqrt(norm2)
    half = (0.5 * gap - 1e-9) * (1.0 - 1e-9)
    return half * half if half > 0.0 else 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _candidate(cost, factor_i, px, py, pz, cx, cy, cz, factor_j):
    """``cost + m² |c - p|²``, m² = ``factor_j`` unless it is 1, else ``factor_i``."""
    dx = cx - px
    dy = cy - py
    dz = cz - pz
    factor = factor_j if factor_j != 1.0 else factor_i
    return cost + factor * (dx * dx + dy * dy + dz * dz)


@njit(cache=True, error_model="numpy", inline="always")
def _lower(value, index, low, at):
    """``(value, index)`` where ``value < low`` (strictly: an equal later candidate keeps the first), else
    ``(low, at)``; without a branch."""
    better = value < low
    return (value if better else low), (index if better else at)


@njit(cache=True, error_model="numpy", inline="always")
def _viterbi_step(prev_points, prev_cost, prev_factor, n_prev, cur_points, cur_factor, n_cur, best, arg):
    """One Viterbi step: for each current survivor j, ``best[j] = min_i prev_cost[i] + m² |x_j - p_i|²`` and
    ``arg[j]`` the first i reaching it (ties: the lowest i, as ``argmin``).

    m² (the two-ray multiplier² when either point has two rays, else 1) is ``cur_factor[j]`` when it is not
    1, else ``prev_factor[i]``. The previous survivors are taken four at a time outside and every current
    one inside, so each j's minimum is updated in registers by four candidates in ascending i (a loop the
    compiler vectorises over j) rather than reduced over i; a strict ``<`` keeps the first minimum. Points
    are (3, S).
    """
    for j in range(n_cur):
        best[j] = np.inf
        arg[j] = 0
    blocked = n_prev - n_prev % 4
    for i in range(0, blocked, 4):
        p0x, p0y, p0z = prev_points[0, i], prev_points[1, i], prev_points[2, i]
        p1x, p1y, p1z = prev_points[0, i + 1], prev_points[1, i + 1], prev_points[2, i + 1]
        p2x, p2y, p2z = prev_points[0, i + 2], prev_points[1, i + 2], prev_points[2, i + 2]
        p3x, p3y, p3z = prev_points[0, i + 3], prev_points[1, i + 3], prev_points[2, i + 3]
        c0, c1, c2, c3 = prev_cost[i], prev_cost[i + 1], prev_cost[i + 2], prev_cost[i + 3]
        f0, f1, f2, f3 = prev_factor[i], prev_factor[i + 1], prev_factor[i + 2], prev_factor[i + 3]
        for j in range(n_cur):
            cx = cur_points[0, j]
            cy = cur_points[1, j]
            cz = cur_points[2, j]
            fj = cur_factor[j]
            low, at = _lower(_candidate(c0, f0, p0x, p0y, p0z, cx, cy, cz, fj), i, best[j], arg[j])
            low, at = _lower(_candidate(c1, f1, p1x, p1y, p1z, cx, cy, cz, fj), i + 1, low, at)
            low, at = _lower(_candidate(c2, f2, p2x, p2y, p2z, cx, cy, cz, fj), i + 2, low, at)
            best[j], arg[j] = _lower(_candidate(c3, f3, p3x, p3y, p3z, cx, cy, cz, fj), i + 3, low, at)
    for i in range(blocked, n_prev):
        px = prev_points[0, i]
        py = prev_points[1, i]
        pz = prev_points[2, i]
        cost = prev_cost[i]
        factor_i = prev_factor[i]
        for j in range(n_cur):
            best[j], arg[j] = _lower(_candidate(cost, factor_i, px, py, pz, cur_points[0, j], cur_points[1, j],
                                                cur_points[2, j], cur_factor[j]), i, best[j], arg[j])


@njit(cache=True, error_model="numpy")
def _triangulate_mask(centers, directions, weights, f, k, camera_mask, terms, rays, acc):
    """Triangulate the cameras of ``camera_mask`` (all used), summing in ascending camera order.

    This is the summation order of the strategic kernel's subset sums (0 + first + second + …), so a subset
    gives the same bits either way. Returns ``(ok, px, py, pz, max_distance)``.
    """
    for q in range(9):
        acc[q] = 0.0
    n = 0
    for c in range(centers.shape[0]):
        if (camera_mask >> c) & 1:
            _ray_terms(centers, directions, weights, c, f, k, terms, rays, n)
            for q in range(9):
                acc[q] += terms[n, q]
            n += 1
    ok, px, py, pz = _solve(acc)
    if not ok:
        return False, 0.0, 0.0, 0.0, 0.0
    worst = 0.0
    for i in range(n):
        d2 = _ray_distance2(rays, i, px, py, pz)
        if d2 > worst:
            worst = d2
    return True, px, py, pz, math.sqrt(worst)


@njit(cache=True, error_model="numpy", nogil=True)
def all_cameras_kernel(centers, directions, weights, f_start, f_stop, min_rays, out_points, out_mask,
                       out_count, out_distance):
    """Weighted triangulation of every camera that saw each marker, frames [f_start, f_stop)."""
    n_cameras = centers.shape[0]
    terms = np.empty((n_cameras, 9))
    rays = np.empty((n_cameras, 6))
    acc = np.empty(9)
    for f in range(f_start, f_stop):
        for k in range(directions.shape[2]):
            mask = 0
            n = 0
            for c in range(n_cameras):
                if _ray_terms(centers, directions, weights, c, f, k, terms, rays, 0):
                    mask |= 1 << c
                    n += 1
            if n < min_rays:
                continue
            ok, px, py, pz, dist = _triangulate_mask(centers, directions, weights, f, k, mask, terms, rays,
                                                     acc)
            if ok:
                out_points[f, k, 0] = px
                out_points[f, k, 1] = py
                out_points[f, k, 2] = pz
                out_mask[f, k] = mask
                out_count[f, k] = n
                out_distance[f, k] = dist


@njit(cache=True, error_model="numpy")
def _write_path(centers, directions, weights, k, base, f_last, j, store, scratch, popcount, out):
    """Write frames [base, f_last] of marker k, following the back-pointers from survivor j of f_last."""
    run_pointer, run_mask, run_offset = store[4], store[5], store[6]
    terms, rays, acc = scratch[0], scratch[1], scratch[4]
    out_points, out_mask, out_count, out_distance = out
    for f in range(f_last, base - 1, -1):
        index = run_offset[f] + j
        mask = run_mask[index]
        _, px, py, pz, dist = _triangulate_mask(centers, directions, weights, f, k, mask, terms, rays, acc)
        out_points[f, k, 0] = px
        out_points[f, k, 1] = py
        out_points[f, k, 2] = pz
        out_mask[f, k] = mask
        out_count[f, k] = popcount[mask]
        out_distance[f, k] = dist
        j = run_pointer[index]


@njit(cache=True, error_model="numpy")
def _commit_settled(centers, directions, weights, k, base, f_last, n_last, fill, store, scratch, popcount,
                    out):
    """Write the frames of the open run that no later frame can change; return the new (base, fill).

    The best paths to the survivors of ``f_last`` are traced back together; from the frame g where they
    all pass through one survivor, every later choice continues that survivor's path, so frames
    [base, g] are final. They are written and dropped from the store, which keeps frames g+1..f_last.
    """
    run_pointer, run_mask, run_offset = store[4], store[5], store[6]
    nodes, next_nodes, mark = scratch[11], scratch[12], scratch[13]
    count = n_last
    for i in range(count):
        nodes[i] = i
    f = f_last
    while count > 1 and f > base:
        n_next = 0
        start = run_offset[f]
        for i in range(count):
            parent = run_pointer[start + nodes[i]]
            if not mark[parent]:
                mark[parent] = True
                next_nodes[n_next] = parent
                n_next += 1
        for i in range(n_next):
            mark[next_nodes[i]] = False
            nodes[i] = next_nodes[i]
        count = n_next
        f -= 1
    if count != 1:
        return base, fill
    _write_path(centers, directions, weights, k, base, f, nodes[0], store, scratch, popcount, out)
    if f == f_last:
        return f_last + 1, 0
    shift = run_offset[f + 1]
    for i in range(fill - shift):
        run_pointer[i] = run_pointer[shift + i]
        run_mask[i] = run_mask[shift + i]
    for g in range(f + 1, f_last + 1):
        run_offset[g] -= shift
    return f + 1, fill - shift


@njit(cache=True, error_model="numpy")
def _close_run(centers, directions, weights, k, base, f_last, n_last, store, scratch, popcount, out):
    """A run ends at ``f_last``: write its unwritten frames from its cheapest survivor (first on ties)."""
    prev_cost = store[1]
    j = 0
    for i in range(1, n_last):
        if prev_cost[i] < prev_cost[j]:
            j = i
    if f_last >= base:
        _write_path(centers, directions, weights, k, base, f_last, j, store, scratch, popcount, out)


@njit(cache=True, error_model="numpy", nogil=True)
def strategic_kernel(centers, directions, weights, k, f_start, f_stop, limit2, multiplier2, min_rays, tables,
                     scratch, store, out):
    """Strategic triangulation of marker k over frames [f_start, f_stop), resumable.

    Args (besides the rays and parameters):
        tables: ``strategic.subset_tables(C)``.
        scratch: work arrays (see ``strategic.py``), shared by all markers.
        store: this marker's state: ``(prev_points (3, S), prev_cost (S,), prev_factor (S,), state (3,),
            run_pointer (cap,), run_mask (cap,), run_offset (F,))``. ``state`` holds the previous frame's
            survivor count, the first unwritten frame of the open run (-1: no open run) and the fill of the
            run store; ``run_offset[f]`` is the store index of frame f's first survivor.
        out: ``(points (F, K, 3), camera_mask (F, K), ray_count (F, K), max_ray_distance (F, K))``.

    Returns:
        The frame reached: ``f_stop``, or an earlier frame whose survivors would overflow the run store (grow
        it and call again from there). Settled frames of an open run are written at ``f_stop``; a run open at
        the trial's last frame is closed and written.
    """
    order, order_start, lowest, popcount, binomial = tables
    (scratch_terms, scratch_rays, scratch_sums, scratch_bound, _, cam_index, cur_points, cur_cost, cur_factor,
     cur_mask, step_arg, _, _, _, listed, level_points, level_worst, level_sums, scratch_row) = scratch
    prev_points, prev_cost, prev_factor, state, run_pointer, run_mask, run_offset = store
    n_frames = directions.shape[1]
    n_cameras = centers.shape[0]
    capacity = run_pointer.shape[0]
    n_prev = state[0]
    base = state[1]
    fill = state[2]
    for f in range(f_start, f_stop):
        # 1. used rays
        n = 0
        for c in range(n_cameras):
            if _ray_terms(centers, directions, weights, c, f, k, scratch_terms, scratch_rays, n):
                cam_index[n] = c
                n += 1
        every_camera = n == n_cameras  # then ray b is camera b and a subset's bitmask is its camera mask
        # 2. subset sums (9, 2^n) and lower bounds of maxRayDistance from the pairs of each subset, by doubling:
        # ray b extends each subset m of the rays before it; m + 2^b's bound is the larger of m's and the
        # largest pair bound of ray b with a ray of m (``scratch_row[m]``, itself built by doubling). Slices
        # keep the loops contiguous and free of negative-index handling, so they are vectorised.
        for q in range(9):
            scratch_sums[q, 0] = 0.0
        scratch_bound[0] = 0.0
        for b in range(n):
            half = 1 << b
            for q in range(9):
                term = scratch_terms[b, q]
                src = scratch_sums[q, :half]
                dst = scratch_sums[q, half:2 * half]
                for m in range(half):
                    dst[m] = src[m] + term
            scratch_row[0] = 0.0
            for i in range(b):
                width = 1 << i
                pair = _pair_bound2(scratch_rays, i, b)
                rsrc = scratch_row[:width]
                rdst = scratch_row[width:2 * width]
                for m in range(width):
                    row = rsrc[m]
                    rdst[m] = row if row > pair else pair
            bsrc = scratch_bound[:half]
            bdst = scratch_bound[half:2 * half]
            for m in range(half):
                below = bsrc[m]
                row = scratch_row[m]
                bdst[m] = below if below > row else row
        # 3. candidates, acceptance and elimination, a level (ray count) at a time: first the level's subsets
        # whose pair bound is within the threshold are listed without branches, then those are solved
        n_cur = 0
        threshold2 = limit2
        stop = order_start[n]
        for rays_in in range(n, max(min_rays, 2) - 1, -1):
            start = stop
            stop = start + binomial[n, rays_in]
            n_listed = 0
            for index in range(start, stop):
                m = order[index]
                listed[n_listed] = m
                n_listed += scratch_bound[m] <= threshold2
            # the level's listed subsets solved side by side from a copy of their sums laid out (9, S) (a
            # loop the compiler vectorises), then the largest distance of each subset's rays: every used
            # ray's distance, kept where the ray is in
            for t in range(n_listed):
                m = listed[t]
                for q in range(9):
                    level_sums[q, t] = scratch_sums[q, m]
            for t in range(n_listed):
                ok, px, py, pz = _solve_parts(level_sums[0, t], level_sums[1, t], level_sums[2, t],
                                              level_sums[3, t], level_sums[4, t], level_sums[5, t],
                                              level_sums[6, t], level_sums[7, t], level_sums[8, t])
                level_points[0, t] = px
                level_points[1, t] = py
                level_points[2, t] = pz
                level_worst[t] = 0.0 if ok else np.inf
            for i in range(n):
                for t in range(n_listed):
                    d2 = _ray_distance2(scratch_rays, i, level_points[0, t], level_points[1, t],
                                        level_points[2, t])
                    keep = ((listed[t] >> i) & 1 != 0) & (d2 > level_worst[t])
                    level_worst[t] = d2 if keep else level_worst[t]
            level_best2 = np.inf
            factor = multiplier2 if rays_in == 2 else 1.0
            for t in range(n_listed):
                worst2 = level_worst[t]
                if worst2 > threshold2:
                    continue
                if worst2 < level_best2:
                    level_best2 = worst2
                m = listed[t]
                mask = m
                if not every_camera:
                    mask = 0
                    bits = m
                    while bits:
                        mask |= 1 << cam_index[lowest[bits]]
                        bits &= bits - 1
                cur_points[0, n_cur] = level_points[0, t]
                cur_points[1, n_cur] = level_points[1, t]
                cur_points[2, n_cur] = level_points[2, t]
                cur_factor[n_cur] = factor
                cur_mask[n_cur] = mask
                n_cur += 1
            if level_best2 < threshold2:
                threshold2 = level_best2
        # 4. Viterbi
        if n_cur == 0:
            if base >= 0:
                _close_run(centers, directions, weights, k, base, f - 1, n_prev, store, scratch, popcount,
                           out)
                base = -1
                fill = 0
            n_prev = 0
            continue
        if fill + n_cur > capacity:
            # nothing of this frame is stored yet: the caller grows the store and this frame is redone
            state[0] = n_prev
            state[1] = base
            state[2] = fill
            return f
        run_offset[f] = fill
        if n_prev == 0:
            base = f
            for j in range(n_cur):
                cur_cost[j] = 0.0
                run_pointer[fill + j] = 0
        else:
            _viterbi_step(prev_points, prev_cost, prev_factor, n_prev, cur_points, cur_factor, n_cur, cur_cost,
                          step_arg)
            for j in range(n_cur):
                run_pointer[fill + j] = step_arg[j]
        for j in range(n_cur):
            run_mask[fill + j] = cur_mask[j]
            prev_points[0, j] = cur_points[0, j]
            prev_points[1, j] = cur_points[1, j]
            prev_points[2, j] = cur_points[2, j]
            prev_cost[j] = cur_cost[j]
            prev_factor[j] = cur_factor[j]
        fill += n_cur
        n_prev = n_cur
    if n_prev > 0:
        if f_stop == n_frames:
            _close_run(centers, directions, weights, k, base, f_stop - 1, n_prev, store, scratch, popcount,
                       out)
            base = -1
            fill = 0
            n_prev = 0
        else:
            base, fill = _commit_settled(centers, directions, weights, k, base, f_stop - 1, n_prev, fill,
                                         store, scratch, popcount, out)
    state[0] = n_prev
    state[1] = base
    state[2] = fill
    return f_stop
