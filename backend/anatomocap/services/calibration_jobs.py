"""Calibration jobs: a rig's mocap-assisted calibration (paper §III-A, ALGORITHMS.md §1 and §6) computed by a
worker from an uploaded wand recording, stored as a draft calibration with its quality figures.

The request (:func:`create_job`, lab managers and admins) validates the ``.npz`` (the wand contract of
``io.calibration_inputs``) and its camera names against the rig's, stores it, and queues a job of one stage,
``calibrate``, on the ``cpu`` queue. The worker runs that stage like a pipeline stage, in three steps, so that
no database transaction stays open during the fit:

1. :func:`plan_calibration` (database): the rig's camera names and the pinned wand file;
2. :func:`compute_calibration` (no database): fit the cameras on the fit frames, the report on the held-out
   frames (3D error of the triangulated wand against the mocap) and the camera map PNG into a scratch folder;
3. :func:`record_calibration` (database): store the PNG, add the draft ``Calibration`` (method ``mocap``,
   cameras in the rig's order, the report as its ``quality``) and link it to the job, then advance the job,
   all in one transaction.
"""

from __future__ import annotations

import json
import uuid
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy import update
from sqlalchemy.orm import Session

from anatomocap.core.calibration.frames import interleaved_split, leading_split
from anatomocap.core.calibration.mocap import WandRecording, calibrate_mocap, preset
from anatomocap.core.calibration.quality import wand_report
from anatomocap.core.camera import Rig as CoreRig
from anatomocap.core.errors import AnatomocapError, InvalidConfig
from anatomocap.db.enums import CalibrationStatus, JobStatus, Role
from anatomocap.db.models import Calibration, Job, Rig
from anatomocap.io._archive import DEFAULT_MAX_UNPACKED_BYTES
from anatomocap.io.calibration_inputs import read_wand_npz
from anatomocap.io.calibration_report import plot_camera_map, report_json_text
from anatomocap.services import audit, jobs
from anatomocap.services.calibrations import camera_parameters, check_camera_names, match_rig, renamed_quality
from anatomocap.services.common import Actor
from anatomocap.services.errors import Conflict, renamed_error
from anatomocap.services.queue import Dispatch
from anatomocap.services.rigs import get_rig
from anatomocap.services.stages.base import Progress, canonical_hash
from anatomocap.services.stages.registry import CALIBRATE
from anatomocap.services.storage import PendingObject, Storage, new_key

STAGE = CALIBRATE
METHOD = "mocap"
WAND_DISPLAY_NAME = "wand.npz"
CAMERA_MAP_MEDIA_TYPE = "image/png"


@dataclass(frozen=True)
class MocapOptions:
    """What a calibration request asks for.

    Attributes:
        fit_fraction: fit on this leading share of the frames (0 < f <= 1), hold out the rest.
        interleave: alternate blocks of this many frames: fit, hold out, ... (at most one of the two; neither:
            every frame is fitted and there is no held-out 3D error).
        preset: the fit parameters (``core.calibration.mocap.PRESETS``).
    """

    fit_fraction: float | None = None
    interleave: int | None = None
    preset: str = "default"


def calibration_config(options: MocapOptions) -> dict[str, Any]:
    """The job's configuration snapshot (the preset's parameters spelled out).

    Raises:
        InvalidConfig: an unknown preset, both split options, or one out of range.
    """
    config = preset(options.preset)
    if options.fit_fraction is not None and options.interleave is not None:
        raise InvalidConfig("choose one of fit_fraction and interleave", field="fit_frames")
    if options.fit_fraction is not None and not 0 < options.fit_fraction <= 1:
        raise InvalidConfig(f"fit_fraction must be in (0, 1], got {options.fit_fraction}", field="fit_fraction")
    if options.interleave is not None and options.interleave < 1:
        raise InvalidConfig(f"interleave must be at least 1 frame, got {options.interleave}", field="interleave")
    return {"stages": [STAGE], "method": METHOD, "preset": options.preset, "calibration": config.to_dict(),
            "fit": {"fit_fraction": options.fit_fraction, "interleave": options.interleave}}


def fit_frames(n_frames: int, fit: dict[str, Any]) -> np.ndarray:
    """(F,) bool, the frames the fit uses under the job's ``fit`` options (all when none is given).

    Raises:
        InvalidConfig: a split that leaves no fit frame.
    """
    if fit["interleave"] is not None:
        return interleaved_split(n_frames, fit["interleave"])
    return leading_split(n_frames, 1.0 if fit["fit_fraction"] is None else fit["fit_fraction"])


def _read_wand(path: Path, max_unpacked_bytes: int = DEFAULT_MAX_UNPACKED_BYTES) -> WandRecording:
    try:
        return read_wand_npz(path, max_unpacked_bytes=max_unpacked_bytes)
    except AnatomocapError as exc:
        raise renamed_error(exc, {path: WAND_DISPLAY_NAME}) from None


def check_request(db: Session, actor: Actor, rig_id: int, options: MocapOptions) -> Rig:
    """What can be refused before the body is read: the role, the rig and the options. Returns the rig.

    Raises:
        PermissionDenied, NotFound, InvalidConfig.
    """
    actor.require(Role.admin, Role.lab_manager)
    rig = get_rig(db, actor, rig_id)
    calibration_config(options)
    return rig


def create_job(db: Session, storage: Storage, actor: Actor, rig_id: int, pending: PendingObject,
               options: MocapOptions, now: datetime, *,
               max_unpacked_bytes: int = DEFAULT_MAX_UNPACKED_BYTES) -> tuple[Job, Dispatch]:
    """Validate the uploaded wand recording, store it, and queue the rig's calibration job. Nothing is stored
    on failure.

    Returns:
        The job and the message to send after the commit.

    Raises:
        PermissionDenied, NotFound: not a manager of the rig's lab.
        InvalidConfig: bad options, or a split that leaves no fit frame for this recording.
        CalibrationFailed: the file breaks the wand contract (corrupt, more than ``max_unpacked_bytes`` once
            unpacked, missing arrays, shapes).
        InvalidCalibration: its cameras are not the rig's.
    """
    rig = check_request(db, actor, rig_id, options)
    config = calibration_config(options)
    recording = _read_wand(pending.local_path, max_unpacked_bytes)
    check_camera_names([c.name for c in rig.cameras], recording.camera_names, WAND_DISPLAY_NAME,
                       rig_name=rig.name, rig_id=rig.id)
    fit_frames(recording.n_frames, config["fit"])
    stored = pending.commit()
    try:
        config["inputs"] = {"wand": {"key": stored.key, "checksum": stored.sha256, "size_bytes": stored.size_bytes,
                                     "n_frames": recording.n_frames, "cameras": list(recording.camera_names)}}
        job = Job(rig_id=rig.id, stages=[STAGE], status=JobStatus.queued, progress=0.0, stage=STAGE,
                  config=config, timings={}, attempts=0, outputs={}, fingerprint=canonical_hash(config),
                  celery_task_id=uuid.uuid4().hex, heartbeat_at=now, created_by_id=actor.user_id)
        db.add(job)
        db.flush()
        audit.record(db, actor, "calibrate", "rig", rig.id, rig.lab_id, job_id=job.id, method=METHOD,
                     checksum=stored.sha256, preset=options.preset)
        db.commit()
    except BaseException:
        db.rollback()
        storage.delete(stored.key)
        raise
    return job, jobs.dispatch_of(job)


@dataclass(frozen=True)
class CalibrationPlan:
    """What the ``calibrate`` stage of a job reads: the pinned wand file, the rig's camera names (empty: the
    rig takes the recording's), the options."""

    job_id: int
    rig_id: int
    rig_name: str
    camera_names: tuple[str, ...]
    wand_key: str
    wand_checksum: str
    config: dict[str, Any]


@dataclass(frozen=True)
class CalibrationOutput:
    """The computed calibration: cameras (mocap frame, metres), the report document, the camera-map PNG."""

    rig: CoreRig
    quality: dict[str, Any]
    camera_map: Path


def plan_calibration(db: Session, storage: Storage, job: Job) -> CalibrationPlan:
    """The plan of the job's ``calibrate`` stage.

    Raises:
        Conflict: the stored wand file is gone (``inputs-changed``).
    """
    rig = db.get_one(Rig, job.rig_id)
    wand = job.config["inputs"]["wand"]
    if not storage.exists(wand["key"]):
        raise Conflict(f"the wand recording of job {job.id} was removed; upload it again",
                       problem_type="inputs-changed", input="wand")
    return CalibrationPlan(job.id, rig.id, rig.name, tuple(c.name for c in rig.cameras), wand["key"],
                           wand["checksum"], job.config)


def compute_calibration(plan: CalibrationPlan, storage: Storage, progress: Progress,
                        folder: Path) -> CalibrationOutput:
    """Fit every camera on the fit frames and report on the held-out ones (no database).

    Raises:
        InvalidCalibration: the recording's cameras are not the rig's.
        CalibrationFailed: a camera that never saw the wand, too few correspondences (``calibrate_mocap``).
        InvalidConfig: a split that leaves no fit frame.
    """
    recording = _read_wand(storage.local_path(plan.wand_key))
    check_camera_names(plan.camera_names, recording.camera_names, WAND_DISPLAY_NAME, rig_name=plan.rig_name,
                       rig_id=plan.rig_id)
    fit = fit_frames(recording.n_frames, plan.config["fit"])
    progress(0.05)
    calibration = calibrate_mocap(recording, preset(plan.config["preset"]), fit)
    progress(0.8)
    metadata = {**calibration.metadata(plan.config["preset"]), "source": WAND_DISPLAY_NAME,
                "wand_checksum": plan.wand_checksum, "job_id": plan.job_id}
    report = wand_report(calibration.rig, recording, fit, calibration.time_offsets_s, metadata)
    camera_map = folder / "camera_map.png"
    plot_camera_map(report, camera_map)
    progress(1.0)
    return CalibrationOutput(calibration.rig, json.loads(report_json_text(report)), camera_map)


def record_calibration(db: Session, storage: Storage, plan: CalibrationPlan, output: CalibrationOutput,
                       job: Job, token: str, elapsed_s: float, now: datetime) -> None:
    """Store the camera map and the draft calibration, link it to the job and finish the job, in one
    transaction (nothing is kept if the claim is gone). Commits.

    Raises:
        LeaseLost: the claim is gone (cancelled or taken over); nothing was stored.
        InvalidCalibration: the rig's cameras changed since the plan.
    """
    stored = storage.put_file(new_key(f"calibrations/rig-{plan.rig_id}", ".png"), output.camera_map)
    try:
        rig = db.get_one(Rig, plan.rig_id)
        cameras = match_rig(rig, output.rig, WAND_DISPLAY_NAME)
        calibration = Calibration(rig=rig, method=METHOD, status=CalibrationStatus.draft,
                                  cameras=[camera_parameters(c, file_name) for c, file_name in cameras],
                                  quality=renamed_quality(output.quality, cameras),
                                  source_name=WAND_DISPLAY_NAME, checksum=plan.wand_checksum,
                                  camera_map_path=stored.key, created_by_id=job.created_by_id)
        db.add(calibration)
        db.flush()
        claimed = db.execute(update(Job).where(Job.id == job.id, Job.worker == token,
                                               Job.status == JobStatus.running)
                             .values(calibration_id=calibration.id))
        if claimed.rowcount != 1:
            raise jobs.LeaseLost(f"job {job.id}: the claim on stage {STAGE} is gone")
        db.flush()
        jobs.advance(db, job, token, STAGE, {}, elapsed_s, now)
    except BaseException:
        db.rollback()
        storage.delete(stored.key)
        raise
