"""Recording: all cameras in lockstep, frame set after frame set, JPEG-encoded in parallel, into the spool.

Each step reads the next frame of every camera still delivering (a triggered camera blocks until its
next exposure) and encodes them on a thread pool (OpenCV releases the GIL), then appends them to their
segments. The recording stops when asked, after ``max_frames`` frame sets, when every source has ended,
when a camera fails, or — before a frame set that would not fit — when the spool would pass its size
limit (``spool-full``) or a camera's video its AVI size limit: frames are never half-written or dropped by
the agent, the recording is shorter.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import cv2

from anatomocap.agent import avi
from anatomocap.agent.errors import CameraUnavailable
from anatomocap.agent.sources import Frame, FrameSource
from anatomocap.agent.spool import Recording, Spool

#: Room kept for the heads and indices written when the recording stops.
FINISH_MARGIN_BYTES = 1 << 20


def encode_jpeg(image, quality: int) -> bytes:
    """JPEG bytes of a (H, W, 3) uint8 BGR image."""
    ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("OpenCV could not encode the frame as JPEG")
    return data.tobytes()


def record(sources: Sequence[FrameSource], spool: Spool, trial_id: int, *, frame_rate: float,
           segment_frames: int, jpeg_quality: int, tolerance_s: float, process: bool, t0_s: float,
           stop: threading.Event, max_frames: int | None = None,
           progress: Callable[[Recording], None] | None = None) -> dict[str, Any]:
    """Record the (already opened) sources into the trial's spool folder until one of the stop conditions
    (module docstring); returns the stopped manifest with its sync report (``stopped_reason`` says why:
    ``stopped``, ``frame-limit``, ``sources-ended``, ``spool-full``, ``video-size-limit``,
    ``camera-failed``)."""
    recording = spool.start(trial_id, [s.name for s in sources], frame_rate, segment_frames, process=process,
                            tolerance_s=tolerance_s)
    active = list(sources)
    largest_set = 0
    reason = "sources-ended"
    failure: CameraUnavailable | None = None

    def grab(source: FrameSource) -> tuple[Frame | None, bytes]:
        frame = source.read()
        return frame, (encode_jpeg(frame.image, jpeg_quality) if frame is not None else b"")

    with ThreadPoolExecutor(max_workers=max(1, len(sources)), thread_name_prefix="grab") as pool:
        steps = 0
        while active:
            if stop.is_set():
                reason = "stopped"
                break
            if max_frames is not None and steps >= max_frames:
                reason = "frame-limit"
                break
            if spool.used_bytes() + 2 * largest_set + FINISH_MARGIN_BYTES > spool.max_bytes:
                reason = "spool-full"
                break
            if max(recording.video_bytes.values()) + 2 * largest_set + FINISH_MARGIN_BYTES > avi.MAX_VIDEO_BYTES:
                reason = "video-size-limit"
                break
            try:
                grabbed = list(pool.map(grab, active))
            except CameraUnavailable as exc:
                reason, failure = "camera-failed", exc
                break
            written = 0
            for source, (frame, jpeg) in zip(active, grabbed, strict=True):
                if frame is not None:
                    written += recording.add(source.name, frame, jpeg)
            active = [s for s, (frame, _) in zip(active, grabbed, strict=True) if frame is not None]
            largest_set = max(largest_set, written)
            steps += 1
            if progress is not None:
                progress(recording)
    return recording.finish(reason, [failure.detail] if failure is not None else [])
