"""Trials and everything attached to them: videos, resumable uploads, artifacts, processing jobs; and the
detector models a lab uses."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    CheckConstraint,
    ForeignKey,
    Index,
    String,
    Text,
    UniqueConstraint,
    text,
)
from sqlalchemy.orm import Mapped, mapped_column, relationship

from anatomocap.db.base import Base, CreatedAt, UtcDateTime, str_enum, utcnow
from anatomocap.db.enums import JobStatus, TrialKind, TrialStatus, UploadStatus, UploadTarget
from anatomocap.db.models.rigs import Calibration, Rig
from anatomocap.db.models.subjects import CaptureSession


class Trial(CreatedAt, Base):
    """One multi-camera recording within a session, tied to the calibration active when it was created;
    ``left_out_of_report`` when a clinician leaves it out of the session's report."""

    __tablename__ = "trials"
    __table_args__ = (CheckConstraint("frame_rate IS NULL OR frame_rate > 0", name="frame_rate_positive"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id"), index=True)
    calibration_id: Mapped[int] = mapped_column(ForeignKey("calibrations.id"), index=True)
    name: Mapped[str] = mapped_column(String(120), default="")
    kind: Mapped[TrialKind] = mapped_column(str_enum(TrialKind, "trial_kind"))
    frame_rate: Mapped[float | None]
    status: Mapped[TrialStatus] = mapped_column(
        str_enum(TrialStatus, "trial_status"), default=TrialStatus.created, index=True
    )
    notes: Mapped[str] = mapped_column(Text, default="")
    left_out_of_report: Mapped[bool] = mapped_column(default=False, server_default=text("false"))
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))

    session: Mapped[CaptureSession] = relationship(lazy="joined")
    calibration: Mapped[Calibration] = relationship(lazy="joined")


class Video(CreatedAt, Base):
    """A complete video of one camera of a trial, stored under a name the service chose (``path`` is relative
    to the storage root)."""

    __tablename__ = "videos"
    __table_args__ = (UniqueConstraint("trial_id", "camera_id"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    trial_id: Mapped[int] = mapped_column(ForeignKey("trials.id", ondelete="CASCADE"), index=True)
    camera_id: Mapped[int] = mapped_column(ForeignKey("cameras.id"))
    path: Mapped[str] = mapped_column(String(512))
    checksum: Mapped[str] = mapped_column(String(64))
    size_bytes: Mapped[int] = mapped_column(BigInteger)
    frames: Mapped[int | None]
    content_type: Mapped[str] = mapped_column(String(100), default="application/octet-stream")


class Upload(CreatedAt, Base):
    """A resumable chunked upload in progress; on completion it becomes a ``Video`` or an ``Artifact``.

    ``id`` is a random public identifier; ``temp_path`` (relative to the storage root) receives the bytes;
    ``received_bytes`` is the offset the next chunk must start at; ``expected_checksum`` (SHA-256 hex), when
    the client declares one, is verified at completion.
    """

    __tablename__ = "uploads"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    trial_id: Mapped[int] = mapped_column(ForeignKey("trials.id", ondelete="CASCADE"), index=True)
    target: Mapped[UploadTarget] = mapped_column(str_enum(UploadTarget, "upload_target"))
    camera_id: Mapped[int | None] = mapped_column(ForeignKey("cameras.id"))
    status: Mapped[UploadStatus] = mapped_column(
        str_enum(UploadStatus, "upload_status"), default=UploadStatus.open
    )
    size_bytes: Mapped[int] = mapped_column(BigInteger)
    received_bytes: Mapped[int] = mapped_column(BigInteger, default=0)
    expected_checksum: Mapped[str | None] = mapped_column(String(64))
    content_type: Mapped[str] = mapped_column(String(100), default="application/octet-stream")
    temp_path: Mapped[str] = mapped_column(String(512))
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    updated_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=utcnow, onupdate=utcnow)
    expires_at: Mapped[datetime] = mapped_column(UtcDateTime())


class Artifact(CreatedAt, Base):
    """A file a trial owns: uploaded inputs (``stage`` "upload": detections, ground truth) and every stage's
    outputs (detect, triangulate, joint_centres, report, export).

    Outputs are keyed by (trial, stage, kind, config hash, inputs hash), so a retried or repeated job finds
    the work already done; ``path`` is relative to the storage root.
    """

    __tablename__ = "artifacts"
    __table_args__ = (UniqueConstraint("trial_id", "stage", "kind", "config_hash", "inputs_hash"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    trial_id: Mapped[int] = mapped_column(ForeignKey("trials.id", ondelete="CASCADE"), index=True)
    job_id: Mapped[int | None] = mapped_column(ForeignKey("jobs.id", ondelete="SET NULL"))
    stage: Mapped[str] = mapped_column(String(32))
    kind: Mapped[str] = mapped_column(String(32))
    path: Mapped[str] = mapped_column(String(512))
    checksum: Mapped[str] = mapped_column(String(64))
    size_bytes: Mapped[int] = mapped_column(BigInteger)
    content_type: Mapped[str] = mapped_column(String(100), default="application/octet-stream")
    config_hash: Mapped[str] = mapped_column(String(64), default="")
    inputs_hash: Mapped[str] = mapped_column(String(64), default="")
    meta: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)


class Job(CreatedAt, Base):
    """A processing request for a trial, or a calibration of a rig: its stages, state and progress, written by
    the workers.

    A job has either ``trial_id`` (the pipeline stages) or ``rig_id`` (the ``calibrate`` stage, whose result
    is the draft ``calibration_id``), never both.

    ``config`` is the snapshot of the scientific parameters used and of the inputs (ids and checksums), so a
    result can be reproduced; ``fingerprint`` is the SHA-256 of stages, config and inputs, and a partial
    unique index allows one queued or running job per trial and fingerprint (a duplicate request gets that
    job). ``problem`` is the RFC 9457 document of a failure; ``timings`` seconds per stage; ``outputs``
    {artifact kind: artifact id} of the stages done so far (the trial's results once ``succeeded``).

    Who runs the job (see ``services.jobs``): ``stage`` is the stage sent to the queue or running, in the
    Celery message ``celery_task_id``; ``worker`` is the claim of the worker running it (NULL while queued
    or between stages), ``attempts`` the starts of the current stage, ``heartbeat_at`` the last sign of
    life (sent, claimed, beat), which lets the sweeper find jobs whose worker or message was lost.
    ``idempotency_key`` makes a repeated process request return the same job. ``progress_detail`` is the
    running detect stage's per-camera progress (``services.detection_progress``), cleared when a stage ends.
    """

    __tablename__ = "jobs"
    __table_args__ = (
        UniqueConstraint("trial_id", "idempotency_key"),
        CheckConstraint("progress >= 0 AND progress <= 1", name="progress_range"),
        CheckConstraint("(trial_id IS NULL) <> (rig_id IS NULL)", name="trial_or_rig"),
        Index(
            "uq_jobs_active_fingerprint",
            "trial_id",
            "fingerprint",
            unique=True,
            sqlite_where=text("status IN ('queued', 'running')"),
            postgresql_where=text("status IN ('queued', 'running')"),
        ),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    trial_id: Mapped[int | None] = mapped_column(ForeignKey("trials.id", ondelete="CASCADE"), index=True)
    rig_id: Mapped[int | None] = mapped_column(ForeignKey("rigs.id", ondelete="CASCADE"), index=True)
    calibration_id: Mapped[int | None] = mapped_column(ForeignKey("calibrations.id", ondelete="SET NULL"))
    stages: Mapped[list[str]] = mapped_column(JSON)
    status: Mapped[JobStatus] = mapped_column(str_enum(JobStatus, "job_status"), default=JobStatus.queued,
                                              index=True)
    progress: Mapped[float] = mapped_column(default=0.0)
    progress_detail: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    stage: Mapped[str | None] = mapped_column(String(32))
    problem: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    config: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    timings: Mapped[dict[str, float]] = mapped_column(JSON, default=dict)
    attempts: Mapped[int] = mapped_column(default=0)
    idempotency_key: Mapped[str | None] = mapped_column(String(128))
    fingerprint: Mapped[str] = mapped_column(String(64), default="")
    outputs: Mapped[dict[str, int] | None] = mapped_column(JSON)
    celery_task_id: Mapped[str | None] = mapped_column(String(64))
    worker: Mapped[str | None] = mapped_column(String(255))
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    started_at: Mapped[datetime | None] = mapped_column(UtcDateTime())
    finished_at: Mapped[datetime | None] = mapped_column(UtcDateTime())
    heartbeat_at: Mapped[datetime | None] = mapped_column(UtcDateTime())

    trial: Mapped[Trial | None] = relationship(lazy="joined")
    rig: Mapped[Rig | None] = relationship(lazy="joined")


class DetectorModel(CreatedAt, Base):
    """A model a lab can choose for its trials (``lab_id`` NULL: bundled, for every lab): a 2D keypoint detector
    (``kind`` ``keypoint-rcnn``) or a lab augmenter (``lab-augmenter``; ``keypoint_names`` are then its output
    markers, ``is_default`` marks the lab's default augmenter)."""

    __tablename__ = "detector_models"
    __table_args__ = (UniqueConstraint("lab_id", "name"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    lab_id: Mapped[int | None] = mapped_column(ForeignKey("labs.id"), index=True)
    name: Mapped[str] = mapped_column(String(120))
    kind: Mapped[str] = mapped_column(String(32))
    keypoint_names: Mapped[list[str]] = mapped_column(JSON)
    path: Mapped[str] = mapped_column(String(512), default="")
    checksum: Mapped[str] = mapped_column(String(64), default="")
    is_enabled: Mapped[bool] = mapped_column(default=True)
    is_default: Mapped[bool] = mapped_column(default=False, server_default=text("false"))
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
