"""The real four-camera trial of ../shared/data/video/pose2sim-demo, and videos made from its frames for the
bad-input cases (written by OpenCV into the test's own folder, never into the repository)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest


@pytest.fixture(scope="session")
def demo(shared_data: Path) -> Path:
    """The pose2sim demo folder: videos/cam01..04.mp4, calibration/Calib_qualisys.toml, reference/."""
    return shared_data / "video" / "pose2sim-demo"


@pytest.fixture(scope="session")
def demo_calibration(demo: Path) -> Path:
    return demo / "calibration" / "Calib_qualisys.toml"


@pytest.fixture(scope="session")
def demo_videos(demo: Path) -> list[Path]:
    return sorted((demo / "videos").glob("cam0*.mp4"))


def real_frames(video: Path, count: int) -> list[np.ndarray]:
    """The first ``count`` frames (BGR) of a real video."""
    capture = cv2.VideoCapture(str(video))
    frames = []
    while len(frames) < count:
        ok, frame = capture.read()
        assert ok, f"{video} has fewer than {count} frames"
        frames.append(frame)
    capture.release()
    return frames


def write_video(path: Path, frames: list[np.ndarray], fps: float = 60.0) -> Path:
    """An MJPEG .avi of these frames (OpenCV's FFmpeg writer; every frame kept)."""
    height, width = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (width, height))
    assert writer.isOpened()
    for frame in frames:
        writer.write(frame)
    writer.release()
    return path
