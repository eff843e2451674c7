"""Capture agents: what they report, the commands queued for them, a trial's capture report."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from anatomocap.api.schemas.common import DbInt, In, Label, Out
from anatomocap.db.models.agents import AgentAction, CommandStatus

#: Trials an agent may report in its spool (a rig's backlog is a handful; 300,000 was a probe's).
MAX_SPOOL_TRIALS = 1000

#: What an agent is doing: ``idle``; ``recording``; ``delivering`` (uploading spooled segments);
#: ``waiting-for-server`` (unreachable or failing: retried with backoff); ``spool-full`` (recording stopped
#: at the spool's size limit); ``error`` (``message`` says which).
AgentStatus = Literal["idle", "recording", "delivering", "waiting-for-server", "spool-full", "error"]


class CameraState(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str = Field(max_length=64)
    source: str = Field(max_length=1024, description="OpenCV device index or the replayed file.")
    ok: bool
    error: str | None = Field(None, max_length=2000)


class AgentState(BaseModel):
    """An agent's heartbeat."""

    model_config = ConfigDict(extra="forbid")

    status: AgentStatus
    message: str = Field("", max_length=2000)
    cameras: list[CameraState] = Field(default_factory=list, max_length=64)
    free_disk_bytes: int = Field(ge=0, description="Free space where the spool is.")
    spool_bytes: int = Field(ge=0, description="Bytes of segments waiting in the spool.")
    spool_trials: list[DbInt] = Field(default_factory=list, max_length=MAX_SPOOL_TRIALS,
                                      description="Trials with segments in the spool.")
    trial_id: DbInt | None = Field(None, description="The trial being recorded or delivered.")
    frames_recorded: int = Field(0, ge=0, description="Frame sets recorded into that trial so far.")


class AgentRegister(In):
    rig_id: DbInt
    name: Label = Field(min_length=1, max_length=120)
    version: str = Field("", max_length=32)
    heartbeat_s: float = Field(5.0, gt=0, le=3600, description="Seconds between the agent's heartbeats.")
    state: AgentState


class AgentOut(Out):
    id: DbInt
    rig_id: DbInt
    lab_id: DbInt
    name: str
    version: str
    online: bool = Field(description="Heard of within three heartbeat intervals.")
    heartbeat_s: float
    last_seen_at: datetime | None
    state: dict[str, Any]
    created_at: datetime


class CommandIn(In):
    action: AgentAction
    trial_id: DbInt | None = Field(None, description="start: the trial to record into (of the agent's rig).")
    process: bool = Field(False, description="start: request processing once the videos are delivered.")


class CommandOut(Out):
    id: DbInt
    agent_id: DbInt
    action: AgentAction
    status: CommandStatus
    params: dict[str, Any]
    result: dict[str, Any]
    created_at: datetime
    delivered_at: datetime | None
    finished_at: datetime | None


class CommandResult(In):
    status: Literal[CommandStatus.done, CommandStatus.failed]
    detail: str = Field("", max_length=4000)
    problem: dict[str, Any] | None = None


class SyncReport(BaseModel):
    """``anatomocap.agent.sync.check_sync``'s report; its fields beyond these are kept as sent."""

    model_config = ConfigDict(extra="allow", allow_inf_nan=False)

    ok: bool
    frame_rate: float = Field(gt=0)
    tolerance_s: float = Field(ge=0)
    frame_counts: dict[str, int]
    problems: list[str]


class CaptureIn(In):
    agent_id: DbInt
    report: SyncReport


class CaptureOut(Out):
    trial_id: DbInt
    agent_id: DbInt | None
    report: dict[str, Any]
    updated_at: datetime
