"""What every stage task does around the core work: claim the job, keep its heartbeat, store the outputs
and advance the job, or fail it with a problem document; and what counts as a transient error.

- A message that is not the job's current one (a duplicate, a stale redelivery, a cancelled job) claims
  nothing and is dropped.
- Expected errors (``AnatomocapError`` from the pipeline, ``ServiceError`` from the use-cases: corrupt
  inputs, detection unavailable, inputs changed) fail the job with their problem document, never retried.
  So does the soft time limit (``time-limit-exceeded``) and, logged with its traceback, anything unexpected
  (``internal-error``).
- Transient infrastructure errors (the database or the broker unreachable) retry the task with exponential
  backoff, at most ``task_retry_max`` times; the retried task takes its own claim back. When the retries
  run out the claim stays as it is, and the sweeper starts the stage again once its heartbeat is stale.
- Stages run on: once a stage is done, the worker runs the job's next stage itself, without a message,
  when it consumes that stage's queue, no other job waits for a worker, and the message has used less than
  half its soft time limit (Celery's time limits count per message, with every stage it runs). It claims
  that stage under the stage's own message id, as if the message had come: a worker lost meanwhile is
  recovered by the sweeper, and a transient error sends that message (after the backoff).
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import time
from dataclasses import dataclass

from celery import Task
from celery.exceptions import SoftTimeLimitExceeded
from kombu.exceptions import OperationalError as BrokerError
from sqlalchemy.exc import InterfaceError, OperationalError

from anatomocap.core.errors import AnatomocapError
from anatomocap.db.base import utcnow
from anatomocap.db.models import Job
from anatomocap.db.session import Database
from anatomocap.services import jobs
from anatomocap.services.queue import WORKER_PUBLISH_RETRY, Dispatch, Dispatcher
from anatomocap.services.runner import execute_stage
from anatomocap.services.stages.base import problem_document
from anatomocap.services.storage import LocalStorage
from anatomocap.settings import Settings, get_settings

logger = logging.getLogger(__name__)

#: Errors of the infrastructure that may go away by themselves: retried with backoff.
TRANSIENT_ERRORS = (OperationalError, InterfaceError, BrokerError, ConnectionError)


@dataclass(frozen=True)
class WorkerContext:
    """What a worker process uses: settings, database, storage, and the dispatcher of next stages."""

    settings: Settings
    database: Database
    storage: LocalStorage
    dispatcher: Dispatcher


_contexts: dict[int, WorkerContext] = {}


def _forget_parent_contexts() -> None:
    # A forked child must not use (or close) its parent's pooled database connections.
    for context in _contexts.values():
        context.database.engine.dispose(close=False)
    _contexts.clear()


os.register_at_fork(after_in_child=_forget_parent_contexts)


def worker_context(task: Task) -> WorkerContext:
    """This process's context, made on first use (per process: the pool's children are forked)."""
    context = _contexts.get(os.getpid())
    if context is None:
        settings = get_settings()
        storage = LocalStorage(settings.storage_dir)
        context = WorkerContext(settings, Database.from_settings(settings), storage,
                                Dispatcher(task.app, WORKER_PUBLISH_RETRY))
        _contexts[os.getpid()] = context
    return context


class Heartbeat:
    """Writes the job's heartbeat and progress from a thread while a stage runs: every ``job_heartbeat_s``,
    and while the progress changes at most every ``job_progress_interval_s``.

    ``progress(fraction, detail)`` (the stage's progress callback) records how far the stage is (and, for
    detection, each camera: ``Job.progress_detail``), and raises ``LeaseLost`` once a beat found the claim
    gone, so the computation stops early.
    """

    def __init__(self, context: WorkerContext, job: Job, stage: str, token: str) -> None:
        self._context, self._job, self._stage, self._token = context, job, stage, token
        self._fraction = 0.0
        self._detail: dict | None = None
        self._lost = threading.Event()
        self._stopped = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"heartbeat-job-{job.id}", daemon=True)

    def __enter__(self) -> Heartbeat:
        self._thread.start()
        return self

    def __exit__(self, *exc_info) -> None:
        self.stop()

    def stop(self) -> None:
        self._stopped.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join()

    def progress(self, fraction: float, detail: dict | None = None) -> None:
        self._fraction, self._detail = fraction, detail if detail is not None else self._detail
        if self._lost.is_set():
            raise jobs.LeaseLost(f"job {self._job.id} was cancelled or taken over")

    def _run(self) -> None:
        settings = self._context.settings
        written, last_beat = None, time.monotonic()
        while not self._stopped.wait(min(settings.job_heartbeat_s, settings.job_progress_interval_s)):
            state = (self._fraction, self._detail)
            if state == written and time.monotonic() - last_beat < settings.job_heartbeat_s:
                continue
            overall = jobs.progress_after(self._job, self._stage, state[0])
            try:
                with self._context.database.sessions() as db:
                    alive = jobs.beat(db, self._job.id, self._token, overall, utcnow(), state[1])
            except TRANSIENT_ERRORS as exc:
                logger.warning("job %d: heartbeat not written (%s)", self._job.id, exc)
                continue
            written, last_beat = state, time.monotonic()
            if not alive:
                self._lost.set()
                return


def _fail(context: WorkerContext, job: Job, token: str, problem: dict) -> None:
    with context.database.sessions() as db:
        if jobs.fail(db, job.id, token, problem, utcnow()):
            logger.info("job %d failed in stage %s: %s", job.id, problem.get("stage"), problem["detail"])


def _run_claimed(context: WorkerContext, job: Job, stage: str, token: str) -> Dispatch | None:
    try:
        with Heartbeat(context, job, stage, token) as heartbeat:
            return execute_stage(context.database, context.storage, job, stage, token, heartbeat.progress,
                                 computed=heartbeat.stop)
    except jobs.LeaseLost as exc:
        logger.info("job %d, stage %s stopped: %s", job.id, stage, exc)
    except AnatomocapError as exc:
        _fail(context, job, token, problem_document(exc, stage=stage))
    except SoftTimeLimitExceeded:
        limit = context.settings.task_soft_time_limit_s
        _fail(context, job, token, {"type": "time-limit-exceeded", "title": "Time limit exceeded",
                                    "detail": f"stage {stage} ran past the time limit of {limit} s", "stage": stage,
                                    "limit_s": limit})
    except TRANSIENT_ERRORS:
        raise
    except Exception:
        logger.exception("job %d: unexpected error in stage %s", job.id, stage)
        _fail(context, job, token, {"type": "internal-error", "title": "Internal error",
                                    "detail": f"an unexpected error occurred in stage {stage}; it has been "
                                              "logged", "stage": stage})
    return None


def _runs_on(context: WorkerContext, task: Task, dispatch: Dispatch, started: float) -> bool:
    """Whether this worker runs the job's next stage itself instead of sending it: a queue it consumes, no
    other job waiting for a worker, and at least half the message's soft time limit left for it."""
    if dispatch.queue not in task.app.amqp.queues.consume_from:
        return False
    if time.monotonic() - started > context.settings.task_soft_time_limit_s / 2:
        return False
    with context.database.sessions() as db:
        return not jobs.others_waiting(db, dispatch.job_id)


def _token(task_id: str) -> str:
    return f"{socket.gethostname()}:{os.getpid()}:{task_id}"


def run_stage(task: Task, job_id: int, stage: str) -> None:
    """Run ``stage`` of job ``job_id`` for the Celery ``task`` whose message this is (see the module
    docstring), then the job's next stages in turn while :func:`_runs_on` allows (their messages are never
    sent); the next stage is sent once the last stage run here has its outputs committed.

    A stage run on here holds its claim under its own message id, exactly as if that message had come: a
    worker lost meanwhile is recovered by the sweeper, and a transient error sends that stage's message
    (after the backoff) instead of retrying this one.
    """
    context = worker_context(task)
    settings = context.settings
    started = time.monotonic()
    delay = min(settings.task_retry_backoff_max_s, settings.task_retry_backoff_s * 2 ** task.request.retries)
    current = Dispatch(job_id, stage, task.request.id, "")
    try:
        with context.database.sessions() as db:
            job = jobs.claim(db, job_id, stage, task.request.id, _token(task.request.id), utcnow(),
                             heartbeat_timeout_s=settings.job_heartbeat_timeout_s,
                             max_attempts=settings.job_max_attempts)
        if job is None:
            logger.info("job %d, stage %s: message %s is not the job's current one; dropped", job_id, stage,
                        task.request.id)
            return
        dispatch = _run_claimed(context, job, stage, _token(task.request.id))
        while dispatch is not None:
            current = dispatch
            if not _runs_on(context, task, dispatch, started):
                break
            with context.database.sessions() as db:
                job = jobs.claim(db, job_id, dispatch.stage, dispatch.task_id, _token(dispatch.task_id),
                                 utcnow(), heartbeat_timeout_s=settings.job_heartbeat_timeout_s,
                                 max_attempts=settings.job_max_attempts)
            if job is None:  # cancelled meanwhile
                return
            logger.info("job %d: stage %s runs on in this worker (message %s not sent)", job_id, dispatch.stage,
                        dispatch.task_id)
            dispatch = _run_claimed(context, job, dispatch.stage, _token(dispatch.task_id))
    except TRANSIENT_ERRORS as exc:
        logger.warning("job %d, stage %s: %s; retry %d of %d in %.1f s", job_id, current.stage, exc,
                       task.request.retries + 1, settings.task_retry_max, delay)
        if current.task_id == task.request.id:
            raise task.retry(exc=exc, countdown=delay, max_retries=settings.task_retry_max) from exc
        context.dispatcher.send(current, countdown_s=delay)
        return
    if dispatch is not None:
        context.dispatcher.send(dispatch)
