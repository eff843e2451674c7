"""The job state machine the workers follow (``services.jobs``), at chosen times: who may claim a stage,
what the sweeper does with dead claims and lost messages, and that a job is marked succeeded only with all
of its outputs committed — also when a worker dies between writing files and committing them."""

from __future__ import annotations

import hashlib
from datetime import timedelta

import pytest
from sqlalchemy import select, update
from typer.testing import CliRunner

from anatomocap.cli.service import jobs_app
from anatomocap.db.base import utcnow
from anatomocap.db.enums import JobStatus
from anatomocap.db.models import Artifact, Job, Trial
from anatomocap.services import jobs, sweeps
from anatomocap.services.runner import execute_stage
from anatomocap.services.stages import plans
from anatomocap.settings import get_settings
from tests.api.trial_files import make_trial, upload_inputs
from tests.processes import settings_environment

TIMEOUT = 10.0


@pytest.fixture
def queued(world, app, scene) -> Job:
    trial = make_trial(world, scene)
    upload_inputs(world, "clinician_a", trial["id"], scene)
    job = world.call("clinician_a", "POST", f"/trials/{trial['id']}/process").json()
    with app.state.database.sessions() as db:
        return db.get_one(Job, job["id"])


def _claim(app, job, token, at, stage="detect", task_id=None, max_attempts=3):
    with app.state.database.sessions() as db:
        return jobs.claim(
            db,
            job.id,
            stage,
            task_id or job.celery_task_id,
            token,
            at,
            heartbeat_timeout_s=TIMEOUT,
            max_attempts=max_attempts,
        )


def _job(app, job_id) -> Job:
    with app.state.database.sessions() as db:
        return db.get_one(Job, job_id)


def _sweep(app, at, max_attempts=3):
    with app.state.database.sessions() as db:
        return sweeps.sweep(
            db,
            app.state.storage,
            at,
            heartbeat_timeout_s=TIMEOUT,
            dispatch_timeout_s=TIMEOUT,
            max_attempts=max_attempts,
        )


def test_only_the_current_message_claims_and_only_without_a_live_claim(app, queued):
    t0 = utcnow()
    assert _claim(app, queued, "w1", t0, stage="triangulate") is None
    assert _claim(app, queued, "w1", t0, task_id="someone-else") is None
    claimed = _claim(app, queued, "w1", t0)
    assert claimed.status is JobStatus.running and claimed.worker == "w1" and claimed.attempts == 1
    assert claimed.started_at == t0
    assert _claim(app, queued, "w2", t0 + timedelta(seconds=TIMEOUT / 2)) is None
    again = _claim(app, queued, "w1", t0 + timedelta(seconds=1))
    assert again.worker == "w1" and again.attempts == 1
    taken = _claim(app, queued, "w2", t0 + timedelta(seconds=TIMEOUT + 2))
    assert taken.worker == "w2" and taken.attempts == 2 and taken.started_at == t0
    with app.state.database.sessions() as db:
        assert jobs.beat(db, queued.id, "w1", 0.5, utcnow()) is False
        with pytest.raises(jobs.LeaseLost):
            jobs.advance(db, queued, "w1", "detect", {}, 0.1, utcnow())
    unchanged = _job(app, queued.id)
    assert (unchanged.stage, unchanged.worker, unchanged.outputs) == ("detect", "w2", {})
    later = t0 + timedelta(seconds=3 * TIMEOUT)
    assert _claim(app, queued, "w3", later, max_attempts=2) is None
    assert _claim(app, queued, "w3", later, max_attempts=3).attempts == 3


def test_the_sweeper_releases_dead_claims_resends_lost_messages_and_gives_up(app, queued):
    t0 = utcnow()
    assert _sweep(app, t0).dispatches == []
    lost = _sweep(app, t0 + timedelta(seconds=TIMEOUT + 1))
    assert [(d.job_id, d.stage, d.task_id) for d in lost.dispatches] == [
        (queued.id, "detect", queued.celery_task_id)
    ]
    assert lost.released == [] and _sweep(app, t0 + timedelta(seconds=TIMEOUT + 2)).dispatches == []

    t1 = t0 + timedelta(seconds=2 * TIMEOUT)
    assert _claim(app, queued, "w1", t1) is not None
    assert _sweep(app, t1 + timedelta(seconds=TIMEOUT / 2)).dispatches == []
    dead = _sweep(app, t1 + timedelta(seconds=TIMEOUT + 1))
    assert dead.released == [queued.id] and [d.task_id for d in dead.dispatches] == [queued.celery_task_id]
    released = _job(app, queued.id)
    assert released.worker is None and released.status is JobStatus.running and released.attempts == 1

    t2 = t1 + timedelta(seconds=3 * TIMEOUT)
    assert _claim(app, queued, "w2", t2).attempts == 2
    given_up = _sweep(app, t2 + timedelta(seconds=TIMEOUT + 1), max_attempts=2)
    assert given_up.failed == [queued.id] and given_up.dispatches == []
    failed = _job(app, queued.id)
    assert failed.status is JobStatus.failed and failed.problem["type"] == "worker-lost"
    assert failed.problem["stage"] == "detect" and failed.finished_at is not None
    with app.state.database.sessions() as db:
        assert db.get_one(Trial, queued.trial_id).status.value == "failed"


def test_succeeded_only_with_every_output_committed_even_after_a_crash(app, queued):
    storage, database = app.state.storage, app.state.database
    t0 = utcnow()
    job = _claim(app, queued, "w1", t0)
    dispatch = execute_stage(database, storage, job, "detect", "w1", lambda _f: None)
    assert dispatch.stage == "triangulate" and dispatch.task_id != queued.celery_task_id

    job = _claim(app, _job(app, queued.id), "w1", utcnow(), stage="triangulate")
    with database.sessions() as db:
        plan = plans.plan_stage(db, job, "triangulate")
    # The worker writes the files and dies before committing them: the files are in storage, no row.
    with storage.scratch() as folder:
        files = plans.compute_stage(plan, storage, lambda _f: None, folder)
        for file in files:
            storage.put_file(f"{plan.folder}/{file.path.name}", file.path)
    with database.sessions() as db:
        assert db.scalars(select(Artifact).where(Artifact.stage == "triangulate")).all() == []
    crashed = _job(app, queued.id)
    assert crashed.status is JobStatus.running and "markers" not in crashed.outputs

    later = utcnow() + timedelta(seconds=TIMEOUT + 1)
    assert _sweep(app, later).released == [queued.id]
    stage = None
    while True:
        current = _job(app, queued.id)
        if current.status is not JobStatus.running:
            break
        assert current.stage != stage, "a stage ran twice"
        stage = current.stage
        claimed = _claim(app, current, "w2", later, stage=stage, task_id=current.celery_task_id)
        execute_stage(database, storage, claimed, stage, "w2", lambda _f: None)
        if stage != "export":
            assert _job(app, queued.id).status is JobStatus.running
    done = _job(app, queued.id)
    assert done.status is JobStatus.succeeded and done.progress == 1.0 and done.stage is None
    with database.sessions() as db:
        rows = {
            a.id: a
            for a in db.scalars(
                select(Artifact).where(Artifact.trial_id == queued.trial_id, Artifact.stage != "upload")
            )
        }
        assert set(done.outputs.values()) == set(rows)
        assert len(db.scalars(select(Artifact).where(Artifact.kind == "markers")).all()) == 1
    for artifact in rows.values():
        assert hashlib.sha256(storage.local_path(artifact.path).read_bytes()).hexdigest() == artifact.checksum


def test_two_workers_storing_the_same_stage_share_one_set_of_outputs(app, queued):
    storage, database = app.state.storage, app.state.database
    job = _claim(app, queued, "w1", utcnow())
    execute_stage(database, storage, job, "detect", "w1", lambda _f: None)
    job = _claim(app, _job(app, queued.id), "w1", utcnow(), stage="triangulate")
    with database.sessions() as db:
        both = [plans.plan_stage(db, job, "triangulate") for _ in range(2)]
    assert [plan.done for plan in both] == [None, None]
    recorded = []
    for plan in both:
        with storage.scratch() as folder:
            files = plans.compute_stage(plan, storage, lambda _f: None, folder)
            with database.sessions() as db:
                recorded.append(plans.record_outputs(db, storage, plan, files))
                db.commit()
    assert recorded[0] == recorded[1] and set(recorded[0]) == {"markers"}
    with database.sessions() as db:
        assert plans.plan_stage(db, job, "triangulate").done == recorded[0]
        assert len(db.scalars(select(Artifact).where(Artifact.stage == "triangulate")).all()) == 1


def test_the_sweep_command_sends_lost_stages_again(app, queued, settings):
    with app.state.database.sessions() as db:
        db.execute(
            update(Job).values(heartbeat_at=utcnow() - timedelta(seconds=settings.job_dispatch_timeout_s + 5))
        )
        db.commit()
    get_settings.cache_clear()
    try:
        result = CliRunner().invoke(jobs_app, ["sweep"], env=settings_environment(settings))
    finally:
        get_settings.cache_clear()
    assert result.exit_code == 0, result.output
    assert f"sent again: job {queued.id} (detect); failed (worker lost): none" in result.output
    assert _job(app, queued.id).heartbeat_at > utcnow() - timedelta(seconds=30)
