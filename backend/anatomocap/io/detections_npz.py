"""2D detections ``.npz`` (DESIGN.md file contracts).

Arrays: ``keypoints`` float32 (C, F, K, 3) = x_px, y_px, confidence; ``camera_names`` (C,);
``keypoint_names`` (K,); ``frame_rate`` scalar. Optional ``metadata_json`` (a JSON string) carries provenance.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import numpy as np

from anatomocap.core.detections import Detections
from anatomocap.core.errors import InvalidDetections
from anatomocap.io._archive import DEFAULT_MAX_UNPACKED_BYTES, ArchiveRefused, check_npz
from anatomocap.io._files import atomic_path

REQUIRED = ("keypoints", "camera_names", "keypoint_names", "frame_rate")


def read_detections(path: str | os.PathLike, *,
                    max_unpacked_bytes: int = DEFAULT_MAX_UNPACKED_BYTES) -> Detections:
    """Read and validate a detections file.

    The arrays' headers are checked first (:func:`anatomocap.io._archive.check_npz`): nothing is decompressed
    unless the whole file unpacks to at most ``max_unpacked_bytes``.

    Raises:
        InvalidDetections: unreadable or corrupt file, over the unpacked-size budget, missing arrays, or
            contents that break the contract (``metadata_json`` included: valid JSON, nested at most a few
            hundred levels).
    """
    path = Path(path)
    try:
        check_npz(path, max_unpacked_bytes=max_unpacked_bytes)
    except ArchiveRefused as exc:
        raise InvalidDetections(f"{path.name}: not a readable detections .npz ({exc})", source=str(path),
                                **exc.fields) from exc
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in REQUIRED if k not in data.files]
            if missing:
                raise InvalidDetections(f"{path.name}: missing arrays {missing} (has {sorted(data.files)})",
                                        source=str(path), missing=missing)
            keypoints = data["keypoints"]
            camera_names = data["camera_names"]
            keypoint_names = data["keypoint_names"]
            frame_rate = data["frame_rate"]
            metadata = json.loads(str(data["metadata_json"])) if "metadata_json" in data.files else {}
    except InvalidDetections:
        raise
    except RecursionError as exc:
        raise InvalidDetections(f"{path.name}: metadata_json is nested too deeply", source=str(path),
                                field="metadata_json") from exc
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, json.JSONDecodeError) as exc:
        raise InvalidDetections(f"{path.name}: not a readable detections .npz ({exc})", source=str(path)) from exc
    if keypoints.dtype.kind != "f":
        raise InvalidDetections(f"{path.name}: keypoints must be floating point, got {keypoints.dtype}",
                                source=str(path), field="keypoints")
    if camera_names.ndim != 1 or keypoint_names.ndim != 1 or np.size(frame_rate) != 1:
        raise InvalidDetections(f"{path.name}: camera_names and keypoint_names must be 1-D, frame_rate a scalar",
                                source=str(path))
    try:
        rate = float(np.asarray(frame_rate).reshape(()))
    except (TypeError, ValueError) as exc:
        raise InvalidDetections(f"{path.name}: frame_rate is not a number", source=str(path)) from exc
    try:
        return Detections(keypoints, tuple(camera_names.tolist()), tuple(keypoint_names.tolist()), rate,
                          metadata)
    except InvalidDetections as exc:
        raise InvalidDetections(f"{path.name}: {exc.detail}", source=str(path), **exc.fields) from exc


def write_detections(detections: Detections, path: str | os.PathLike) -> None:
    """Write detections to ``.npz`` atomically."""
    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        np.savez_compressed(
            handle,
            keypoints=detections.keypoints.astype(np.float32),
            camera_names=np.array(detections.camera_names),
            keypoint_names=np.array(detections.keypoint_names),
            frame_rate=np.float64(detections.frame_rate),
            metadata_json=np.array(json.dumps(detections.metadata)),
        )
