"""Running a claimed stage of a job: plan, compute, store and advance (``services.stages.plans`` and
``services.jobs`` together), for the Celery workers and for running a whole job in this process.

No database transaction is open while the core computes; the outputs and the job's advance are committed
together at the end.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable

from anatomocap.core.errors import AnatomocapError
from anatomocap.db.base import utcnow
from anatomocap.db.models import Job
from anatomocap.db.session import Database
from anatomocap.services import calibration_jobs, datasets, jobs
from anatomocap.services.errors import Conflict
from anatomocap.services.queue import Dispatch
from anatomocap.services.stages.base import Progress, problem_document
from anatomocap.services.stages.plans import compute_stage, plan_stage, record_outputs
from anatomocap.services.storage import Storage


def execute_stage(database: Database, storage: Storage, job: Job, stage: str, token: str,
                  progress: Progress,
                  computed: Callable[[], None] = lambda: None) -> Dispatch | None:
    """Run ``stage`` of the job claimed by ``token`` and advance the job (see ``jobs.advance``); the
    ``calibrate`` stage of a rig's calibration job is run by ``services.calibration_jobs``, the ``train`` stage
    of a training job by ``services.datasets``.

    ``progress(fraction)`` follows the computation; ``computed()`` is called once the outputs are written,
    before they are committed (the worker stops its heartbeat there).

    Raises:
        AnatomocapError: the stage cannot be done with these inputs (the caller fails the job; a ServiceError is
            one too).
        LeaseLost: the claim went away (nothing of the job was changed).
    """
    started = time.monotonic()
    if stage == calibration_jobs.STAGE:
        with database.sessions() as db:
            calibration_plan = calibration_jobs.plan_calibration(db, storage, job)
        with storage.scratch() as folder:
            output = calibration_jobs.compute_calibration(calibration_plan, storage, progress, folder)
            computed()
            with database.sessions() as db:
                calibration_jobs.record_calibration(db, storage, calibration_plan, output, job, token,
                                                    time.monotonic() - started, utcnow())
        return None
    if stage == datasets.STAGE:
        datasets.run_training(database, storage, job, token, progress, computed)
        return None
    with database.sessions() as db:
        plan = plan_stage(db, job, stage)
    with storage.scratch() as folder:
        files = compute_stage(plan, storage, progress, folder) if plan.done is None else []
        computed()
        with database.sessions() as db:
            outputs = record_outputs(db, storage, plan, files)
            return jobs.advance(db, job, token, stage, outputs, time.monotonic() - started, utcnow())


def _ignore_progress(fraction: float, detail: dict | None = None) -> None:
    """Progress goes nowhere when a job runs inline."""


def run_inline(database: Database, storage: Storage, job_id: int, *, heartbeat_timeout_s: float = 60.0,
               max_attempts: int = 3) -> Job:
    """Run every stage of a queued job in this process, without the queue (tools and tests); an expected
    error fails the job with its problem document, as on a worker. Returns the finished job.

    Raises:
        Conflict: a worker holds the job (``job-claimed``).
    """
    while True:
        with database.sessions() as db:
            current = db.get_one(Job, job_id)
            if current.status not in jobs.ACTIVE:
                return current
            stage, task_id = current.stage, current.celery_task_id
            token = f"inline:{os.getpid()}:{task_id}"
            job = jobs.claim(db, job_id, stage, task_id, token, utcnow(),
                             heartbeat_timeout_s=heartbeat_timeout_s, max_attempts=max_attempts)
        if job is None:
            raise Conflict(f"job {job_id} is being run by a worker", problem_type="job-claimed",
                           job_id=job_id)
        try:
            execute_stage(database, storage, job, stage, token, _ignore_progress)
        except AnatomocapError as exc:
            with database.sessions() as db:
                jobs.fail(db, job_id, token, problem_document(exc, stage=stage), utcnow())
