"""Process requests and jobs: the 202 job and its message, one job for duplicate requests (also concurrent
ones), idempotency keys, bad options, cancel, listing, server-sent events, failures as problem documents."""

from __future__ import annotations

import json
import sqlite3
import threading
from pathlib import Path

import httpx
from sqlalchemy import make_url, select

from anatomocap.core.detections import Detections
from anatomocap.core.triangulation import PRESETS, TEMPORAL_PRESETS
from anatomocap.db.base import utcnow
from anatomocap.db.enums import JobStatus, Role
from anatomocap.db.models import Camera, Job, Video
from anatomocap.io.detections_npz import read_detections, write_detections
from anatomocap.services import jobs
from anatomocap.services.common import Actor
from anatomocap.services.options import ProcessOptions
from anatomocap.services.runner import run_inline
from tests.api.conftest import assert_problem
from tests.api.live_server import live_server
from tests.api.trial_files import make_trial, put_file, upload_inputs, video_bytes


def _ready(world, scene, user="clinician_a", ground_truth=True) -> dict:
    trial = make_trial(world, scene)
    upload_inputs(world, user, trial["id"], scene, ground_truth=ground_truth)
    return trial


def _process(world, trial_id, body=None, user="clinician_a", key=None):
    headers = {"Idempotency-Key": key} if key else {}
    return world.call(user, "POST", f"/trials/{trial_id}/process", json=body, headers=headers)


def _broker_messages(settings) -> list[dict]:
    path = make_url(settings.broker_url.split("+", 1)[1]).database
    with sqlite3.connect(path) as broker:
        return [json.loads(payload) for (payload,) in broker.execute("SELECT payload FROM kombu_message")]


def test_process_queues_a_job_with_its_full_config(world, app, scene, settings):
    trial = _ready(world, scene)
    response = _process(world, trial["id"])
    assert response.status_code == 202, response.text
    job = response.json()
    assert response.headers["location"].endswith(f"/api/v1/jobs/{job['id']}")
    assert job["status"] == "queued" and job["stage"] == "detect" and job["progress"] == 0.0
    assert job["stages"] == ["detect", "triangulate", "augment", "joint_centres", "report", "export"]
    config = job["config"]
    assert config["triangulation"] == PRESETS["paper"].to_dict() and config["method"] == "temporal"
    assert config["temporal"] == TEMPORAL_PRESETS["robust-smoother"].to_dict()
    assert config["joint_centres"]["preset"] == "c-motion" and config["joint_centres"]["hip_lateral"] == 0.36
    inputs = world.call("clinician_a", "GET", f"/trials/{trial['id']}/inputs").json()
    assert config["inputs"]["detections"]["checksum"] == inputs["detections"]["checksum"]
    assert config["inputs"]["ground_truth"]["checksum"] == inputs["ground_truth"]["checksum"]
    assert world.call("clinician_a", "GET", f"/jobs/{job['id']}").json() == job
    assert world.call("clinician_a", "GET", f"/trials/{trial['id']}").json()["status"] == "processing"
    with app.state.database.sessions() as db:
        task_id = db.get_one(Job, job["id"]).celery_task_id
    [message] = _broker_messages(settings)
    assert message["headers"]["task"] == "anatomocap.detect" and message["headers"]["id"] == task_id
    assert message["properties"]["delivery_info"]["routing_key"] == "cpu"


def test_duplicate_requests_get_one_job(world, app, scene, settings):
    trial = _ready(world, scene)
    first = _process(world, trial["id"]).json()
    assert _process(world, trial["id"], user="manager_a").json()["id"] == first["id"]
    assert (
        _process(
            world,
            trial["id"],
            {"stages": ["export", "detect", "report", "augment", "triangulate", "joint_centres"], "preset": "paper"},
        ).json()["id"]
        == first["id"]
    )
    other = _process(world, trial["id"], {"method": "weighted"}).json()
    assert other["id"] != first["id"] and other["config"]["method"] == "weighted"
    assert len(_broker_messages(settings)) == 2

    # Concurrent identical requests (each its own session and transaction): still one job.
    actor = Actor(user_id=world.user_ids["clinician_a"], role=Role.clinician, lab_id=world.lab_ids["A"])
    made, barrier = [], threading.Barrier(6)

    def request() -> None:
        with app.state.database.sessions() as db:
            barrier.wait()
            job, _ = jobs.create_job(
                db, actor, trial["id"], ProcessOptions(y_up=True), idempotency_key=None, now=utcnow()
            )
            made.append(job.id)

    threads = [threading.Thread(target=request) for _ in range(6)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(made) == 6 and len(set(made)) == 1
    listed = world.call("clinician_a", "GET", "/jobs", params={"trial_id": trial["id"]}).json()
    assert listed["total"] == 3 and [j["id"] for j in listed["items"]] == sorted(
        {*made, first["id"], other["id"]}, reverse=True
    )


def test_idempotency_keys(world, app, scene):
    trial = _ready(world, scene)
    first = _process(world, trial["id"], key="run-0001")
    again = _process(world, trial["id"], key="run-0001")
    assert first.status_code == again.status_code == 202 and again.json()["id"] == first.json()["id"]
    run_inline(app.state.database, app.state.storage, first.json()["id"])
    finished = _process(world, trial["id"], key="run-0001").json()
    assert finished["id"] == first.json()["id"] and finished["status"] == "succeeded"
    problem = assert_problem(
        _process(world, trial["id"], {"method": "weighted"}, key="run-0001"), 422, "idempotency-key-reused"
    )
    assert problem["job_id"] == first.json()["id"]
    assert _process(world, trial["id"], key="run-0002").json()["id"] != first.json()["id"]
    assert_problem(_process(world, trial["id"], key="bad key with spaces"), 422, "validation-error")


def test_bad_requests_make_no_job(world, app, scene):
    trial = make_trial(world, scene)
    assert_problem(_process(world, trial["id"]), 409, "missing-inputs")
    upload_inputs(world, "clinician_a", trial["id"], scene)
    for body, status, problem_type in (
        ({"stages": ["detect", "fly"]}, 422, "validation-error"),
        ({"stages": []}, 422, "validation-error"),
        ({"method": "magic"}, 422, "validation-error"),
        ({"preset": "nonsense"}, 422, "invalid-config"),
        ({"triangulation": {"acceptance_limit_m": -0.1}}, 422, "invalid-config"),
        ({"triangulation": {"speed": 2}}, 422, "invalid-config"),
        ({"joint_centres": {"shoulder_fraction": 3.0}}, 422, "invalid-config"),
        ({"joint_centres": {"knee_width": 0.1}}, 422, "invalid-config"),
        ({"colour": "red"}, 422, "validation-error"),
    ):
        assert_problem(_process(world, trial["id"], body), status, problem_type)
    response = world.call(
        "clinician_a",
        "POST",
        f"/trials/{trial['id']}/process",
        content=b"stages=all",
        headers={"Content-Type": "application/x-www-form-urlencoded"},
    )
    assert_problem(response, 415, "unsupported-media-type")
    for user, trial_id in (("clinician_b", trial["id"]), ("clinician_a", 123456)):
        assert_problem(_process(world, trial_id, user=user), 404, "not-found")
    assert world.call("clinician_a", "GET", "/jobs").json()["total"] == 0


def test_jobs_are_scoped_to_the_lab(world, scene):
    trial = _ready(world, scene)
    job = _process(world, trial["id"]).json()
    for user in ("clinician_b", "manager_b"):
        assert_problem(world.call(user, "GET", f"/jobs/{job['id']}"), 404, "not-found")
        assert_problem(world.call(user, "POST", f"/jobs/{job['id']}/cancel"), 404, "not-found")
        assert_problem(world.call(user, "GET", f"/jobs/{job['id']}/events"), 404, "not-found")
        assert world.call(user, "GET", "/jobs").json()["total"] == 0
    assert world.call("admin", "GET", "/jobs", params={"status": "queued"}).json()["total"] == 1
    assert world.call("admin", "GET", "/jobs", params={"status": "failed"}).json()["total"] == 0


def test_cancel_stops_the_job_and_frees_the_inputs(world, app, scene):
    trial = _ready(world, scene)
    job = _process(world, trial["id"]).json()
    busy = put_file(
        world,
        "clinician_a",
        trial["id"],
        "detections",
        scene.files.detections.read_bytes(),
        "application/octet-stream",
    )
    assert_problem(busy, 409, "trial-busy")
    with app.state.database.sessions() as db:
        claimed = jobs.claim(
            db,
            job["id"],
            "detect",
            db.get_one(Job, job["id"]).celery_task_id,
            "w1",
            utcnow(),
            heartbeat_timeout_s=60,
            max_attempts=3,
        )
        assert claimed is not None
    cancelled = world.call("clinician_a", "POST", f"/jobs/{job['id']}/cancel")
    assert cancelled.status_code == 200 and cancelled.json()["status"] == "cancelled"
    assert cancelled.json()["finished_at"] is not None
    with app.state.database.sessions() as db:
        assert jobs.beat(db, job["id"], "w1", 0.5, utcnow()) is False
        with_lease = db.get_one(Job, job["id"])
        assert with_lease.worker is None and with_lease.status is JobStatus.cancelled
    assert_problem(world.call("clinician_a", "POST", f"/jobs/{job['id']}/cancel"), 409, "job-finished")
    assert world.call("clinician_a", "GET", f"/trials/{trial['id']}").json()["status"] == "ready"
    assert (
        put_file(
            world,
            "clinician_a",
            trial["id"],
            "detections",
            scene.files.detections.read_bytes(),
            "application/octet-stream",
        ).status_code
        == 200
    )
    assert _process(world, trial["id"]).json()["id"] != job["id"]


def test_an_unreadable_video_fails_detection_with_a_problem_naming_the_camera(world, app, scene):
    trial = make_trial(world, scene)
    for camera in scene.camera_names:
        response = put_file(world, "clinician_a", trial["id"], f"videos/{camera}", video_bytes(), "video/mp4")
        assert response.status_code == 200
    # The stored file of the first camera is damaged after its upload was probed.
    camera = scene.camera_names[0]
    with app.state.database.sessions() as db:
        stored = db.scalar(select(Video.path).join(Camera, Camera.id == Video.camera_id)
                           .where(Video.trial_id == trial["id"], Camera.name == camera))
    app.state.storage.local_path(stored).write_bytes(b"\x00" * 100)
    job = _process(world, trial["id"]).json()
    with app.state.database.sessions() as db:
        assert jobs.dispatch_of(db.get_one(Job, job["id"])).queue == "gpu"
    finished = run_inline(app.state.database, app.state.storage, job["id"])
    assert finished.status is JobStatus.failed and finished.stage == "detect"
    document = world.call("clinician_a", "GET", f"/jobs/{job['id']}").json()
    problem = document["problem"]
    assert problem["type"] == "invalid-video" and problem["stage"] == "detect"
    assert "not a readable video" in problem["detail"] and f"the video of camera {camera}" in problem["detail"]
    assert Path(stored).name not in json.dumps(problem)
    assert world.call("clinician_a", "GET", f"/trials/{trial['id']}").json()["status"] == "failed"
    assert_problem(world.call("clinician_a", "GET", f"/trials/{trial['id']}/markers"), 404, "not-processed")


def test_pipeline_errors_fail_the_job_and_keep_the_stages_done(world, app, scene, tmp_path):
    trial = make_trial(world, scene)
    good = read_detections(scene.files.detections)
    wild = tuple(f"kp{k}" for k in range(len(good.keypoint_names)))
    write_detections(
        Detections(good.keypoints, good.camera_names, wild, good.frame_rate, good.metadata),
        tmp_path / "wild.npz",
    )
    assert (
        put_file(
            world,
            "clinician_a",
            trial["id"],
            "detections",
            (tmp_path / "wild.npz").read_bytes(),
            "application/octet-stream",
        ).status_code
        == 200
    )
    assert (
        put_file(
            world,
            "clinician_a",
            trial["id"],
            "ground-truth",
            scene.files.ground_truth.read_bytes(),
            "text/plain",
            format="trc",
        ).status_code
        == 200
    )
    job = _process(world, trial["id"], {"stages": ["report"]}).json()
    assert job["stages"] == ["detect", "triangulate", "report"]
    finished = run_inline(app.state.database, app.state.storage, job["id"])
    assert finished.status is JobStatus.failed and finished.stage == "report"
    document = world.call("clinician_a", "GET", f"/jobs/{job['id']}").json()
    problem = document["problem"]
    assert problem["stage"] == "report" and problem["type"] == "invalid-trajectories"
    assert problem["title"] and "marker" in problem["detail"]
    assert document["outputs"] == ["markers"] and set(document["timings"]) == {"detect", "triangulate"}
    assert_problem(world.call("clinician_a", "GET", f"/trials/{trial['id']}/report"), 404, "not-processed")


def test_events_stream_the_job_until_it_ends(world, app, scene):
    trial = _ready(world, scene, ground_truth=False)
    job = _process(world, trial["id"]).json()
    token = world.token("clinician_a")
    seen = []
    with (
        live_server(app) as base_url,
        httpx.Client(
            base_url=f"{base_url}/api/v1", timeout=30, headers={"Authorization": f"Bearer {token}"}
        ) as http,
    ):
        with http.stream("GET", f"/jobs/{job['id']}/events") as stream:
            assert stream.headers["content-type"].startswith("text/event-stream")
            worker = threading.Thread(
                target=run_inline, args=(app.state.database, app.state.storage, job["id"])
            )
            worker.start()
            event = None
            for line in stream.iter_lines():
                if line.startswith("event: "):
                    event = line.removeprefix("event: ")
                elif line.startswith("data: ") and event == "job":
                    seen.append(json.loads(line.removeprefix("data: ")))
                elif line.startswith("data: ") and event == "end":
                    break
            worker.join()
    assert seen[0]["status"] == "queued" and seen[-1]["status"] == "succeeded" and seen[-1]["progress"] == 1.0
    progress = [document["progress"] for document in seen]
    assert progress == sorted(progress) and len(seen) >= 2
