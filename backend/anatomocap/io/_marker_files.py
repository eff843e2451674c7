"""What the marker file readers (TRC, Qualisys TSV, marker CSV) share: the file's text, errors that name the
file, and the trajectories built from what they parsed."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from anatomocap.core.errors import InvalidTrajectories
from anatomocap.core.trajectories import Trajectories


def marker_text(path: str | os.PathLike, what: str) -> str:
    """The text of a marker file (UTF-8; a leading byte-order mark is dropped).

    Raises:
        InvalidTrajectories: ``cannot read {what} {path}: {reason}`` (``source``: the path).
    """
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8-sig", errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidTrajectories(f"cannot read {what} {path}: {exc}", source=str(path)) from exc


def file_error(source: str, problem: str, **fields: Any) -> InvalidTrajectories:
    """``{source}: {problem}``, with ``source`` and ``fields``."""
    return InvalidTrajectories(f"{source}: {problem}", source=source, **fields)


def check_frame_count(source: str, key: str, n_frames: int, n_rows: int) -> None:
    """Refuse a file whose header's frame count (the header value ``key``) is not its number of data rows.

    Raises:
        InvalidTrajectories: ``header says {key}=... but the file has ... data rows (truncated?)``.
    """
    if n_rows != n_frames:
        raise file_error(source, f"header says {key}={n_frames} but the file has {n_rows} data rows (truncated?)",
                         frames=n_frames, rows=n_rows)


def file_trajectories(source: str, points: np.ndarray, names: Sequence[str], frame_rate: float,
                      time_s: np.ndarray | None, metadata: dict[str, Any]) -> Trajectories:
    """The parsed file's :class:`Trajectories`; what they refuse is named as the file's (:func:`file_error`)."""
    try:
        return Trajectories(points, tuple(names), frame_rate, time_s, metadata)
    except InvalidTrajectories as exc:
        raise file_error(source, exc.detail, **exc.fields) from exc
