"""Per-camera progress of a job's detection from video, and its time left at the pace so far.

The worker feeds :class:`DetectionPace` with each camera's frames done (``anatomocap.pipeline.detect`` reports every
camera every quarter of a second) and stores :meth:`DetectionPace.document` with the job's progress
(``Job.progress_detail``; the API's ``JobOut.detection_progress``)::

    {"cameras": [{"camera": "cam_01", "frames_done": 40, "frame_count": 100}, …],
     "frames_per_s": 58.2, "seconds_left": 4.1}

The pace is the frames detected since the first report of a detected frame, over the time since (so the
start — probing the videos, starting the detectors — does not count as slow detection), all cameras
together as they run at once; a camera whose first report is already complete was taken from an earlier
attempt's part file and is not counted. ``seconds_left`` is the frames still to detect at that pace; both
are null until frames have been detected for :data:`MIN_ELAPSED_S`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

#: Seconds of detection before a pace is judged.
MIN_ELAPSED_S = 1.0


class DetectionPace:
    """Frames done per camera, and the pace of detection (``clock()``: seconds, monotonic).

    Args:
        cameras: the cameras in the order the document lists them; cameras not reported yet show 0 of 0.
    """

    def __init__(self, cameras: Sequence[str], clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._done = dict.fromkeys(cameras, 0)
        self._counts = dict.fromkeys(cameras, 0)
        self._earlier = 0
        self._first: tuple[float, int] | None = None  # (time, frames detected) at the first detected frame

    def update(self, camera: str, done: int, frame_count: int) -> None:
        """``camera`` has ``done`` of its ``frame_count`` frames (a first report of all of them: an earlier run's)."""
        if self._counts.get(camera, 0) == 0 and done >= frame_count > 0:
            self._earlier += frame_count
        self._done[camera] = done
        self._counts[camera] = frame_count
        if self._first is None and self._detected() > 0:
            self._first = (self._clock(), self._detected())

    def _detected(self) -> int:
        return sum(self._done.values()) - self._earlier

    def fraction(self) -> float:
        """Frames done over frames to do, all cameras (0 before any report)."""
        total = sum(self._counts.values())
        return sum(self._done.values()) / total if total else 0.0

    def document(self) -> dict[str, Any]:
        """The progress document (see the module docstring)."""
        rate = None
        if self._first is not None:
            elapsed, detected = self._clock() - self._first[0], self._detected() - self._first[1]
            rate = detected / elapsed if detected > 0 and elapsed >= MIN_ELAPSED_S else None
        left = sum(self._counts.values()) - sum(self._done.values())
        return {
            "cameras": [{"camera": camera, "frames_done": done, "frame_count": self._counts[camera]}
                        for camera, done in self._done.items()],
            "frames_per_s": None if rate is None else round(rate, 2),
            "seconds_left": None if rate is None else round(left / rate, 2),
        }
