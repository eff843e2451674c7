"""Capture agents: registration, their reported state (online while they keep in touch), the start/stop
commands queued for them and fetched by their long poll, and the capture report they attach to a trial.

An agent authenticates with the API token of a user of its rig's lab, so a rig of another lab is not found
(404, as every other lab's id). Lab managers and admins see the agents and queue commands.
"""

from __future__ import annotations

from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import select, update
from sqlalchemy.orm import Session

from anatomocap.db.enums import Role, TrialStatus
from anatomocap.db.models import Agent, AgentCommand, Trial, TrialCapture
from anatomocap.db.models.agents import AgentAction, CommandStatus
from anatomocap.services import audit
from anatomocap.services.common import Actor, Page, conflict_on_integrity, paginate, scoped
from anatomocap.services.errors import Conflict, InvalidInput, NotFound
from anatomocap.services.rigs import get_rig
from anatomocap.services.trials import get_trial

#: An agent is offline once it has not been heard of for this many of its heartbeat intervals.
OFFLINE_AFTER_HEARTBEATS = 3.0
#: Trials a start command may record into: nothing processed yet.
RECORDABLE = frozenset({TrialStatus.created, TrialStatus.ready})


def is_online(agent: Agent, now: datetime) -> bool:
    """Whether the agent was heard of within ``OFFLINE_AFTER_HEARTBEATS`` of its heartbeat intervals."""
    if agent.last_seen_at is None:
        return False
    return now - agent.last_seen_at <= timedelta(seconds=OFFLINE_AFTER_HEARTBEATS * agent.heartbeat_s)


def register_agent(db: Session, actor: Actor, *, rig_id: int, name: str, version: str, heartbeat_s: float,
                   state: dict[str, Any], now: datetime) -> tuple[Agent, bool]:
    """The agent ``name`` of the rig, created on first contact (then ``True``) or updated with ``state``.

    Raises:
        NotFound: the rig is not the actor's lab's (a token of another lab's user).
    """
    rig = get_rig(db, actor, rig_id)
    agent = db.scalar(select(Agent).where(Agent.rig_id == rig.id, Agent.name == name))
    created = agent is None
    if created:
        agent = Agent(rig_id=rig.id, lab_id=rig.lab_id, name=name, registered_by_id=actor.user_id)
        db.add(agent)
    agent.version, agent.heartbeat_s, agent.state, agent.last_seen_at = version, heartbeat_s, state, now
    with conflict_on_integrity(db, f"agent {name!r} of rig {rig.id} was registered meanwhile; retry",
                               problem_type="agent-exists"):
        db.flush()
        if created:
            audit.record(db, actor, "register", "agent", agent.id, rig.lab_id, rig_id=rig.id, name=name)
        db.commit()
    return agent, created


def get_agent(db: Session, actor: Actor, agent_id: int) -> Agent:
    """An agent of the actor's lab (any other is not found)."""
    agent = db.scalar(scoped(select(Agent).where(Agent.id == agent_id), actor, Agent.lab_id))
    if agent is None:
        raise NotFound("agent", agent_id)
    return agent


def list_agents(db: Session, actor: Actor, *, rig_id: int | None, limit: int, offset: int) -> Page[Agent]:
    """The lab's agents (lab managers and admins), by rig and name."""
    actor.require(Role.admin, Role.lab_manager)
    statement = scoped(select(Agent), actor, Agent.lab_id)
    if rig_id is not None:
        statement = statement.where(Agent.rig_id == rig_id)
    return paginate(db, statement.order_by(Agent.rig_id, Agent.name), limit, offset)


def view_agent(db: Session, actor: Actor, agent_id: int) -> Agent:
    """One agent, for lab managers and admins."""
    actor.require(Role.admin, Role.lab_manager)
    return get_agent(db, actor, agent_id)


def report_state(db: Session, actor: Actor, agent_id: int, state: dict[str, Any], now: datetime) -> Agent:
    """The agent's heartbeat: its current state; it is online from now."""
    agent = get_agent(db, actor, agent_id)
    agent.state, agent.last_seen_at = state, now
    db.commit()
    return agent


def queue_command(db: Session, actor: Actor, agent_id: int, *, action: AgentAction, trial_id: int | None,
                  process: bool, now: datetime) -> AgentCommand:
    """Queue ``start`` (recording into ``trial_id``, a trial of the agent's rig not processed yet; with
    ``process`` the agent asks for processing once the videos are delivered) or ``stop``.

    Raises:
        PermissionDenied: not a lab manager or admin. NotFound: the agent or trial.
        InvalidInput: ``trial-required`` (start without a trial), ``trial-not-on-rig``.
        Conflict: ``trial-not-recordable`` (the trial is processing or processed).
    """
    actor.require(Role.admin, Role.lab_manager)
    agent = get_agent(db, actor, agent_id)
    params: dict[str, Any] = {}
    if action is AgentAction.start:
        if trial_id is None:
            raise InvalidInput("a start command needs the trial to record into (trial_id)",
                               problem_type="trial-required")
        trial = get_trial(db, actor, trial_id)
        if trial.calibration.rig_id != agent.rig_id:
            raise InvalidInput(f"trial {trial.id} is recorded on rig {trial.calibration.rig_id}, not on agent "
                               f"{agent.name!r}'s rig {agent.rig_id}", problem_type="trial-not-on-rig",
                               trial_id=trial.id, rig_id=agent.rig_id)
        if trial.status not in RECORDABLE:
            raise Conflict(f"trial {trial.id} is {trial.status.value}; record into a new trial",
                           problem_type="trial-not-recordable", trial_id=trial.id)
        params = {"trial_id": trial.id, "process": process}
    command = AgentCommand(agent_id=agent.id, action=action, status=CommandStatus.queued, params=params,
                           result={}, created_by_id=actor.user_id, created_at=now)
    db.add(command)
    db.flush()
    audit.record(db, actor, "command", "agent", agent.id, agent.lab_id, command=action.value, **params)
    db.commit()
    return command


def claim_command(db: Session, actor: Actor, agent_id: int, now: datetime) -> AgentCommand | None:
    """Hand the oldest queued command to the agent (marked ``delivered``, once only, also when two polls
    race), or ``None``. Counts as contact: the agent is online."""
    agent = get_agent(db, actor, agent_id)
    agent.last_seen_at = now
    db.commit()
    while True:
        command_id = db.scalar(select(AgentCommand.id).where(AgentCommand.agent_id == agent.id,
                                                             AgentCommand.status == CommandStatus.queued)
                               .order_by(AgentCommand.id).limit(1))
        if command_id is None:
            db.commit()
            return None
        claimed = db.execute(update(AgentCommand)
                             .where(AgentCommand.id == command_id, AgentCommand.status == CommandStatus.queued)
                             .values(status=CommandStatus.delivered, delivered_at=now))
        db.commit()
        if claimed.rowcount == 1:
            return db.get_one(AgentCommand, command_id, populate_existing=True)


def finish_command(db: Session, actor: Actor, agent_id: int, command_id: int, *, status: CommandStatus,
                   result: dict[str, Any], now: datetime) -> AgentCommand:
    """The agent's outcome of a delivered command (``done`` or ``failed``, with ``detail``/``problem``)."""
    agent = get_agent(db, actor, agent_id)
    command = db.get(AgentCommand, command_id)
    if command is None or command.agent_id != agent.id:
        raise NotFound("command", command_id)
    if status not in (CommandStatus.done, CommandStatus.failed):
        raise InvalidInput(f"a command ends done or failed, not {status.value}", problem_type="bad-status")
    if command.status in (CommandStatus.done, CommandStatus.failed):
        raise Conflict(f"command {command.id} already ended {command.status.value}",
                       problem_type="command-finished", ended=command.status.value)
    command.status, command.result, command.finished_at = status, result, now
    agent.last_seen_at = now
    db.commit()
    return command


def list_commands(db: Session, actor: Actor, agent_id: int, *, limit: int, offset: int) -> Page[AgentCommand]:
    """The agent's commands, newest first (lab managers and admins)."""
    actor.require(Role.admin, Role.lab_manager)
    agent = get_agent(db, actor, agent_id)
    statement = select(AgentCommand).where(AgentCommand.agent_id == agent.id).order_by(AgentCommand.id.desc())
    return paginate(db, statement, limit, offset)


def put_capture(db: Session, actor: Actor, trial_id: int, *, agent_id: int, report: dict[str, Any],
                now: datetime) -> TrialCapture:
    """Attach (or replace) the synchronisation report of the trial the agent recorded.

    Raises:
        NotFound: the trial or agent. InvalidInput: ``trial-not-on-rig``.
    """
    trial: Trial = get_trial(db, actor, trial_id)
    agent = get_agent(db, actor, agent_id)
    if trial.calibration.rig_id != agent.rig_id:
        raise InvalidInput(f"trial {trial.id} is not recorded on agent {agent.name!r}'s rig {agent.rig_id}",
                           problem_type="trial-not-on-rig", trial_id=trial.id, rig_id=agent.rig_id)
    capture = db.get(TrialCapture, trial.id)
    if capture is None:
        capture = TrialCapture(trial_id=trial.id)
        db.add(capture)
    capture.agent_id, capture.report, capture.updated_at = agent.id, report, now
    audit.record(db, actor, "capture-report", "trial", trial.id, agent.lab_id, agent_id=agent.id,
                 ok=bool(report.get("ok")))
    db.commit()
    return capture


def get_capture(db: Session, actor: Actor, trial_id: int) -> TrialCapture:
    """The trial's capture report (not found until its agent attached one)."""
    trial = get_trial(db, actor, trial_id)
    capture = db.get(TrialCapture, trial.id)
    if capture is None:
        raise NotFound("capture report of trial", trial.id)
    return capture
