"""Marker trajectories as CSV: one row per frame, for spreadsheets and scripts.

Columns: ``frame`` (0-based frame index k), ``time_s``, then per marker ``<name>_x_mm``, ``<name>_y_mm``,
``<name>_z_mm`` and, when given, ``<name>_ray_count`` and ``<name>_max_ray_distance_mm`` (the triangulation's
quality figures, ALGORITHMS.md §3). A blank cell is a missing value. The file carries no frame rate: the
reader takes it from the time column (or from its caller, for a single frame). Filled samples (a temporal
model's bridged gaps: a position with ray count 0) are listed in a comment line ``# FILLED NAME:FIRST-LAST;...``
(``anatomocap.io.filled_runs``), read back into the metadata.
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass

import numpy as np

from anatomocap.core.errors import InvalidTrajectories
from anatomocap.core.trajectories import Trajectories
from anatomocap.io import marker_sources
from anatomocap.io._files import atomic_path
from anatomocap.io._marker_files import marker_text
from anatomocap.io._text import format_rows
from anatomocap.io.filled_runs import FILLED_KEY, parse_run_strings, run_strings

_AXES = ("_x_mm", "_y_mm", "_z_mm")
_RAY_COUNT = "_ray_count"
#: First line of a CSV made from simulated data (lines starting with ``#`` are comments).
SIMULATED_COMMENT = "# SIMULATED data"
_MAX_RAY_DISTANCE = "_max_ray_distance_mm"
#: Start of the comment line listing filled samples (``anatomocap.io.filled_runs``).
FILLED_COMMENT = "# FILLED "


@dataclass(frozen=True, eq=False)
class MarkersCsv:
    """What a marker CSV holds.

    Attributes:
        trajectories: (F, K, 3) metres.
        ray_count: (F, K) int rays per estimate, or None when the file has no ray-count columns.
        max_ray_distance_m: (F, K) metres, NaN where blank, or None when the file has no such columns.
    """

    trajectories: Trajectories
    ray_count: np.ndarray | None = None
    max_ray_distance_m: np.ndarray | None = None


def per_marker_array(values, shape: tuple[int, int], what: str, dtype) -> np.ndarray | None:
    """``values`` as a (frames, markers) array of ``dtype`` (None stays None); InvalidTrajectories otherwise."""
    if values is None:
        return None
    array = np.asarray(values, dtype=dtype)
    if array.shape != shape:
        raise InvalidTrajectories(f"{what} has shape {array.shape}, expected (frames, markers) = {shape}",
                                  field=what, shape=list(array.shape))
    return array


def markers_csv_text(trajectories: Trajectories, *, ray_count: np.ndarray | None = None,
                     max_ray_distance_m: np.ndarray | None = None) -> str:
    """Serialise trajectories (and, optionally, per-estimate quality figures) as CSV text.

    Args:
        trajectories: (F, K, 3) metres.
        ray_count: (F, K) non-negative integers (0 where there is no estimate).
        max_ray_distance_m: (F, K) metres, NaN where there is no estimate; written in mm.

    Raises:
        InvalidTrajectories: an extra array of the wrong shape, negative ray counts, or empty names.
    """
    shape = trajectories.points.shape[:2]
    rays = per_marker_array(ray_count, shape, "ray_count", np.int64)
    distance_mm = per_marker_array(max_ray_distance_m, shape, "max_ray_distance_m", np.float64)
    if rays is not None and (rays < 0).any():
        raise InvalidTrajectories("ray_count holds negative values", field="ray_count")
    if distance_mm is not None:
        distance_mm = distance_mm * 1e3
    empty = [n for n in trajectories.names if not n.strip()]
    if empty:
        raise InvalidTrajectories("marker names cannot be empty in a CSV header", names=empty)
    columns = ["frame", "time_s"]
    per_marker = ["%.6f"] * 3
    for name in trajectories.names:
        columns += [name + axis for axis in _AXES]
        if rays is not None:
            columns.append(name + _RAY_COUNT)
        if distance_mm is not None:
            columns.append(name + _MAX_RAY_DISTANCE)
    if rays is not None:
        per_marker.append("%d")
    if distance_mm is not None:
        per_marker.append("%.6f")
    points_mm = trajectories.points * 1e3
    points_mm[~np.isfinite(points_mm).all(axis=-1)] = np.nan
    n_frames, n_markers = shape
    cells = [points_mm] + [extra[..., None] for extra in (rays, distance_mm) if extra is not None]
    table = np.column_stack([np.arange(n_frames), trajectories.time_s,
                             np.concatenate(cells, axis=2).reshape(n_frames, n_markers * len(per_marker))])
    buffer = io.StringIO()
    if trajectories.metadata.get("simulated", False):
        buffer.write(SIMULATED_COMMENT + "\n")
    for comment in marker_sources.csv_comments(trajectories.metadata):
        buffer.write(comment + "\n")
    filled = run_strings(trajectories.metadata.get(FILLED_KEY) or [])
    if filled:
        buffer.write(FILLED_COMMENT + ";".join(filled) + "\n")
    csv.writer(buffer, lineterminator="\n").writerow(columns)
    buffer.write(format_rows(table, ["%d", "%.9f", *per_marker * n_markers], ","))
    return buffer.getvalue()


def write_markers_csv(trajectories: Trajectories, path: str | os.PathLike, *,
                      ray_count: np.ndarray | None = None,
                      max_ray_distance_m: np.ndarray | None = None) -> None:
    """Write a marker CSV atomically. See ``markers_csv_text``."""
    text = markers_csv_text(trajectories, ray_count=ray_count, max_ray_distance_m=max_ray_distance_m)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def _layout(columns: list[str], source: str) -> tuple[list[str], bool, bool]:
    """Marker names and whether ray-count / ray-distance columns follow each marker's x, y, z."""
    if columns[:2] != ["frame", "time_s"]:
        raise InvalidTrajectories(f"{source}: the first columns must be 'frame' and 'time_s', got "
                                  f"{columns[:2]}", source=source)
    rest = columns[2:]
    if not rest or not rest[0].endswith(_AXES[0]):
        raise InvalidTrajectories(f"{source}: no '<name>_x_mm' column after 'time_s'", source=source)
    name = rest[0][: -len(_AXES[0])]
    with_rays = len(rest) > 3 and rest[3] == name + _RAY_COUNT
    after = 4 if with_rays else 3
    with_distance = len(rest) > after and rest[after] == name + _MAX_RAY_DISTANCE
    group = 3 + with_rays + with_distance
    if len(rest) % group:
        raise InvalidTrajectories(f"{source}: {len(rest)} marker columns do not form groups of {group}",
                                  source=source)
    names = []
    for start in range(0, len(rest), group):
        name = rest[start][: -len(_AXES[0])]
        expected = [name + axis for axis in _AXES]
        expected += [name + _RAY_COUNT] if with_rays else []
        expected += [name + _MAX_RAY_DISTANCE] if with_distance else []
        if rest[start:start + group] != expected:
            raise InvalidTrajectories(f"{source}: columns {rest[start:start + group]} are not {expected}",
                                      source=source, columns=rest[start:start + group])
        names.append(name)
    return names, with_rays, with_distance


def parse_markers_csv(text: str, source: str = "<string>", *, frame_rate: float | None = None) -> MarkersCsv:
    """Parse marker CSV text written by ``markers_csv_text``.

    Args:
        text: the whole file.
        source: file name used in error messages.
        frame_rate: frames per second; default: 1 / median step of the time column (needs two frames).

    Raises:
        InvalidTrajectories: a header that is not this layout, a row of another width, a cell that is not a
            number, or no way to know the frame rate.
    """
    lines = text.splitlines()
    comments = [line for line in lines if line.startswith("#")]
    rows = list(csv.reader(io.StringIO("\n".join(line for line in lines if not line.startswith("#")))))
    if not rows:
        raise InvalidTrajectories(f"{source}: empty file", source=source)
    names, with_rays, with_distance = _layout(rows[0], source)
    group = 3 + with_rays + with_distance
    width = 2 + group * len(names)
    body = [row for row in rows[1:] if row]
    data = np.empty((len(body), width))
    for index, row in enumerate(body):
        if len(row) != width:
            raise InvalidTrajectories(f"{source}: line {index + 2} has {len(row)} cells, expected {width}",
                                      source=source, line=index + 2)
        try:
            data[index] = [float(c) if c.strip() else math.nan for c in row]
        except ValueError as exc:
            raise InvalidTrajectories(f"{source}: line {index + 2} holds a cell that is not a number ({exc})",
                                      source=source, line=index + 2) from exc
    time_s = data[:, 1]
    if frame_rate is None:
        steps = np.diff(time_s)
        if steps.size == 0 or not np.median(steps) > 0:
            raise InvalidTrajectories(f"{source}: the frame rate cannot be told from {len(body)} time "
                                      "stamp(s); pass frame_rate", source=source)
        frame_rate = float(1.0 / np.median(steps))
    groups = data[:, 2:].reshape(len(body), len(names), group)
    points = groups[..., :3] * 1e-3
    ray_count = None
    if with_rays:
        counts = groups[..., 3]
        if not np.isfinite(counts).all() or (counts != np.round(counts)).any() or (counts < 0).any():
            raise InvalidTrajectories(f"{source}: ray counts must be non-negative integers", source=source)
        ray_count = counts.astype(np.int64)
    distance = groups[..., group - 1] * 1e-3 if with_distance else None
    metadata = {"source": source, "format": "csv", "units": "mm",
                **({"simulated": True} if SIMULATED_COMMENT in comments else {})}
    for comment in comments:
        if comment.startswith(FILLED_COMMENT):
            metadata[FILLED_KEY] = parse_run_strings(comment[len(FILLED_COMMENT):].split(";"), source)
    try:
        trajectories = Trajectories(points, tuple(names), frame_rate, time_s, metadata)
        sources = marker_sources.from_csv_comments(comments, names)
        if sources is not None:
            trajectories.metadata["marker_sources"] = sources
    except InvalidTrajectories as exc:
        raise InvalidTrajectories(f"{source}: {exc.detail}", source=source, **exc.fields) from exc
    return MarkersCsv(trajectories, ray_count, distance)


def read_markers_csv(path: str | os.PathLike, *, frame_rate: float | None = None) -> MarkersCsv:
    """Read a marker CSV. See ``parse_markers_csv``.

    Raises:
        InvalidTrajectories: the file cannot be read as text, or ``parse_markers_csv``'s cases.
    """
    return parse_markers_csv(marker_text(path, "marker CSV"), source=str(path), frame_rate=frame_rate)
