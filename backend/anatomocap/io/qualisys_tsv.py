"""Qualisys Track Manager 3D export (``.tsv``).

Layout (tab-separated): header lines ``KEY<TAB>value...`` (``NO_OF_FRAMES``, ``NO_OF_CAMERAS``,
``NO_OF_MARKERS``, ``FREQUENCY``, ``NO_OF_ANALOG``, ``ANALOG_FREQUENCY``, ``DESCRIPTION``, ``TIME_STAMP``,
``DATA_INCLUDED``, ``MARKER_NAMES``, and in newer exports ``TRAJECTORY_TYPES`` ...), optionally a column
header row starting with ``Frame``, then one row per frame. A row holds either ``frame, time_s`` and three
values per marker, or only the three values per marker (both occur: ``rris-walking.tsv`` and
``rris-static.tsv``). Positions are in mm; ``NULL`` or a blank cell is a missing value.

``NO_OF_MARKERS`` counts the columns' markers; ``MARKER_NAMES`` may name fewer of them (the walking file names
72 of 211): the named ones come first, the unnamed trajectories follow and are dropped unless asked for.
"""

from __future__ import annotations

import os

import numpy as np

from anatomocap.core.trajectories import Trajectories
from anatomocap.io._marker_files import check_frame_count, file_error, file_trajectories, marker_text

_MISSING = ("", "NULL")



def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _header_number(header: dict[str, list[str]], key: str, source: str, kind=int):
    try:
        return kind(header[key][0])
    except (KeyError, IndexError, ValueError) as exc:
        raise file_error(source, f"header line {key} is missing or not a number ({header.get(key)})",
                         field=key) from exc


def parse_qualisys_tsv(text: str, source: str = "<string>", *, include_unnamed: bool = False) -> Trajectories:
    """Parse a Qualisys 3D TSV export into trajectories in metres.

    Args:
        text: the whole file.
        source: file name used in error messages and metadata.
        include_unnamed: keep the trajectories that ``MARKER_NAMES`` does not name, as ``unnamed_<n>``
            (n = their 1-based column-group number).

    Returns:
        (F, K, 3) metres, NaN where missing; ``frame_rate`` = FREQUENCY; ``time_s`` from the Time column where
        the file has one, else ``arange(F) / FREQUENCY``. Metadata: ``source``, ``format``, ``units`` (mm),
        ``frame_numbers`` (first, last; absent without a Frame column), ``unnamed_markers`` (their count),
        ``header`` (the header lines).

    Raises:
        InvalidTrajectories: no header, a header number missing, data other than 3D, more names than
            markers, rows whose width fits neither layout, a cell that is not a number, or a row count other
            than NO_OF_FRAMES (a truncated file).
    """
    lines = text.splitlines()
    header: dict[str, list[str]] = {}
    index = 0
    while index < len(lines):
        cells = lines[index].split("\t")
        if not cells[0].strip() or _is_number(cells[0]) or cells[0].strip() == "Frame":
            break
        header[cells[0].strip()] = [c.strip() for c in cells[1:]]
        index += 1
    if "MARKER_NAMES" not in header:
        raise file_error(source, "not a Qualisys 3D TSV export: no MARKER_NAMES header line")
    n_frames = _header_number(header, "NO_OF_FRAMES", source)
    n_markers = _header_number(header, "NO_OF_MARKERS", source)
    rate = _header_number(header, "FREQUENCY", source, float)
    included = header.get("DATA_INCLUDED", ["3D"])
    if included[:1] != ["3D"]:
        raise file_error(source, f"DATA_INCLUDED is {included}; only 3D marker exports are supported")
    names = [n for n in header["MARKER_NAMES"] if n]
    if len(names) > n_markers:
        raise file_error(source, f"MARKER_NAMES names {len(names)} markers but NO_OF_MARKERS is {n_markers}")
    if index < len(lines) and lines[index].split("\t")[0].strip() == "Frame":
        index += 1
    rows = [(number, line) for number, line in enumerate(lines[index:], start=index + 1) if line.strip()]
    values_width = 3 * n_markers
    first_width = len(rows[0][1].split("\t")) if rows else values_width
    with_time = first_width in (values_width + 2, values_width + 3)
    if not with_time and first_width not in (values_width, values_width + 1):
        raise file_error(source, f"line {rows[0][0]} has {first_width} cells: neither 3 x {n_markers} values nor "
                                 f"frame, time and those values", line=rows[0][0])
    width = values_width + (2 if with_time else 0)
    data = np.empty((len(rows), width))
    for row, (number, line) in enumerate(rows):
        cells = line.split("\t")
        if len(cells) < width or any(c.strip() for c in cells[width:]):
            raise file_error(source, f"line {number} has {len(cells)} cells, expected {width}", line=number)
        try:
            data[row] = [np.nan if c.strip() in _MISSING else float(c) for c in cells[:width]]
        except ValueError as exc:
            raise file_error(source, f"line {number} holds a cell that is not a number ({exc})",
                             line=number) from exc
    check_frame_count(source, "NO_OF_FRAMES", n_frames, len(rows))
    points = data[:, width - values_width:].reshape(n_frames, n_markers, 3) * 1e-3
    all_names = names + [f"unnamed_{k + 1}" for k in range(len(names), n_markers)]
    if not include_unnamed:
        points, all_names = points[:, :len(names)], names
    metadata = {"source": source, "format": "qualisys-tsv", "units": "mm",
                "unnamed_markers": n_markers - len(names), "header": header}
    time_s = None
    if with_time:
        if not np.isfinite(data[:, :2]).all():
            raise file_error(source, "a data row lacks its frame number or time")
        time_s = data[:, 1]
        if n_frames:
            metadata["frame_numbers"] = [int(data[0, 0]), int(data[-1, 0])]
    return file_trajectories(source, points, all_names, rate, time_s, metadata)


def read_qualisys_tsv(path: str | os.PathLike, *, include_unnamed: bool = False) -> Trajectories:
    """Read a Qualisys 3D TSV export. See ``parse_qualisys_tsv``.

    Raises:
        InvalidTrajectories: the file cannot be read as text, or ``parse_qualisys_tsv``'s cases.
    """
    return parse_qualisys_tsv(marker_text(path, "Qualisys TSV file"), source=str(path), include_unnamed=include_unnamed)
