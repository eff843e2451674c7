"""Reading the project's ``torch.save`` checkpoint files: a plain dictionary with ``format`` and ``version``,
loaded with ``weights_only=True`` (a file cannot run code when it is opened), checked against its registered
SHA-256 first."""

from __future__ import annotations

import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

import torch

from anatomocap.core.errors import InvalidCheckpoint
from anatomocap.io._files import file_sha256

#: What each known ``format`` is, for the message when a file of another kind is given.
KNOWN_FORMATS = {"anatomocap.keypoint-rcnn": "a Keypoint R-CNN detector checkpoint",
                 "anatomocap.lab-augmenter": "a lab augmenter checkpoint"}


def read_payload(path: str | os.PathLike, fmt: str, version: int, *,
                 sha256: str | None = None) -> tuple[dict[str, Any], str]:
    """The checkpoint's dictionary and the file's SHA-256, after checking checksum, format and version.

    Raises:
        InvalidCheckpoint: missing or unreadable file, a checksum other than ``sha256``, another format (named:
            e.g. a detector checkpoint where an augmenter is wanted), another version.
    """
    path = Path(path)
    if not path.is_file():
        raise InvalidCheckpoint(f"{path}: no such checkpoint file", source=str(path))
    actual = file_sha256(path)
    if sha256 is not None and actual != sha256.lower():
        raise InvalidCheckpoint(f"{path.name}: SHA-256 {actual} does not match the registered {sha256}",
                                source=str(path), expected_sha256=sha256, sha256=actual)
    if not zipfile.is_zipfile(path):
        raise InvalidCheckpoint(f"{path.name}: not a checkpoint file (a torch.save archive is expected; is it a "
                                f"markers, ONNX or other file?)", source=str(path))
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except (OSError, RuntimeError, EOFError, pickle.UnpicklingError, zipfile.BadZipFile, ValueError) as exc:
        first_line = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise InvalidCheckpoint(f"{path.name}: not a readable checkpoint file ({first_line})"[:400],
                                source=str(path)) from exc
    found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
    if found != fmt:
        raise InvalidCheckpoint(f"{path.name}: {KNOWN_FORMATS.get(str(found), f'format {found!r}')}, not "
                                f"{KNOWN_FORMATS.get(fmt, fmt)}", source=str(path), format=str(found),
                                expected_format=fmt)
    if payload.get("version") != version:
        raise InvalidCheckpoint(f"{path.name}: checkpoint version {payload.get('version')} is not {version}",
                                source=str(path))
    return payload, actual
