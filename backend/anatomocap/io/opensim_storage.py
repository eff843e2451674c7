"""OpenSim storage files (``.mot``, ``.sto``): the joint angles IK writes and the tables it reports.

Layout: header lines (``name``, ``version=1``, ``nRows=…``, ``nColumns=…``, ``inDegrees=yes|no``, free text)
up to a line ``endheader``, then a tab-separated row of column names starting with ``time``, then one row
per frame.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np

from anatomocap.core.errors import InvalidTrajectories
from anatomocap.core.kinematics import JointAngles
from anatomocap.io._files import atomic_path


def read_storage(path: str | os.PathLike) -> tuple[dict[str, str], tuple[str, ...], np.ndarray]:
    """The header ({key: value} of its ``key=value`` lines), column names and (F, C) values of a storage file.

    Raises:
        InvalidTrajectories: unreadable, no ``endheader`` line, no ``time`` column, or ragged rows.
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidTrajectories(f"cannot read OpenSim storage file {path}: {exc}", source=str(path)) from exc
    try:
        end = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader")
    except StopIteration:
        raise InvalidTrajectories(f"{path}: not an OpenSim storage file (no 'endheader' line)",
                                  source=str(path)) from None
    header = dict(line.split("=", 1) for line in lines[:end] if "=" in line)
    rows = [line.split("\t") for line in lines[end + 1:] if line.strip()]
    if not rows or rows[0][0].strip() != "time":
        raise InvalidTrajectories(f"{path}: the column names after 'endheader' must start with 'time'",
                                  source=str(path))
    names = tuple(c.strip() for c in rows[0])
    try:
        values = np.array([[float(c) for c in row] for row in rows[1:]], dtype=np.float64)
    except ValueError as exc:
        raise InvalidTrajectories(f"{path}: a row holds a cell that is not a number ({exc})",
                                  source=str(path)) from exc
    if values.size and values.shape[1] != len(names):
        raise InvalidTrajectories(f"{path}: rows have {values.shape[1]} cells for {len(names)} columns",
                                  source=str(path))
    return header, names, values.reshape(-1, len(names))


def read_mot(path: str | os.PathLike) -> JointAngles:
    """Joint angles from an IK ``.mot`` file; rotations in degrees (converted when ``inDegrees=no``).

    Raises:
        InvalidTrajectories: see :func:`read_storage`; no frames.
    """
    header, names, values = read_storage(path)
    if len(values) == 0:
        raise InvalidTrajectories(f"{path}: the motion has no frames", source=str(path))
    angles = JointAngles(values[:, 0], names[1:], values[:, 1:], {"source": str(path)})
    if header.get("inDegrees", "yes").strip().lower() == "no":
        rotations = [i for i, n in enumerate(angles.names) if n in angles.rotations]
        converted = angles.values.copy()
        converted[:, rotations] = np.degrees(converted[:, rotations])
        angles = JointAngles(angles.time_s, angles.names, converted, angles.metadata)
    return angles


def install_file(source: str | os.PathLike, target: str | os.PathLike) -> None:
    """Copy a file a tool wrote into its place, atomically (the target is whole or untouched)."""
    with atomic_path(target) as tmp:
        shutil.copyfile(source, tmp)


def join_storage_rows(parts: list[tuple[Path, slice]], target: str | os.PathLike) -> Path:
    """Join the rows ``parts`` [(storage file, its rows kept)] of storage files with the same columns into
    ``target``, in order: the first file's header (``nRows`` counting the rows kept), every kept row as its
    file wrote it. Returns ``target``."""
    head, rows = [], []
    for index, (path, kept) in enumerate(parts):
        lines = Path(path).read_text(encoding="utf-8").splitlines()
        end = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader")
        if index == 0:
            head = lines[:end + 2]
        rows += [line for line in lines[end + 2:] if line.strip()][kept]
    head = [f"nRows={len(rows)}" if line.startswith("nRows=") else line for line in head]
    with atomic_path(target) as tmp:
        Path(tmp).write_text("\n".join(head + rows) + "\n", encoding="utf-8")
    return Path(target)
