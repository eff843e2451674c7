"""Training jobs: a lab manager picks marker-based sessions recorded on one of the lab's rigs; a job on the
``gpu`` queue builds the 67-keypoint training set from them (:func:`anatomocap.pipeline.training.build_dataset_files`),
trains the Keypoint R-CNN (:func:`anatomocap.pipeline.training.train_files`) and registers the checkpoint as a
detector model of the lab (:mod:`anatomocap.services.detector_models`).

A *marker-based trial* has at least two videos, its calibration (every trial has one: the rig's active
calibration when it was created) and a ground-truth (mocap) upload. The job is a rig's job (``Job.rig_id``,
like a calibration job), so it is listed, swept and cancelled with the others; ``Job.config`` pins the trials'
files by checksum, and the finished job's ``outputs`` hold ``{"detector_model": id}``.

Timing: the videos' frames are matched to the mocap as ``t_k = time_offset + k/rate + delay + exposure/2``
(:class:`anatomocap.core.dataset.labels.VideoTiming`) with the trial's frame rate (or the videos') and the
request's delay, exposure and offset, the same for every trial of the job.
"""

from __future__ import annotations

import os
import time
import uuid
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from anatomocap.core.dataset.build import DatasetConfig
from anatomocap.core.dataset.labels import LabelConfig, VideoTiming
from anatomocap.core.errors import InvalidDataset
from anatomocap.core.extras import require_torch
from anatomocap.core.training.config import preset
from anatomocap.db.base import utcnow
from anatomocap.db.enums import JobStatus, Role
from anatomocap.db.models import Artifact, Calibration, Camera, Job, Trial, Video
from anatomocap.db.session import Database
from anatomocap.services import audit, jobs
from anatomocap.services.calibrations import core_rig
from anatomocap.services.capture_sessions import get_session
from anatomocap.services.common import Actor
from anatomocap.services.detector_models import check_registration, register_file
from anatomocap.services.errors import Conflict, InvalidInput
from anatomocap.services.queue import Dispatch
from anatomocap.services.rigs import get_rig
from anatomocap.services.stages.base import GROUND_TRUTH, UPLOAD_STAGE, canonical_hash
from anatomocap.services.stages.registry import TRAIN
from anatomocap.services.storage import Storage

STAGE = TRAIN


@dataclass(frozen=True)
class TrainingRequest:
    """What a lab manager asks for (see the module docstring for the timing)."""

    session_ids: list[int]
    model_name: str
    preset: str = "small"
    iterations: int | None = None
    frame_step: int = 1
    min_keypoints: int = 4
    occlusion: bool = False
    trigger_delay_s: float = 0.0
    exposure_s: float = 0.0
    time_offset_s: float = 0.0
    required_markers: list[str] | None = None
    overrides: dict[str, Any] = field(default_factory=dict)


def _training_config(request: TrainingRequest) -> dict[str, Any]:
    config = preset(request.preset).with_overrides(iterations=request.iterations, **request.overrides)
    return config.to_dict()


def _dataset_config(request: TrainingRequest) -> DatasetConfig:
    labels = LabelConfig(occlusion=request.occlusion) if request.required_markers is None else LabelConfig(
        occlusion=request.occlusion, required_markers=tuple(request.required_markers))
    return DatasetConfig(labels=labels, frame_step=request.frame_step, min_keypoints=request.min_keypoints)


def marker_based_trials(db: Session, actor: Actor, rig_id: int, session_ids: list[int]) -> list[dict[str, Any]]:
    """The pinned inputs of every marker-based trial of the sessions recorded on the rig.

    Raises:
        NotFound: a session or the rig is not the actor's lab's.
        InvalidDataset: a session has no marker-based trial on this rig (naming what its trials lack).
    """
    if not session_ids:
        raise InvalidInput("choose at least one session", field="session_ids")
    pinned = []
    for session_id in dict.fromkeys(session_ids):
        session = get_session(db, actor, session_id)
        trials = db.scalars(select(Trial).join(Trial.calibration).where(Trial.session_id == session.id,
                                                                        Calibration.rig_id == rig_id)
                            .order_by(Trial.id)).unique().all()
        lacking = []
        found = 0
        for trial in trials:
            videos = db.execute(select(Video, Camera.name).join(Camera, Camera.id == Video.camera_id)
                                .where(Video.trial_id == trial.id).order_by(Camera.index)).all()
            truth = db.scalar(select(Artifact).where(Artifact.trial_id == trial.id, Artifact.stage == UPLOAD_STAGE,
                                                     Artifact.kind == GROUND_TRUTH))
            if len(videos) < 2 or truth is None:
                lacking.append(f"trial {trial.id}: {len(videos)} video(s)"
                               + ("" if truth is not None else ", no ground-truth upload"))
                continue
            found += 1
            pinned.append({"trial_id": trial.id, "name": f"session{session.id}-trial{trial.id}",
                           "calibration_id": trial.calibration_id, "frame_rate": trial.frame_rate,
                           "videos": [{"camera": name, "key": video.path, "checksum": video.checksum}
                                      for video, name in videos],
                           "ground_truth": {"key": truth.path, "checksum": truth.checksum,
                                            "marker_set": truth.meta.get("marker_set", "auto"),
                                            "simulated": bool(truth.meta.get("simulated", False))}})
        if not found:
            raise InvalidDataset(f"session {session.id} has no marker-based trial on rig {rig_id} (videos of at "
                                 f"least two cameras, a calibration and a ground-truth upload)"
                                 + (f": {'; '.join(lacking[:5])}" if lacking else ": it has no trial on this rig"),
                                 session_id=session.id, rig_id=rig_id)
    return pinned


def create_training_job(db: Session, actor: Actor, rig_id: int, request: TrainingRequest,
                        now: datetime) -> tuple[Job, Dispatch]:
    """Queue a training job of the rig (lab managers and admins).

    Raises:
        PermissionDenied, NotFound, InvalidInput, InvalidConfig (a bad preset or override),
        Conflict (the model name is taken), InvalidDataset (a session without marker-based trials).
    """
    actor.require(Role.admin, Role.lab_manager)
    rig = get_rig(db, actor, rig_id)
    check_registration(db, None, request.model_name, rig.lab_id)
    config = {"preset": request.preset, "training": _training_config(request),
              "dataset": _dataset_config(request).to_dict(), "model_name": request.model_name.strip(),
              "timing": {"trigger_delay_s": request.trigger_delay_s, "exposure_s": request.exposure_s,
                         "time_offset_s": request.time_offset_s},
              "request": asdict(request)}
    VideoTiming(frame_period_s=1.0, **config["timing"])          # refuses bad timing before any job exists
    config["inputs"] = {"trials": marker_based_trials(db, actor, rig.id, request.session_ids)}
    job = Job(rig_id=rig.id, stages=[STAGE], status=JobStatus.queued, progress=0.0, stage=STAGE, config=config,
              timings={}, attempts=0, outputs={}, fingerprint=canonical_hash(config),
              celery_task_id=uuid.uuid4().hex, heartbeat_at=now, created_by_id=actor.user_id)
    db.add(job)
    db.flush()
    audit.record(db, actor, "train", "rig", rig.id, rig.lab_id, job_id=job.id, sessions=request.session_ids,
                 preset=request.preset, model_name=request.model_name)
    db.commit()
    return job, jobs.dispatch_of(job)


def _stage_trials(db: Session, storage: Storage, job: Job, folder: Path) -> list:
    """The job's trials as files in ``folder`` (calibration TOML, links named after the cameras)."""
    from anatomocap.io.calibration_toml import write_calibration_toml
    from anatomocap.pipeline.training import TrialFiles

    trials = []
    timing = job.config["timing"]
    for entry in job.config["inputs"]["trials"]:
        trial_dir = folder / entry["name"]
        trial_dir.mkdir(parents=True)
        calibration = db.get(Calibration, entry["calibration_id"])
        if calibration is None:
            raise InvalidDataset(f"trial {entry['trial_id']} has no calibration any more", trial=entry["trial_id"])
        write_calibration_toml(core_rig(calibration), trial_dir / "calibration.toml")
        current = {v.checksum for v in db.scalars(select(Video).where(Video.trial_id == entry["trial_id"]))}
        videos = []
        for video in entry["videos"]:
            if video["checksum"] not in current or not storage.exists(video["key"]):
                raise Conflict(f"a video of trial {entry['trial_id']} changed or was removed after job {job.id} was "
                               "created", problem_type="inputs-changed", input="videos")
            link = trial_dir / f"{video['camera']}.video"
            os.symlink(storage.local_path(video["key"]), link)
            videos.append(link)
        truth = entry["ground_truth"]
        if not storage.exists(truth["key"]):
            raise Conflict(f"the ground truth of trial {entry['trial_id']} was removed after job {job.id} was "
                           "created", problem_type="inputs-changed", input="ground_truth")
        rate = entry["frame_rate"]
        if rate is None:
            from anatomocap.io.video import probe_video

            rate = probe_video(videos[0]).frame_rate
        trials.append(TrialFiles(name=entry["name"], calibration=trial_dir / "calibration.toml",
                                 mocap=storage.local_path(truth["key"]), videos=tuple(videos),
                                 timing=VideoTiming(frame_period_s=1.0 / rate, **timing),
                                 marker_set=truth["marker_set"], simulated=truth["simulated"]))
    return trials


def run_training(database: Database, storage: Storage, job: Job, token: str, progress: Callable[[float], None],
                 computed: Callable[[], None]) -> None:
    """The ``train`` stage: build the dataset, train, register the checkpoint, finish the job (see
    ``services.runner.execute_stage``). A lost claim after the model was registered leaves the model: it is
    a correct result.

    Raises:
        AnatomocapError (InvalidDataset, InvalidVideo, UnknownMarkers, InvalidConfig, ExtraNotInstalled, ...),
            ServiceError.
    """
    require_torch("training a detector model")
    import torch

    from anatomocap.core.training.config import TrainingConfig
    from anatomocap.pipeline.training import build_dataset_files, train_files

    started = time.monotonic()
    with storage.scratch() as folder:
        with database.sessions() as db:
            trials = _stage_trials(db, storage, job, folder / "trials")
        build_dataset_files(folder / "dataset", trials, DatasetConfig.from_dict(job.config["dataset"]))
        progress(0.2)
        config = TrainingConfig.from_dict(job.config["training"])
        device = "cuda" if torch.cuda.is_available() else "cpu"
        summary = train_files(folder / "dataset", folder / "model.pt", config, preset=job.config["preset"],
                              device=device, progress=lambda done: progress(0.2 + 0.75 * done / config.iterations))
        computed()
        with database.sessions() as db:
            model = register_file(db, storage, None, summary.checkpoint, name=job.config["model_name"],
                                  lab_id=db.get_one(Job, job.id).rig.lab_id, created_by_id=job.created_by_id)
            jobs.advance(db, job, token, STAGE, {"detector_model": model.id}, time.monotonic() - started, utcnow())
