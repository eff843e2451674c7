"""SYNC.json, the cameras' time offsets (``anatomocap sync``; docs/synchronisation.md):
``{"reference": CAMERA, "offsets_s": {CAMERA: s}, "confidence": {CAMERA: 0…1}, "frame_rates": {CAMERA: fps},
"method": "…"}``, ``offsets_s[c]`` the exposure time of camera c's frame 0 minus the reference's."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path

from anatomocap.core.errors import SynchronisationFailed
from anatomocap.core.synchronisation import SyncResult
from anatomocap.io._files import atomic_path

#: A file larger than this is not a SYNC.json.
MAX_BYTES = 1_000_000


def read_sync(path: str | os.PathLike, cameras: Sequence[str], *, max_offset_s: float | None = None) -> SyncResult:
    """Read and check a SYNC.json against the trial's cameras (``SyncResult.from_json``).

    Raises:
        SynchronisationFailed: unreadable, not JSON, too large, or contents that do not fit the cameras.
    """
    path = Path(path)
    try:
        if path.stat().st_size > MAX_BYTES:
            raise SynchronisationFailed(f"{path.name}: larger than {MAX_BYTES} bytes, not a SYNC.json",
                                        reason="invalid", source=str(path))
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise SynchronisationFailed(f"{path.name}: not a readable SYNC.json ({exc})", reason="invalid",
                                    source=str(path)) from exc
    try:
        return SyncResult.from_json(document, cameras, max_offset_s=max_offset_s)
    except SynchronisationFailed as exc:
        raise SynchronisationFailed(f"{path.name}: {exc.detail}", **{"source": str(path), **exc.fields}) from exc


def write_sync(result: SyncResult, path: str | os.PathLike) -> None:
    """Write SYNC.json atomically (exactly its five keys)."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(result.to_json(), indent=2) + "\n", encoding="utf-8")
