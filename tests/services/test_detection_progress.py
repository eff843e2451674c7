"""The per-camera detection progress document and its pace, on a clock the test sets."""

from __future__ import annotations

import pytest

from anatomocap.services.detection_progress import MIN_ELAPSED_S, DetectionPace


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_the_pace_counts_from_the_first_detected_frame_and_gives_the_time_left():
    clock = Clock()
    pace = DetectionPace(["a", "b", "c"], clock)
    assert pace.document() == {"cameras": [{"camera": c, "frames_done": 0, "frame_count": 0} for c in "abc"],
                               "frames_per_s": None, "seconds_left": None}
    clock.now += 3.0  # probing and starting the detectors: not detection
    pace.update("a", 10, 100)
    pace.update("b", 0, 100)
    pace.update("c", 0, 100)
    assert pace.fraction() == pytest.approx(10 / 300)
    clock.now += MIN_ELAPSED_S / 2
    pace.update("a", 20, 100)
    assert pace.document()["seconds_left"] is None  # too early to judge
    clock.now += 1.5  # 2 s after the first detected frame: 40 more frames, 20 frames/s
    pace.update("a", 40, 100)
    pace.update("b", 10, 100)
    document = pace.document()
    assert document["cameras"][:2] == [{"camera": "a", "frames_done": 40, "frame_count": 100},
                                       {"camera": "b", "frames_done": 10, "frame_count": 100}]
    assert document["frames_per_s"] == pytest.approx(20.0)
    assert document["seconds_left"] == pytest.approx((300 - 50) / 20.0)


def test_a_camera_finished_by_an_earlier_attempt_is_not_counted_as_pace():
    clock = Clock()
    pace = DetectionPace(["a", "b"], clock)
    pace.update("a", 100, 100)  # taken from its part file at once
    pace.update("b", 0, 100)
    clock.now += 1.0
    pace.update("b", 5, 100)
    clock.now += 2.0
    pace.update("b", 25, 100)
    document = pace.document()
    assert pace.fraction() == pytest.approx(125 / 200)
    assert document["frames_per_s"] == pytest.approx(10.0)
    assert document["seconds_left"] == pytest.approx(75 / 10.0)
