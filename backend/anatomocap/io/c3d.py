"""C3D marker files, through ezc3d.

Reading: the POINT group's data with its labels (``LABELS``, then ``LABELS2``, ``LABELS3`` ... when a file
has more than 255 points), ``POINT:UNITS`` (mm, cm or m) and ``POINT:RATE``. A point whose residual is
negative has no position in that frame (C3D convention) and becomes NaN. Model outputs that Vicon and others
store as POINT data but that are not positions (the labels listed under ``POINT:ANGLES``, ``FORCES``,
``MOMENTS``, ``POWERS``, ``SCALARS`` and the other ``POINT:TYPE_GROUPS`` except ``MODELED_MARKERS``) are left
out unless asked for. Time: ezc3d's (0-based) first frame f0 gives ``time_s = (f0 + k) / rate``, the
convention of Qualisys' exported Time column.

ezc3d reads a file cut short without complaint and returns the frames that are there; the reader compares
that with the frame range in the file's own header and reports a truncated file.

Writing: markers in mm, labels, rate, residual -1 where a position is missing, 0 elsewhere; filled samples
(``metadata["filled"]``, a temporal model's bridged gaps) are listed in ``ANATOMOCAP:FILLED``, one
``NAME:FIRST-LAST`` string per run (``anatomocap.io.filled_runs``), and read back into the metadata. C3D stores a
constant rate from a whole first frame, so the times must be evenly spaced at the rate; the first frame is
``round(time_s[0] * rate)`` (a sub-frame offset is not kept).
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import ezc3d
import numpy as np

from anatomocap.core.errors import InvalidTrajectories
from anatomocap.core.trajectories import Trajectories
from anatomocap.io import marker_sources
from anatomocap.io._files import atomic_path
from anatomocap.io.filled_runs import FILLED_KEY, parse_run_strings, run_strings
from anatomocap.io.trc import METRES_PER_UNIT

#: Parameter group whose ``SIMULATED`` parameter marks a file made from simulated data.
SIMULATED_GROUP = "ANATOMOCAP"

#: POINT parameters that list labels of non-position outputs.
NON_POSITION_GROUPS: tuple[str, ...] = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS")

#: C3D header words are 16-bit: a last frame at this value may be clipped (LONG_FRAMES files).
_CLIPPED_FRAME = 65535
_PROCESSOR_BYTE_ORDER = {84: "<", 85: "<", 86: ">"}  # Intel, DEC, MIPS


def _fail(source: str, problem: str, **fields) -> InvalidTrajectories:
    return InvalidTrajectories(f"{source}: {problem}", source=source, **fields)


def _header_frame_range(path: Path) -> tuple[int, int] | None:
    """First and last frame (1-based) as the file header states them, or None when it cannot tell."""
    with open(path, "rb") as handle:
        header = handle.read(512)
        if len(header) < 12:
            return None
        parameter_block = header[0]
        handle.seek(max(parameter_block - 1, 0) * 512 + 3)
        processor = handle.read(1)
    order = _PROCESSOR_BYTE_ORDER.get(processor[0]) if processor else None
    if order is None:
        return None
    first, last = struct.unpack(order + "HH", header[6:10])
    return first, last


def _labels(point: dict, used: int, source: str) -> list[str]:
    labels: list[str] = []
    for key in ["LABELS", *(f"LABELS{i}" for i in range(2, 1000))]:
        if key not in point or len(labels) >= used:
            break
        labels += [str(label).strip() for label in point[key]["value"]]
    if len(labels) < used:
        raise _fail(source, f"POINT:USED says {used} points but the LABELS parameters name {len(labels)}",
                    used=used, labels=len(labels))
    return labels[:used]


def _non_position_labels(point: dict) -> set[str]:
    groups = set(NON_POSITION_GROUPS)
    type_groups = [str(v).strip() for v in point.get("TYPE_GROUPS", {}).get("value", [])]
    groups |= {name for name in type_groups[0::2] if name != "MODELED_MARKERS"}
    return {str(label).strip() for group in groups for label in point.get(group, {}).get("value", [])}


def read_c3d(path: str | os.PathLike, *, markers_only: bool = True) -> Trajectories:
    """Read the POINT data of a C3D file.

    Args:
        path: the ``.c3d`` file.
        markers_only: leave out the model outputs that are not positions (angles, forces, moments, powers,
            scalars; see the module docstring). Unlabelled trajectories (``*115``) and modelled markers stay.

    Returns:
        (F, K, 3) positions in metres in the file's frame, NaN where the residual is negative or a
        coordinate is NaN. Metadata: ``source``, ``format``, ``units``, ``first_frame`` (1-based, as in the
        file header), ``left_out`` (non-position labels dropped).

    Raises:
        InvalidTrajectories: not a readable C3D file, fewer data frames than the header's range (truncated),
            labels missing, unknown units, a non-positive rate or duplicate labels.
    """
    path = Path(path)
    source = str(path)
    try:
        c3d = ezc3d.c3d(source)
        frame_range = _header_frame_range(path)
    except (OSError, RuntimeError, ValueError, IndexError) as exc:
        raise _fail(source, f"not a readable C3D file ({exc})") from exc
    point = c3d["parameters"]["POINT"]
    data = c3d["data"]["points"]
    n_points, n_frames = data.shape[1], data.shape[2]
    if frame_range is not None and frame_range[1] < _CLIPPED_FRAME:
        expected = frame_range[1] - frame_range[0] + 1
        if n_frames != expected:
            raise _fail(source, f"the header gives frames {frame_range[0]}..{frame_range[1]} ({expected}) "
                                f"but the file holds {n_frames} (truncated?)", frames=expected, read=n_frames)
    labels = _labels(point, n_points, source)
    units_value = [str(v).strip() for v in point.get("UNITS", {}).get("value", [])]
    units = units_value[0].lower() if units_value else ""
    if units not in METRES_PER_UNIT:
        raise _fail(source, f"POINT:UNITS is {units_value!r}; expected one of {sorted(METRES_PER_UNIT)}",
                    units=units_value)
    rate_value = point.get("RATE", {}).get("value", [])
    rate = float(rate_value[0]) if len(rate_value) else float(c3d["header"]["points"]["frame_rate"])
    points = np.transpose(data[:3], (2, 1, 0)).astype(np.float64) * METRES_PER_UNIT[units]
    residuals = c3d["data"]["meta_points"]["residuals"]
    if residuals.shape == (1, n_points, n_frames):
        points[np.transpose(residuals[0]) < 0] = np.nan
    left_out: list[str] = []
    if markers_only:
        non_position = _non_position_labels(point)
        keep = [k for k, label in enumerate(labels) if label not in non_position]
        left_out = [label for label in labels if label in non_position]
        points, labels = points[:, keep], [labels[k] for k in keep]
    first_frame = int(c3d["header"]["points"]["first_frame"])
    metadata = {"source": source, "format": "c3d", "units": units, "first_frame": first_frame + 1,
                "left_out": left_out}
    group = c3d["parameters"].get(SIMULATED_GROUP, {})
    if group.get("SIMULATED", {}).get("value") is not None:
        metadata["simulated"] = True
    if group.get("AUGMENTER", {}).get("value") is not None:
        metadata["marker_sources"] = marker_sources.sources_from_fields(
            str(group["AUGMENTER"]["value"][0]).strip(), str(group["AUGMENTER_SHA256"]["value"][0]).strip(),
            [str(v).strip() for v in group.get("AUGMENTED", {}).get("value", [])], labels)
    if group.get("FILLED", {}).get("value") is not None:
        metadata[FILLED_KEY] = parse_run_strings([str(v) for v in group["FILLED"]["value"]], source)
    try:
        return Trajectories(points, tuple(labels), rate, (first_frame + np.arange(n_frames)) / rate, metadata)
    except InvalidTrajectories as exc:
        raise _fail(source, exc.detail, **exc.fields) from exc


def write_c3d(trajectories: Trajectories, path: str | os.PathLike) -> None:
    """Write trajectories as C3D POINT data in mm, atomically.

    Raises:
        InvalidTrajectories: times not evenly spaced at the rate, a negative first frame, or empty or
            over-long labels.
    """
    rate = trajectories.frame_rate
    frames = trajectories.time_s * rate
    first = int(np.round(frames[0])) if frames.size else 0
    if frames.size and (not np.allclose(np.diff(frames), 1.0, rtol=0, atol=1e-6) or first < 0):
        raise InvalidTrajectories(
            "C3D stores a constant rate from a whole, non-negative first frame: the times are not evenly "
            f"spaced at {rate:g} Hz or start before 0", frame_rate=rate)
    bad = [n for n in trajectories.names if not n.strip() or len(n) > 255]
    if bad:
        raise InvalidTrajectories(f"marker labels cannot be written to C3D: {bad}", names=bad)
    n_frames, n_markers = trajectories.points.shape[:2]
    missing = ~np.isfinite(trajectories.points).all(axis=-1)
    points = np.ones((4, n_markers, n_frames))
    points[:3] = np.transpose(trajectories.points, (2, 1, 0)) / METRES_PER_UNIT["mm"]
    points[:3, missing.T] = np.nan
    residuals = np.where(missing.T, -1.0, 0.0)[np.newaxis]
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(trajectories.names)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    c3d["header"]["points"]["first_frame"] = first
    c3d["data"]["points"] = points
    c3d["data"]["meta_points"] = {"residuals": residuals,
                                  "camera_masks": np.zeros((7, n_markers, n_frames), dtype=bool)}
    if trajectories.metadata.get("simulated", False):
        c3d.add_parameter(SIMULATED_GROUP, "SIMULATED", [1])
    augmented = marker_sources.augmented_fields(trajectories.metadata)
    if augmented is not None:
        c3d.add_parameter(SIMULATED_GROUP, "AUGMENTER", [augmented[0]])
        c3d.add_parameter(SIMULATED_GROUP, "AUGMENTER_SHA256", [augmented[1]])
        c3d.add_parameter(SIMULATED_GROUP, "AUGMENTED", list(augmented[2]))
    filled = run_strings(trajectories.metadata.get(FILLED_KEY) or [])
    if filled:
        c3d.add_parameter(SIMULATED_GROUP, "FILLED", filled)
    with atomic_path(path) as tmp:
        c3d.write(str(tmp))
