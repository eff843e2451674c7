import json

import numpy as np
import pytest

from anatomocap.core.errors import InvalidTrajectories
from anatomocap.core.evaluation.report import gap_lengths, trial_report, triangulation_quality
from anatomocap.core.joint_centres import JOINT_CENTRE_NAMES, JointCentreConfig
from anatomocap.core.trajectories import Trajectories
from tests.core.test_joint_centres import STATIC, _read_qualisys_tsv_mm

NAN = float("nan")


@pytest.fixture(scope="module")
def static_gt(shared_data):
    markers = _read_qualisys_tsv_mm(shared_data / STATIC)
    names = tuple(markers)
    return Trajectories(np.stack([markers[n] for n in names], axis=1) / 1000.0, names, 200.0,
                        metadata={"source": STATIC})


def test_gap_lengths():
    assert gap_lengths(np.array([True, True])).tolist() == []
    assert gap_lengths(np.array([False, False, False])).tolist() == [3]
    assert gap_lengths(np.array([False, True, False, False, True, False])).tolist() == [1, 2, 1]


def test_quality_figures_by_hand():
    ray_count = np.array([[0, 2], [2, 2], [3, 2], [NAN, 2], [0, 2], [4, 2]], dtype=float)
    distance_m = np.array([[NAN, 0.005], [0.01, 0.005], [0.02, 0.005], [NAN, 0.005], [NAN, 0.005],
                           [0.04, 0.005]])
    quality = triangulation_quality(ray_count, distance_m, ("A", "B"))
    a, b, pooled = quality.per_marker["A"], quality.per_marker["B"], quality.overall
    assert (a.n_samples, a.reconstructed, a.gap_count, a.longest_gap_frames) == (6, 3, 2, 2)
    assert a.mean_ray_count == pytest.approx(3.0)
    assert a.mean_max_ray_distance_m == pytest.approx(0.07 / 3)
    assert a.p95_max_ray_distance_m == pytest.approx(0.02 + 0.9 * 0.02)  # rank 1.9 of [10, 20, 40] mm
    assert (b.reconstructed, b.gap_count, b.longest_gap_frames, b.mean_ray_count) == (6, 0, 0, 2.0)
    assert (pooled.n_samples, pooled.reconstructed) == (12, 9)
    assert (pooled.gap_count, pooled.longest_gap_frames) == (2, 2)
    assert pooled.mean_ray_count == pytest.approx(21 / 9)
    assert pooled.mean_max_ray_distance_m == pytest.approx(0.1 / 9)
    d = quality.to_dict()
    assert d["per_marker"]["A"]["mean_max_ray_distance_mm"] == pytest.approx(70 / 3)
    assert d["per_marker"]["B"]["p95_max_ray_distance_mm"] == pytest.approx(5.0)
    with pytest.raises(InvalidTrajectories):
        triangulation_quality(ray_count, distance_m[:, :1], ("A", "B"))


def test_report_on_real_static_trial(static_gt):
    """Estimate = ground truth shifted by 10.5 mm, RFLE lost in frame 3: every marker and joint-centre error
    is 10.5 mm (the rules are translation-equivariant), and RKJC misses one frame."""
    shift = np.array([0.0063, -0.0084, 0.0])
    points = static_gt.points + shift
    points[3, static_gt.index("RFLE")] = NAN
    estimate = Trajectories(points, static_gt.names, 200.0, metadata={"simulated": True})
    n = static_gt.n_frames
    ray_count = np.full((n, len(static_gt.names)), 3.0)
    ray_count[3, static_gt.index("RFLE")] = 0
    report = trial_report(estimate, static_gt, method={"name": "shifted ground truth"},
                          config={"shift_mm": 10.5}, joint_centre_config=JointCentreConfig.c_motion(),
                          ray_count=ray_count, max_ray_distance_m=np.full(ray_count.shape, 0.002))
    assert report.simulated and report.n_frames == n and report.frame_rate == 200.0
    overall = report.markers.overall
    assert overall.mean_m == pytest.approx(0.0105) and overall.max_m == pytest.approx(0.0105)
    assert overall.n_ground_truth == n * len(static_gt.names) and overall.count == overall.n_ground_truth - 1
    jc = report.joint_centres.errors
    assert jc.names == JOINT_CENTRE_NAMES
    for name in JOINT_CENTRE_NAMES:
        stats = jc.per_marker[name]
        assert stats.mean_m == pytest.approx(0.0105, abs=1e-9) and stats.std_m < 1e-9, name
        assert stats.coverage == (pytest.approx((n - 1) / n) if name == "RKJC" else 1.0)
    # Every error is 10.5 mm: share 0 up to 10 mm and 1 from 11 mm, so the trapezoid gives (100.5 - 11) / 100.
    assert jc.per_marker["RHJC"].auc == pytest.approx((100.5 - 11) / 100)
    assert report.quality.per_marker["RFLE"].gap_count == 1
    assert report.quality.overall.mean_max_ray_distance_m == pytest.approx(0.002)

    d = json.loads(json.dumps(report.to_dict(), allow_nan=False))
    assert d["format"] == "anatomocap-trial-report" and d["simulated"] is True
    assert d["method"] == {"name": "shifted ground truth"}
    assert d["markers"]["overall"]["mean_mm"] == pytest.approx(10.5)
    assert "not verified" in d["joint_centres"]["rules"]["LSJC"]
    assert d["joint_centres"]["config"]["hip_posterior"] == 0.19
    assert d["joint_centres"]["per_marker"]["RKJC"]["count"] == n - 1
    assert d["triangulation_quality"]["per_marker"]["RFLE"]["longest_gap_frames"] == 1
    assert d["subset_study"] is None


def test_report_without_ground_truth_and_bad_diagnostics(static_gt):
    report = trial_report(static_gt, method={"name": "x"}, config={},
                          joint_centre_config=JointCentreConfig.c_motion())
    assert report.markers is None and report.joint_centres is None and not report.simulated
    assert any("no ground truth" in note for note in report.notes)
    assert report.to_dict()["markers"] is None
    with pytest.raises(InvalidTrajectories, match="both"):
        trial_report(static_gt, method={}, config={}, ray_count=np.zeros((static_gt.n_frames, 3)))
    with pytest.raises(InvalidTrajectories):
        trial_report(static_gt, method={}, config={}, ray_count=np.zeros((2, len(static_gt.names))),
                     max_ray_distance_m=np.zeros((2, len(static_gt.names))))
