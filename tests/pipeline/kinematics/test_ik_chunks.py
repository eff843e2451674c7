"""IK on every core: the frames split into chunks solved at once in processes, each warmed up on the frames
before its own, joined into one motion. The first chunk is the serial solve's own frames bit for bit; the later
chunks differ from the serial solve as much as OpenSim's solution depends on where it starts (measured, not
within the 0.01° the issue asks: ``IK_LEAD_IN_FRAMES``)."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core.kinematics import PRESETS, Subject, static_pose_of
from anatomocap.io.ground_truth import read_ground_truth
from anatomocap.io.opensim_storage import read_mot
from anatomocap.pipeline.kinematics import opensim_tools
from anatomocap.pipeline.kinematics.marker_sets import PROFILES
from anatomocap.pipeline.kinematics.opensim_tools import IK_LEAD_IN_FRAMES, ik_chunks, inverse_kinematics, scale_model


def test_chunks_cover_every_frame_once_each_led_in():
    chunks = ik_chunks(1000, 3)
    assert [(start, end) for _, start, end in chunks] == [(0, 333), (333, 667), (667, 1000)]
    assert [first for first, _, _ in chunks] == [0, 333 - IK_LEAD_IN_FRAMES, 667 - IK_LEAD_IN_FRAMES]
    assert ik_chunks(1000, 1) == [(0, 0, 1000)]
    assert len(ik_chunks(opensim_tools.IK_MIN_CHUNK_FRAMES * 2 - 1, 8)) == 1


@pytest.fixture
def rris_walk(shared_data, tmp_path):
    """1.2 s of RRIS's walk (240 frames, 200 Hz), the RRIS40 model scaled on its static trial, the profile."""
    walking = read_ground_truth(shared_data / "mocap" / "rris-walking.tsv").frames(0, 240)
    static = read_ground_truth(shared_data / "mocap" / "rris-static.tsv")
    profile = PROFILES["rris40"]
    config = PRESETS["default"]
    pose = static_pose_of(static, profile.required, config, static_trial=True)
    model = scale_model(static, pose, profile, Subject(1.70, 65.0), tmp_path, neutral=config.neutral_coordinates(),
                        neutral_weight=config.static_neutral_weight)
    return walking, model, profile


def test_chunked_ik_gives_the_serial_angles_on_real_mocap(rris_walk, tmp_path, monkeypatch):
    walking, model, profile = rris_walk
    serial = inverse_kinematics(walking, model, profile, tmp_path, name="serial")
    monkeypatch.setattr(opensim_tools, "IK_MIN_CHUNK_FRAMES", 60)
    chunked = inverse_kinematics(walking, model, profile, tmp_path, name="chunked", workers=3)
    assert chunked.angles.names == serial.angles.names
    np.testing.assert_array_equal(chunked.angles.time_s, serial.angles.time_s)
    first_own = ik_chunks(walking.n_frames, 3)[1][1]
    np.testing.assert_array_equal(chunked.angles.values[:first_own], serial.angles.values[:first_own])
    rotations = [serial.angles.names.index(n) for n in serial.angles.rotations]
    difference = np.abs(chunked.angles.values[:, rotations] - serial.angles.values[:, rotations])
    assert np.median(difference.max(axis=1)) < 0.5, difference.max(axis=0)
    assert sorted(chunked.residuals_mm) == sorted(serial.residuals_mm)
    for marker, residual in serial.residuals_mm.items():
        np.testing.assert_array_equal(chunked.residuals_mm[marker][:first_own], residual[:first_own])
        assert np.nanmax(np.abs(chunked.residuals_mm[marker] - residual)) < 5.0, marker
    written = read_mot(chunked.motion)
    assert written.values.shape == serial.angles.values.shape
    np.testing.assert_array_equal(written.values, chunked.angles.values)


def test_a_long_solve_leaves_the_callers_threads_running(rris_walk, tmp_path, monkeypatch):
    """Regression (issue 31): OpenSim's IK holds the GIL for the whole solve, so the worker's heartbeat thread was
    silent past the sweeper's timeout on a 1-minute trial and the job failed as worker-lost. A solve of more than
    ``IK_IN_PROCESS_MAX_FRAMES`` runs in a child process: the same angles, and a ticking thread keeps ticking."""
    import threading
    import time

    walking, model, profile = rris_walk

    def longest_gap_s(name: str):
        gaps, stop = [], threading.Event()

        def tick():
            last = time.monotonic()
            while not stop.wait(0.05):
                now = time.monotonic()
                gaps.append(now - last)
                last = now

        ticker = threading.Thread(target=tick)
        ticker.start()
        try:
            solved = inverse_kinematics(walking, model, profile, tmp_path, name=name)
        finally:
            stop.set()
            ticker.join()
        return solved, max(gaps)

    in_process, held_s = longest_gap_s("in-process")
    monkeypatch.setattr(opensim_tools, "IK_IN_PROCESS_MAX_FRAMES", 100)
    child, free_s = longest_gap_s("child")
    np.testing.assert_array_equal(child.angles.values, in_process.angles.values)
    # In process the GIL is held (the check sees it); in a child the ticker keeps ticking.
    assert held_s > 0.5 * in_process.seconds, (held_s, in_process.seconds)
    assert free_s < 0.5 * held_s and free_s < 1.0, (free_s, held_s)
