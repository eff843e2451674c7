"""Image coverage of calibration points: the grid and its share, the round trip through a calibration file's
metadata, the flags of trial points whose rays pass through uncovered cells, and the report's summary."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core.calibration.coverage import (
    ImageCoverage,
    coverage_from_metadata,
    coverage_metadata,
    coverage_summary,
    image_coverage,
    rig_coverage,
    uncovered_points,
)
from anatomocap.core.errors import InvalidCalibration
from anatomocap.core.synthetic.rig import ring_rig


def left_half_points(n=4000, size=(1920, 1200), seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0, size[0] / 2 - 1, n), rng.uniform(0, size[1] - 1, n)])


def test_points_on_the_left_half_cover_half_the_cells():
    coverage = image_coverage("cam01", (1920, 1200), left_half_points())
    assert coverage.covered.shape == (10, 16) and coverage.cell_px == 120
    assert coverage.covered[:, :8].all() and not coverage.covered[:, 8:].any()
    assert coverage.share == 0.5 and not coverage.low
    right = np.array([[1500.0, 600.0], [100.0, 600.0], [np.nan, 3.0], [5000.0, 10.0]])
    # Outside the image or NaN is not "in an uncovered cell": nothing is known there.
    assert coverage.uncovered(right).tolist() == [True, False, False, False]


def test_a_cell_needs_min_points_and_a_corner_of_the_image_is_low_coverage():
    corner = np.array([[10.0, 10.0], [20.0, 20.0], [30.0, 30.0], [700.0, 700.0]])
    coverage = image_coverage("cam01", (1920, 1200), corner, min_points=3)
    assert coverage.covered.sum() == 1 and coverage.covered[0, 0]
    assert coverage.low and coverage.share == pytest.approx(1 / 160)


def test_portrait_images_have_square_cells_and_the_last_row_is_cut():
    coverage = image_coverage("cam", (1088, 1920), np.zeros((0, 2)))
    assert coverage.cell_px == 120 and coverage.covered.shape == (16, 10)
    assert coverage.uncovered(np.array([[1087.0, 1919.0]])).tolist() == [True]


def test_round_trip_through_metadata_and_malformed_grids():
    rig = ring_rig(2)
    coverages = rig_coverage(rig, [left_half_points(), left_half_points(seed=1)[:10]])
    metadata = {"image_coverage": coverage_metadata(coverages)}
    back = coverage_from_metadata(rig, metadata)
    assert [c.camera for c in back] == list(rig.names)
    for a, b in zip(coverages, back, strict=True):
        np.testing.assert_array_equal(a.covered, b.covered)
        assert a.share == b.share
    assert coverage_from_metadata(rig, {}) == ()
    broken = {"grid": ["#" * 16] * 9, "cell_px": 120}
    with pytest.raises(InvalidCalibration, match="not 10 rows of 16"):
        ImageCoverage.from_dict("cam01", (1920, 1200), broken)
    with pytest.raises(InvalidCalibration, match="'#'/'.' cells"):
        ImageCoverage.from_dict("cam01", (1920, 1200), {"grid": ["x" * 16] * 10, "cell_px": 120})


def test_trial_points_are_flagged_by_the_rays_used():
    size = (1920, 1200)
    left = image_coverage("a", size, left_half_points())
    full = image_coverage("b", size, np.column_stack([np.repeat(np.arange(60, 1920, 120), 10),
                                                      np.tile(np.arange(60, 1200, 120), 16)]).repeat(3, 0))
    assert full.share == 1.0
    # 2 cameras, 3 frames, 2 keypoints: camera a sees keypoint 0 on its right half in frame 1.
    keypoints = np.full((2, 3, 2, 3), np.nan)
    keypoints[..., :2] = 300.0
    keypoints[..., 2] = 0.9
    keypoints[0, 1, 0, 0] = 1500.0
    keypoints[0, 2, 1, :2] = [1500.0, 500.0]
    keypoints[0, 2, 1, 2] = 0.0  # not detected with any confidence: not a ray
    flags = uncovered_points({"a": left, "b": full}, ("a", "b"), keypoints)
    assert np.argwhere(flags).tolist() == [[1, 0]]
    # With the triangulation's camera mask: camera a's ray was not used for frame 1 → not flagged.
    mask = np.full((3, 2), 0b11)
    mask[1, 0] = mask[2, 1] = 0b10
    assert not uncovered_points({"a": left, "b": full}, ("a", "b"), keypoints, mask).any()
    # A camera without coverage counts as covered.
    assert not uncovered_points({"b": full}, ("a", "b"), keypoints).any()

    points = np.zeros((3, 2, 3))
    points[0, 0] = np.nan
    summary = coverage_summary(flags, points, ("RASIS", "LASIS"))
    assert summary["n_points"] == 5 and summary["n_uncovered"] == 1
    assert summary["share_uncovered"] == pytest.approx(0.2)
    assert summary["per_marker"] == {"RASIS": 0.5, "LASIS": 0.0}
    assert coverage_summary(flags, np.full((3, 2, 3), np.nan), ("RASIS", "LASIS"))["share_uncovered"] is None
