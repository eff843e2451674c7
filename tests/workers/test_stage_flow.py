"""A real worker running whole jobs: detection from video reports each camera's frames and the time left
through the API while it runs; the stages of a job run on in the worker that did the first, without a
message each, unless another job waits for the worker."""

from __future__ import annotations

import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from anatomocap.db.enums import JobStatus
from tests.api.trial_files import make_trial, put_file, upload_inputs
from tests.core.detection.conftest import real_frames, write_video
from tests.workers.jobs_polling import finished, wait_job

pytestmark = [pytest.mark.slow, pytest.mark.realdata]

CAMERAS = ["cam_01", "cam_02", "cam_03", "cam_04"]
#: Frames of each camera's video: the demo's first 45 (seconds of detection for four cameras on two cores).
N_FRAMES = 45


@pytest.fixture(scope="module")
def demo_clips(shared_data: Path, tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    demo = shared_data / "video" / "pose2sim-demo"
    folder = tmp_path_factory.mktemp("clips")
    return [write_video(folder / f"{v.stem}.avi", real_frames(v, N_FRAMES))
            for v in sorted((demo / "videos").glob("cam0*.mp4"))]


def _received(worker, stage: str) -> int:
    """Messages of ``stage`` the worker received (Celery logs each at INFO; the sweeper may have sent one again
    before the worker was up, and the worker drops such a duplicate)."""
    return sum(1 for line in worker.output().splitlines()
               if f"Task anatomocap.{stage}[" in line and line.endswith("] received"))


@pytest.mark.parametrize("backend", ["sqlite"])
def test_detection_reports_each_camera_and_the_stages_run_on_in_one_message(
    world, app, shared_data, demo_clips, start_worker
):
    calibration = shared_data / "video" / "pose2sim-demo" / "calibration" / "Calib_qualisys.toml"
    trial = make_trial(world, SimpleNamespace(camera_names=CAMERAS, files=SimpleNamespace(calibration=calibration)))
    for camera, clip in zip(CAMERAS, demo_clips, strict=True):
        response = put_file(world, "clinician_a", trial["id"], f"videos/{camera}", clip.read_bytes(), "video/x-msvideo")
        assert response.status_code == 200, response.text
    worker = start_worker()
    job = world.call("clinician_a", "POST", f"/trials/{trial['id']}/process", json={}).json()
    seen = []
    deadline = time.monotonic() + 240
    while job["status"] in ("queued", "running"):
        assert time.monotonic() < deadline, job
        if job["detection_progress"] is not None:
            seen.append(job["detection_progress"])
        time.sleep(0.1)
        job = world.call("clinician_a", "GET", f"/jobs/{job['id']}").json()
    assert job["status"] == "succeeded", job["problem"]
    assert job["detection_progress"] is None  # cleared once detection is done

    assert seen, "no per-camera progress was seen while the job detected"
    assert all([c["camera"] for c in detail["cameras"]] == CAMERAS for detail in seen)
    counts = [[c["frames_done"] for c in detail["cameras"]] for detail in seen]
    assert all(0 <= n <= N_FRAMES for row in counts for n in row)
    assert all(a <= b for earlier, later in zip(counts[:-1], counts[1:], strict=True)
               for a, b in zip(earlier, later, strict=True)), counts
    # Seen part-way (a camera with some frames done, not all), with a pace and time left.
    assert any(0 < n < N_FRAMES for row in counts for n in row), counts
    estimates = [detail for detail in seen if detail["seconds_left"] is not None]
    assert estimates and all(d["frames_per_s"] > 0 and d["seconds_left"] >= 0 for d in estimates), seen

    # Detect's message ran every stage: the worker received no message of another stage.
    assert _received(worker, "detect") >= 1
    assert all(_received(worker, stage) == 0 for stage in job["stages"][1:]), worker.output()[-3000:]


@pytest.mark.parametrize("backend", ["sqlite"])
def test_a_waiting_job_is_not_held_up_behind_the_rest_of_another(world, app, scene, start_worker):
    trials = [make_trial(world, scene, code=f"S{i}", rig_name=f"ring {i}") for i in range(2)]
    for trial in trials:
        upload_inputs(world, "clinician_a", trial["id"], scene)
    first, second = (world.call("clinician_a", "POST", f"/trials/{t['id']}/process", json={}).json()
                     for t in trials)
    worker = start_worker()
    done = [wait_job(app, job["id"], finished, 120, "finished") for job in (first, second)]
    assert all(job.status is JobStatus.succeeded for job in done), [job.problem for job in done]
    # The first job's next stage went back to the queue behind the waiting job, which started before the
    # first job finished (the one worker runs one stage at a time).
    assert done[1].started_at < done[0].finished_at
    assert _received(worker, "triangulate") >= 1
