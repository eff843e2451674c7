import numpy as np
import pytest

from anatomocap.core.errors import InvalidConfig, InvalidTrajectories
from anatomocap.core.timing import mid_exposure_times, resample, rig_exposure_offset_s
from anatomocap.core.trajectories import Trajectories


def test_mid_exposure_times_of_the_mcalib_benchmark():
    # shared/data/README.md: t_k = 0.02·k + 6.969e-5 + 0.000996/2 s.
    times = mid_exposure_times(3, 0.02, trigger_delay_s=6.969e-5, exposure_s=0.000996)
    np.testing.assert_allclose(times, [0.00056769, 0.02056769, 0.04056769], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(mid_exposure_times(4, 0.5), [0.0, 0.5, 1.0, 1.5])
    assert mid_exposure_times(0, 0.02).shape == (0,)


@pytest.mark.parametrize("kwargs", [
    {"n_frames": -1, "frame_period_s": 0.02}, {"n_frames": 2.5, "frame_period_s": 0.02},
    {"n_frames": 3, "frame_period_s": 0.0}, {"n_frames": 3, "frame_period_s": 0.02, "exposure_s": -0.001},
    {"n_frames": 3, "frame_period_s": 0.02, "trigger_delay_s": float("nan")},
])
def test_mid_exposure_times_rejects_bad_timing(kwargs):
    with pytest.raises(InvalidConfig):
        mid_exposure_times(**kwargs)


def _two_markers() -> Trajectories:
    # Marker "a" moves 1 m per sample along x from x = 0; marker "b" is missing at sample 2.
    points = np.zeros((4, 2, 3))
    points[:, 0, 0] = [0.0, 1.0, 2.0, 3.0]
    points[:, 1] = [[0, 0, 0], [0, 0, 10], [np.nan] * 3, [0, 0, 30]]
    return Trajectories(points, ("a", "b"), 200.0, 2.665 + np.arange(4) / 200.0, {"source": "hand"})


def test_resample_interpolates_linearly_by_hand():
    markers = _two_markers()
    out = resample(markers, 2.665 + np.array([0.0025, 0.00125, 0.015, 0.0125, 0.005]))
    # Halfway and a quarter of the way between samples 0 and 1; the last sample; between 2 and 3; on sample 1.
    np.testing.assert_allclose(out.points[:, 0, 0], [0.5, 0.25, 3.0, 2.5, 1.0], atol=1e-9)
    np.testing.assert_allclose(out.points[[0, 1, 4], 1, 2], [5.0, 2.5, 10.0], atol=1e-9)
    assert out.names == ("a", "b") and out.metadata == {"source": "hand"}
    np.testing.assert_allclose(out.time_s, 2.665 + np.array([0.0025, 0.00125, 0.015, 0.0125, 0.005]))


def test_resample_gives_nan_next_to_gaps_and_outside_the_recording():
    markers = _two_markers()
    out = resample(markers, 2.665 + np.array([0.0075, 0.0125, 0.005, -0.001, 0.0151]))
    # b: both intervals touching the missing sample 2 are NaN, but sample 1 itself is known.
    assert np.isnan(out.points[0, 1]).all() and np.isnan(out.points[1, 1]).all()
    assert out.points[2, 1, 2] == pytest.approx(10.0)
    # a is known everywhere inside, but nothing is extrapolated before the first or after the last sample.
    np.testing.assert_allclose(out.points[:3, 0, 0], [1.5, 2.5, 1.0])
    assert np.isnan(out.points[3:]).all()


def test_resample_matches_numpy_interp_on_random_motion():
    rng = np.random.default_rng(5)
    source_s = np.cumsum(rng.uniform(0.004, 0.006, 300))
    points = rng.normal(size=(300, 3, 3))
    markers = Trajectories(points, ("a", "b", "c"), 200.0, source_s)
    query_s = rng.uniform(source_s[0], source_s[-1], 500)
    out = resample(markers, query_s, frame_rate=50.0)
    assert out.frame_rate == 50.0
    for k in range(3):
        for axis in range(3):
            np.testing.assert_allclose(out.points[:, k, axis], np.interp(query_s, source_s, points[:, k, axis]),
                                       atol=1e-12)


def test_resample_frame_rate_defaults_to_the_query_spacing():
    out = resample(_two_markers(), 2.665 + np.arange(3) * 0.005)
    assert out.frame_rate == pytest.approx(200.0)


def test_resample_rejects_unsorted_sample_times_and_nan_queries():
    markers = _two_markers()
    shuffled = Trajectories(markers.points, markers.names, 200.0, markers.time_s[[0, 2, 1, 3]])
    with pytest.raises(InvalidTrajectories, match="frame 2"):
        resample(shuffled, [2.666])
    with pytest.raises(InvalidTrajectories):
        resample(markers, [np.nan])


def test_the_rigs_exposure_offset_is_the_mean_of_its_cameras():
    offsets = {"a": 0.001, "b": 0.0002, "c": float("nan")}
    assert rig_exposure_offset_s(offsets, ("a", "b", "z")) == pytest.approx(0.0004)  # z: no offset
    assert rig_exposure_offset_s({}, ("a",)) == 0.0 and rig_exposure_offset_s(offsets, ()) == 0.0
    with pytest.raises(InvalidConfig, match="finite"):
        rig_exposure_offset_s(offsets, ("a", "c"))
