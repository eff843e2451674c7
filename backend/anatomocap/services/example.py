"""The example a fresh embedded service starts with: a lab, a subject, a session, a rig with its active
calibration, and a trial with detections and ground truth, all SIMULATED from the project's own procedural
walking subject (``anatomocap.pipeline.simulate.simulate_scene_from("procedural")``), with its processing job queued.

Every name says SIMULATED, and the detections and ground truth carry ``simulated: true``, so the report
says so too. No default password exists: the example's admin gets a random password, shown once.
"""

from __future__ import annotations

import datetime as dt
import secrets
import shutil
from dataclasses import dataclass
from pathlib import Path

from sqlalchemy import exists, select
from sqlalchemy.orm import Session

from anatomocap.db.enums import Role, TrialKind
from anatomocap.db.models import Job, User
from anatomocap.pipeline.simulate import PROCEDURAL, simulate_scene_from, write_scene
from anatomocap.services import (
    calibrations,
    capture_sessions,
    jobs,
    labs,
    rigs,
    subjects,
    trials,
    uploads,
    users,
)
from anatomocap.services.auth import Passwords
from anatomocap.services.common import Actor
from anatomocap.services.options import ProcessOptions
from anatomocap.services.queue import Dispatch
from anatomocap.services.storage import Storage, new_key

EXAMPLE_LAB = "Example lab"
EXAMPLE_ADMIN = "admin"
SIMULATED_NOTE = ("SIMULATED: the built-in procedural walking subject (anatomocap.pipeline.simulate."
                  "simulate_scene_from('procedural')) seen by 8 virtual cameras with detector-like errors; "
                  "not a real recording.")


@dataclass(frozen=True)
class Example:
    """What :func:`create_example` made: the admin's one-time password, the trial, and its job's message."""

    admin_username: str
    admin_password: str
    lab_id: int
    trial_id: int
    job: Job
    dispatch: Dispatch | None


def is_fresh(db: Session) -> bool:
    """Whether the database has no users yet (the example is only made on a fresh data folder)."""
    return not db.scalar(select(exists().where(User.id.is_not(None))))


def _copy_in(storage: Storage, source: Path, key: str):
    pending = storage.create(key)
    with open(source, "rb") as handle:
        shutil.copyfileobj(handle, pending)
    return pending


def create_example(db: Session, storage: Storage, passwords: Passwords, scratch: Path, now: dt.datetime,
                   seed: int = 0) -> Example:
    """Create the admin (random password) and the SIMULATED example trial, and queue its processing.

    Call on a fresh database only (:func:`is_fresh`); ``scratch`` is a folder for the simulated files.
    """
    password = secrets.token_urlsafe(12)
    admin = users.create_user(db, passwords, None, username=EXAMPLE_ADMIN, password=password, role=Role.admin,
                              lab_id=None)
    actor = Actor(user_id=admin.id, role=admin.role, lab_id=None)
    lab = labs.create_lab(db, None, EXAMPLE_LAB)
    scene = simulate_scene_from(PROCEDURAL, seed=seed)
    files = write_scene(scene, scratch, {"source": PROCEDURAL, "cameras": len(scene.rig), "seed": seed,
                                         "corruption": "default", "frame_rate": scene.detections.frame_rate})
    subject = subjects.create_subject(db, actor, lab_id=lab.id, code="SIMULATED-01", notes=SIMULATED_NOTE)
    session = capture_sessions.create_session(db, actor, subject_id=subject.id, date=now.date(),
                                              condition="SIMULATED walk", notes=SIMULATED_NOTE)
    rig = rigs.create_rig(db, actor, lab_id=lab.id, name="SIMULATED ring of 8 cameras",
                          description=SIMULATED_NOTE, camera_names=list(scene.rig.names))
    calibration = calibrations.create_from_file(db, actor, rig_id=rig.id, data=files.calibration.read_bytes(),
                                                source="simulated-calibration.toml")
    calibrations.activate(db, actor, calibration.id, now)
    trial = trials.create_trial(db, actor, session_id=session.id, rig_id=rig.id, kind=TrialKind.validation,
                                name="SIMULATED procedural walk", frame_rate=scene.detections.frame_rate,
                                notes=SIMULATED_NOTE)
    detections = _copy_in(storage, files.detections, new_key(f"trials/{trial.id}/inputs", ".npz"))
    with detections:
        uploads.store_detections(db, storage, actor, trial.id, detections, "application/octet-stream")
    truth = _copy_in(storage, files.ground_truth, uploads.ground_truth_key(trial.id, "trc"))
    with truth:
        uploads.store_ground_truth(db, storage, actor, trial.id, truth, "text/plain", fmt="trc",
                                   marker_set="auto", strict=False)
    job, dispatch = jobs.create_job(db, actor, trial.id, ProcessOptions(), idempotency_key="example", now=now)
    return Example(EXAMPLE_ADMIN, password, lab.id, trial.id, job, dispatch)
