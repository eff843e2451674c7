"""The project's ``torch.save`` checkpoint files, written and read in one place: a plain dictionary with
``format`` and ``version`` beside the format's own members, loaded with ``weights_only=True`` (a file cannot
run code when it is opened) and checked against its registered SHA-256 first. Each kind of file is a
:class:`CheckpointFormat`; ``io.keypoint_checkpoint`` and ``io.augmenter_checkpoint`` say what their members
are and how to build a model from them."""

from __future__ import annotations

import os
import pickle
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from anatomocap.core.errors import InvalidCheckpoint
from anatomocap.io._archive import DEFAULT_MAX_CHECKPOINT_BYTES, ArchiveRefused, check_zip
from anatomocap.io._files import atomic_path, file_sha256


@dataclass(frozen=True)
class CheckpointFormat:
    """One kind of checkpoint file: the ``format`` and ``version`` it stores, and what messages call it."""

    format: str
    version: int
    description: str

    def save(self, path: str | os.PathLike, members: Mapping[str, Any]) -> str:
        """Write ``{format, version, **members}`` atomically and return the file's SHA-256."""
        with atomic_path(path) as tmp:
            torch.save({"format": self.format, "version": self.version, **members}, tmp)
        return file_sha256(path)

    def read(self, path: str | os.PathLike, *, sha256: str | None = None,
             max_unpacked_bytes: int = DEFAULT_MAX_CHECKPOINT_BYTES,
             display_name: str | None = None) -> tuple[dict[str, Any], str]:
        """The checkpoint's dictionary and the file's SHA-256, after checking checksum, format and version.

        Only torch's zip format (``torch.save``'s default since torch 1.6) is read, and only when its members
        unpack to at most ``max_unpacked_bytes`` (:func:`anatomocap.io._archive.check_zip`), before
        ``torch.load`` sees it. Errors name the file, never its folder (``source`` is the file name, or
        ``display_name``: an upload's name rather than the temporary file it is written to).

        Raises:
            InvalidCheckpoint: missing or unreadable file, a checksum other than ``sha256``, not a zip, over
                the budget, another format (named: e.g. a detector checkpoint where an augmenter is wanted),
                another version.
        """
        path = Path(path)
        name = display_name or path.name
        if not path.is_file():
            raise InvalidCheckpoint(f"{name}: no such checkpoint file", source=name)
        actual = file_sha256(path)
        if sha256 is not None and actual != sha256.lower():
            raise InvalidCheckpoint(f"{name}: SHA-256 {actual} does not match the registered {sha256}",
                                    source=name, expected_sha256=sha256, sha256=actual)
        if not zipfile.is_zipfile(path):
            raise InvalidCheckpoint(f"{name}: not a checkpoint file: not a zip archive (torch.save writes one; "
                                    f"is it a markers, ONNX or other file?)", source=name)
        try:
            check_zip(path, max_unpacked_bytes=max_unpacked_bytes)
        except ArchiveRefused as exc:
            raise InvalidCheckpoint(f"{name}: not a checkpoint that can be read ({exc})", source=name,
                                    **exc.fields) from exc
        try:
            payload = torch.load(path, map_location="cpu", weights_only=True)
        except (OSError, RuntimeError, EOFError, IndexError, pickle.UnpicklingError, zipfile.BadZipFile,
                ValueError) as exc:
            first_line = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise InvalidCheckpoint(f"{name}: not a readable checkpoint file ({first_line})"[:400],
                                    source=name) from exc
        found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        if found != self.format:
            raise InvalidCheckpoint(f"{name}: {KNOWN_FORMATS.get(str(found), f'format {found!r}')}, not "
                                    f"{self.description}", source=name, format=str(found),
                                    expected_format=self.format)
        if payload.get("version") != self.version:
            raise InvalidCheckpoint(f"{name}: checkpoint version {payload.get('version')} is not "
                                    f"{self.version}", source=name)
        return payload, actual


KEYPOINT_RCNN = CheckpointFormat("anatomocap.keypoint-rcnn", 1, "a Keypoint R-CNN detector checkpoint")
LAB_AUGMENTER = CheckpointFormat("anatomocap.lab-augmenter", 2, "a lab augmenter checkpoint")
#: What each known ``format`` is, for the message when a file of another kind is given.
KNOWN_FORMATS = {known.format: known.description for known in (KEYPOINT_RCNN, LAB_AUGMENTER)}
