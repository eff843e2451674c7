"""Training jobs in the service: a lab manager picks a marker-based session (SIMULATED videos rendered from the
real RRIS walking mocap, the mocap itself as ground truth, the calibration), the job builds the dataset,
trains (a few iterations of the small preset on the CPU) and registers the checkpoint as a detector model."""

from __future__ import annotations

from pathlib import Path

import pytest

from anatomocap.core.markerset import KEYPOINTS67
from anatomocap.db.models import Job
from anatomocap.io._files import file_sha256
from anatomocap.io.keypoint_checkpoint import load_checkpoint
from anatomocap.services.queue import GPU_QUEUE
from anatomocap.services.runner import run_inline
from tests.api.conftest import assert_problem
from tests.api.trial_files import put_file
from tests.core.dataset.trial_folder import TrialFolder, make_trial


@pytest.fixture(scope="module")
def trial_folder(shared_data: Path, tmp_path_factory) -> TrialFolder:
    return make_trial(tmp_path_factory.mktemp("marker-trial"), shared_data, n_cameras=2, count=3,
                      size_px=(128, 160), focal_px=130.0, margin_px=6.0)


def _ok(response, status=201):
    assert response.status_code == status, response.text
    return response.json()


def _marker_based_session(world, folder: TrialFolder, *, ground_truth: bool = True) -> tuple[int, int]:
    """(rig id, session id) of a session with one trial: the folder's calibration, videos and mocap."""
    subject = _ok(world.call("manager_a", "POST", "/subjects", json={"code": f"S{ground_truth:d}"}))
    session = _ok(world.call("manager_a", "POST", "/sessions", json={"subject_id": subject["id"],
                                                                     "date": "2026-12-01"}))
    rigs = world.call("manager_a", "GET", "/rigs").json()["items"]
    if rigs:
        rig = rigs[0]
    else:
        rig = _ok(world.call("manager_a", "POST", "/rigs", json={"name": "lab", "cameras": list(folder.rig.names)}))
        calibration = _ok(world.call("manager_a", "POST", "/calibrations", data={"rig_id": str(rig["id"])},
                                     files={"file": ("calib.toml", folder.calibration.read_bytes(),
                                                     "application/toml")}))
        _ok(world.call("manager_a", "POST", f"/calibrations/{calibration['id']}/activate"), 200)
    trial = _ok(world.call("manager_a", "POST", "/trials", json={"session_id": session["id"], "rig_id": rig["id"],
                                                                 "kind": "dynamic", "name": "walk",
                                                                 "frame_rate": folder.frame_rate}))
    for video in folder.videos:
        _ok(put_file(world, "manager_a", trial["id"], f"videos/{video.stem}", video.read_bytes(), "video/x-msvideo"),
            200)
    if ground_truth:
        _ok(put_file(world, "manager_a", trial["id"], "ground-truth", folder.mocap.read_bytes(),
                     "application/octet-stream", format="tsv", marker_set="rris"), 200)
    return rig["id"], session["id"]


def _request(rig_id: int, session_id: int, **values) -> dict:
    return {"rig_id": rig_id, "session_ids": [session_id], "model_name": "walking model", "preset": "small",
            "iterations": 2, "time_offset_s": 0.0, **values}


def test_training_job_registers_a_loadable_detector_model(world, app, storage, trial_folder):
    rig_id, session_id = _marker_based_session(world, trial_folder)
    response = world.call("manager_a", "POST", "/training-jobs",
                          json=_request(rig_id, session_id, time_offset_s=trial_folder.time_offset_s))
    job = _ok(response, 202)
    assert response.headers["location"].endswith(f"/api/v1/jobs/{job['id']}")
    assert job["stages"] == ["train"] and job["status"] == "queued"
    with app.state.database.sessions() as db:
        stored = db.get_one(Job, job["id"])
        assert stored.rig_id == rig_id and stored.trial_id is None
        from anatomocap.services.jobs import dispatch_of

        assert dispatch_of(stored).queue == GPU_QUEUE
    finished = run_inline(app.state.database, storage, job["id"])
    assert finished.status.value == "succeeded", finished.problem
    model_id = finished.outputs["detector_model"]
    model = _ok(world.call("clinician_a", "GET", f"/detector-models/{model_id}"), 200)
    assert model["name"] == "walking model" and model["lab_id"] == world.lab_ids["A"]
    assert model["keypoint_names"] == list(KEYPOINTS67) and model["is_enabled"]
    with app.state.database.sessions() as db:
        from anatomocap.db.models import DetectorModel

        path = storage.local_path(db.get_one(DetectorModel, model_id).path)
    assert file_sha256(path) == model["checksum"]
    loaded = load_checkpoint(path, keypoint_names=KEYPOINTS67, sha256=model["checksum"])
    assert loaded.meta["iteration"] == 2 and loaded.meta["simulated"] is False
    assert loaded.meta["dataset"]["images"] == len(trial_folder.frames) * len(trial_folder.rig)
    assert world.call("manager_b", "GET", f"/jobs/{job['id']}").status_code == 404
    assert_problem(world.call("manager_a", "POST", "/training-jobs", json=_request(rig_id, session_id)), 409,
                   "conflict")                                       # the model name is taken now


def test_training_requests_that_cannot_work_are_refused_without_a_job(world, app, trial_folder):
    rig_id, session_id = _marker_based_session(world, trial_folder, ground_truth=False)
    problem = assert_problem(world.call("manager_a", "POST", "/training-jobs", json=_request(rig_id, session_id)),
                             422, "invalid-dataset")
    assert "no ground-truth upload" in problem["detail"] and problem["session_id"] == session_id
    assert_problem(world.call("clinician_a", "POST", "/training-jobs", json=_request(rig_id, session_id)), 403,
                   "forbidden")
    assert_problem(world.call("manager_b", "POST", "/training-jobs", json=_request(rig_id, session_id)), 404,
                   "not-found")
    assert_problem(world.call("manager_a", "POST", "/training-jobs",
                              json=_request(rig_id, session_id, preset="huge")), 422, "invalid-config")
    with app.state.database.sessions() as db:
        assert db.query(Job).count() == 0
