"""Capture agents (the program on a rig's PC that records and uploads), the commands queued for them, and
the capture report (synchronisation check) an agent attaches to a trial it recorded."""

from __future__ import annotations

import enum
from datetime import datetime
from typing import Any

from sqlalchemy import JSON, ForeignKey, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column, relationship

from anatomocap.db.base import Base, CreatedAt, UtcDateTime, str_enum, utcnow
from anatomocap.db.models.rigs import Rig


class AgentAction(enum.StrEnum):
    """What a command asks an agent to do."""

    start = "start"
    stop = "stop"


class CommandStatus(enum.StrEnum):
    """``queued`` until the agent fetches it, ``delivered`` until it reports ``done`` or ``failed``."""

    queued = "queued"
    delivered = "delivered"
    done = "done"
    failed = "failed"


class Agent(CreatedAt, Base):
    """A capture agent of a rig, known by (rig, name). ``state`` is what it reported last (``status``,
    ``message``, ``cameras``, ``free_disk_bytes``, ``spool_backlog_bytes``, ``spool_backlog_trials``,
    ``trial_id``); it is online while its last contact is younger than three ``heartbeat_s``."""

    __tablename__ = "agents"
    __table_args__ = (UniqueConstraint("rig_id", "name"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    rig_id: Mapped[int] = mapped_column(ForeignKey("rigs.id", ondelete="CASCADE"), index=True)
    lab_id: Mapped[int] = mapped_column(ForeignKey("labs.id"), index=True)
    name: Mapped[str] = mapped_column(String(120))
    version: Mapped[str] = mapped_column(String(32), default="")
    heartbeat_s: Mapped[float] = mapped_column(default=5.0)
    state: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    registered_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    last_seen_at: Mapped[datetime | None] = mapped_column(UtcDateTime())

    rig: Mapped[Rig] = relationship(lazy="joined")


class AgentCommand(CreatedAt, Base):
    """A start or stop command for an agent (``params``: ``trial_id``, ``process`` for start), queued by a
    user and fetched by the agent's long poll, with the agent's ``result`` (``detail``, ``problem``)."""

    __tablename__ = "agent_commands"

    id: Mapped[int] = mapped_column(primary_key=True)
    agent_id: Mapped[int] = mapped_column(ForeignKey("agents.id", ondelete="CASCADE"), index=True)
    action: Mapped[AgentAction] = mapped_column(str_enum(AgentAction, "agent_action"))
    status: Mapped[CommandStatus] = mapped_column(
        str_enum(CommandStatus, "command_status"), default=CommandStatus.queued, index=True
    )
    params: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    result: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    delivered_at: Mapped[datetime | None] = mapped_column(UtcDateTime())
    finished_at: Mapped[datetime | None] = mapped_column(UtcDateTime())


class TrialCapture(Base):
    """How a trial was captured: the agent and its synchronisation report (frame counts per camera, frames
    missing, timestamp skew between cameras against the tolerance; see ``anatomocap.agent.sync``)."""

    __tablename__ = "trial_captures"

    trial_id: Mapped[int] = mapped_column(ForeignKey("trials.id", ondelete="CASCADE"), primary_key=True)
    agent_id: Mapped[int | None] = mapped_column(ForeignKey("agents.id", ondelete="SET NULL"), index=True)
    report: Mapped[dict[str, Any]] = mapped_column(JSON)
    updated_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=utcnow)
