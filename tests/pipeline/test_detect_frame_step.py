"""Detecting every n-th frame of a real video (``DetectorSpec.frame_step``): the frames handed to the detector
are the ones a full decode gives at those indices, plus the last; an impossible step is refused (and by the
command, before any work)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from anatomocap.core.errors import InvalidConfig
from anatomocap.io.video import probe_video, read_frames
from anatomocap.pipeline.detect import DetectorSpec

pytestmark = pytest.mark.realdata


def _frames(batches) -> dict[int, np.ndarray]:
    return {k: frame for indices, frames in batches for k, frame in zip(indices, frames, strict=True)}


def test_every_nth_frame_and_the_last_are_the_full_decodes_frames(demo_videos):
    info = probe_video(demo_videos[1])   # cam02, VP9
    every = _frames(read_frames(info, batch_size=7))
    stepped = _frames(read_frames(info, batch_size=5, step=4))
    assert list(every) == list(range(100)) and info.frame_count == 100
    assert list(stepped) == [*range(0, 100, 4), 99]
    for k, frame in stepped.items():
        np.testing.assert_array_equal(frame, every[k])


@pytest.mark.parametrize("step", [0, -1, 11])
def test_a_frame_step_outside_one_to_ten_is_refused(step):
    with pytest.raises(InvalidConfig, match="frame step"):
        DetectorSpec("mediapipe", frame_step=step)


def test_the_command_refuses_a_frame_step_in_one_line_and_writes_nothing(demo_calibration, demo_videos, tmp_path):
    output = tmp_path / "d.npz"
    done = subprocess.run([sys.executable, "-m", "anatomocap.cli", "detect", *map(str, demo_videos),
                           "--calibration", str(demo_calibration), "-o", str(output), "--frame-step", "11"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "frame step must be 1 to 10" in done.stderr, done.stderr
    assert not output.exists() and not list(tmp_path.iterdir())
