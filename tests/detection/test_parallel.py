"""Cameras detected in processes at once: a caller that gives up (its progress callback raises) stops every
camera still running, starts none of the others, and gets its own exception back."""

from __future__ import annotations

import pytest

from anatomocap.detect import detect_files, parse_detector

pytestmark = pytest.mark.realdata


class GiveUp(Exception):
    pass


def test_a_progress_callback_that_raises_stops_the_detection_processes(demo_calibration, demo_videos, tmp_path):
    reports: list[tuple[str, int, int]] = []

    def progress(camera: str, done: int, total: int) -> None:
        reports.append((camera, done, total))
        if done > 0:
            raise GiveUp

    work = tmp_path / "work"
    with pytest.raises(GiveUp):
        detect_files(demo_calibration, demo_videos, parse_detector("mediapipe"), tmp_path / "d.npz",
                     work_dir=work, workers=2, progress=progress)
    # Two cameras were running (one process each), with frames done but not all 100. No part was written (the
    # pool waits for its processes: they stopped at their next frame, not after their last), and the two
    # waiting cameras never started.
    camera, done, total = reports[-1]
    assert total == 100 and 0 < done < total
    assert {c for c, d, _ in reports if d > 0} <= {"cam_01", "cam_02"}
    assert list(work.glob("*.npz")) == []
