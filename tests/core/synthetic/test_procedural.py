import numpy as np
import pytest

from anatomocap.core.errors import InvalidConfig
from anatomocap.core.joint_centres import JointCentreConfig, hip_joint_centres
from anatomocap.core.markerset import RRIS40_LABELS
from anatomocap.core.synthetic.procedural import procedural_walk


@pytest.fixture(scope="module")
def walk():
    return procedural_walk(800, 200.0, rng=3)


def _mid(walk, a, b):
    return 0.5 * (walk.marker(a) + walk.marker(b))


def test_all_rris40_markers_metres_and_provenance(walk):
    assert walk.names == RRIS40_LABELS and walk.points.shape == (800, 40, 3)
    assert np.isfinite(walk.points).all() and walk.frame_rate == 200.0
    np.testing.assert_allclose(walk.time_s[:3], [0.0, 0.005, 0.01])
    meta = walk.metadata
    assert meta["simulated"] is True and meta["generator"] == "procedural_walk" and meta["seed"] == 3
    assert meta["height_m"] == 1.70 and meta["speed_m_s"] == 1.2 and meta["pelvis_width_m"] == pytest.approx(0.24)
    # Comfortable walking at 1.2 m/s: about 100-120 steps/min (stride length × cadence / 120 = speed).
    assert 100 <= meta["cadence_steps_per_min"] <= 120
    assert meta["stride_length_m"] * meta["cadence_steps_per_min"] / 120 == pytest.approx(1.2)


def test_same_seed_same_subject_and_generator_state_is_recorded():
    a, b = procedural_walk(50, rng=11), procedural_walk(50, rng=11)
    np.testing.assert_array_equal(a.points, b.points)
    assert not np.allclose(a.points, procedural_walk(50, rng=12).points)
    generator = np.random.default_rng(11)
    from_generator = procedural_walk(50, rng=generator)
    restored = np.random.default_rng()
    restored.bit_generator.state = from_generator.metadata["rng_state"]
    np.testing.assert_array_equal(procedural_walk(50, rng=restored).points, from_generator.points)


def test_bell_and_brand_hip_centres_lie_inside_the_pelvis(walk):
    rasis, lasis, rpsis, lpsis = (walk.marker(n) for n in ("RASIS", "LASIS", "RPSIS", "LPSIS"))
    right, left = hip_joint_centres(rasis, lasis, rpsis, lpsis, JointCentreConfig.c_motion())
    origin = 0.5 * (rasis + lasis)
    lateral = (rasis - lasis) / np.linalg.norm(rasis - lasis, axis=1, keepdims=True)
    up = np.cross(lateral, origin - 0.5 * (rpsis + lpsis))
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    anterior = np.cross(up, lateral)
    depth = np.einsum("fd,fd->f", origin - 0.5 * (rpsis + lpsis), anterior)
    for centre, sign in ((right, 1), (left, -1)):
        offset = centre - origin
        x = np.einsum("fd,fd->f", offset, lateral) * sign
        y = np.einsum("fd,fd->f", offset, anterior)
        z = np.einsum("fd,fd->f", offset, up)
        half_width = 0.5 * np.linalg.norm(rasis - lasis, axis=1)
        assert np.all((x > 0.05) & (x < half_width))  # lateral of the midline, medial of the ASIS
        assert np.all((y < 0) & (y > -depth))  # between the ASIS and PSIS planes
        assert np.all((z < -0.05) & (z > -0.12))  # 5-12 cm below the ASIS-PSIS plane
    # Bell & Brand puts the hip centres about 0.36 × 0.24 m apart × 2 ≈ 0.17 m, as the body was built.
    assert np.linalg.norm(right - left, axis=1).mean() == pytest.approx(0.18, abs=0.02)


def test_segment_lengths_and_widths_are_anthropometric(walk):
    height = walk.metadata["height_m"]
    rasis, lasis, rpsis, lpsis = (walk.marker(n) for n in ("RASIS", "LASIS", "RPSIS", "LPSIS"))
    right_hip, left_hip = hip_joint_centres(rasis, lasis, rpsis, lpsis, JointCentreConfig.c_motion())
    for side, hip in (("R", right_hip), ("L", left_hip)):
        knee = _mid(walk, side + "FLE", side + "FME")
        ankle = _mid(walk, side + "FAL", side + "TAM")
        thigh = np.linalg.norm(hip - knee, axis=1)
        shank = np.linalg.norm(knee - ankle, axis=1)
        # Winter (2009): thigh 0.245 H, shank 0.246 H; Bell & Brand vs the built-in centre: within 2.5 cm.
        assert thigh.mean() == pytest.approx(0.245 * height, abs=0.025) and thigh.std() < 0.01
        assert shank.mean() == pytest.approx(0.246 * height, abs=0.012) and shank.std() < 0.005
        knee_width = np.linalg.norm(walk.marker(side + "FLE") - walk.marker(side + "FME"), axis=1)
        assert 0.09 < knee_width.mean() < 0.12
        ankle_width = np.linalg.norm(walk.marker(side + "FAL") - walk.marker(side + "TAM"), axis=1)
        assert 0.06 < ankle_width.mean() < 0.09
        elbow = _mid(walk, side + "HLE", side + "HME")
        wrist = _mid(walk, side + "RSP", side + "USP")
        assert np.linalg.norm(elbow - wrist, axis=1).mean() == pytest.approx(0.146 * height, abs=0.015)
    assert np.linalg.norm(rasis - lasis, axis=1).mean() == pytest.approx(0.24, abs=0.012)
    head = walk.points[:, [walk.index(n) for n in ("RHEAD", "LHEAD")], 2]
    assert head.mean() == pytest.approx(0.938 * height, abs=0.06)  # walking is a few cm lower than standing


def test_walks_along_x_at_the_requested_speed_with_planted_feet(walk):
    pelvis = 0.25 * sum(walk.marker(n) for n in ("RASIS", "LASIS", "RPSIS", "LPSIS"))
    duration = walk.time_s[-1] - walk.time_s[0]
    assert (pelvis[-1, 0] - pelvis[0, 0]) / duration == pytest.approx(1.2, rel=0.02)
    assert np.ptp(pelvis[:, 1]) < 0.08 and 0.02 < np.ptp(pelvis[:, 2]) < 0.08
    assert abs(pelvis[:, 0].mean()) < 0.1  # the path is centred on the origin
    for label in ("RFCC", "RFMT1", "RFMT5", "LFCC", "LFMT1", "LFMT5"):
        z = walk.marker(label)[:, 2]
        assert z.min() > 0.0  # never below the floor
        on_floor = z < z.min() + 0.003
        speed = np.linalg.norm(np.diff(walk.marker(label)[:, :2], axis=0), axis=1) * walk.frame_rate
        assert on_floor.mean() > 0.03 and np.median(speed[on_floor[1:]]) < 0.12  # no sliding in stance
    # The heel-marker height repeats once per stride (autocorrelation peak at 120 / cadence seconds).
    heel = walk.marker("RFCC")[:, 2] - walk.marker("RFCC")[:, 2].mean()
    correlation = np.correlate(heel, heel, "full")[heel.size:]
    lag = (np.argmax(correlation[60:]) + 61) / walk.frame_rate
    assert lag == pytest.approx(120 / walk.metadata["cadence_steps_per_min"], abs=0.02)
    # The left leg runs half a stride behind the right one.
    left = walk.marker("LFCC")[:, 2] - walk.marker("LFCC")[:, 2].mean()
    cross = np.correlate(left, heel, "full")[heel.size - 1:]
    half = 60 / walk.metadata["cadence_steps_per_min"] * walk.frame_rate
    assert abs(np.argmax(cross[: int(1.5 * half)]) - half) < 0.05 * walk.frame_rate


def test_height_scales_the_body():
    short, tall = procedural_walk(100, rng=1, height_m=1.5), procedural_walk(100, rng=1, height_m=1.9)
    width = [np.linalg.norm(w.marker("RFLE") - w.marker("RFME"), axis=1).mean() for w in (short, tall)]
    assert width[1] / width[0] == pytest.approx(1.9 / 1.5, rel=0.05)
    assert tall.marker("C7")[:, 2].mean() > short.marker("C7")[:, 2].mean() + 0.3
    assert tall.metadata["stride_length_m"] > short.metadata["stride_length_m"]


@pytest.mark.parametrize("kwargs", [
    {"n_frames": 0}, {"n_frames": 10, "height_m": 3.0}, {"n_frames": 10, "speed_m_s": 0.1},
    {"n_frames": 10, "frame_rate": -1.0}, {"n_frames": 10, "pelvis_width_m": 0.6}, {"n_frames": 2.5},
])
def test_rejects_parameters_out_of_range(kwargs):
    with pytest.raises(InvalidConfig):
        procedural_walk(**kwargs)
