"""Cameras detected in processes at once: a caller that gives up (its progress callback raises) stops every
camera still running, starts none of the others, and gets its own exception back; a starter killed
outright leaves no detection process behind."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from anatomocap.pipeline.detect import STARTER_CHECK_S, detect_files, parse_detector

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


def _descendants(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    children = [int(p) for p in path.read_text().split()] if path.exists() else []
    return children + [d for child in children for d in _descendants(child)]


def _running(pid: int) -> bool:
    """Alive and not a zombie (a zombie is reaped by whoever adopted it)."""
    try:
        state = next(line for line in Path(f"/proc/{pid}/status").read_text().splitlines()
                     if line.startswith("State:"))
    except FileNotFoundError:
        return False
    return "zombie" not in state


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="reads children from Linux's /proc")
def test_detection_processes_exit_when_the_process_that_started_them_is_killed(demo_calibration, demo_videos,
                                                                               tmp_path):
    """A worker killed at its hard time limit (SIGKILL, its children spared) leaves no detection running."""
    script = ("import sys; from anatomocap.pipeline.detect import detect_files, parse_detector; "
              "detect_files(sys.argv[1], sys.argv[3:], parse_detector('mediapipe'), sys.argv[2], workers=2)")
    starter = subprocess.Popen([sys.executable, "-c", script, str(demo_calibration), str(tmp_path / "d.npz"),
                                *map(str, demo_videos)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        # The fork server and the two detection processes it forked.
        while len(children := [c for c in _descendants(starter.pid) if _running(c)]) < 3:
            assert starter.poll() is None and time.monotonic() < deadline, "no detection processes started"
            time.sleep(0.05)
    finally:
        starter.kill()
        starter.wait()
    deadline = time.monotonic() + 10 * STARTER_CHECK_S
    while any(_running(c) for c in children):
        assert time.monotonic() < deadline, [c for c in children if _running(c)]
        time.sleep(0.1)
