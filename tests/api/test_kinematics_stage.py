"""The kinematics stage through the service: asked for by name; a clear problem when the subject record lacks
its mass; without a static trial in the session, scaled from the walk itself (``dynamic-trial``); with the
session's static trial, from it: the summary, the motion, the model and the plots, for the trial's own lab
only."""

from __future__ import annotations

from anatomocap.api.schemas.documents import GaitFile, KinematicsDocument
from anatomocap.db.enums import JobStatus
from anatomocap.services.runner import run_inline
from tests.api.conftest import assert_problem
from tests.api.test_documents import assert_describes
from tests.api.trial_files import make_trial, upload_inputs


def _process(world, app, trial_id: int, stages: list[str]):
    job = world.call("clinician_a", "POST", f"/trials/{trial_id}/process", json={"stages": stages}).json()
    return job, run_inline(app.state.database, app.state.storage, job["id"])


def test_kinematics_stage_problems_then_results(world, app, scene):
    trial = make_trial(world, scene)
    upload_inputs(world, "clinician_a", trial["id"], scene, ground_truth=False)
    default = world.call("clinician_a", "POST", f"/trials/{trial['id']}/process", json={}).json()
    assert "kinematics" not in default["stages"]
    run_inline(app.state.database, app.state.storage, default["id"])

    job, finished = _process(world, app, trial["id"], ["kinematics"])
    assert job["stages"] == ["detect", "triangulate", "augment", "kinematics"]
    assert finished.status is JobStatus.failed
    assert finished.problem["type"] == "invalid-subject" and finished.problem["stage"] == "kinematics"
    problem = assert_problem(world.call("clinician_a", "GET", f"/trials/{trial['id']}/kinematics"), 404,
                             "result-not-produced")
    assert "kinematics" in problem["detail"]

    session = world.call("clinician_a", "GET", f"/sessions/{trial['session_id']}").json()
    patched = world.call("clinician_a", "PATCH", f"/subjects/{session['subject_id']}",
                         json={"height_m": 1.7, "mass_kg": 65.0})
    assert patched.status_code == 200, patched.text
    _, finished = _process(world, app, trial["id"], ["kinematics"])
    assert finished.status is JobStatus.succeeded, finished.problem      # #30: a walk alone gives angles
    walk_alone = world.call("clinician_a", "GET", f"/trials/{trial['id']}/kinematics").json()
    assert walk_alone["static"]["source"] == "dynamic-trial" and walk_alone["static"]["trial_id"] is None
    assert walk_alone["static"]["description"].startswith("scaled from the dynamic trial")
    assert walk_alone["static"]["expected_error"]["mean_rmse_deg"] > 0
    assert walk_alone["gait"]["walking"] is True and len(walk_alone["angles_deg"]["knee_angle_r"]) > 10
    assert_describes(KinematicsDocument, walk_alone)

    static = world.call("clinician_a", "POST", "/trials", json={
        "session_id": trial["session_id"], "rig_id": trial["rig_id"], "kind": "static", "name": "static"}).json()
    upload_inputs(world, "clinician_a", static["id"], scene, ground_truth=False)
    _, finished = _process(world, app, static["id"], ["triangulate"])
    assert finished.status is JobStatus.succeeded
    job, finished = _process(world, app, trial["id"], ["kinematics"])
    assert finished.status is JobStatus.succeeded, finished.problem

    summary = world.call("clinician_a", "GET", f"/trials/{trial['id']}/kinematics").json()
    assert summary["static"]["source"] == "static-trial" and summary["static"]["trial_id"] == static["id"]
    assert summary["simulated"] is True and summary["marker_set"] == "rris40"
    assert len(summary["time_s"]) == len(summary["angles_deg"]["knee_angle_r"]) == summary["frames"]
    assert summary["coordinates"]["knee_angle_r"]["rmse_deg"] is None
    motion = world.call("clinician_a", "GET", f"/trials/{trial['id']}/kinematics/ik.mot")
    assert motion.status_code == 200 and "knee_angle_r" in motion.text
    markers = world.call("clinician_a", "GET", f"/trials/{trial['id']}/kinematics/ik.trc")
    assert markers.status_code == 200 and markers.text.startswith("PathFileType") and "RASIS" in markers.text
    assert summary["heading"]["source"] in ("travel", "facing")
    model = world.call("clinician_a", "GET", f"/trials/{trial['id']}/kinematics/scaled.osim")
    assert model.status_code == 200 and "<Model" in model.text
    gait = world.call("clinician_a", "GET", f"/trials/{trial['id']}/kinematics/gait.json").json()
    assert {k: v for k, v in gait.items() if k not in ("expected_error", "warnings")} == summary["gait"]
    assert gait["walking"] is True and gait["warnings"] == summary["warnings"]
    # every video-derived angle has its expected error, named by benchmark, recording and method
    assert gait["expected_error"] == summary["expected_error"] and summary["expected_error"]["measured"]
    knee = summary["expected_error"]["per_coordinate"]["knee_angle_r"]
    assert knee["rmse_deg"] > 0 and knee["recording"] in summary["expected_error"]["source"]
    assert summary["expected_error"]["method"] in summary["expected_error"]["source"]
    # the figures are the job's own triangulation method's, as its markers record it
    assert summary["expected_error"]["method"] == job["config"]["method"], (summary["expected_error"], job["config"])
    assert "do not record" not in summary["expected_error"]["note"]
    assert_describes(KinematicsDocument, summary)
    assert_describes(GaitFile, gait)
    plots = world.call("clinician_a", "GET", f"/trials/{trial['id']}/kinematics/plots").json()
    assert "angles" in plots
    png = world.call("clinician_a", "GET", f"/trials/{trial['id']}/kinematics/plots/angles")
    assert png.status_code == 200 and png.content[:4] == b"\x89PNG"
    for path in ("kinematics", "kinematics/ik.mot", "kinematics/plots/angles"):
        assert world.call("clinician_b", "GET", f"/trials/{trial['id']}/{path}").status_code == 404
