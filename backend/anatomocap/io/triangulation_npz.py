"""Per-point triangulation diagnostics as ``.npz``: which cameras, how many rays, maxRayDistance.

Arrays: ``camera_names`` (C,), ``marker_names`` (K,), ``camera_mask`` uint32 (F, K) (bit c = camera c),
``ray_count`` int32 (F, K), ``max_ray_distance_m`` float (F, K), ``method`` (str).
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from anatomocap.core.triangulation import TriangulationResult
from anatomocap.io._files import atomic_path


def write_triangulation_diagnostics(result: TriangulationResult, camera_names: Sequence[str],
                                    marker_names: Sequence[str], path: str | os.PathLike, *,
                                    uncovered: np.ndarray | None = None) -> None:
    """Write the diagnostics of a triangulation atomically (the points go to a marker file); ``uncovered``
    (F, K) bool, the points with a ray through an image region the calibration did not cover, when known."""
    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        np.savez_compressed(handle, camera_names=np.array(list(camera_names)),
                            marker_names=np.array(list(marker_names)), camera_mask=result.camera_mask,
                            ray_count=result.ray_count, max_ray_distance_m=result.max_ray_distance_m,
                            method=np.array(result.method),
                            **({} if uncovered is None else {"uncovered": np.asarray(uncovered, dtype=bool)}))
