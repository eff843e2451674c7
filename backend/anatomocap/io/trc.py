"""TRC marker files (OpenSim / Motion Analysis "PathFileType 4" text format).

Layout (tab-separated)::

    PathFileType  4  (X/Y/Z)  <file name>
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
    <the eight values>
    Frame#  Time  <name 1>  ''  ''  <name 2>  ''  '' ...
    ''  ''  X1  Y1  Z1  X2  Y2  Z2 ...
    <blank line (optional when reading)>
    <one row per frame: frame number, time in seconds, 3 values per marker; a blank cell = no value>

Units come from the header (``mm``, ``cm`` or ``m``); the returned trajectories are in metres.

Axes. By default the file holds the world frame of the trajectories unchanged. With ``y_up=True`` the
writer rotates the project's Z-up world into OpenSim's Y-up frame the way Pose2Sim does:
``TRC (X, Y, Z) = world (Y, Z, X)``, a cyclic permutation (a proper rotation, right-handed, det = +1), and
the reader applies the inverse, ``world (X, Y, Z) = TRC (Z, X, Y)``. This is the convention of
``shared/data/video/pose2sim-demo/reference/pose2sim-body25b-triangulated.trc``: read with ``y_up=True``
and projected through that trial's calibration, its joints land on the 2D detections Pose2Sim triangulated
them from (tests/io/test_trc.py).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from anatomocap.core.errors import InvalidTrajectories
from anatomocap.core.trajectories import Trajectories
from anatomocap.io import marker_sources
from anatomocap.io._files import atomic_path
from anatomocap.io._marker_files import check_frame_count, file_error, file_trajectories, marker_text
from anatomocap.io._text import format_rows
from anatomocap.io.filled_runs import FILLED_KEY, parse_run_strings, run_strings

#: Metres per file unit, for the units the TRC and C3D readers accept.
METRES_PER_UNIT: dict[str, float] = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}

#: Axis order of ``y_up`` files: TRC (X, Y, Z) = world[..., Y_UP_AXES] = world (Y, Z, X).
Y_UP_AXES: tuple[int, int, int] = (1, 2, 0)
#: Inverse order: world (X, Y, Z) = TRC[..., WORLD_FROM_Y_UP_AXES] = TRC (Z, X, Y).
WORLD_FROM_Y_UP_AXES: tuple[int, int, int] = (2, 0, 1)

_HEADER_KEYS = ("DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units", "OrigDataRate",
                "OrigDataStartFrame", "OrigNumFrames")
_DECIMALS = {"mm": 6, "cm": 7, "m": 9}



def _header_int(header: dict[str, str], key: str, source: str) -> int:
    try:
        return int(header[key].strip())
    except (KeyError, ValueError) as exc:
        raise file_error(source, f"header value {key} is missing or not an integer ({header.get(key)!r})",
                         field=key) from exc


#: The first-line field that marks a file as made from simulated data.
SIMULATED_TAG = "SIMULATED"
#: Prefix of the first line's field listing filled samples (``anatomocap.io.filled_runs``).
FILLED_TAG = "FILLED="


def parse_trc(text: str, source: str = "<string>", *, y_up: bool = False) -> Trajectories:
    """Parse TRC text into trajectories in metres.

    Args:
        text: the whole file.
        source: file name used in error messages and metadata.
        y_up: the file is in OpenSim's Y-up frame written by ``write_trc(..., y_up=True)`` (or by Pose2Sim):
            undo it, ``world (X, Y, Z) = TRC (Z, X, Y)``.

    Returns:
        (F, K, 3) positions in metres, NaN where a cell is blank or NaN; ``time_s`` from the Time column;
        ``frame_rate`` from DataRate. Metadata: ``source``, ``format``, ``units``, ``frame_numbers`` (first,
        last), ``y_up``.

    Raises:
        InvalidTrajectories: not a TRC file, a header value missing or malformed, unknown units, a marker
            count that disagrees with NumMarkers, a row with too many cells or a non-number, or a row count
            that disagrees with NumFrames (a truncated file).
    """
    lines = text.splitlines()
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise file_error(source, "not a TRC file: the first line must start with 'PathFileType' and five header "
                                 "lines must follow")
    keys = [k.strip() for k in lines[1].split("\t")]
    values = [v.strip() for v in lines[2].split("\t")]
    header = dict(zip(keys, values, strict=False))
    missing = [k for k in ("DataRate", "NumFrames", "NumMarkers", "Units") if k not in header]
    if missing:
        raise file_error(source, f"header line 2 lacks {missing}", missing=missing)
    try:
        rate = float(header["DataRate"])
    except ValueError as exc:
        raise file_error(source, f"DataRate is not a number ({header['DataRate']!r})", field="DataRate") from exc
    n_frames = _header_int(header, "NumFrames", source)
    n_markers = _header_int(header, "NumMarkers", source)
    units = header["Units"].lower()
    if units not in METRES_PER_UNIT:
        raise file_error(source, f"unknown units {header['Units']!r} (expected one of {sorted(METRES_PER_UNIT)})",
                         field="Units", units=header["Units"])
    name_cells = lines[3].split("\t")
    if [c.strip() for c in name_cells[:2]] != ["Frame#", "Time"]:
        raise file_error(source, f"line 4 must start with 'Frame#' and 'Time', got {name_cells[:2]}")
    names = [c.strip() for c in name_cells[2:] if c.strip()]
    if len(names) != n_markers:
        raise file_error(source, f"header says NumMarkers={n_markers} but line 4 names {len(names)} markers",
                         markers=n_markers, names=len(names))
    width = 2 + 3 * n_markers
    rows = []
    for line_number, line in enumerate(lines[5:], start=6):
        if not line.strip():
            continue
        cells = [c.strip() for c in line.split("\t")]
        if len(cells) > width:
            if any(cells[width:]):
                raise file_error(source, f"line {line_number} has {len(cells)} cells, more than the {width} of "
                                         f"{n_markers} markers", line=line_number)
            cells = cells[:width]
        cells += [""] * (width - len(cells))
        try:
            rows.append([float(c) if c else math.nan for c in cells])
        except ValueError as exc:
            raise file_error(source, f"line {line_number} holds a cell that is not a number ({exc})",
                             line=line_number) from exc
    check_frame_count(source, "NumFrames", n_frames, len(rows))
    data = np.array(rows, dtype=np.float64).reshape(n_frames, width)
    points = data[:, 2:].reshape(n_frames, n_markers, 3) * METRES_PER_UNIT[units]
    if y_up:
        points = points[..., list(WORLD_FROM_Y_UP_AXES)]
    frames = data[:, 0]
    if n_frames and not np.isfinite(data[:, :2]).all():
        raise file_error(source, "a data row lacks its frame number or time")
    metadata = {"source": source, "format": "trc", "units": units, "y_up": bool(y_up),
                "frame_numbers": [int(frames[0]), int(frames[-1])] if n_frames else []}
    tags = [c.strip() for c in lines[0].split("\t")[4:]]
    if SIMULATED_TAG in tags:
        metadata["simulated"] = True
    sources = marker_sources.from_trc_fields(lines[0].split("\t")[4:], names)
    if sources is not None:
        metadata["marker_sources"] = sources
    for tag in tags:
        if tag.startswith(FILLED_TAG):
            metadata[FILLED_KEY] = parse_run_strings(tag[len(FILLED_TAG):].split(";"), source)
    return file_trajectories(source, points, names, rate, data[:, 1], metadata)


def read_trc(path: str | os.PathLike, *, y_up: bool = False) -> Trajectories:
    """Read a TRC file. See ``parse_trc``.

    Raises:
        InvalidTrajectories: the file cannot be read as text, or ``parse_trc``'s cases.
    """
    return parse_trc(marker_text(path, "TRC file"), source=str(path), y_up=y_up)


def _check_names(names: tuple[str, ...], what: str) -> None:
    bad = [n for n in names if not n.strip() or any(ch in n for ch in "\t\r\n")]
    if bad:
        raise InvalidTrajectories(f"marker names cannot be written to {what}: {bad} (empty, or holding a tab "
                                  f"or line break)", names=bad)


def trc_text(trajectories: Trajectories, *, units: str = "mm", y_up: bool = False,
             file_name: str = "markers.trc") -> str:
    """Serialise trajectories as TRC text.

    Args:
        trajectories: (F, K, 3) metres.
        units: ``"mm"`` (default), ``"cm"`` or ``"m"``.
        y_up: write OpenSim's Y-up frame, ``TRC (X, Y, Z) = world (Y, Z, X)``; default: the world frame.
        file_name: the name on the first header line.

    Trajectories whose metadata says ``simulated`` get a fifth field ``SIMULATED`` on the first line (which
    TRC readers such as OpenSim ignore), augmented ones the fields of ``io.marker_sources``; filled samples
    (``metadata["filled"]``, a temporal model's bridged gaps) a further field ``FILLED=...``
    (``anatomocap.io.filled_runs``); ``parse_trc`` reads them all back into the metadata.

    Returns:
        The file text: frame numbers 1..F, times from ``trajectories.time_s``, blank cells where a marker
        has no position (any coordinate NaN).

    Raises:
        InvalidTrajectories: unknown units, or marker names holding tabs or line breaks.
    """
    if units not in METRES_PER_UNIT:
        raise InvalidTrajectories(f"unknown TRC units {units!r} (expected one of {sorted(METRES_PER_UNIT)})",
                                  units=units)
    _check_names(trajectories.names, "TRC")
    simulated = bool(trajectories.metadata.get("simulated", False))
    filled = run_strings(trajectories.metadata.get(FILLED_KEY) or [])
    points = trajectories.points[..., list(Y_UP_AXES)] if y_up else trajectories.points
    values = points / METRES_PER_UNIT[units]
    values[~np.isfinite(values).all(axis=-1)] = np.nan
    n_frames, n_markers = values.shape[:2]
    rate = format(trajectories.frame_rate, ".10g")
    lines = [
        "\t".join([f"PathFileType\t4\t(X/Y/Z)\t{file_name}", *([SIMULATED_TAG] if simulated else []),
                   *marker_sources.trc_fields(trajectories.metadata),
                   *([f"{FILLED_TAG}{';'.join(filled)}"] if filled else [])]),
        "\t".join(_HEADER_KEYS),
        "\t".join([rate, rate, str(n_frames), str(n_markers), units, rate, "1", str(n_frames)]),
        "\t".join(["Frame#", "Time", *(f"{name}\t\t" for name in trajectories.names)]),
        "\t".join(["", "", *(f"{axis}{k + 1}" for k in range(n_markers) for axis in "XYZ")]),
        "",
    ]
    table = np.column_stack([np.arange(1, n_frames + 1), trajectories.time_s,
                             values.reshape(n_frames, 3 * n_markers)])
    rows = format_rows(table, ["%d", "%.9f", *[f"%.{_DECIMALS[units]}f"] * (3 * n_markers)], "\t")
    return "\n".join(lines) + "\n" + rows


def write_trc(trajectories: Trajectories, path: str | os.PathLike, *, units: str = "mm",
              y_up: bool = False) -> None:
    """Write trajectories as a TRC file, atomically. See ``trc_text`` (mm and world frame by default)."""
    path = Path(path)
    text = trc_text(trajectories, units=units, y_up=y_up, file_name=path.name)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
