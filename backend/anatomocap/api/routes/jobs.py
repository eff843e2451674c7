"""Processing: ``POST /trials/{id}/process`` makes a job; jobs are read, listed, followed (server-sent
events) and cancelled here. The workers write the job's state; these routes only read it."""

from __future__ import annotations

import json
from collections.abc import AsyncIterator
from dataclasses import replace
from typing import Annotated

import anyio
from fastapi import APIRouter, Header, Request, status
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool

from anatomocap.api.deps import CurrentActor, Db, NewLocation, PageWindow
from anatomocap.api.problems import PROBLEM_RESPONSES
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt, Page
from anatomocap.api.schemas.jobs import JobOut, ProcessIn
from anatomocap.db.base import utcnow
from anatomocap.db.enums import JobStatus
from anatomocap.services import jobs
from anatomocap.services.common import Actor
from anatomocap.services.jobs import IDEMPOTENCY_KEY_PATTERN

router = APIRouter(tags=["jobs"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)

#: How often the event stream reads the job, and sends a comment to keep idle connections open (seconds).
EVENTS_POLL_S = 0.5
EVENTS_KEEPALIVE_S = 15.0


@router.post("/trials/{trial_id}/process", status_code=status.HTTP_202_ACCEPTED)
def process_trial(
    trial_id: DbInt, actor: CurrentActor, request: Request, location: NewLocation, db: Db,
    body: ProcessIn | None = None,
    idempotency_key: Annotated[str | None, Header(alias="Idempotency-Key", pattern=IDEMPOTENCY_KEY_PATTERN,
                                                  description="Repeating a request with the same key returns "
                                                              "the same job.")] = None,
) -> JobOut:
    """Process the trial's current inputs in the background; 202 with the job (poll ``GET /jobs/{id}`` or
    follow ``/jobs/{id}/events``). While a job for the same inputs and options is queued or running, that
    job is returned instead of a second one."""
    options = replace((body or ProcessIn()).options(), detect_queue=request.app.state.settings.detect_queue)
    job, dispatch = jobs.create_job(db, actor, trial_id, options, idempotency_key=idempotency_key,
                                    now=utcnow())
    if dispatch is not None:
        request.app.state.dispatcher.send(dispatch)
    location.set("get_job", job_id=job.id)
    return JobOut.of(job)


@router.get("/jobs")
def list_jobs(actor: CurrentActor, db: Db, window: PageWindow, trial_id: DbInt | None = None,
              status: JobStatus | None = None) -> Page[JobOut]:
    """Jobs newest first."""
    page = jobs.list_jobs(db, actor, trial_id=trial_id, status=status, limit=window.limit,
                          offset=window.offset)
    return Page[JobOut](items=[JobOut.of(job) for job in page.items], total=page.total, limit=page.limit,
                        offset=page.offset)


@router.get("/jobs/{job_id}")
def get_job(job_id: DbInt, actor: CurrentActor, db: Db) -> JobOut:
    """Status, stage, progress (0..1), timings, the problem document of a failure, the config snapshot."""
    return JobOut.of(jobs.get_job(db, actor, job_id))


@router.post("/jobs/{job_id}/cancel")
def cancel_job(job_id: DbInt, actor: CurrentActor, db: Db) -> JobOut:
    """Cancel a queued or running job (409 ``job-finished`` otherwise); its worker stops at its next
    heartbeat, and the stages it finished keep their outputs for a later job."""
    return JobOut.of(jobs.cancel_job(db, actor, job_id, utcnow()))


def _job_document(request: Request, actor: Actor, job_id: DbInt) -> str:
    with request.app.state.database.sessions() as db:
        return JobOut.of(jobs.get_job(db, actor, job_id)).model_dump_json()


@router.get("/jobs/{job_id}/events", response_class=StreamingResponse,
            responses={200: {"content": {"text/event-stream": {}},
                             "description": "`job` events (the job as JSON) until `end`."}})
async def job_events(job_id: DbInt, request: Request, actor: CurrentActor, db: Db) -> StreamingResponse:
    """Server-sent events: a ``job`` event with the job whenever it changes, then ``end`` once it has
    finished (succeeded, failed or cancelled)."""
    first = await run_in_threadpool(_job_document, request, actor, job_id)
    db.close()

    async def events() -> AsyncIterator[str]:
        document, sent, quiet = first, None, 0.0
        count = 0
        yield "retry: 2000\n\n"
        while True:
            if document != sent:
                count += 1
                yield f"event: job\nid: {count}\ndata: {document}\n\n"
                sent, quiet = document, 0.0
            if json.loads(document)["status"] in {s.value for s in jobs.FINISHED}:
                yield "event: end\ndata: {}\n\n"
                return
            await anyio.sleep(EVENTS_POLL_S)
            quiet += EVENTS_POLL_S
            if await request.is_disconnected():
                return
            if quiet >= EVENTS_KEEPALIVE_S:
                yield ": keep-alive\n\n"
                quiet = 0.0
            document = await run_in_threadpool(_job_document, request, actor, job_id)

    return StreamingResponse(events(), media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})
