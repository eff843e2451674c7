"""The TRC and CSV writers format blocks of rows, not values: their text equals, byte for byte, the text of
the cell-by-cell writers they replaced (kept here, literally, as the reference)."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest

from anatomocap.core.trajectories import Trajectories
from anatomocap.io._text import BLOCK_ROWS, format_rows
from anatomocap.io.csv_markers import markers_csv_text
from anatomocap.io.trc import trc_text


def _reference_trc_rows(trajectories: Trajectories, units: str, y_up: bool) -> list[str]:
    """The data rows as the former writer made them: one ``str.format`` per cell."""
    points = trajectories.points[..., [1, 2, 0]] if y_up else trajectories.points
    values = points / {"mm": 1e-3, "cm": 1e-2, "m": 1.0}[units]
    values[~np.isfinite(values).all(axis=-1)] = np.nan
    cell = f"{{:.{ {'mm': 6, 'cm': 7, 'm': 9}[units] }f}}".format
    flat = values.reshape(values.shape[0], -1)
    return ["\t".join([str(frame), f"{time_s:.9f}", *("" if math.isnan(v) else cell(v) for v in row.tolist())])
            for frame, (time_s, row) in enumerate(zip(trajectories.time_s, flat, strict=True), start=1)]


def _reference_csv(trajectories: Trajectories, rays, distance_m) -> str:
    """The former CSV writer's rows (csv.writer, one f-string per cell), header included."""
    points_mm = trajectories.points * 1e3
    points_mm[~np.isfinite(points_mm).all(axis=-1)] = np.nan
    distance_mm = None if distance_m is None else distance_m * 1e3
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    columns = ["frame", "time_s"]
    for name in trajectories.names:
        columns += [name + axis for axis in ("_x_mm", "_y_mm", "_z_mm")]
        columns += [name + "_ray_count"] if rays is not None else []
        columns += [name + "_max_ray_distance_mm"] if distance_mm is not None else []
    writer.writerow(columns)

    def mm(value: float) -> str:
        return "" if math.isnan(value) else f"{value:.6f}"

    for frame in range(points_mm.shape[0]):
        row = [str(frame), f"{trajectories.time_s[frame]:.9f}"]
        for k in range(points_mm.shape[1]):
            row += [mm(v) for v in points_mm[frame, k].tolist()]
            if rays is not None:
                row.append(str(int(rays[frame, k])))
            if distance_mm is not None:
                row.append(mm(float(distance_mm[frame, k])))
        writer.writerow(row)
    return buffer.getvalue()


def _awkward_trajectories(n_frames: int, n_markers: int, seed: int) -> Trajectories:
    """Values that stress formatting: gaps, partial NaN, ±0, tiny and huge magnitudes, halfway decimals."""
    rng = np.random.default_rng(seed)
    points = rng.normal(0.0, 1.5, (n_frames, n_markers, 3))
    points[rng.random((n_frames, n_markers)) < 0.1] = np.nan
    points[rng.random((n_frames, n_markers, 3)) < 0.02] = np.nan
    points.flat[rng.integers(0, points.size, 20)] = -0.0
    points.flat[rng.integers(0, points.size, 20)] = rng.normal(0, 1e-9, 20)
    points.flat[rng.integers(0, points.size, 20)] = rng.normal(0, 1e4, 20)
    points.flat[rng.integers(0, points.size, 20)] = rng.integers(-10**6, 10**6, 20) / 2e9  # x.xxxxxx5 mm
    return Trajectories(points, tuple(f"M{k}" for k in range(n_markers)), 100.0)


@pytest.mark.parametrize(("units", "y_up"), [("mm", False), ("cm", True), ("m", False)])
def test_trc_rows_equal_the_cell_by_cell_writer(units, y_up):
    trajectories = _awkward_trajectories(BLOCK_ROWS + 37, 5, seed=1)
    text = trc_text(trajectories, units=units, y_up=y_up)
    rows = text.split("\n")[6:-1]
    assert rows == _reference_trc_rows(trajectories, units, y_up)
    assert text.endswith("\n") and not text.endswith("\n\n")


@pytest.mark.parametrize(("with_rays", "with_distance"), [(False, False), (True, False), (True, True)])
def test_csv_equals_the_cell_by_cell_writer(with_rays, with_distance):
    trajectories = _awkward_trajectories(BLOCK_ROWS * 2 + 1, 4, seed=2)
    rng = np.random.default_rng(3)
    rays = rng.integers(0, 9, trajectories.points.shape[:2]) if with_rays else None
    distance = np.where(rng.random(trajectories.points.shape[:2]) < 0.2, np.nan,
                        rng.random(trajectories.points.shape[:2]) * 0.05) if with_distance else None
    assert (markers_csv_text(trajectories, ray_count=rays, max_ray_distance_m=distance)
            == _reference_csv(trajectories, rays, distance))


def test_no_frames_gives_the_header_only():
    empty = Trajectories(np.zeros((0, 2, 3)), ("A", "B"), 50.0)
    assert trc_text(empty).endswith("X1\tY1\tZ1\tX2\tY2\tZ2\n\n")
    assert markers_csv_text(empty).count("\n") == 1


def test_format_rows_checks_its_width():
    with pytest.raises(ValueError, match=r"\(F, 2\)"):
        format_rows(np.zeros((3, 3)), ["%d", "%.1f"], ",")
