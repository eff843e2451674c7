"""Recovering lost jobs (the sweep; the rules are in ``services.jobs``' docstring): a claim without a
heartbeat is released and its stage sent again, or the job fails with ``worker-lost`` after its attempts; an
unclaimed stage not picked up is sent again under the same message id; expired resumable uploads are
discarded. Several sweepers may run at once: every change is a conditional ``UPDATE``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime, timedelta

from sqlalchemy import select, update
from sqlalchemy.orm import Session

from anatomocap.db.enums import JobStatus, UploadStatus
from anatomocap.db.models import Job, Upload
from anatomocap.services.jobs import ACTIVE, dispatch_of, refresh_trial_of
from anatomocap.services.queue import Dispatch, Dispatcher
from anatomocap.services.storage import Storage
from anatomocap.settings import Settings


@dataclass(frozen=True)
class SweepReport:
    """What a sweep did: stages to send again, jobs failed, uploads discarded."""

    dispatches: Sequence[Dispatch]
    released: Sequence[int]
    failed: Sequence[int]
    expired_uploads: Sequence[str]


def sweep(db: Session, storage: Storage, now: datetime, *, heartbeat_timeout_s: float,
          dispatch_timeout_s: float, max_attempts: int) -> SweepReport:
    """Recover jobs whose worker or message was lost, and discard expired resumable uploads. Commits.

    Returns the stages to send again (the caller sends them).
    """
    dispatches: list[Dispatch] = []
    released: list[int] = []
    failed: list[int] = []
    silent_since = now - timedelta(seconds=heartbeat_timeout_s)
    dead = db.scalars(select(Job).where(Job.status == JobStatus.running, Job.worker.is_not(None),
                                        Job.heartbeat_at < silent_since)).all()
    for job in dead:
        unchanged = (Job.id == job.id, Job.worker == job.worker, Job.heartbeat_at == job.heartbeat_at,
                     Job.status == JobStatus.running)
        if job.attempts >= max_attempts:
            detail = (f"the computer processing it stopped answering {job.attempts} times (nothing heard "
                      f"from it for {heartbeat_timeout_s:g} s); the job was given up")
            problem = {"type": "worker-lost", "title": "Worker lost", "detail": detail, "stage": job.stage,
                       "attempts": job.attempts}
            if db.execute(update(Job).where(*unchanged).values(status=JobStatus.failed, problem=problem,
                                                               finished_at=now, worker=None)).rowcount:
                refresh_trial_of(db, job.trial_id)
                failed.append(job.id)
        elif db.execute(update(Job).where(*unchanged).values(worker=None, heartbeat_at=now)).rowcount:
            released.append(job.id)
            dispatches.append(dispatch_of(job))
    lost = db.scalars(select(Job).where(Job.status.in_(ACTIVE), Job.worker.is_(None),
                                        Job.heartbeat_at < now - timedelta(seconds=dispatch_timeout_s))).all()
    for job in lost:
        if db.execute(update(Job).where(Job.id == job.id, Job.worker.is_(None), Job.status.in_(ACTIVE),
                                        Job.heartbeat_at == job.heartbeat_at)
                      .values(heartbeat_at=now)).rowcount:
            dispatches.append(dispatch_of(job))
    expired = db.execute(select(Upload.id, Upload.temp_path).where(Upload.status == UploadStatus.open,
                                                                   Upload.expires_at < now)).all()
    swept = [(upload_id, part) for upload_id, part in expired  # one a completion claimed meanwhile is its own
             if db.execute(update(Upload).where(Upload.id == upload_id, Upload.status == UploadStatus.open)
                           .values(status=UploadStatus.aborted)).rowcount]
    db.commit()
    for _, part in swept:
        storage.delete(part)
    storage.remove_stale_scratch()
    return SweepReport(dispatches, released, failed, [upload_id for upload_id, _ in swept])


def sweep_and_send(db: Session, storage: Storage, dispatcher: Dispatcher, settings: Settings,
                   now: datetime) -> SweepReport:
    """:func:`sweep` with the deployment's limits, then send the stages it found to the broker."""
    report = sweep(db, storage, now, heartbeat_timeout_s=settings.job_heartbeat_timeout_s,
                   dispatch_timeout_s=settings.job_dispatch_timeout_s, max_attempts=settings.job_max_attempts)
    for dispatch in report.dispatches:
        dispatcher.send(dispatch)
    return report
