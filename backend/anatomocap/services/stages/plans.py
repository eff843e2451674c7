"""Running one stage of a processing job in its three steps (``services/stages/base.py``): :func:`plan_stage`
(database), :func:`compute_stage` (no database), :func:`record_outputs` (database, caller commits); and
:func:`current_inputs` and the ``pinned_*_model`` functions, the inputs a new job pins."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from anatomocap.db.models import Artifact, DetectorModel, Job, Trial, Video
from anatomocap.services import detector_models
from anatomocap.services.choices import DEFAULT_AUGMENTER, OPENCAP, model_id
from anatomocap.services.errors import InvalidInput
from anatomocap.services.stages.base import (
    DETECTIONS,
    GROUND_TRUTH,
    UPLOAD_STAGE,
    OutputFile,
    Progress,
    StageInputs,
    StagePlan,
    canonical_hash,
)
from anatomocap.services.stages.registry import REGISTRY
from anatomocap.services.storage import Storage


def current_inputs(db: Session, trial: Trial) -> dict[str, Any]:
    """The trial's inputs now: calibration, detections, ground truth (id and checksum) and videos."""

    def upload(kind: str) -> dict[str, Any] | None:
        artifact = db.scalar(select(Artifact).where(Artifact.trial_id == trial.id,
                                                    Artifact.stage == UPLOAD_STAGE, Artifact.kind == kind))
        return None if artifact is None else {"artifact_id": artifact.id, "checksum": artifact.checksum}

    videos = db.execute(select(Video.camera_id, Video.checksum).where(Video.trial_id == trial.id)
                        .order_by(Video.camera_id)).all()
    return {
        "calibration": {"id": trial.calibration_id, "checksum": trial.calibration.checksum},
        DETECTIONS: upload(DETECTIONS),
        GROUND_TRUTH: upload(GROUND_TRUTH),
        "videos": {str(camera_id): checksum for camera_id, checksum in videos},
    }


def pinned_detector_model(db: Session, trial: Trial, detector: str) -> dict[str, Any]:
    """{id, checksum} of the registered detector model ``model:<id>`` a job of ``trial`` may use.

    Raises:
        InvalidInput: no such enabled model for the trial's lab (``unknown-detector-model``).
    """
    model = db.get(DetectorModel, model_id(detector))
    lab_id = trial.session.subject.lab_id
    if (model is None or model.kind != detector_models.KIND or not model.is_enabled
            or model.lab_id not in (None, lab_id) or not model.path):
        raise InvalidInput(f"detector {detector!r}: no enabled detector model of this lab has that id",
                           problem_type="unknown-detector-model", field="detector")
    return {"id": model.id, "checksum": model.checksum}


def pinned_augmenter_model(db: Session, trial: Trial, augmenter: str) -> dict[str, Any] | None:
    """{id, checksum} of the lab augmenter model a job of ``trial`` uses: ``model:<id>``, or for ``default`` the
    lab's default augmenter model; None for OpenCap's (``opencap``, or ``default`` in a lab without one).

    Raises:
        InvalidInput: ``model:<id>`` is no enabled augmenter model of the trial's lab (``unknown-augmenter-model``).
    """
    lab_id = trial.session.subject.lab_id
    if augmenter == OPENCAP:
        return None
    if augmenter == DEFAULT_AUGMENTER:
        model = detector_models.default_augmenter(db, lab_id)
        return None if model is None else {"id": model.id, "checksum": model.checksum}
    model = db.get(DetectorModel, model_id(augmenter))
    if (model is None or model.kind != detector_models.AUGMENTER_KIND or not model.is_enabled
            or model.lab_id not in (None, lab_id) or not model.path):
        raise InvalidInput(f"augmenter {augmenter!r}: no enabled augmenter model of this lab has that id",
                           problem_type="unknown-augmenter-model", field="augmenter")
    return {"id": model.id, "checksum": model.checksum}


def plan_stage(db: Session, job: Job, stage: str) -> StagePlan:
    """The plan of ``stage`` for ``job``: its inputs (pinned by the job; outputs of its earlier stages), its
    key, and the outputs already stored under that key (``done``), if any.

    Raises:
        Conflict: an input the job was created with has been replaced (``inputs-changed``), or an earlier
            stage's output is missing (``stage-outputs-missing``).
    """
    record = REGISTRY[stage]
    inputs = StageInputs(db, job)
    files = record.inputs(inputs)
    stage_config = record.config(job.config, inputs)
    pinned = job.config["inputs"]
    config_hash = canonical_hash(stage_config)
    inputs_hash = canonical_hash({
        "calibration": pinned["calibration"]["checksum"] if inputs.rig is not None else None,
        **{name: file.checksum for name, file in files.items()},
    })
    plan = StagePlan(job.id, job.trial_id, stage, stage_config, files, config_hash, inputs_hash, inputs.rig,
                     bool(pinned["videos"]), calibration_quality=inputs.calibration_quality)
    existing = db.scalars(select(Artifact).where(
        Artifact.trial_id == job.trial_id, Artifact.stage == stage, Artifact.config_hash == config_hash,
        Artifact.inputs_hash == inputs_hash)).all()
    if existing:
        return replace(plan, done={a.kind: a.id for a in existing})
    return plan


def compute_stage(plan: StagePlan, storage: Storage, progress: Progress, folder: Path) -> list[OutputFile]:
    """Run the stage's computation on its inputs; output files go into ``folder`` (a scratch folder).

    ``progress(fraction)`` is called with the stage's progress in [0, 1] (often, for triangulation).

    Raises:
        AnatomocapError: inputs the pipeline cannot use (the job fails with this problem).
        Conflict: ``missing-inputs`` (neither detections nor videos).
    """
    return REGISTRY[plan.stage].compute(plan, storage, progress, folder)


def record_outputs(db: Session, storage: Storage, plan: StagePlan, files: list[OutputFile]) -> dict[str, int]:
    """Move the stage's files into storage under the plan's key and add their artifacts, as the first writes
    of ``db``'s transaction (flushed; the caller commits them with the job's update). If another worker
    stored the same outputs meanwhile, the transaction is rolled back and those are returned instead.

    Returns:
        {kind: artifact id}.
    """
    if plan.done is not None:
        return dict(plan.done)
    stored = [(file, storage.put_file(f"{plan.folder}/{file.path.name}", file.path)) for file in files]
    artifacts = [Artifact(trial_id=plan.trial_id, job_id=plan.job_id, stage=plan.stage, kind=file.kind,
                          path=obj.key, checksum=obj.sha256, size_bytes=obj.size_bytes,
                          content_type=file.content_type, config_hash=plan.config_hash,
                          inputs_hash=plan.inputs_hash, meta=file.meta)
                 for file, obj in stored]
    db.add_all(artifacts)
    try:
        db.flush()
    except IntegrityError:
        db.rollback()
        existing = db.scalars(select(Artifact).where(
            Artifact.trial_id == plan.trial_id, Artifact.stage == plan.stage,
            Artifact.config_hash == plan.config_hash, Artifact.inputs_hash == plan.inputs_hash)).all()
        return {a.kind: a.id for a in existing}
    return {a.kind: a.id for a in artifacts}
