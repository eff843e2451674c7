"""Capture agents and what they attach to trials.

The agent (``anatomocap agent run``) registers, sends its state as a heartbeat, and keeps one long poll
open for commands; lab managers see the agents and queue start/stop commands::

    POST /agents                        {rig_id, name, heartbeat_s, state}   → the agent (201 when new)
    PUT  /agents/{id}/state             {status, cameras, free_disk_bytes, spool_bytes, ...}
    GET  /agents/{id}/commands/next?wait_s=25   → the oldest queued command (now delivered), or 204
    POST /agents/{id}/commands/{cid}/result      {status: done|failed, detail, problem}
    GET  /agents[?rig_id=]   GET /agents/{id}   GET /agents/{id}/commands     (lab managers, admins)
    POST /agents/{id}/commands          {action: start|stop, trial_id, process}   (lab managers, admins)
    PUT  /trials/{id}/capture           {agent_id, report}   GET /trials/{id}/capture

The videos themselves come through the resumable uploads (``/trials/{id}/videos/{camera}/uploads``).
"""

from __future__ import annotations

import asyncio
import time
from typing import Annotated

from fastapi import APIRouter, Query, Response, status
from starlette.concurrency import run_in_threadpool

from anatomocap.api.deps import CurrentActor, Db, ManagerActor, PageWindow
from anatomocap.api.problems import PROBLEM_RESPONSES
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.agents import (
    AgentOut,
    AgentRegister,
    AgentState,
    CaptureIn,
    CaptureOut,
    CommandIn,
    CommandOut,
    CommandResult,
)
from anatomocap.api.schemas.common import DbInt, Page
from anatomocap.db.base import utcnow
from anatomocap.db.models import Agent
from anatomocap.services import agents

router = APIRouter(prefix="/agents", tags=["capture agents"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)
trial_router = APIRouter(prefix="/trials", tags=["capture agents"], route_class=ApiRoute,
                         responses=PROBLEM_RESPONSES)

#: How often a long poll looks for a new command.
POLL_INTERVAL_S = 0.25


def _agent_out(agent: Agent) -> AgentOut:
    return AgentOut(id=agent.id, rig_id=agent.rig_id, lab_id=agent.lab_id, name=agent.name,
                    version=agent.version, online=agents.is_online(agent, utcnow()),
                    heartbeat_s=agent.heartbeat_s, last_seen_at=agent.last_seen_at, state=agent.state,
                    created_at=agent.created_at)


@router.post("", responses={201: {"description": "Registered now"}})
def register_agent(body: AgentRegister, actor: CurrentActor, db: Db, response: Response) -> AgentOut:
    """Register the agent of a rig of the token's lab (or update it): another lab's rig is not found."""
    agent, created = agents.register_agent(db, actor, rig_id=body.rig_id, name=body.name, version=body.version,
                                           heartbeat_s=body.heartbeat_s, state=body.state.model_dump(),
                                           now=utcnow())
    if created:
        response.status_code = status.HTTP_201_CREATED
    return _agent_out(agent)


@router.get("")
def list_agents(actor: ManagerActor, db: Db, window: PageWindow,
                rig_id: Annotated[DbInt | None, Query(description="One rig's agents.")] = None) -> Page[AgentOut]:
    """The lab's agents: online or offline, cameras, free disk, spool backlog (lab managers, admins)."""
    page = agents.list_agents(db, actor, rig_id=rig_id, limit=window.limit, offset=window.offset)
    return Page[AgentOut](items=[_agent_out(a) for a in page.items], total=page.total, limit=page.limit,
                          offset=page.offset)


@router.get("/{agent_id}")
def get_agent(agent_id: DbInt, actor: ManagerActor, db: Db) -> AgentOut:
    return _agent_out(agents.view_agent(db, actor, agent_id))


@router.put("/{agent_id}/state")
def report_state(agent_id: DbInt, body: AgentState, actor: CurrentActor, db: Db) -> AgentOut:
    """The agent's heartbeat."""
    return _agent_out(agents.report_state(db, actor, agent_id, body.model_dump(), utcnow()))


@router.post("/{agent_id}/commands", status_code=status.HTTP_201_CREATED)
def queue_command(agent_id: DbInt, body: CommandIn, actor: ManagerActor, db: Db) -> CommandOut:
    """Queue start (into a trial of the agent's rig) or stop; the agent fetches it with its long poll."""
    command = agents.queue_command(db, actor, agent_id, action=body.action, trial_id=body.trial_id,
                                   process=body.process, now=utcnow())
    return CommandOut.model_validate(command)


@router.get("/{agent_id}/commands")
def list_commands(agent_id: DbInt, actor: ManagerActor, db: Db, window: PageWindow) -> Page[CommandOut]:
    page = agents.list_commands(db, actor, agent_id, limit=window.limit, offset=window.offset)
    return Page[CommandOut](items=[CommandOut.model_validate(c) for c in page.items], total=page.total,
                            limit=page.limit, offset=page.offset)


@router.get("/{agent_id}/commands/next", responses={204: {"description": "No command within wait_s"}})
async def next_command(agent_id: DbInt, actor: CurrentActor, db: Db,
                       wait_s: Annotated[float, Query(ge=0, le=60, description="Long poll: seconds to wait "
                                                                                "for a command.")] = 25.0,
                       ) -> CommandOut:
    """The oldest queued command, handed out once (``delivered``); after ``wait_s`` without one, 204."""
    deadline = time.monotonic() + wait_s
    while True:
        command = await run_in_threadpool(agents.claim_command, db, actor, agent_id, utcnow())
        db.close()  # no connection held while waiting
        if command is not None:
            return CommandOut.model_validate(command)
        if time.monotonic() >= deadline:
            return Response(status_code=status.HTTP_204_NO_CONTENT)
        await asyncio.sleep(min(POLL_INTERVAL_S, max(0.0, deadline - time.monotonic())))


@router.post("/{agent_id}/commands/{command_id}/result")
def finish_command(agent_id: DbInt, command_id: DbInt, body: CommandResult, actor: CurrentActor,
                   db: Db) -> CommandOut:
    result = {"detail": body.detail, **({"problem": body.problem} if body.problem else {})}
    command = agents.finish_command(db, actor, agent_id, command_id, status=body.status, result=result,
                                    now=utcnow())
    return CommandOut.model_validate(command)


@trial_router.put("/{trial_id}/capture")
def put_capture(trial_id: DbInt, body: CaptureIn, actor: CurrentActor, db: Db) -> CaptureOut:
    """Attach the synchronisation report of the trial's recording (frame counts, missing frames per camera,
    timestamp skew between cameras against the tolerance)."""
    capture = agents.put_capture(db, actor, trial_id, agent_id=body.agent_id, report=body.report.model_dump(),
                                 now=utcnow())
    return CaptureOut.model_validate(capture)


@trial_router.get("/{trial_id}/capture")
def get_capture(trial_id: DbInt, actor: CurrentActor, db: Db) -> CaptureOut:
    """How the trial was captured: its agent and synchronisation report."""
    return CaptureOut.model_validate(agents.get_capture(db, actor, trial_id))
