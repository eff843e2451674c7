"""Strategic triangulation: the compiled kernel against the literal reference, and hand-made cases."""

import os

import numpy as np
import pytest

from anatomocap.core.cores import usable_cores
from anatomocap.core.errors import InvalidCalibration, InvalidConfig
from anatomocap.core.triangulation import (
    StrategicConfig,
    _kernels,
    triangulate_all_cameras,
    triangulate_rays,
    triangulate_strategic,
)
from anatomocap.core.triangulation.reference import triangulate_strategic_reference


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def ring(n_cameras, rng=None):
    angles = 2 * np.pi * np.arange(n_cameras) / n_cameras
    heights = np.full(n_cameras, 1.7)
    if rng is not None:
        angles = angles + rng.normal(0, 0.1, n_cameras)
        heights = heights + rng.normal(0, 0.2, n_cameras)
    return np.stack([4 * np.cos(angles), 4 * np.sin(angles), heights], axis=1)


def messy_scene(rng, n_cameras, n_frames, n_markers):
    """Rays of a moving marker set with noise, outliers, swaps, misses, two-ray-only frames and gaps."""
    centers = ring(n_cameras, rng)
    start = rng.uniform(-0.6, 0.6, (n_markers, 3)) + [0, 0, 1]
    truth = start + np.cumsum(rng.normal(0, 0.02, (n_frames, n_markers, 3)), axis=0)
    shape = (n_cameras, n_frames, n_markers)
    target = np.broadcast_to(truth, shape + (3,)).copy()
    swapped = rng.random(shape) < 0.05                                   # another marker's position
    target[swapped] = np.broadcast_to(np.roll(truth, 1, axis=1), shape + (3,))[swapped]
    directions = target - centers[:, None, None] + rng.normal(0, 0.004, shape + (3,))
    outlier = rng.random(shape) < 0.05
    directions[outlier] += rng.normal(0, 0.4, (outlier.sum(), 3))
    directions = unit(directions)
    weights = rng.uniform(0.2, 1.0, shape)
    directions[rng.random(shape) < 0.12] = np.nan
    weights[rng.random(shape) < 0.03] = 0.0
    for f, k in zip(*np.nonzero(rng.random((n_frames, n_markers)) < 0.12), strict=True):
        keep = rng.choice(n_cameras, size=int(rng.integers(0, 3)), replace=False)   # 0 to 2 rays
        drop = np.setdiff1d(np.arange(n_cameras), keep)
        directions[drop, f, k] = np.nan
    return centers, directions, weights


def assert_same_result(fast, reference):
    np.testing.assert_array_equal(fast.camera_mask, reference.camera_mask)
    np.testing.assert_array_equal(fast.ray_count, reference.ray_count)
    np.testing.assert_allclose(fast.points_world, reference.points_world, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.max_ray_distance_m, reference.max_ray_distance_m, rtol=1e-7, atol=1e-12)


@pytest.mark.parametrize(("seed", "n_cameras", "n_frames", "n_markers"),
                         [(0, 6, 50, 3), (1, 5, 80, 2), (2, 8, 12, 2), (3, 4, 60, 3)])
def test_fast_path_equals_the_reference_on_messy_scenes(seed, n_cameras, n_frames, n_markers):
    rng = np.random.default_rng(seed)
    centers, directions, weights = messy_scene(rng, n_cameras, n_frames, n_markers)
    config = StrategicConfig()
    fast = triangulate_strategic(centers, directions, weights, config)
    reference = triangulate_strategic_reference(centers, directions, weights, config)
    assert_same_result(fast, reference)
    # the scene exercises what it should: gaps, two-ray estimates, outliers dropped, several runs
    counts = fast.ray_count
    assert (counts == 0).any() and (counts == 2).any() and (counts >= 3).any()
    found = np.isfinite(fast.points_world[..., 0])
    assert np.any(found[1:] & ~found[:-1])                               # a run starts after a gap
    assert fast.method == "strategic" and reference.method == "reference-strategic"


def test_other_parameters_match_the_reference_too():
    rng = np.random.default_rng(7)
    centers, directions, weights = messy_scene(rng, 6, 40, 2)
    config = StrategicConfig(acceptance_limit_m=0.02, two_ray_multiplier=3.0, min_rays=3)
    fast = triangulate_strategic(centers, directions, weights, config)
    assert_same_result(fast, triangulate_strategic_reference(centers, directions, weights, config))
    assert fast.ray_count[fast.ray_count > 0].min() >= 3
    assert np.nanmax(fast.max_ray_distance_m) <= 0.02


def test_result_does_not_depend_on_the_chunk_size():
    rng = np.random.default_rng(8)
    centers, directions, weights = messy_scene(rng, 6, 150, 3)
    whole = triangulate_strategic(centers, directions, weights, StrategicConfig(chunk_frames=1000))
    calls = []
    for chunk in (1, 7, 64):
        part = triangulate_strategic(centers, directions, weights, StrategicConfig(chunk_frames=chunk),
                                     progress=lambda done, total: calls.append((done, total)))
        np.testing.assert_array_equal(part.points_world, whole.points_world)
        np.testing.assert_array_equal(part.camera_mask, whole.camera_mask)
        np.testing.assert_array_equal(part.max_ray_distance_m, whole.max_ray_distance_m)
    assert calls[-1] == (150, 150) and calls[:3] == [(1, 150), (2, 150), (3, 150)]


@pytest.mark.parametrize("threads", [2, 3, 9])
def test_threads_give_the_same_bits_and_progress_as_one(threads):
    """Blocks of markers on threads (3 for 7 markers: uneven blocks; 9: more threads than markers)."""
    rng = np.random.default_rng(12)
    centers, directions, weights = messy_scene(rng, 6, 90, 7)
    config = StrategicConfig(chunk_frames=13)
    results, calls = [], ([], [])
    for count, log in zip((1, threads), calls, strict=True):
        results.append(triangulate_strategic(centers, directions, weights, config, threads=count,
                                             progress=lambda done, total, log=log: log.append((done, total))))
    one, many = results
    assert one.ray_count.any() and (one.ray_count == 0).any()
    for name in ("points_world", "camera_mask", "ray_count", "max_ray_distance_m"):
        np.testing.assert_array_equal(getattr(many, name), getattr(one, name))
    assert calls[0] == calls[1] and calls[0][-1] == (90, 90)


def test_threads_default_to_the_cores_this_process_may_use_and_bad_counts_are_refused():
    assert usable_cores() == len(os.sched_getaffinity(0))
    centers, directions, weights = messy_scene(np.random.default_rng(1), 4, 5, 2)
    for value in (0, -1, 1.5, True, "2"):
        with pytest.raises(InvalidConfig, match="threads must be an integer >= 1") as caught:
            triangulate_strategic(centers, directions, weights, threads=value)
        assert caught.value.fields["field"] == "threads"


def test_runs_separated_by_a_gap_are_independent():
    rng = np.random.default_rng(9)
    centers, directions, weights = messy_scene(rng, 5, 60, 1)
    directions[1:, 30] = np.nan                                           # frame 30: one ray only
    whole = triangulate_strategic(centers, directions, weights)
    assert np.isnan(whole.points_world[30]).all() and whole.ray_count[30, 0] == 0
    for part in (slice(0, 30), slice(31, 60)):
        alone = triangulate_strategic(centers, directions[:, part], weights[:, part])
        np.testing.assert_array_equal(alone.points_world, whole.points_world[part])
        np.testing.assert_array_equal(alone.camera_mask, whole.camera_mask[part])


def test_the_viterbi_step_takes_the_first_of_equal_costs():
    """The kernel's Viterbi step updates every current survivor's minimum while walking the previous ones;
    on equal costs (integer points and costs: exact arithmetic, many ties) it must keep the first previous
    survivor, as the reference's ``argmin``, and use the two-ray factor of either point."""
    rng = np.random.default_rng(11)
    multiplier2 = 2.25
    ties = 0
    for n_prev, n_cur in [(1, 1), (3, 5), (17, 9), (33, 33), (40, 7)]:
        for _ in range(10):
            prev_points = rng.integers(-2, 3, (3, n_prev)).astype(float)
            cur_points = rng.integers(-2, 3, (3, n_cur)).astype(float)
            prev_cost = rng.integers(0, 4, n_prev).astype(float)
            prev_factor = np.where(rng.random(n_prev) < 0.3, multiplier2, 1.0)
            cur_factor = np.where(rng.random(n_cur) < 0.3, multiplier2, 1.0)
            best, arg = np.empty(n_cur), np.empty(n_cur, dtype=np.int64)
            _kernels._viterbi_step(prev_points, prev_cost, prev_factor, n_prev, cur_points, cur_factor, n_cur,
                                   best, arg)
            squared = ((cur_points[:, None, :] - prev_points[:, :, None]) ** 2).sum(axis=0)   # (prev, cur)
            factor = np.where(cur_factor[None] != 1.0, cur_factor[None], prev_factor[:, None])
            table = prev_cost[:, None] + factor * squared
            ties += int((table == table.min(axis=0)).sum()) - n_cur
            np.testing.assert_array_equal(arg, np.argmin(table, axis=0))
            np.testing.assert_array_equal(best, table.min(axis=0))
    assert ties > 100                                                     # the check met ties to break


def test_subsets_listed_by_their_pair_bound_are_the_ones_the_reference_accepts():
    """Subsets whose pair bound exceeds the threshold are not solved: on eight cameras with many outliers
    (most subsets skipped, thresholds falling level by level) the choices stay the reference's."""
    rng = np.random.default_rng(12)
    centers, directions, weights = messy_scene(rng, 8, 15, 3)
    outlier = rng.random(weights.shape) < 0.2
    directions[outlier] = unit(directions[outlier] + rng.normal(0, 0.05, (outlier.sum(), 3)))
    for config in (StrategicConfig(), StrategicConfig(acceptance_limit_m=0.01)):
        fast = triangulate_strategic(centers, directions, weights, config)
        assert_same_result(fast, triangulate_strategic_reference(centers, directions, weights, config))


def line_rays(points, directions):
    """Rays on given lines, seen from 4 m back along each line."""
    directions = unit(directions)
    return np.asarray(points, dtype=float) - 4 * directions, directions


def elimination_scene(c_height, gap=0.05):
    # A: the x axis (weight 1); B: the line x = 0, z = gap along y (weight 0.25); C: horizontal at height
    # c_height, along (1, -1, 0) (weight 1). Frame 0 sees A and B only; frame 1 the same A, B and also C.
    centers, directions = line_rays([[0, 0, 0], [0, 0, gap], [0, 0, c_height]],
                                    [[1, 0, 0], [0, 1, 0], [1, -1, 0]])
    rays = np.repeat(directions[:, None, None], 2, axis=1)
    rays[2, 0] = np.nan
    weights = np.array([1.0, 0.25, 1.0])[:, None, None] * np.ones((3, 2, 1))
    return centers, rays, weights


@pytest.mark.parametrize(("c_height", "eliminated"), [(0.025, True), (0.005, False)])
def test_a_pair_beaten_by_a_larger_combination_is_eliminated(c_height, eliminated):
    centers, rays, weights = elimination_scene(c_height)
    _, d_ab = triangulate_rays(centers[:2], rays[:2, 1, 0], weights[:2, 1, 0])
    _, d_abc = triangulate_rays(centers, rays[:, 1, 0], weights[:, 1, 0])
    # hand values: d_AB = gap · 1 / 1.25 = 0.04 m; with C at mid-height ABC sits at z = gap / 3
    assert d_ab == pytest.approx(0.04, abs=1e-12)
    assert (d_abc < d_ab) == eliminated
    result = triangulate_strategic(centers, rays, weights)
    assert result.camera_mask[0, 0] == 0b011
    # frame 1's AB is frame 0's point again (zero cost): chosen exactly when it survives elimination
    assert (result.camera_mask[1, 0] == 0b011) == (not eliminated)
    assert_same_result(result, triangulate_strategic_reference(centers, rays, weights))


def multiplier_scene():
    """Frames 0 and 2: three rays passing within 1 µm of X; frame 1: the same cameras, noisy (mm). X lies on
    the line through frame 1's triple T and one of its surviving pairs Y, beyond Y: |X - Y| = 4δ,
    |X - T| = 5δ."""
    rng = np.random.default_rng(4)
    centers = ring(3)
    noisy = unit(rng.normal(0, 0.01, (3, 3)) + [0, 0, 1] - centers)
    weights = np.ones((3, 3, 1))
    t, d_t = triangulate_rays(centers, noisy, np.ones(3))
    pairs = {mask: triangulate_rays(centers[list(idx)], noisy[list(idx)], np.ones(2))
             for mask, idx in ((0b011, (0, 1)), (0b101, (0, 2)), (0b110, (1, 2)))}
    survivors = {mask: p for mask, (p, d) in pairs.items() if d <= d_t}
    y_mask = min(survivors, key=lambda m: np.linalg.norm(survivors[m] - t))
    y = survivors[y_mask]
    delta = np.linalg.norm(t - y)
    x = y - 4 * delta * (t - y) / delta
    for mask, p in survivors.items():                                    # no other pair competes
        assert mask == y_mask or np.linalg.norm(p - x) > 4.5 * delta
    rays = np.empty((3, 3, 1, 3))
    rays[:, 1, 0] = noisy
    for f in (0, 2):
        rays[:, f, 0] = unit(x + rng.normal(0, 1e-6, (3, 3)) - centers)
    return centers, rays, weights, y_mask


@pytest.mark.parametrize(("multiplier", "chooses_pair"), [(1.5, False), (1.0, True)])
def test_the_two_ray_multiplier_changes_the_choice(multiplier, chooses_pair):
    # Through Y the cost is 2 (m · 4δ)², through T 2 (5δ)²: Y wins without the penalty, T with m = 1.5.
    centers, rays, weights, y_mask = multiplier_scene()
    config = StrategicConfig(two_ray_multiplier=multiplier)
    result = triangulate_strategic(centers, rays, weights, config)
    assert result.camera_mask[1, 0] == (y_mask if chooses_pair else 0b111)
    if not chooses_pair:                            # m_f = 1 needs three rays on both sides of each step
        assert result.ray_count[0, 0] == result.ray_count[2, 0] == 3
    assert_same_result(result, triangulate_strategic_reference(centers, rays, weights, config))


def test_a_one_frame_run_keeps_its_largest_combination():
    rng = np.random.default_rng(12)
    centers = ring(5)
    rays = unit(rng.normal(0, 0.005, (5, 3)) + [0.2, -0.1, 1.0] - centers)[:, None, None]
    result = triangulate_strategic(centers, rays, np.ones((5, 1, 1)))
    point, distance = triangulate_rays(centers, rays[:, 0, 0], np.ones(5))
    assert result.camera_mask[0, 0] == 0b11111 and result.ray_count[0, 0] == 5
    assert result.cameras_used(0, 0) == (0, 1, 2, 3, 4)
    np.testing.assert_allclose(result.points_world[0, 0], point, atol=1e-12)
    assert result.max_ray_distance_m[0, 0] == pytest.approx(distance, rel=1e-9)


def test_parallel_rays_give_no_estimate_not_an_exception():
    centers = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [5.0, 5.0, 5.0]])
    rays = np.full((3, 2, 1, 3), np.nan)
    rays[:2, :, 0] = [1.0, 0.0, 0.0]                                      # two parallel rays, twice
    for run in (triangulate_strategic, triangulate_all_cameras, triangulate_strategic_reference):
        result = run(centers, rays, np.ones((3, 2, 1)))
        assert np.isnan(result.points_world).all() and np.isnan(result.max_ray_distance_m).all()
        assert not result.camera_mask.any() and not result.ray_count.any()


def test_all_cameras_method_is_plain_weighted_triangulation_without_acceptance_limit():
    rng = np.random.default_rng(13)
    centers, directions, weights = messy_scene(rng, 6, 30, 3)
    result = triangulate_all_cameras(centers, directions, weights)
    expected, distance = triangulate_rays(centers, np.moveaxis(directions, 0, 2), np.moveaxis(weights, 0, 2))
    np.testing.assert_allclose(result.points_world, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.max_ray_distance_m, distance, rtol=1e-7)
    used = np.isfinite(directions[..., 0]) & (weights > 0)
    np.testing.assert_array_equal(result.ray_count, np.where(np.isfinite(expected[..., 0]), used.sum(0), 0))
    bits = (used * (1 << np.arange(6))[:, None, None]).sum(0)
    np.testing.assert_array_equal(result.camera_mask, np.where(result.ray_count > 0, bits, 0))
    assert np.nanmax(result.max_ray_distance_m) > 0.1                     # outliers are reported as they are
    assert result.method == "weighted"


def test_input_checks():
    centers = ring(3)
    rays = np.full((3, 2, 1, 3), np.nan)
    with pytest.raises(ValueError, match="weights"):
        triangulate_strategic(centers, rays, np.ones((3, 2)))
    with pytest.raises(ValueError, match="weights"):
        triangulate_strategic(centers, rays, -np.ones((3, 2, 1)))
    with pytest.raises(ValueError, match="directions"):
        triangulate_strategic(centers[:2], rays, np.ones((3, 2, 1)))
    with pytest.raises(InvalidCalibration) as caught:
        triangulate_strategic(ring(17), np.full((17, 1, 1, 3), np.nan), np.ones((17, 1, 1)))
    assert caught.value.fields == {"cameras": 17, "max_cameras": 16}
    empty = triangulate_strategic(centers, np.zeros((3, 0, 2, 3)), np.zeros((3, 0, 2)))
    assert empty.points_world.shape == (0, 2, 3)
