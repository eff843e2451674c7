"""The kinematics stage through the service: asked for by name, it fails with one clear problem when the
subject record lacks its mass or no static pose exists, and its results then answer 404 problems."""

from __future__ import annotations

from anatomocap.db.enums import JobStatus
from anatomocap.services.runner import run_inline
from tests.api.conftest import assert_problem
from tests.api.trial_files import make_trial, upload_inputs


def test_kinematics_needs_the_subjects_mass_and_a_static_pose(world, app, scene):
    trial = make_trial(world, scene)
    upload_inputs(world, "clinician_a", trial["id"], scene, ground_truth=False)
    job = world.call("clinician_a", "POST", f"/trials/{trial['id']}/process", json={"stages": ["kinematics"]}).json()
    assert job["stages"] == ["detect", "triangulate", "kinematics"]
    finished = run_inline(app.state.database, app.state.storage, job["id"])
    assert finished.status is JobStatus.failed
    assert finished.problem["type"] == "invalid-subject" and finished.problem["stage"] == "kinematics"
    problem = assert_problem(world.call("clinician_a", "GET", f"/trials/{trial['id']}/kinematics"), 404,
                             "not-processed")
    assert "process" in problem["detail"]
    assert world.call("clinician_b", "GET", f"/trials/{trial['id']}/kinematics").status_code == 404
    default = world.call("clinician_a", "POST", f"/trials/{trial['id']}/process", json={}).json()
    assert "kinematics" not in default["stages"]
