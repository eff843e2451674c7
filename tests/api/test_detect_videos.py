"""Detection from video in the service: the real four-camera trial uploaded as videos, processed by the
``detect`` stage (MediaPipe) through to joint centres; a detector model of another lab refused."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from anatomocap.core.detection import DEFAULT_FRAME_STEP
from anatomocap.db.base import utcnow
from anatomocap.db.enums import JobStatus, Role
from anatomocap.db.models import Artifact, DetectorModel, Job
from anatomocap.services import jobs
from anatomocap.services.common import Actor
from anatomocap.services.options import ProcessOptions
from anatomocap.services.runner import run_inline
from tests.api.conftest import assert_problem
from tests.api.trial_files import make_trial, put_file

pytestmark = [pytest.mark.realdata, pytest.mark.slow]


@pytest.fixture()
def demo_trial(world, shared_data):
    demo = shared_data / "video" / "pose2sim-demo"
    scene = SimpleNamespace(camera_names=["cam_01", "cam_02", "cam_03", "cam_04"],
                            files=SimpleNamespace(calibration=demo / "calibration" / "Calib_qualisys.toml"))
    trial = make_trial(world, scene)
    for camera, video in zip(scene.camera_names, sorted((demo / "videos").glob("cam0*.mp4")), strict=True):
        response = put_file(world, "clinician_a", trial["id"], f"videos/{camera}", Path(video).read_bytes(),
                            "video/mp4")
        assert response.status_code == 200, response.text
    return trial


def test_videos_are_detected_triangulated_and_joint_centres_follow(world, app, demo_trial):
    job = world.call("clinician_a", "POST", f"/trials/{demo_trial['id']}/process", json={}).json()
    assert job["config"]["detect"] == {"detector": "mediapipe", "queue": "gpu", "frame_step": DEFAULT_FRAME_STEP}
    with app.state.database.sessions() as db:
        assert jobs.dispatch_of(db.get_one(Job, job["id"])).queue == "gpu"
    finished = run_inline(app.state.database, app.state.storage, job["id"])
    assert finished.status is JobStatus.succeeded, finished.problem
    with app.state.database.sessions() as db:
        detections = db.get_one(Artifact, finished.outputs["detections"])
        assert detections.stage == "detect" and detections.meta["detector"] == "mediapipe-pose-full"
        centres_meta = db.get_one(Artifact, finished.outputs["joint_centres"]).meta
        assert centres_meta["from"] == "wild-keypoints" and "anatomical model" in centres_meta["note"]
    centres = world.call("clinician_a", "GET", f"/trials/{demo_trial['id']}/joint-centres",
                         params={"format": "json"})
    assert centres.status_code == 200
    document = centres.json()
    present = np.array([[p is not None for p in frame] for frame in document["positions_mm"]])
    assert present.shape == (100, 12) and present.all(axis=1).mean() >= 0.95
    # A second request with the same inputs reuses the stored detections instead of detecting again.
    again = world.call("clinician_a", "POST", f"/trials/{demo_trial['id']}/process",
                       json={"stages": ["triangulate"], "method": "weighted"}).json()
    rerun = run_inline(app.state.database, app.state.storage, again["id"])
    assert rerun.status is JobStatus.succeeded and rerun.outputs["detections"] == finished.outputs["detections"]


def test_a_detector_model_of_another_lab_is_refused(world, app, demo_trial):
    with app.state.database.sessions() as db:
        model = DetectorModel(lab_id=world.lab_ids["B"], name="theirs", kind="keypoint-rcnn", keypoint_names=["a"],
                              path="models/theirs.pt", checksum="0" * 64)
        db.add(model)
        db.commit()
        model_id = model.id
    response = world.call("clinician_a", "POST", f"/trials/{demo_trial['id']}/process",
                          json={"detector": f"model:{model_id}"})
    assert_problem(response, 422, "unknown-detector-model")


def test_a_deployment_without_a_gpu_worker_detects_on_the_cpu_queue(world, app, demo_trial):
    actor = Actor(user_id=world.user_ids["clinician_a"], role=Role.clinician, lab_id=world.lab_ids["A"])
    with app.state.database.sessions() as db:
        job, dispatch = jobs.create_job(db, actor, demo_trial["id"], ProcessOptions(detect_queue="cpu"),
                                        idempotency_key=None, now=utcnow())
        db.commit()
        assert dispatch.queue == "cpu" and job.config["detect"] == {"detector": "mediapipe", "queue": "cpu",
                                                                   "frame_step": DEFAULT_FRAME_STEP}
