"""The compact columnar binary form of markers (``anatomocap-markers-f32``): bytes read by hand at the documented
offsets, round trips with and without diagnostics, and clear errors for what is not this format."""

import json
import struct

import numpy as np
import pytest

from anatomocap.core.errors import InvalidTrajectories
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.markers_f32 import markers_f32_bytes, read_markers_f32


def _trajectories(n_frames=7, names=("RASIS", "LASIS", "RPSIS"), rate=50.0):
    points = np.random.default_rng(5).uniform(-2.0, 2.0, (n_frames, len(names), 3))
    points[2, 1] = np.nan
    return Trajectories(points, names, rate, 0.25 + np.arange(n_frames) / rate, {"simulated": True})


def test_layout_read_by_hand():
    one = Trajectories(np.array([[[0.001, -2.5, 1.25], [np.nan, 0.0, 0.0]],
                                 [[0.002, -2.0, 1.0], [0.5, 0.25, 0.125]]]), ("A", "B"), 30.0)
    data = markers_f32_bytes(one, ray_count=[[3, 0], [2, 4]], max_ray_distance_m=[[0.0125, np.nan], [0.0, 0.5]])
    assert data[:4] == b"AMF1"
    (length,) = struct.unpack("<I", data[4:8])
    assert (8 + length) % 8 == 0
    header = json.loads(data[8:8 + length])
    assert header["format"] == "anatomocap-markers-f32" and header["version"] == 1
    assert header["names"] == ["A", "B"] and header["n_frames"] == 2 and header["frame_rate"] == 30.0
    base = 8 + length
    spec = header["arrays"]
    assert spec["positions_mm"]["shape"] == [2, 3, 2] and spec["positions_mm"]["dtype"] == "float32"
    assert all(s["offset"] % 8 == 0 for s in spec.values())

    def at(name, fmt, index):
        return struct.unpack_from(fmt, data, base + spec[name]["offset"] + index * struct.calcsize(fmt))[0]

    assert [at("time_s", "<d", f) for f in range(2)] == [0.0, 1 / 30]
    # Marker-major: A's x over both frames, then A's y, …, then B's x.
    assert [at("positions_mm", "<f", i) for i in range(4)] == [1.0, 2.0, -2500.0, -2000.0]
    assert np.isnan(at("positions_mm", "<f", 6)) and at("positions_mm", "<f", 7) == 500.0
    assert [at("ray_count", "<B", i) for i in range(4)] == [3, 2, 0, 4]
    assert at("max_ray_distance_mm", "<f", 0) == 12.5 and np.isnan(at("max_ray_distance_mm", "<f", 2))


@pytest.mark.parametrize(("with_rays", "with_distance"), [(False, False), (True, False), (True, True)])
def test_round_trip(with_rays, with_distance):
    original = _trajectories()
    shape = original.points.shape[:2]
    rays = np.random.default_rng(6).integers(0, 9, shape) if with_rays else None
    distance = np.random.default_rng(7).uniform(0, 0.05, shape) if with_distance else None
    again = read_markers_f32(markers_f32_bytes(original, ray_count=rays, max_ray_distance_m=distance))
    t = again.trajectories
    assert t.names == original.names and t.frame_rate == 50.0 and t.metadata == {"simulated": True}
    np.testing.assert_array_equal(t.time_s, original.time_s)
    np.testing.assert_allclose(t.points, original.points, rtol=1e-7, atol=1e-9)
    assert np.isnan(t.points[2, 1]).all()
    if with_rays:
        np.testing.assert_array_equal(again.ray_count, rays)
    else:
        assert again.ray_count is None
    if with_distance:
        np.testing.assert_allclose(again.max_ray_distance_m, distance, rtol=1e-7)
    else:
        assert again.max_ray_distance_m is None


def test_bad_inputs_are_named():
    markers = _trajectories()
    with pytest.raises(InvalidTrajectories, match="do not fit"):
        markers_f32_bytes(markers, ray_count=np.full(markers.points.shape[:2], 300))
    with pytest.raises(InvalidTrajectories, match=r"ray_count has shape \(2, 2\)"):
        markers_f32_bytes(markers, ray_count=np.zeros((2, 2)))
    with pytest.raises(InvalidTrajectories, match="no AMF1 magic"):
        read_markers_f32(b'{"names": []}')
    data = markers_f32_bytes(markers)
    with pytest.raises(InvalidTrajectories, match="past the document"):
        read_markers_f32(data[:-8])
