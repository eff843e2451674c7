"""Calibration quality figures: coverage by hand-counted voxels, 3D wand error, reports; frame selections."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core.calibration.frames import (
    describe_frames,
    frame_ranges,
    interleaved_split,
    leading_split,
    ranges_mask,
)
from anatomocap.core.calibration.mocap import calibrate_mocap
from anatomocap.core.calibration.quality import (
    ErrorSummary,
    board_report,
    default_capture_box,
    triangulate_wand,
    volume_coverage,
    wand_error,
    wand_report,
)
from anatomocap.core.calibration.synthetic import SmoothPath, simulate_wand
from anatomocap.core.errors import InvalidConfig
from anatomocap.core.synthetic.rig import ring_rig


@pytest.fixture(scope="module")
def rig():
    return ring_rig(4, 4.0, 2.0, (1920, 1200), 1000.0, target_world=(0.0, 0.0, 1.0))


def test_coverage_counts_voxels_seen_by_the_cameras(rig):
    box = (np.array([-0.5, -0.5, 0.5]), np.array([0.5, 0.5, 1.5]))  # 10 × 10 × 10 voxels, all in view
    samples = np.array([[-0.45, -0.45, 0.55], [-0.44, -0.41, 0.52], [0.05, 0.05, 1.05], [0.3, -0.2, 1.4],
                        [5.0, 5.0, 5.0], [np.nan, 0.0, 0.0]])
    coverage = volume_coverage(rig, samples, 0.1, box)
    assert coverage.n_volume_voxels == 1000
    assert coverage.n_covered_voxels == 3  # two samples share a voxel; one is outside; NaN is ignored
    assert coverage.share == pytest.approx(0.003)
    low, high = default_capture_box(rig)
    np.testing.assert_allclose(low, [-4.0, -4.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(high, [4.0, 4.0, 2.0], atol=1e-9)
    # Far outside every camera's view nothing belongs to the volume.
    empty = volume_coverage(rig, samples, 0.5, (np.array([30.0, 30, 0]), np.array([31.0, 31, 1])))
    assert empty.n_volume_voxels == 0 and np.isnan(empty.share)
    with pytest.raises(InvalidConfig):
        volume_coverage(rig, samples, 0.0)
    with pytest.raises(InvalidConfig):
        volume_coverage(rig, samples, 0.1, box, min_cameras=5)


def test_perfect_observations_triangulate_to_the_truth(rig):
    points = np.array([[0.1, 0.2, 1.0], [-0.3, 0.4, 1.6], [0.0, 0.0, 0.5]])
    centroids = np.stack([c.project(points) for c in rig], axis=1)
    centroids[1, 0] = np.nan  # seen by three cameras only
    found, n_cameras = triangulate_wand(rig, centroids)
    np.testing.assert_allclose(found, points, atol=1e-9)
    assert n_cameras.tolist() == [4, 3, 4]
    shifted = points + [0.003, 0.0, -0.004]
    error = wand_error(rig, centroids, shifted, np.array([True, False, True]))
    assert error.frames.tolist() == [0, 2]
    np.testing.assert_allclose(error.errors_m, 0.005, atol=1e-9)
    assert error.summary.mean_mm == pytest.approx(5.0)


def test_error_summary_in_millimetres():
    summary = ErrorSummary.of(np.array([0.001, 0.002, 0.003, np.nan]))
    assert (summary.count, summary.mean_mm, summary.median_mm, summary.max_mm) == (3, 2.0, 2.0, 3.0)
    assert summary.p95_mm == pytest.approx(2.9)
    assert ErrorSummary.of(np.array([])).count == 0


def test_wand_report_separates_fit_and_held_out_frames(rig):
    rng = np.random.default_rng(0)
    recording, _ = simulate_wand(rig, rng, n_frames=1000, time_offsets_s=(0.0, 4e-4, 8e-4, 0.0), noise_px=0.1,
                                 path=SmoothPath(rng, (0.0, 0.0, 1.0), (1.2, 1.2, 0.6)))
    fit = leading_split(1000, 0.5)
    calibration = calibrate_mocap(recording, fit_frames=fit)
    report = wand_report(calibration.rig, recording, fit, calibration.time_offsets_s)
    assert report.held_out.frames.min() >= 500 and report.held_out.summary.count > 400
    assert report.held_out_fitted_time.summary.mean_mm < report.held_out.summary.mean_mm
    for quality, fit_result in zip(report.cameras, calibration.fits, strict=True):
        assert quality.rms_px == pytest.approx(fit_result.rms_px, rel=0.05)
        assert quality.held_out_rms_px < 0.2
    assert 0 < report.coverage.share < 1
    document = report.to_dict()
    assert document["cameras"][1]["time_offset_s"] == pytest.approx(calibration.time_offsets_s["cam02"])
    unknown = wand_report(calibration.rig, recording, None)
    assert unknown.held_out.summary.count > report.held_out.summary.count
    assert any("unknown" in note for note in unknown.notes)
    with pytest.raises(InvalidConfig, match="no camera"):
        wand_report(rig.subset(["cam01", "cam02"]), recording)


def test_board_report_without_samples(rig):
    report = board_report(rig, {"cam01": 0.2}, {"cam01": 54}, None)
    assert report.coverage is None and report.cameras[0].rms_px == 0.2 and np.isnan(report.cameras[1].rms_px)


def test_frame_selections():
    assert frame_ranges([5, 1, 2, 3, 9, 9]) == [(1, 3), (5, 5), (9, 9)]
    assert frame_ranges(np.array([False, True, True, False])) == [(1, 2)]
    assert describe_frames([1, 2, 3, 7]) == "1-3, 7" and describe_frames([]) == "no frames"
    np.testing.assert_array_equal(ranges_mask([(1, 2), (4, 4)], 6), [False, True, True, False, True, False])
    assert leading_split(10, 0.3).tolist() == [True] * 3 + [False] * 7
    assert interleaved_split(6, 2).tolist() == [True, True, False, False, True, True]
    with pytest.raises(InvalidConfig):
        ranges_mask([(3, 8)], 6)
    with pytest.raises(InvalidConfig):
        leading_split(10, 1.5)
