"""Video files: what a trial's per-camera videos hold, and their frames, decoded by OpenCV (FFmpeg backend:
H.264, VP9, MJPEG, …).

Frame counts come from the container first (cheap, checked across cameras before any work) and are then
confirmed by decoding: a video that decodes fewer frames than its container announces is truncated.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from anatomocap.core.errors import InvalidVideo


@dataclass(frozen=True)
class VideoInfo:
    """What the container of one video says.

    Attributes:
        path: the file.
        frame_count: F, frames announced by the container.
        frame_rate: frames per second.
        width_px, height_px: decoded image size.
        codec: FourCC, e.g. ``"h264"``, ``"VP90"``.
    """

    path: Path
    frame_count: int
    frame_rate: float
    width_px: int
    height_px: int
    codec: str


def _open(path: Path) -> cv2.VideoCapture:
    if not path.is_file():
        raise InvalidVideo(f"{path.name}: no such video file", source=str(path))
    capture = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    if not capture.isOpened():
        capture.release()
        raise InvalidVideo(f"{path.name}: not a readable video (OpenCV/FFmpeg cannot open it)", source=str(path))
    return capture


def probe_video(path: str | os.PathLike) -> VideoInfo:
    """Read the container's frame count, rate, size and codec, and decode the first frame.

    Raises:
        InvalidVideo: missing or unreadable file, no frames, no frame rate.
    """
    path = Path(path)
    capture = _open(path)
    try:
        frame_count = int(round(capture.get(cv2.CAP_PROP_FRAME_COUNT)))
        frame_rate = float(capture.get(cv2.CAP_PROP_FPS))
        fourcc = int(capture.get(cv2.CAP_PROP_FOURCC))
        ok, frame = capture.read()
    finally:
        capture.release()
    if not ok or frame is None:
        raise InvalidVideo(f"{path.name}: no frame could be decoded", source=str(path))
    if frame_count <= 0:
        raise InvalidVideo(f"{path.name}: the container announces no frames", source=str(path))
    if not np.isfinite(frame_rate) or frame_rate <= 0:
        raise InvalidVideo(f"{path.name}: the container gives no frame rate", source=str(path))
    codec = fourcc.to_bytes(4, "little").decode("ascii", errors="replace").strip("\x00")
    return VideoInfo(path=path, frame_count=frame_count, frame_rate=frame_rate, width_px=int(frame.shape[1]),
                     height_px=int(frame.shape[0]), codec=codec)


def read_frames(info: VideoInfo, *, batch_size: int = 1, step: int = 1) -> Iterator[tuple[list[int], list[np.ndarray]]]:
    """Decode all frames in order and return every ``step``-th one and the last, in batches; the frames between
    are decoded (a video's frames depend on the ones before) but not converted (``grab`` without
    ``retrieve``: ≈ 2 ms of a 1080×1920 frame's ≈ 7 ms of CPU).

    Yields:
        (the batch's frame indices (B,), B frames (H, W, 3) uint8 RGB), B ≤ ``batch_size``.

    Raises:
        InvalidVideo: the stream ends before ``info.frame_count`` frames (truncated), a frame of another size.
    """
    capture = _open(info.path)
    try:
        indices, batch = [], []
        for index in range(info.frame_count):
            wanted = index % step == 0 or index == info.frame_count - 1
            ok = capture.grab()
            if ok and wanted:
                ok, frame = capture.retrieve()
                ok = ok and frame is not None
            if not ok:
                raise InvalidVideo(f"{info.path.name}: truncated: decoded {index} of the {info.frame_count} "
                                   f"frames the container announces", source=str(info.path), frames_decoded=index,
                                   frame_count=info.frame_count)
            if not wanted:
                continue
            if frame.shape[:2] != (info.height_px, info.width_px):
                raise InvalidVideo(f"{info.path.name}: frame {index} is {frame.shape[1]}×{frame.shape[0]}, not "
                                   f"{info.width_px}×{info.height_px}", source=str(info.path), frame=index)
            indices.append(index)
            batch.append(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
            if len(batch) == batch_size:
                yield indices, batch
                indices, batch = [], []
        if batch:
            yield indices, batch
    finally:
        capture.release()
