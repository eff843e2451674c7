"""Writes markers.f32: a small ``anatomocap-markers-f32`` document (2 markers, 4 frames, gaps, diagnostics) made
by the service's own writer, the oracle of markerColumns.test.ts and plotData.test.ts.

Run from the repository root:
    PYTHONPATH=backend .venv/bin/python frontend/src/features/trial-review/__fixtures__/make_markers_f32.py
"""

from pathlib import Path

import numpy as np

from anatomocap.core.trajectories import Trajectories
from anatomocap.io.markers_f32 import markers_f32_bytes

nan = np.nan
points_mm = np.array([
    [[1, 2, 3], [10, 20, 30]],
    [[nan, nan, nan], [11, 21, 31]],
    [[nan, nan, nan], [12, 22, 32]],
    [[4, 5, 6], [nan, nan, nan]],
], dtype=float)
markers = Trajectories(points_mm / 1e3, ("RASIS", "LASIS"), 50.0, metadata={"simulated": True})
ray_count = np.array([[3, 5], [0, 4], [0, 6], [2, 0]])
max_ray_distance_mm = np.array([[1.5, 2.5], [nan, 4], [nan, 3], [9, nan]])
data = markers_f32_bytes(markers, ray_count=ray_count, max_ray_distance_m=max_ray_distance_mm / 1e3)
(Path(__file__).parent / "markers.f32").write_bytes(data)
