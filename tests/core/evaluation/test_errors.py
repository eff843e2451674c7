import json
import math

import numpy as np
import pytest

from anatomocap.core.errors import InvalidConfig, InvalidTrajectories, UnknownMarkers
from anatomocap.core.evaluation.errors import (
    DEFAULT_THRESHOLDS_M,
    accuracy_profile,
    error_stats,
    evaluate,
)
from anatomocap.core.trajectories import Trajectories

NAN = float("nan")


def _scene():
    """Two markers over 5 frames; estimate offsets (mm) with known norms, none on a whole millimetre (a
    threshold) except 0 and 120, so that float rounding cannot move a sample across a threshold.

    A: ground truth everywhere; errors 0, 5.5 (1.1 x 3-4-5), 10.5, missing, 10.5 (1.05 x 6-8-10) mm.
    B: ground truth missing in frame 0 (where the estimate exists: no sample); errors 1.5, 2.5,
       7.7 (1.1 x 2-3-6), 120 mm.
    """
    gt = np.zeros((5, 2, 3))
    gt[:, 0] = [0.1, 0.2, 0.3]
    gt[:, 1] = [-0.4, 0.5, 1.0]
    gt[0, 1] = NAN
    offsets_mm = np.array([
        [[0, 0, 0], [9, 9, 9]],
        [[3.3, 4.4, 0], [1.5, 0, 0]],
        [[0, 0, 10.5], [0, 2.5, 0]],
        [[NAN, NAN, NAN], [2.2, 3.3, 6.6]],
        [[0, 6.3, 8.4], [0, 0, 120]],
    ], dtype=float)
    est = gt + offsets_mm / 1000.0
    est[0, 1] = [-0.4, 0.5, 1.0]
    return (Trajectories(est, ("A", "B"), 100.0), Trajectories(gt, ("A", "B"), 100.0))


def test_per_marker_and_overall_stats_by_hand():
    estimate, ground_truth = _scene()
    report = evaluate(estimate, ground_truth)
    a, b, overall = report.per_marker["A"], report.per_marker["B"], report.overall

    # A: samples [0, 5.5, 10.5, 10.5] mm of 5 ground-truth samples.
    assert (a.count, a.n_ground_truth) == (4, 5)
    assert a.coverage == pytest.approx(0.8)
    assert a.mean_m * 1000 == pytest.approx(26.5 / 4)
    assert a.median_m * 1000 == pytest.approx(8.0)
    # Population std: deviations -6.625, -1.125, 3.875, 3.875 -> variance 75.1875 / 4.
    assert a.std_m * 1000 == pytest.approx(math.sqrt(75.1875 / 4))
    # Linear percentiles of the sorted samples: q1 at rank 0.75 -> 0.75 x 5.5; q3 (rank 2.25) and p95
    # (rank 2.85) between the two 10.5 values.
    assert a.q1_m * 1000 == pytest.approx(4.125)
    assert a.q3_m * 1000 == pytest.approx(10.5)
    assert a.p95_m * 1000 == pytest.approx(10.5)
    assert (a.min_m * 1000, a.max_m * 1000) == pytest.approx((0.0, 10.5))
    # AUC by the trapezoid on 0..100 mm: a sample of error e mm in (0, 100] has share 0 below ceil(e) and 1
    # from ceil(e), so it contributes (100.5 - ceil(e)) / 100; e = 0 contributes 1, a missing estimate or
    # e > 100 mm contributes 0; divide by the number of ground-truth samples.
    assert a.auc == pytest.approx((100 + 94.5 + 89.5 + 89.5) / 100 / 5)

    # B: frame 0 has no ground truth, so samples are [1.5, 2.5, 7.7, 120] mm of 4; 120 is beyond the cutoff.
    assert (b.count, b.n_ground_truth, b.coverage) == (4, 4, 1.0)
    assert b.mean_m * 1000 == pytest.approx(131.7 / 4)
    assert b.median_m * 1000 == pytest.approx(5.1)
    assert b.max_m * 1000 == pytest.approx(120.0)
    assert b.auc == pytest.approx((98.5 + 97.5 + 92.5 + 0) / 100 / 4)

    assert (overall.count, overall.n_ground_truth) == (8, 9)
    assert overall.coverage == pytest.approx(8 / 9)
    assert overall.mean_m * 1000 == pytest.approx(158.2 / 8)
    assert overall.median_m * 1000 == pytest.approx(6.6)  # sorted 0 1.5 2.5 5.5 7.7 10.5 10.5 120
    assert overall.auc == pytest.approx((373.5 + 288.5) / 100 / 9)
    assert report.profile.auc == pytest.approx(overall.auc)
    # Profile at a few thresholds: share of the 9 GT samples with error <= t.
    share = dict(zip(np.round(report.profile.thresholds_m * 1000).astype(int), report.profile.share,
                     strict=True))
    assert share[0] == pytest.approx(1 / 9)
    assert share[5] == pytest.approx(3 / 9)
    assert share[6] == pytest.approx(4 / 9)
    assert share[100] == pytest.approx(7 / 9)
    np.testing.assert_array_equal(np.isnan(report.errors_m), [[0, 1], [0, 0], [0, 0], [1, 0], [0, 0]])


def test_auc_of_known_profiles():
    gt = np.ones((10, 3), dtype=bool)
    assert accuracy_profile(np.zeros((10, 3)), gt).auc == 1.0
    # All errors 50 mm: share 0 below 50 mm, 1 from 50 mm; the trapezoid on [49, 50] adds half a step.
    assert accuracy_profile(np.full((10, 3), 0.050), gt).auc == pytest.approx(0.505)
    assert accuracy_profile(np.full((10, 3), NAN), gt).auc == 0.0
    assert accuracy_profile(np.full(4, 0.2)).auc == 0.0
    empty = accuracy_profile(np.zeros(4), np.zeros(4, dtype=bool))
    assert math.isnan(empty.auc) and np.isnan(empty.share).all() and empty.n_ground_truth == 0
    # A coarse custom grid 0, 10, 20 mm with errors 5 and 15 mm: share 0, 0.5, 1 -> area 10 mm of 20.
    coarse = accuracy_profile(np.array([0.005, 0.015]), thresholds_m=np.array([0.0, 0.010, 0.020]))
    np.testing.assert_allclose(coarse.share, [0.0, 0.5, 1.0])
    assert coarse.auc == pytest.approx(0.5)
    assert DEFAULT_THRESHOLDS_M.shape == (101,) and DEFAULT_THRESHOLDS_M[-1] == pytest.approx(0.1)


def test_stats_without_samples_and_json_form():
    stats = error_stats(np.full(3, NAN))
    assert (stats.count, stats.n_ground_truth, stats.coverage, stats.auc) == (0, 3, 0.0, 0.0)
    assert math.isnan(stats.mean_m)
    d = stats.to_dict()
    assert d["mean_mm"] is None and d["coverage"] == 0.0
    none = error_stats(np.zeros(0))
    assert math.isnan(none.coverage) and none.to_dict()["coverage"] is None

    estimate, ground_truth = _scene()
    report = evaluate(estimate, ground_truth).to_dict()
    text = json.dumps(report, allow_nan=False)
    back = json.loads(text)
    assert back["markers"] == ["A", "B"]
    assert back["per_marker"]["B"]["max_mm"] == pytest.approx(120.0)
    assert back["overall"]["mean_mm"] == pytest.approx(158.2 / 8)
    assert back["accuracy_profile"]["thresholds_mm"][:3] == pytest.approx([0.0, 1.0, 2.0])


def test_marker_selection_and_input_errors():
    estimate, ground_truth = _scene()
    extra_est = Trajectories(np.concatenate([estimate.points, np.zeros((5, 1, 3))], axis=1), ("A", "B", "C"),
                             100.0)
    extra_gt = Trajectories(np.concatenate([ground_truth.points, np.zeros((5, 1, 3))], axis=1),
                            ("D", "B", "A"), 100.0)
    report = evaluate(extra_est, extra_gt)
    assert report.names == ("A", "B")
    assert report.estimate_only == ("C",) and report.ground_truth_only == ("D",)
    assert evaluate(extra_est, extra_gt, names=["B"]).overall.mean_m * 1000 == pytest.approx(131.7 / 4)

    with pytest.raises(UnknownMarkers) as info:
        evaluate(extra_est, extra_gt, names=["C"])
    assert info.value.fields["unknown"] == ["C"] and info.value.fields["side"] == "ground truth"
    with pytest.raises(InvalidTrajectories, match="share no marker"):
        evaluate(estimate, Trajectories(ground_truth.points, ("X", "Y"), 100.0))
    with pytest.raises(InvalidTrajectories) as info:
        evaluate(estimate, Trajectories(ground_truth.points[:4], ("A", "B"), 100.0))
    assert info.value.fields == {"estimate_frames": 5, "ground_truth_frames": 4}
    with pytest.raises(InvalidConfig):
        accuracy_profile(np.zeros(3), thresholds_m=np.array([0.0, 0.0]))
    with pytest.raises(InvalidTrajectories):
        error_stats(np.zeros(3), np.ones(4, dtype=bool))
