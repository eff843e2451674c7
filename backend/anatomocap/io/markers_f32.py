"""Marker trajectories as compact columnar binary (``anatomocap-markers-f32`` version 1), for the review page
and for scripts that want the whole trial without parsing JSON: ``GET /trials/{id}/markers?format=f32``.

Layout, little-endian throughout:

- bytes 0–3: ASCII ``AMF1``; bytes 4–7: uint32 H, the length of the header;
- bytes 8 … 8+H: the header, UTF-8 JSON padded with spaces so that 8 + H is a multiple of 8:
  ``format``, ``version``, ``units``, ``names`` (K,), ``frame_rate`` (Hz), ``n_frames`` F, ``metadata`` and
  ``arrays``: {name: {``dtype`` (``float64``, ``float32`` or ``uint8``), ``shape``, ``offset`` (bytes from the
  end of the header, byte 8 + H; a multiple of 8)}};
- the arrays, each C-ordered and zero-padded to a multiple of 8 bytes:
  ``time_s`` float64 (F,); ``positions_mm`` float32 (K, 3, F), marker-major so that one marker's x, y or z
  over the trial is one contiguous run, NaN where missing; when given, ``ray_count`` uint8 (K, F) and
  ``max_ray_distance_mm`` float32 (K, F), NaN where there is no estimate.

30,000 frames × 40 markers take 20 MiB (the JSON form: 54 MiB), readable in the browser as typed-array
views without parsing. Read with ``numpy.frombuffer`` at the header's offsets, or :func:`read_markers_f32`.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

from anatomocap.core.errors import InvalidTrajectories
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.csv_markers import per_marker_array

FORMAT = "anatomocap-markers-f32"
MAGIC = b"AMF1"
_ALIGN = 8
_DTYPES = {"float64": "<f8", "float32": "<f4", "uint8": "u1"}


@dataclass(frozen=True, eq=False)
class MarkersF32:
    """What an ``anatomocap-markers-f32`` document holds.

    Attributes:
        trajectories: (F, K, 3) metres, from float32 mm (relative error ≤ 6e-8: 0.3 µm at 5 m).
        ray_count: (F, K) int, or None when the document has none.
        max_ray_distance_m: (F, K) metres, NaN where none, or None when the document has none.
    """

    trajectories: Trajectories
    ray_count: np.ndarray | None = None
    max_ray_distance_m: np.ndarray | None = None


def _padded(data: bytes, fill: bytes) -> bytes:
    return data + fill * (-len(data) % _ALIGN)


def markers_f32_bytes(markers: Trajectories, *, ray_count: np.ndarray | None = None,
                      max_ray_distance_m: np.ndarray | None = None) -> bytes:
    """The document of ``markers`` (F, K, 3 metres) and, when given, their (F, K) diagnostics (ray counts;
    maxRayDistance in metres, NaN where none).

    Raises:
        InvalidTrajectories: diagnostics of another shape, or a ray count outside 0…255.
    """
    frames, count = markers.n_frames, len(markers.names)
    arrays: dict[str, np.ndarray] = {
        "time_s": np.asarray(markers.time_s, dtype="<f8"),
        "positions_mm": np.ascontiguousarray((markers.points * 1e3).transpose(1, 2, 0), dtype="<f4"),
    }
    if ray_count is not None:
        rays = per_marker_array(ray_count, (frames, count), "ray_count", float)
        if rays.size and (rays.min() < 0 or rays.max() > 255):
            raise InvalidTrajectories(f"ray counts {rays.min()}…{rays.max()} do not fit the format's 0…255",
                                      field="ray_count")
        arrays["ray_count"] = np.ascontiguousarray(rays.T, dtype="u1")
    if max_ray_distance_m is not None:
        distance = per_marker_array(max_ray_distance_m, (frames, count), "max_ray_distance_m", float)
        arrays["max_ray_distance_mm"] = np.ascontiguousarray(distance.T * 1e3, dtype="<f4")
    header: dict[str, Any] = {
        "format": FORMAT, "version": 1, "units": {"position": "mm", "time": "s", "max_ray_distance": "mm"},
        "names": list(markers.names), "frame_rate": markers.frame_rate, "n_frames": frames,
        "metadata": markers.metadata, "arrays": {},
    }
    blobs, offset = [], 0
    for name, array in arrays.items():
        dtype = next(k for k, v in _DTYPES.items() if np.dtype(v) == array.dtype)
        header["arrays"][name] = {"dtype": dtype, "shape": list(array.shape), "offset": offset}
        blobs.append(_padded(array.tobytes(), b"\0"))
        offset += len(blobs[-1])
    text = _padded(json.dumps(header, separators=(",", ":"), allow_nan=False).encode(), b" ")
    return MAGIC + struct.pack("<I", len(text)) + text + b"".join(blobs)


def read_markers_f32(data: bytes) -> MarkersF32:
    """Parse a document written by :func:`markers_f32_bytes`.

    Raises:
        InvalidTrajectories: not this format, a newer version, or arrays outside the data.
    """
    if len(data) < 8 or data[:4] != MAGIC:
        raise InvalidTrajectories("not an anatomocap-markers-f32 document (no AMF1 magic)", field="format")
    (length,) = struct.unpack("<I", data[4:8])
    try:
        header = json.loads(data[8:8 + length])
    except ValueError as exc:
        raise InvalidTrajectories(f"the f32 document's header is not JSON: {exc}", field="header") from exc
    if header.get("format") != FORMAT or header.get("version") != 1:
        raise InvalidTrajectories(f"format {header.get('format')!r} version {header.get('version')!r}, expected "
                                  f"{FORMAT} version 1", field="format")

    def array(name: str) -> np.ndarray | None:
        spec = header["arrays"].get(name)
        if spec is None:
            return None
        dtype = np.dtype(_DTYPES[spec["dtype"]])
        size = int(np.prod(spec["shape"], dtype=np.int64))
        start = 8 + length + spec["offset"]
        end = start + size * dtype.itemsize
        if end > len(data):
            raise InvalidTrajectories(f"array {name} ends at byte {end}, past the document's {len(data)}",
                                      field=name)
        return np.frombuffer(data, dtype, size, start).reshape(spec["shape"])

    positions = array("positions_mm")
    rays, distance = array("ray_count"), array("max_ray_distance_mm")
    trajectories = Trajectories(positions.transpose(2, 0, 1) / 1e3, tuple(header["names"]),
                                float(header["frame_rate"]), np.array(array("time_s")), header["metadata"])
    return MarkersF32(trajectories, None if rays is None else rays.T.astype(int),
                      None if distance is None else distance.T / 1e3)
