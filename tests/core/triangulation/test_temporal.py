"""The temporal model over strategic triangulation (issue 18; docs/temporal-model.md)."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core.detections import Detections
from anatomocap.core.errors import InvalidConfig
from anatomocap.core.evaluation import error_stats, marker_errors
from anatomocap.core.markerset import WILD27
from anatomocap.core.reconstruction import filled_runs, reconstruct
from anatomocap.core.triangulation import (
    TEMPORAL_PRESETS,
    StrategicConfig,
    TemporalConfig,
    TriangulationResult,
    apply_temporal_model,
    detection_rays,
    triangulate_strategic,
    triangulate_temporal,
    triangulation_function,
)
from anatomocap.core.triangulation.temporal import robust_smooth, segments, smooth_tracks, smoothing_lambda
from anatomocap.pipeline.simulate import PROCEDURAL, simulate_scene_from


@pytest.fixture(scope="module")
def scene():
    return simulate_scene_from(PROCEDURAL, seed=3)


@pytest.fixture(scope="module")
def rays(scene):
    return detection_rays(scene.rig, scene.detections)


def _stats(points, scene):
    truth = scene.ground_truth.select(scene.detections.keypoint_names)
    errors, has_truth = marker_errors(truth.with_points(points), truth, truth.names)
    return error_stats(errors, has_truth)


@pytest.mark.parametrize(("field", "value"), [("cutoff_hz", 0.0), ("gate_rad", -1.0), ("huber_m", float("nan")),
                                              ("huber_iterations", 0), ("max_gap_s", -0.1),
                                              ("huber_iterations", 1.5), ("gate_cutoff_hz", True)])
def test_config_rejects_values_out_of_range_naming_the_field(field, value):
    with pytest.raises(InvalidConfig, match=field) as caught:
        TemporalConfig(**{field: value})
    assert caught.value.fields["field"] == field


def test_config_round_trip_and_unknown_fields():
    config = TEMPORAL_PRESETS["robust-smoother"]
    assert TemporalConfig.from_dict(config.to_dict()) == config
    with pytest.raises(InvalidConfig, match="unknown temporal"):
        TemporalConfig.from_dict({"window": 3})
    with pytest.raises(InvalidConfig, match="Nyquist"):
        smoothing_lambda(30.0, 50.0)


def test_the_smoother_halves_a_sinusoid_at_its_cutoff():
    rate, cutoff = 50.0, 7.0
    t = np.arange(4000) / rate
    track = np.zeros((t.size, 3))
    track[:, 0] = np.sin(2 * np.pi * cutoff * t)
    track[:, 1] = np.sin(2 * np.pi * 0.5 * t)
    smoothed = robust_smooth(track, smoothing_lambda(cutoff, rate), huber_m=1e3, iterations=1)
    middle = slice(500, -500)
    gain_cutoff = np.abs(smoothed[middle, 0]).max()
    gain_low = np.abs(smoothed[middle, 1]).max()
    assert gain_cutoff == pytest.approx(0.5, abs=0.01)
    assert gain_low == pytest.approx(1.0, abs=0.01)


def test_the_robust_smoother_ignores_a_gross_outlier():
    t = np.linspace(0, 1, 101)
    track = np.stack([t, t ** 2, np.zeros_like(t)], axis=1)
    spiked = track.copy()
    spiked[50, 2] = 0.2
    smoothed = robust_smooth(spiked, smoothing_lambda(7.0, 100.0), huber_m=0.01, iterations=5)
    plain = robust_smooth(spiked, smoothing_lambda(7.0, 100.0), huber_m=1e3, iterations=1)
    assert np.abs(smoothed - track).max() < 0.004
    assert np.abs(plain - track).max() > 0.02


def test_segments_split_at_long_gaps_only():
    known = np.array([0, 1, 1, 0, 0, 1, 0, 0, 0, 0, 1, 1, 0], bool)
    assert segments(known, 2) == [(1, 6), (10, 12)]
    assert segments(known, 0) == [(1, 3), (5, 6), (10, 12)]
    assert segments(np.zeros(5, bool), 3) == []


def test_smooth_tracks_leaves_short_segments_and_long_gaps_alone():
    points = np.full((30, 1, 3), np.nan)
    points[0:3, 0] = 1.0
    points[10:30, 0] = np.linspace(0, 1, 20)[:, None]
    out = smooth_tracks(points, smoothing_lambda(5.0, 50.0), TemporalConfig(), max_gap_frames=5)
    assert np.array_equal(out[0:3], points[0:3])
    assert np.isnan(out[3:10]).all()
    assert np.allclose(out[10:30], points[10:30], atol=1e-6)


def test_beats_strategic_on_a_scene_it_was_not_tuned_on(scene, rays):
    strategic = triangulate_strategic(*rays)
    temporal = triangulate_temporal(*rays, frame_rate=scene.detections.frame_rate)
    before, after = _stats(strategic.points_world, scene), _stats(temporal.points_world, scene)
    assert after.coverage == 1.0
    assert after.mean_m < 0.8 * before.mean_m
    assert after.p95_m <= before.p95_m
    assert not temporal.filled.any()
    assert temporal.method == "temporal"
    assert (temporal.ray_count >= 2).all()
    counts = np.array([[bin(int(m)).count("1") for m in row] for row in temporal.camera_mask])
    assert np.array_equal(counts, temporal.ray_count)


def test_short_gaps_are_filled_and_flagged_long_gaps_stay_empty(scene, rays):
    centers, directions, weights = rays
    weights = weights.copy()
    weights[:, 60:63, 5] = 0.0
    weights[:, 100:130, 5] = 0.0
    result = triangulate_temporal(centers, directions, weights, frame_rate=50.0,
                                  temporal=TemporalConfig(max_gap_s=0.1))
    filled = np.flatnonzero(result.filled[:, 5])
    assert filled.tolist() == [60, 61, 62]
    assert result.filled.sum() == 3
    assert (result.ray_count[60:63, 5] == 0).all() and (result.camera_mask[60:63, 5] == 0).all()
    assert np.isnan(result.max_ray_distance_m[60:63, 5]).all()
    truth = scene.ground_truth.select(scene.detections.keypoint_names).points
    assert np.linalg.norm(result.points_world[60:63, 5] - truth[60:63, 5], axis=1).max() < 0.03
    assert np.isnan(result.points_world[100:130, 5]).all()
    never = triangulate_temporal(centers, directions, weights, frame_rate=50.0,
                                 temporal=TemporalConfig(max_gap_s=0.0))
    assert not never.filled.any() and np.isnan(never.points_world[60:63, 5]).all()


def test_the_result_does_not_depend_on_the_chunk_size(rays):
    whole = triangulate_temporal(*rays, frame_rate=50.0)
    chunked = triangulate_temporal(*rays, StrategicConfig(chunk_frames=37), frame_rate=50.0)
    assert np.allclose(whole.points_world, chunked.points_world, atol=1e-12, equal_nan=True)
    assert np.array_equal(whole.camera_mask, chunked.camera_mask)


def test_reconstruct_records_the_parameters_and_the_filled_runs(scene):
    reconstruction = reconstruct(scene.rig, scene.detections, "temporal")
    metadata = reconstruction.markers.metadata
    assert metadata["method"] == "temporal"
    assert metadata["temporal"] == TemporalConfig().to_dict()
    assert metadata["filled"] == []
    run = triangulation_function("temporal", frame_rate=scene.detections.frame_rate)
    assert np.array_equal(run(*detection_rays(scene.rig, scene.detections)).points_world,
                          reconstruction.result.points_world)


def test_filled_runs_lists_each_run():
    filled = np.zeros((10, 2), bool)
    filled[2:4, 0] = True
    filled[9, 0] = True
    filled[0, 1] = True
    assert filled_runs(filled, ("A", "B")) == [{"marker": "A", "first_frame": 2, "last_frame": 3},
                                               {"marker": "A", "first_frame": 9, "last_frame": 9},
                                               {"marker": "B", "first_frame": 0, "last_frame": 0}]


@pytest.mark.slow
def test_rris_walking_default_corruption(shared_data):
    scene = simulate_scene_from(str(shared_data / "mocap" / "rris-walking.tsv"), seed=0)
    rays = detection_rays(scene.rig, scene.detections)
    before = _stats(triangulate_strategic(*rays).points_world, scene)
    after = _stats(triangulate_temporal(*rays, frame_rate=scene.detections.frame_rate).points_world, scene)
    assert after.coverage == 1.0
    assert after.mean_m < 0.75 * before.mean_m
    assert after.p95_m < before.p95_m


def test_the_model_applies_to_an_existing_strategic_result(rays):
    strategic = triangulate_strategic(*rays)
    applied = apply_temporal_model(*rays, strategic, frame_rate=50.0)
    whole = triangulate_temporal(*rays, frame_rate=50.0)
    assert np.array_equal(applied.points_world, whole.points_world)
    with pytest.raises(ValueError, match="strategic result"):
        apply_temporal_model(*rays, TriangulationResult.empty(3, 2, "strategic"), frame_rate=50.0)
    with pytest.raises(InvalidConfig, match="frame rate"):
        apply_temporal_model(*rays, strategic, frame_rate=0.0)


def test_the_temporal_method_needs_the_frame_rate():
    with pytest.raises(InvalidConfig, match="frame rate"):
        triangulation_function("temporal")


def test_wild_keypoints_are_smoothed_alike(scene):
    """Nothing depends on the keypoint names: MediaPipe's wild keypoints go through the same model."""
    anatomical = scene.detections.select_keypoints(scene.detections.keypoint_names[:len(WILD27)])
    wild = Detections(anatomical.keypoints, anatomical.camera_names, WILD27, anatomical.frame_rate)
    a = reconstruct(scene.rig, anatomical, "temporal")
    b = reconstruct(scene.rig, wild, "temporal")
    assert b.markers.names == WILD27
    assert np.array_equal(a.markers.points, b.markers.points, equal_nan=True)


def test_the_banded_solver_agrees_with_lapack():
    from scipy.linalg import solveh_banded

    from anatomocap.core.triangulation._temporal_kernels import solve_banded_spd
    from anatomocap.core.triangulation.temporal import _penalty_band

    rng = np.random.default_rng(1)
    for n in (4, 5, 7, 300):
        band = _penalty_band(n, 2.5)
        band[3] += rng.uniform(0.1, 1.0, n)
        rhs = rng.normal(size=(n, 3))
        out = np.empty_like(rhs)
        assert solve_banded_spd(band, rhs, np.empty((n + 3, 4)), out)
        np.testing.assert_allclose(out, solveh_banded(band, rhs), rtol=1e-9, atol=1e-12)
    singular = _penalty_band(10, 1.0)
    assert not solve_banded_spd(singular, np.ones((10, 3)), np.empty((13, 4)), np.empty((10, 3)))
