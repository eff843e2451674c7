"""Frame sources: one per camera, behind one interface (``FrameSource``), so that a GenICam or vendor SDK
source can be added beside the two here.

- ``OpenCVCamera``: a camera through ``cv2.VideoCapture(device)``; with a hardware trigger every camera
  exposes frame k together, so the k-th frame read is trigger index k; the capture timestamp is the host's
  clock when the frame was grabbed.
- ``FileSource``: a video replayed as if it were a triggered camera: frame k carries index k and timestamp
  ``t0 + k / frame_rate`` (what the trigger would have produced); ``drop_frames`` makes it a faulty camera
  whose frames in those ranges never arrive (a real gap in its stream); ``realtime`` paces it at the rate.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from anatomocap.agent.errors import CameraUnavailable
from anatomocap.agent.settings import AgentSettings, CameraSettings


@dataclass(frozen=True)
class Frame:
    """One captured image: ``index`` the trigger count from the recording's start, ``timestamp_s`` the
    capture time (s, one clock for all cameras), ``image`` (H, W, 3) uint8 BGR."""

    index: int
    timestamp_s: float
    image: np.ndarray


class FrameSource(Protocol):
    """A camera. ``open`` raises ``CameraUnavailable``; ``read`` blocks until the next frame, ``None`` when the
    source has no more (a replayed file's end)."""

    name: str

    def open(self, t0_s: float) -> None: ...

    def read(self) -> Frame | None: ...

    def close(self) -> None: ...


class OpenCVCamera:
    """A camera opened by OpenCV device index, set to the frame rate and exposure."""

    def __init__(self, name: str, device: int, frame_rate: float, exposure_us: float | None) -> None:
        self.name, self.device, self.frame_rate, self.exposure_us = name, device, frame_rate, exposure_us
        self._capture: cv2.VideoCapture | None = None
        self._count = 0

    def open(self, t0_s: float) -> None:
        capture = cv2.VideoCapture(self.device)
        if not capture.isOpened():
            capture.release()
            raise CameraUnavailable(f"camera {self.name}: OpenCV cannot open device {self.device}",
                                    camera=self.name, source=f"device {self.device}")
        capture.set(cv2.CAP_PROP_FPS, self.frame_rate)
        if self.exposure_us is not None:
            capture.set(cv2.CAP_PROP_EXPOSURE, self.exposure_us / 1000.0)
        self._capture, self._count = capture, 0

    def read(self) -> Frame | None:
        ok, image = self._capture.read()
        stamp = time.time()
        if not ok:
            raise CameraUnavailable(f"camera {self.name}: device {self.device} stopped delivering frames after "
                                    f"{self._count}", camera=self.name, frames=self._count)
        frame = Frame(self._count, stamp, image)
        self._count += 1
        return frame

    def close(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None


class FileSource:
    """A video file replayed as a triggered camera (see the module's docstring)."""

    def __init__(self, name: str, path: Path, frame_rate: float, *, drop_frames: list[tuple[int, int]] = (),
                 realtime: bool = False) -> None:
        self.name, self.path, self.frame_rate = name, Path(path), frame_rate
        self.drop_frames, self.realtime = tuple(drop_frames), realtime
        self._capture: cv2.VideoCapture | None = None
        self._next = 0
        self._t0 = 0.0

    def open(self, t0_s: float) -> None:
        capture = cv2.VideoCapture(str(self.path), cv2.CAP_FFMPEG) if self.path.is_file() else None
        if capture is None or not capture.isOpened():
            if capture is not None:
                capture.release()
            reason = "no such file" if capture is None else "not a readable video"
            raise CameraUnavailable(f"camera {self.name}: cannot open {self.path} ({reason})", camera=self.name,
                                    source=str(self.path))
        self._capture, self._next, self._t0 = capture, 0, t0_s

    def _dropped(self, index: int) -> bool:
        return any(first <= index < end for first, end in self.drop_frames)

    def read(self) -> Frame | None:
        while True:
            ok, image = self._capture.read()
            if not ok:
                return None
            index = self._next
            self._next += 1
            if not self._dropped(index):
                break
        timestamp_s = self._t0 + index / self.frame_rate
        if self.realtime:
            delay = timestamp_s - time.time()
            if delay > 0:
                time.sleep(delay)
        return Frame(index, timestamp_s, image)

    def close(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None


def make_source(camera: CameraSettings, settings: AgentSettings) -> FrameSource:
    """The source a camera's settings describe."""
    if camera.device is not None:
        return OpenCVCamera(camera.name, camera.device, settings.frame_rate, settings.exposure_us)
    return FileSource(camera.name, camera.source, settings.frame_rate, drop_frames=camera.drop_frames,
                      realtime=settings.realtime)
