"""The API's JSON form of markers (``anatomocap-markers`` version 1)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from anatomocap.core.trajectories import Trajectories

MARKERS_JSON_FORMAT = "anatomocap-markers"


def markers_json_text(markers: Trajectories, *, ray_count: np.ndarray | None = None,
                      max_ray_distance_m: np.ndarray | None = None) -> str:
    """The markers as ``anatomocap-markers`` version 1 JSON.

    Members: ``names`` (K,), ``frame_rate`` (Hz), ``time_s`` (F,), ``positions_mm`` (F, K, 3) with ``null``
    for a missing marker, ``metadata``; with diagnostics also ``ray_count`` (F, K) and
    ``max_ray_distance_mm`` (F, K, ``null`` where no estimate).
    """
    def rounded(values: np.ndarray) -> list:
        return [None if not np.isfinite(v) else round(float(v), 6) for v in values]

    points_mm = markers.points * 1e3
    present = np.isfinite(points_mm).all(axis=-1)
    positions = [[rounded(points_mm[f, k]) if present[f, k] else None for k in range(len(markers.names))]
                 for f in range(markers.n_frames)]
    document: dict[str, Any] = {
        "format": MARKERS_JSON_FORMAT,
        "version": 1,
        "units": {"position": "mm", "time": "s"},
        "names": list(markers.names),
        "frame_rate": markers.frame_rate,
        "time_s": [round(float(t), 9) for t in markers.time_s],
        "positions_mm": positions,
        "metadata": markers.metadata,
    }
    if ray_count is not None:
        document["ray_count"] = np.asarray(ray_count, dtype=int).tolist()
    if max_ray_distance_m is not None:
        document["max_ray_distance_mm"] = [rounded(row) for row in np.asarray(max_ray_distance_m) * 1e3]
    return json.dumps(document, separators=(",", ":"), allow_nan=False)
