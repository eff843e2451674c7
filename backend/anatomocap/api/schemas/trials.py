"""Trials and the audit log."""

from __future__ import annotations

from datetime import date, datetime
from typing import Annotated, Any

from pydantic import AliasPath, Field

from anatomocap.api.schemas.common import DbInt, In, Label, Notes, Out, Patch
from anatomocap.db.enums import TrialKind, TrialStatus

FrameRate = Annotated[float, Field(gt=0, le=10_000, description="Frames per second.")]


class TrialCreate(In):
    session_id: DbInt
    rig_id: DbInt = Field(description="The rig recorded with; its active calibration is linked now.")
    kind: TrialKind
    name: Label = ""
    frame_rate: FrameRate | None = None
    notes: Notes = ""


class TrialUpdate(Patch):
    required = frozenset({"name", "kind", "notes"})

    name: Label | None = None
    kind: TrialKind | None = None
    frame_rate: FrameRate | None = None
    notes: Notes | None = None


class TrialFailureOut(Out):
    """The trial's latest finished job, when it failed and no later job succeeded: shown beside the results
    an earlier job left (they stay reachable; ``TrialOut.status`` is then ``processed``)."""

    job_id: DbInt = Field(validation_alias="id")
    stage: str | None = Field(description="The stage that failed.")
    stages: list[str] = Field(description="The stages the job was to run.")
    problem: dict[str, Any] | None = Field(description="Its RFC 9457 document (type, title, detail).")
    finished_at: datetime | None


class TrialOut(Out):
    """A trial. ``status``: ``processed`` while a job's results are intact, even if a later job failed
    (``latest_failure`` says which and why)."""

    id: DbInt
    session_id: DbInt
    subject_id: DbInt = Field(validation_alias=AliasPath("session", "subject_id"))
    subject_code: str = Field(validation_alias=AliasPath("session", "subject", "code"),
                              description="The pseudonymous code of the trial's subject.")
    session_date: date = Field(validation_alias=AliasPath("session", "date"),
                               description="The date of the trial's session (the pages name the session by it).")
    calibration_id: DbInt
    rig_id: DbInt = Field(validation_alias=AliasPath("calibration", "rig_id"))
    name: str
    kind: TrialKind
    frame_rate: float | None
    status: TrialStatus
    notes: str
    created_by_id: DbInt | None
    created_at: datetime
    latest_failure: TrialFailureOut | None = None


class AuditOut(Out):
    id: DbInt
    at: datetime
    user_id: DbInt | None
    lab_id: DbInt | None
    action: str
    target_type: str
    target_id: DbInt | None
    details: dict[str, Any]
