"""Processing jobs: created by process requests, run stage by stage by the workers, swept when lost.

A job's life (every change a conditional ``UPDATE``, so that concurrent workers, sweepers and cancels
cannot overwrite each other):

- **created** ``queued`` with its first stage, a message id (``celery_task_id``) and ``heartbeat_at`` = now;
  the caller sends the :class:`~anatomocap.services.queue.Dispatch` after the commit. One queued or running
  job per trial and fingerprint (stages, config, input checksums): a duplicate request gets that job; an
  ``Idempotency-Key`` returns the job made with that key, whatever its state.
- **claimed** (:func:`claim`) by the worker that receives the stage's message: only if the message is the
  job's current one and the job is not claimed by a live worker; ``worker`` holds the claim, ``attempts``
  counts starts of the stage. A duplicate or stale message claims nothing and is dropped.
- **beating** (:func:`beat`): the claim holder writes ``heartbeat_at`` and progress; a beat that changes
  nothing means the claim is gone (cancelled, or taken over after the worker was thought dead).
- **advanced** (:func:`advance`) when a stage's outputs are stored, in the same transaction: the next stage
  gets a new message id and the job is unclaimed until a worker takes it; after the last stage the job is
  ``succeeded`` with its outputs — never before every artifact is committed.
- **failed** (:func:`fail`) with a problem document for an expected error (never retried); **cancelled**.
- **swept** (``services.sweeps.sweep``): a claim without a heartbeat for ``heartbeat_timeout_s`` is released and its
  stage sent again (up to ``max_attempts`` starts, then the job fails with ``worker-lost``); an unclaimed
  stage not picked up for ``dispatch_timeout_s`` is sent again under the same message id (a lost message
  is replaced; a duplicate is dropped by :func:`claim`).
"""

from __future__ import annotations

import uuid
from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import case, exists, func, or_, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, lazyload

from anatomocap.db.enums import JobStatus, Role, TrialStatus
from anatomocap.db.models import (
    Artifact,
    Camera,
    CaptureSession,
    Job,
    Rig,
    Subject,
    Trial,
    Video,
)
from anatomocap.services import audit
from anatomocap.services.choices import SYNC_GIVEN, model_id
from anatomocap.services.common import Actor, Page, narrowed, one_or_not_found, paginate, scoped
from anatomocap.services.errors import Conflict, InvalidInput
from anatomocap.services.options import ProcessOptions, job_config, sync_config
from anatomocap.services.queue import CPU_QUEUE, GPU_QUEUE, Dispatch
from anatomocap.services.stages.augment import require_measurements
from anatomocap.services.stages.base import AUGMENTER_MODEL, DETECTIONS, DETECTOR_MODEL, UPLOAD_STAGE, canonical_hash
from anatomocap.services.stages.plans import current_inputs, pinned_augmenter_model, pinned_detector_model
from anatomocap.services.stages.registry import TRAIN, stage_weights
from anatomocap.services.trials import get_trial

ACTIVE = (JobStatus.queued, JobStatus.running)
FINISHED = (JobStatus.succeeded, JobStatus.failed, JobStatus.cancelled)
IDEMPOTENCY_KEY_PATTERN = r"^[\x21-\x7e]{1,128}$"


class LeaseLost(Exception):
    """The worker's claim on a job is gone (cancelled, or taken over): stop without writing."""


#: Loader options for jobs read for their own fields (``JobOut``, a trial's results and failures): their trial
#: and rig, each joined with its own eager relationships (session, subject, calibration, rig, cameras), load
#: when read instead (issue #34).
JOB_FIELDS_ONLY = (lazyload(Job.trial), lazyload(Job.rig))


def _visible(actor: Actor):
    """Jobs of the actor's lab: a trial's through its subject, a calibration job's through its rig; their own
    fields (``JOB_FIELDS_ONLY``)."""
    statement = (select(Job).outerjoin(Job.trial).outerjoin(Trial.session).outerjoin(CaptureSession.subject)
                 .outerjoin(Rig, Rig.id == Job.rig_id).options(*JOB_FIELDS_ONLY))
    return scoped(statement, actor, func.coalesce(Subject.lab_id, Rig.lab_id))


def job_lab_id(job: Job) -> int:
    """The lab a job belongs to (its trial's subject's, or its rig's)."""
    return job.trial.session.subject.lab_id if job.trial is not None else job.rig.lab_id


def refresh_trial_of(db: Session, trial_id: int | None) -> None:
    if trial_id is not None:
        refresh_trial_status(db, trial_id)


def detects_from_video(job: Job) -> bool:
    """Whether the job's detect stage detects from video (the trial had no uploaded 2D detections)."""
    return "detect" in job.stages and job.config["inputs"].get(DETECTIONS) is None


def stage_queue(job: Job, stage: str) -> str:
    """The job's detection queue (``gpu`` unless the deployment says ``cpu``) for detection from video, ``gpu``
    for a training job (``services.datasets``), else ``cpu`` (uploaded detections are only checked;
    calibration)."""
    if stage == "detect" and detects_from_video(job):
        return job.config.get("detect", {}).get("queue", GPU_QUEUE)
    if stage == TRAIN:
        return GPU_QUEUE
    return CPU_QUEUE


def dispatch_of(job: Job) -> Dispatch:
    """The message that runs the job's current stage."""
    return Dispatch(job.id, job.stage, job.celery_task_id, stage_queue(job, job.stage))


def missing_cameras(db: Session, trial: Trial) -> list[str]:
    """The cameras of the trial's calibration without a (probed, usable) video, in the calibration's order."""
    with_video = set(db.scalars(select(Camera.name).join(Video, Video.camera_id == Camera.id)
                                .where(Video.trial_id == trial.id)))
    return [camera["name"] for camera in trial.calibration.cameras if camera["name"] not in with_video]


def refresh_trial_status(db: Session, trial_id: int) -> TrialStatus:
    """Set the trial's status from its jobs and inputs (caller commits).

    ``processing`` with a queued or running job; else ``processed`` if a succeeded job's outputs still exist
    (replacing an input removes the results derived from it), even when a later job failed (an add-on such
    as joint angles failing hides no good result: the failure is the trial's ``latest_failure``);
    ``failed`` if the latest finished job failed and no result is left; else ``ready`` with 2D detections or
    a (probed, usable) video for every camera of its calibration, ``created`` otherwise.
    """
    trial = db.get_one(Trial, trial_id)
    if db.scalar(select(exists().where(Job.trial_id == trial_id, Job.status.in_(ACTIVE)))):
        status = TrialStatus.processing
    elif any(_outputs_intact(db, job) for job in db.scalars(
            select(Job).where(Job.trial_id == trial_id, Job.status == JobStatus.succeeded)
            .order_by(Job.id.desc()).execution_options(populate_existing=True))):
        status = TrialStatus.processed
    elif latest_failure_of(db, [trial_id]):
        status = TrialStatus.failed
    else:
        has_detections = db.scalar(select(exists().where(Artifact.trial_id == trial_id,
                                                         Artifact.stage == UPLOAD_STAGE,
                                                         Artifact.kind == DETECTIONS)))
        has_inputs = has_detections or not missing_cameras(db, trial)
        status = TrialStatus.ready if has_inputs else TrialStatus.created
    trial.status = status
    return status


def _outputs_intact(db: Session, job: Job) -> bool:
    ids = set((job.outputs or {}).values())
    return bool(ids) and db.scalar(select(func.count()).select_from(Artifact)
                                   .where(Artifact.id.in_(ids))) == len(ids)


def latest_failure_of(db: Session, trial_ids: list[int]) -> dict[int, Job]:
    """Per trial, its latest finished (succeeded or failed) job if that job failed: a failure no later job
    has made good. Trials whose latest finished job succeeded, or that have none, are absent."""
    latest = (select(func.max(Job.id)).where(Job.trial_id.in_(trial_ids),
                                             Job.status.in_((JobStatus.succeeded, JobStatus.failed)))
              .group_by(Job.trial_id))
    failed = db.scalars(select(Job).where(Job.id.in_(latest), Job.status == JobStatus.failed)
                        .options(*JOB_FIELDS_ONLY).execution_options(populate_existing=True))
    return {job.trial_id: job for job in failed}


def lock_trial(db: Session, trial_id: int) -> None:
    """Make a write on the trial the first statement of the transaction, so that changes of its inputs and
    jobs are serialised (a row lock on PostgreSQL; the database's write lock on SQLite)."""
    db.execute(update(Trial).where(Trial.id == trial_id).values(status=Trial.status))


def create_job(db: Session, actor: Actor, trial_id: int, options: ProcessOptions, *,
               idempotency_key: str | None, now: datetime) -> tuple[Job, Dispatch | None]:
    """A job processing the trial's current inputs, or the job that already does.

    Returns:
        The job, and the message to send after the commit (None when an existing job is returned).

    Raises:
        NotFound: the trial is not the actor's lab's.
        InvalidConfig: bad options (unknown stage, method, preset, parameter; given sync offsets that do not
            fit the rig's cameras, ``options.sync_config``).
        PermissionDenied: given sync offsets from someone who is no lab manager.
        Conflict: the trial has no 2D detections and not a video for every camera of its calibration
            (``missing-inputs``, with ``missing_cameras``).
        InvalidSubject: augmentation asked for (``augment: yes``) while the subject lacks height or mass.
        InvalidInput: the idempotency key was used for a different request (``idempotency-key-reused``);
            ``model:<id>`` that is not an enabled model of the trial's lab (``unknown-detector-model``).
    """
    trial = get_trial(db, actor, trial_id)
    config = job_config(options)
    rig = trial.calibration.rig
    config["sync"] = sync_config(options.sync, [camera.name for camera in rig.cameras], rig.hardware_synchronised)
    if config["sync"]["choice"] == SYNC_GIVEN:
        actor.require(Role.admin, Role.lab_manager)
    require_measurements(db, trial.id, options.augment)
    lock_trial(db, trial.id)
    config["inputs"] = current_inputs(db, trial)
    missing = missing_cameras(db, trial) if config["inputs"][DETECTIONS] is None else []
    if missing and not config["inputs"]["videos"]:
        raise Conflict(f"trial {trial.id} has nothing to process: upload 2D detections or one video per "
                       f"camera ({', '.join(missing)})", problem_type="missing-inputs", trial_id=trial.id,
                       missing_cameras=missing)
    if missing:
        raise Conflict(f"trial {trial.id} has no video yet for camera{'s' * (len(missing) > 1)} "
                       f"{', '.join(missing)}: upload one video per camera (or 2D detections) before "
                       "processing", problem_type="missing-inputs", trial_id=trial.id, missing_cameras=missing)
    if model_id(options.detector) is not None:
        # Checked even when uploaded detections make the detect stage skip it: another lab's model or an
        # unknown one is refused, never queued.
        model = pinned_detector_model(db, trial, options.detector)
        if config["inputs"][DETECTIONS] is None:
            config["inputs"][DETECTOR_MODEL] = model
    config["inputs"][AUGMENTER_MODEL] = pinned_augmenter_model(db, trial, options.augmenter)
    fingerprint = canonical_hash(config)

    def existing() -> Job | None:
        if idempotency_key is not None:
            keyed = db.scalar(select(Job).where(Job.trial_id == trial_id,
                                                Job.idempotency_key == idempotency_key))
            if keyed is not None:
                if keyed.fingerprint != fingerprint:
                    raise InvalidInput(f"the Idempotency-Key {idempotency_key!r} was used for job {keyed.id} "
                                       "with other options or inputs", problem_type="idempotency-key-reused",
                                       job_id=keyed.id)
                return keyed
        return db.scalar(select(Job).where(Job.trial_id == trial_id, Job.fingerprint == fingerprint,
                                           Job.status.in_(ACTIVE)))

    found = existing()
    if found is not None:
        return found, None
    job = Job(trial_id=trial.id, stages=config["stages"], status=JobStatus.queued, progress=0.0,
              stage=config["stages"][0], config=config, timings={}, attempts=0, outputs={},
              idempotency_key=idempotency_key, fingerprint=fingerprint, celery_task_id=uuid.uuid4().hex,
              heartbeat_at=now, created_by_id=actor.user_id)
    db.add(job)
    try:
        db.flush()
    except IntegrityError:
        db.rollback()
        found = existing()  # a concurrent identical request won
        if found is None:
            raise Conflict(f"a job for trial {trial_id} was created concurrently; retry",
                           problem_type="concurrent-request") from None
        return found, None
    refresh_trial_status(db, trial.id)
    audit.record(db, actor, "process", "trial", trial.id, trial.session.subject.lab_id, job_id=job.id,
                 stages=config["stages"], method=config["method"])
    db.commit()
    return job, dispatch_of(job)


def get_job(db: Session, actor: Actor, job_id: int) -> Job:
    return one_or_not_found(db, _visible(actor).where(Job.id == job_id), "job", job_id)


def list_jobs(db: Session, actor: Actor, *, trial_id: int | None, status: JobStatus | None, limit: int,
              offset: int) -> Page[Job]:
    """Jobs newest first, filtered by trial and status."""
    statement = narrowed(_visible(actor), {Job.trial_id: trial_id, Job.status: status})
    return paginate(db, statement.order_by(Job.id.desc()), limit, offset)


def cancel_job(db: Session, actor: Actor, job_id: int, now: datetime) -> Job:
    """Cancel a queued or running job; its worker stops at its next heartbeat, writing nothing more.

    Raises:
        Conflict: the job has finished (``job-finished``).
    """
    job = get_job(db, actor, job_id)
    result = db.execute(update(Job).where(Job.id == job.id, Job.status.in_(ACTIVE))
                        .values(status=JobStatus.cancelled, finished_at=now, worker=None))
    if result.rowcount != 1:
        db.rollback()
        db.refresh(job)
        raise Conflict(f"job {job.id} is {job.status.value}; only queued or running jobs can be cancelled",
                       problem_type="job-finished", job_status=job.status.value)
    refresh_trial_of(db, job.trial_id)
    audit.record(db, actor, "cancel", "job", job.id, job_lab_id(job), trial_id=job.trial_id, rig_id=job.rig_id)
    db.commit()
    db.refresh(job)
    return job


def has_active_job(db: Session, trial_id: int) -> bool:
    return bool(db.scalar(select(exists().where(Job.trial_id == trial_id, Job.status.in_(ACTIVE)))))


# --- the workers' side -----------------------------------------------------------------------------------


def claim(db: Session, job_id: int, stage: str, task_id: str, token: str, now: datetime, *,
          heartbeat_timeout_s: float, max_attempts: int) -> Job | None:
    """Take the job for the worker ``token`` if message ``task_id`` is its current one for ``stage`` and no
    live worker holds it; None (nothing changed) for a duplicate or stale message. Commits.

    The same token (the same task retried in the same process) takes its own claim back without counting
    another attempt.
    """
    stale = now - timedelta(seconds=heartbeat_timeout_s)
    result = db.execute(
        update(Job)
        .where(Job.id == job_id, Job.status.in_(ACTIVE), Job.stage == stage, Job.celery_task_id == task_id,
               or_(Job.worker.is_(None), Job.worker == token, Job.heartbeat_at < stale),
               or_(Job.worker == token, Job.attempts < max_attempts))
        .values(status=JobStatus.running, worker=token, heartbeat_at=now,
                attempts=case((Job.worker == token, Job.attempts), else_=Job.attempts + 1))
    )
    if result.rowcount != 1:
        db.rollback()
        return None
    job = db.get_one(Job, job_id, populate_existing=True)
    if job.started_at is None:
        job.started_at = now
    db.commit()
    return job


def beat(db: Session, job_id: int, token: str, progress: float, now: datetime,
         detail: dict[str, Any] | None = None) -> bool:
    """Record that the claim holder is alive and how far it is (with the stage's ``detail``, when it has one:
    ``Job.progress_detail``); False if the claim is gone. Commits."""
    values: dict[str, Any] = {"heartbeat_at": now, "progress": min(max(progress, 0.0), 1.0)}
    if detail is not None:
        values["progress_detail"] = detail
    result = db.execute(update(Job).where(Job.id == job_id, Job.worker == token,
                                          Job.status == JobStatus.running).values(**values))
    db.commit()
    return result.rowcount == 1


def others_waiting(db: Session, job_id: int) -> bool:
    """Whether a job other than ``job_id`` waits for a worker (queued, or between stages, and unclaimed)."""
    return bool(db.scalar(select(exists().where(Job.id != job_id, Job.status.in_(ACTIVE), Job.worker.is_(None)))))


def progress_after(job: Job, stage: str, fraction: float) -> float:
    """The job's overall progress at ``fraction`` of ``stage``."""
    weights = stage_weights(job.stages, video_detection=detects_from_video(job))
    done = sum(weights[s] for s in job.stages[: job.stages.index(stage)])
    return min(1.0, done + weights[stage] * min(max(fraction, 0.0), 1.0))


def advance(db: Session, job: Job, token: str, stage: str, outputs: dict[str, int], elapsed_s: float,
            now: datetime) -> Dispatch | None:
    """Finish ``stage``: record its outputs and time, then queue the next stage (returned, to send after
    the commit) or mark the job succeeded (None). The stage's artifacts must be flushed in ``db``: they are
    committed together. Commits.

    Raises:
        LeaseLost: the claim is gone; nothing of the job changed (the artifacts are committed: they are
            correct results under their own key).
    """
    position = job.stages.index(stage)
    values: dict[str, Any] = {
        "outputs": {**(job.outputs or {}), **outputs},
        "timings": {**job.timings, stage: round(elapsed_s, 3)},
        "worker": None,
        "heartbeat_at": now,
        "progress_detail": None,
    }
    following = job.stages[position + 1] if position + 1 < len(job.stages) else None
    if following is None:
        values.update(status=JobStatus.succeeded, progress=1.0, finished_at=now, stage=None)
    else:
        values.update(stage=following, celery_task_id=uuid.uuid4().hex, attempts=0,
                      progress=progress_after(job, stage, 1.0))
    result = db.execute(update(Job).where(Job.id == job.id, Job.worker == token,
                                          Job.status == JobStatus.running).values(**values))
    if result.rowcount != 1:
        db.commit()
        raise LeaseLost(f"job {job.id}: the claim on stage {stage} is gone")
    if following is None:
        refresh_trial_of(db, job.trial_id)
    db.commit()
    job = db.get_one(Job, job.id, populate_existing=True)
    return None if following is None else dispatch_of(job)


def fail(db: Session, job_id: int, token: str, problem: dict[str, Any], now: datetime) -> bool:
    """Mark the claimed job failed with ``problem``; False if the claim was gone. Commits."""
    result = db.execute(update(Job).where(Job.id == job_id, Job.worker == token,
                                          Job.status == JobStatus.running)
                        .values(status=JobStatus.failed, problem=problem, finished_at=now, worker=None))
    if result.rowcount == 1:
        refresh_trial_of(db, db.get_one(Job, job_id).trial_id)
    db.commit()
    return result.rowcount == 1
