"""The local spool: each trial's recording as segments per camera, and its manifest, on the agent's disk.

Layout (``trial-<id>/``)::

    manifest.json              trial, cameras, frame rate, state (recording → stopped), why it stopped,
                               the sync report, each camera's video (size, SHA-256, upload id, done)
    <camera>/seg-00000.json    the segment's trigger indices, capture timestamps (s) and JPEG sizes
    <camera>/seg-00000.dat     its frames as AVI ``00dc`` chunks (``.dat.part`` while being written)
    <camera>/head.bin, index.bin   the AVI head and index, made when the recording stops

A segment holds the frames of trigger indices [n·S, (n+1)·S) of one camera (S = ``segment_frames``); it
counts once its ``.dat`` exists (the sidecar is written first, the data renamed last, both fsynced), so a
killed agent leaves only whole segments and ``.part`` files, which recovery discards. A camera's video is
``head ‖ segments ‖ index``; its segments are deleted only after the server confirmed the video's SHA-256.
Every file written here is written atomically (``anatomocap.io._files.atomic_path``).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from anatomocap.agent import avi
from anatomocap.agent.sources import Frame
from anatomocap.agent.sync import check_sync
from anatomocap.io._files import atomic_path

MANIFEST = "manifest.json"
CONTENT_TYPE = "video/x-msvideo"


def write_json(path: Path, value: Any) -> None:
    """Write ``value`` as JSON atomically, fsynced."""
    with atomic_path(path) as tmp:
        with open(tmp, "w") as handle:
            json.dump(value, handle)
            handle.flush()
            os.fsync(handle.fileno())


def read_json(path: Path) -> Any:
    return json.loads(path.read_text())


def _tree_bytes(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file()) if folder.exists() else 0


class Spool:
    """The spool folder and its size limit; ``used_bytes`` is kept current by the recordings writing into
    it and rescanned after deliveries delete from it."""

    def __init__(self, folder: Path, max_bytes: int) -> None:
        self.folder, self.max_bytes = Path(folder), max_bytes
        self.folder.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._used = _tree_bytes(self.folder)

    def used_bytes(self) -> int:
        with self._lock:
            return self._used

    def grew(self, n_bytes: int) -> None:
        with self._lock:
            self._used += n_bytes

    def rescan(self) -> int:
        with self._lock:
            self._used = _tree_bytes(self.folder)
            return self._used

    def free_disk_bytes(self) -> int:
        return shutil.disk_usage(self.folder).free

    def trial_dir(self, trial_id: int) -> Path:
        return self.folder / f"trial-{trial_id}"

    def trials(self) -> list[Path]:
        """Trial folders with a manifest, oldest trial first."""
        found = [p for p in self.folder.glob("trial-*") if (p / MANIFEST).is_file()]
        return sorted(found, key=lambda p: int(p.name.removeprefix("trial-")))

    def backlog(self) -> list[int]:
        return [int(p.name.removeprefix("trial-")) for p in self.trials()]

    def start(self, trial_id: int, cameras: list[str], frame_rate: float, segment_frames: int, *,
              process: bool, tolerance_s: float) -> Recording:
        """A new recording into the trial's folder (which must not hold one already)."""
        folder = self.trial_dir(trial_id)
        if (folder / MANIFEST).exists():
            raise FileExistsError(f"the spool already holds a recording of trial {trial_id}")
        manifest = {"trial_id": trial_id, "cameras": cameras, "frame_rate": frame_rate,
                    "segment_frames": segment_frames, "tolerance_s": tolerance_s, "process": process,
                    "state": "recording", "stopped_reason": None, "sizes_px": {}, "videos": {}, "sync": None,
                    "capture_reported": False, "job_id": None}
        folder.mkdir(parents=True)
        write_json(folder / MANIFEST, manifest)
        self.grew(_tree_bytes(folder))
        return Recording(self, folder, manifest)

    def recover(self, folder: Path) -> dict[str, Any]:
        """Close a recording its agent did not stop (killed): keep the segments complete in every camera,
        discard the rest, and stop it with ``stopped_reason`` ``agent-interrupted``. Returns the manifest."""
        manifest = read_json(folder / MANIFEST)
        cameras = manifest["cameras"]
        finished = {c: sorted(int(p.stem.removeprefix("seg-")) for p in (folder / c).glob("seg-*.dat"))
                    for c in cameras}
        keep = min((max(n) if n else -1) for n in finished.values())
        recording = Recording(self, folder, manifest)
        for camera in cameras:
            for path in sorted((folder / camera).glob("seg-*")) if (folder / camera).exists() else []:
                number = int(path.name.split(".")[0].removeprefix("seg-"))
                complete = path.suffix in (".dat", ".json") and (folder / camera / f"seg-{number:05d}.dat").exists()
                if number > keep or not complete:
                    path.unlink()
            for number in range(keep + 1):
                sidecar = folder / camera / f"seg-{number:05d}.json"
                if sidecar.exists():
                    recording.load_segment(camera, number, read_json(sidecar))
        self.rescan()
        return recording.finish("agent-interrupted")


@dataclass
class _Segment:
    number: int
    data: BinaryIO
    indices: list[int] = field(default_factory=list)
    timestamps_s: list[float] = field(default_factory=list)
    jpeg_sizes: list[int] = field(default_factory=list)


class Recording:
    """One trial being written into the spool, camera by camera, segment by segment."""

    def __init__(self, spool: Spool, folder: Path, manifest: dict[str, Any]) -> None:
        self.spool, self.folder, self.manifest = spool, folder, manifest
        self.segment_frames = manifest["segment_frames"]
        self._open: dict[str, _Segment] = {}
        self._done: dict[str, list[int]] = {c: [] for c in manifest["cameras"]}
        self._frames: dict[str, tuple[list[int], list[float], list[int]]] = {
            c: ([], [], []) for c in manifest["cameras"]}
        self.video_bytes = dict.fromkeys(manifest["cameras"], 0)

    @property
    def frames_recorded(self) -> int:
        """Frames of the camera with the fewest so far."""
        return min(len(i) for i, _, _ in self._frames.values())

    def add(self, camera: str, frame: Frame, jpeg: bytes) -> int:
        """Append a frame to the camera's segment of its index; returns the bytes written."""
        number = frame.index // self.segment_frames
        segment = self._open.get(camera)
        if segment is not None and segment.number != number:
            self._close(camera)
            segment = None
        if segment is None:
            (self.folder / camera).mkdir(exist_ok=True)
            handle = open(self.folder / camera / f"seg-{number:05d}.dat.part", "wb")
            segment = self._open[camera] = _Segment(number, handle)
        if camera not in self.manifest["sizes_px"]:
            height, width = frame.image.shape[:2]
            self.manifest["sizes_px"][camera] = [int(width), int(height)]
            write_json(self.folder / MANIFEST, self.manifest)
        chunk = avi.frame_chunk(jpeg)
        segment.data.write(chunk)
        segment.indices.append(frame.index)
        segment.timestamps_s.append(frame.timestamp_s)
        segment.jpeg_sizes.append(len(jpeg))
        indices, stamps, sizes = self._frames[camera]
        indices.append(frame.index)
        stamps.append(frame.timestamp_s)
        sizes.append(len(jpeg))
        self.video_bytes[camera] += len(chunk)
        self.spool.grew(len(chunk))
        return len(chunk)

    def _close(self, camera: str) -> None:
        segment = self._open.pop(camera)
        segment.data.flush()
        os.fsync(segment.data.fileno())
        segment.data.close()
        stem = self.folder / camera / f"seg-{segment.number:05d}"
        write_json(stem.with_suffix(".json"), {"indices": segment.indices, "timestamps_s": segment.timestamps_s,
                                               "jpeg_sizes": segment.jpeg_sizes})
        os.replace(stem.with_suffix(".dat.part"), stem.with_suffix(".dat"))
        self._done[camera].append(segment.number)

    def load_segment(self, camera: str, number: int, sidecar: dict[str, Any]) -> None:
        """Take a finished segment found on disk into the recording (recovery)."""
        indices, stamps, sizes = self._frames[camera]
        indices.extend(sidecar["indices"])
        stamps.extend(sidecar["timestamps_s"])
        sizes.extend(sidecar["jpeg_sizes"])
        self._done[camera].append(number)

    def finish(self, reason: str, problems: Sequence[str] = ()) -> dict[str, Any]:
        """Close the segments, check synchronisation (``problems`` found while recording are added to it),
        write each camera's AVI head and index, record each video's size and SHA-256; the manifest's state
        becomes ``stopped``. Returns the manifest."""
        for camera in list(self._open):
            self._close(camera)
        m = self.manifest
        frames = {c: (np.asarray(i), np.asarray(t)) for c, (i, t, _) in self._frames.items()}
        report = check_sync(frames, m["frame_rate"], m["tolerance_s"])
        report["stopped_reason"] = reason
        if problems:
            report["problems"] += list(problems)
            report["ok"] = False
        for camera in m["cameras"]:
            sizes = self._frames[camera][2]
            width, height = m["sizes_px"].get(camera, [0, 0])
            folder = self.folder / camera
            folder.mkdir(exist_ok=True)
            for name, data in (("head.bin", avi.head(sizes, m["frame_rate"], width, height)),
                               ("index.bin", avi.index(sizes))):
                with atomic_path(folder / name) as tmp:
                    tmp.write_bytes(data)
                self.spool.grew(len(data))
            parts = video_parts(self.folder, camera, self._done[camera])
            digest = hashlib.sha256()
            for block in read_parts(parts, 0, sum(size for _, size in parts)):
                digest.update(block)
            m["videos"][camera] = {"segments": self._done[camera], "size_bytes": sum(s for _, s in parts),
                                   "sha256": digest.hexdigest(), "n_frames": len(sizes), "upload_id": None,
                                   "done": False}
        m["sync"], m["state"], m["stopped_reason"] = report, "stopped", reason
        write_json(self.folder / MANIFEST, m)
        return m


def video_parts(folder: Path, camera: str, segments: list[int]) -> list[tuple[Path, int]]:
    """The files whose concatenation is the camera's video, with their sizes."""
    paths = [folder / camera / "head.bin"]
    paths += [folder / camera / f"seg-{n:05d}.dat" for n in segments]
    paths.append(folder / camera / "index.bin")
    return [(p, p.stat().st_size) for p in paths]


def read_parts(parts: list[tuple[Path, int]], offset: int, length: int,
               block_bytes: int = 1 << 20) -> Iterator[bytes]:
    """Bytes [offset, offset + length) of the concatenation of ``parts``, in blocks."""
    position = 0
    for path, size in parts:
        if length <= 0:
            return
        if offset < position + size:
            with open(path, "rb") as handle:
                handle.seek(max(0, offset - position))
                left = min(size - max(0, offset - position), length)
                while left > 0:
                    block = handle.read(min(block_bytes, left))
                    if not block:
                        raise OSError(f"{path} is shorter than the spool recorded")
                    left -= len(block)
                    length -= len(block)
                    offset += len(block)
                    yield block
        position += size
