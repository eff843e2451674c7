"""A real Celery worker (the command ``anatomocap serve`` starts, consuming ``cpu`` and ``gpu``) runs a training
job from a marker-based session to a registered detector model (SQLite + SQLite broker, PostgreSQL + Redis)."""

from __future__ import annotations

import pytest

from anatomocap.settings import Settings
from tests.api.conftest import make_settings
from tests.api.test_training_jobs import _marker_based_session, _ok, _request, trial_folder  # noqa: F401
from tests.processes import FAST_JOBS
from tests.workers.jobs_polling import finished, wait_job


@pytest.fixture
def settings(tmp_path, database_url: str, broker_url: str | None) -> Settings:
    """The workers' fast job timing, with a heartbeat timeout that survives writing a 240 MB checkpoint on a
    busy machine (saving and validating one holds the interpreter for seconds)."""
    overrides = dict(FAST_JOBS, job_heartbeat_timeout_s=120.0, job_dispatch_timeout_s=30.0,
                     **({"broker_url": broker_url} if broker_url else {}))
    return make_settings(tmp_path / "data", database_url, **overrides)


@pytest.mark.slow
def test_a_worker_trains_and_registers_the_model(world, app, start_worker, trial_folder):  # noqa: F811
    rig_id, session_id = _marker_based_session(world, trial_folder)
    start_worker()
    job = _ok(world.call("manager_a", "POST", "/training-jobs",
                         json=_request(rig_id, session_id, time_offset_s=trial_folder.time_offset_s)), 202)
    done = wait_job(app, job["id"], finished, 600, "finished")
    assert done.status.value == "succeeded", done.problem
    model = _ok(world.call("manager_a", "GET", f"/detector-models/{done.outputs['detector_model']}"), 200)
    assert model["name"] == "walking model" and model["is_enabled"]
    listed = _ok(world.call("manager_a", "GET", "/jobs", params={"rig_id": rig_id}), 200)
    assert job["id"] in [j["id"] for j in listed["items"]]
