"""A trial's status tells the truth (issue #30): a failed add-on job hides no good result, and says why; a
trial is processed only once every camera has its input, and a refusal names the cameras missing."""

from __future__ import annotations

from anatomocap.db.enums import JobStatus
from anatomocap.services.runner import run_inline
from tests.api.conftest import assert_problem
from tests.api.trial_files import make_trial, put_file, upload_inputs, video_bytes


def _run(world, app, trial_id: int, body: dict):
    job = world.call("clinician_a", "POST", f"/trials/{trial_id}/process", json=body)
    assert job.status_code == 202, job.text
    return run_inline(app.state.database, app.state.storage, job.json()["id"])


def test_a_failed_later_job_keeps_the_results_and_is_shown_beside_them(world, app, scene):
    trial = make_trial(world, scene)
    upload_inputs(world, "clinician_a", trial["id"], scene, ground_truth=False)
    good = _run(world, app, trial["id"], {})
    assert good.status is JobStatus.succeeded
    # Joint angles without the subject's mass: the job fails in its kinematics stage.
    failed = _run(world, app, trial["id"], {"stages": ["kinematics"]})
    assert failed.status is JobStatus.failed and failed.stage == "kinematics"

    shown = world.call("clinician_a", "GET", f"/trials/{trial['id']}").json()
    assert shown["status"] == "processed"
    failure = shown["latest_failure"]
    assert failure["job_id"] == failed.id and failure["stage"] == "kinematics"
    assert failure["problem"]["type"] == "invalid-subject" and failure["problem"]["detail"]
    listed = world.call("clinician_a", "GET", "/trials", params={"session_id": trial["session_id"]}).json()
    assert [(t["status"], (t["latest_failure"] or {}).get("job_id")) for t in listed["items"]] == [
        ("processed", failed.id)]
    assert world.call("clinician_a", "GET", f"/trials/{trial['id']}/report").status_code == 200

    # A later success makes the failure history, not news.
    again = _run(world, app, trial["id"], {"stages": ["export"], "export_formats": ["trc"]})
    assert again.status is JobStatus.succeeded
    assert world.call("clinician_a", "GET", f"/trials/{trial['id']}").json()["latest_failure"] is None


def test_a_trial_whose_only_job_failed_is_failed_with_its_reason(world, app, scene):
    trial = make_trial(world, scene)
    upload_inputs(world, "clinician_a", trial["id"], scene, ground_truth=False)
    failed = _run(world, app, trial["id"], {"stages": ["kinematics"]})
    assert failed.status is JobStatus.failed
    shown = world.call("clinician_a", "GET", f"/trials/{trial['id']}").json()
    assert shown["status"] == "failed" and shown["latest_failure"]["stage"] == "kinematics"
    assert shown["subject_code"] == "S01" and shown["subject_id"]


def test_processing_is_refused_until_every_camera_has_its_video(world, app, scene):
    trial = make_trial(world, scene)
    cameras = scene.camera_names
    inputs = world.call("clinician_a", "GET", f"/trials/{trial['id']}/inputs").json()
    assert inputs["missing_cameras"] == cameras
    problem = assert_problem(world.call("clinician_a", "POST", f"/trials/{trial['id']}/process", json={}),
                             409, "missing-inputs")
    assert problem["missing_cameras"] == cameras and "nothing to process" in problem["detail"]

    response = put_file(world, "clinician_a", trial["id"], f"videos/{cameras[0]}", video_bytes(), "video/mp4")
    assert response.status_code == 200, response.text
    problem = assert_problem(world.call("clinician_a", "POST", f"/trials/{trial['id']}/process", json={}),
                             409, "missing-inputs")
    assert problem["missing_cameras"] == cameras[1:]
    assert ", ".join(cameras[1:]) in problem["detail"]
    assert world.call("clinician_a", "GET", "/jobs", params={"trial_id": trial["id"]}).json()["total"] == 0
    assert world.call("clinician_a", "GET", f"/trials/{trial['id']}").json()["status"] == "created"

    # 2D detections are input enough for every camera.
    upload_inputs(world, "clinician_a", trial["id"], scene, ground_truth=False)
    assert world.call("clinician_a", "GET", f"/trials/{trial['id']}/inputs").json()["missing_cameras"] == []
    assert world.call("clinician_a", "POST", f"/trials/{trial['id']}/process", json={}).status_code == 202
