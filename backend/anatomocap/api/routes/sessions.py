"""Capture sessions of subjects."""

from __future__ import annotations

import datetime as dt
from typing import Annotated

from fastapi import APIRouter, Query, status

from anatomocap.api.deps import CurrentActor, Db, NewLocation, PageWindow
from anatomocap.api.problems import PROBLEM_RESPONSES
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt, Page, page_of
from anatomocap.api.schemas.subjects import SessionCreate, SessionOut, SessionUpdate
from anatomocap.services import capture_sessions

router = APIRouter(prefix="/sessions", tags=["sessions"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)


@router.get("")
def list_sessions(actor: CurrentActor, db: Db, window: PageWindow, subject_id: DbInt | None = None,
                  date_from: Annotated[dt.date | None, Query(description="On or after.")] = None,
                  date_to: Annotated[dt.date | None, Query(description="On or before.")] = None,
                  condition: Annotated[str | None, Query(max_length=200, description="Substring.")] = None,
                  in_reference_group: Annotated[bool | None, Query(
                      description="Only the lab's reference group (true) or the others (false).")] = None,
                  ) -> Page[SessionOut]:
    """Sessions, newest date first."""
    page = capture_sessions.list_sessions(db, actor, subject_id=subject_id, date_from=date_from,
                                          date_to=date_to, condition=condition,
                                          in_reference_group=in_reference_group, limit=window.limit,
                                          offset=window.offset)
    return page_of(SessionOut, page)


@router.post("", status_code=status.HTTP_201_CREATED)
def create_session(body: SessionCreate, actor: CurrentActor, location: NewLocation, db: Db) -> SessionOut:
    session = capture_sessions.create_session(db, actor, **body.model_dump())
    location.set("get_session", session_id=session.id)
    return SessionOut.model_validate(session)


@router.get("/{session_id}")
def get_session(session_id: DbInt, actor: CurrentActor, db: Db) -> SessionOut:
    return SessionOut.model_validate(capture_sessions.get_session(db, actor, session_id))


@router.patch("/{session_id}")
def update_session(session_id: DbInt, body: SessionUpdate, actor: CurrentActor, db: Db) -> SessionOut:
    return SessionOut.model_validate(capture_sessions.update_session(db, actor, session_id, body.changes()))


@router.delete("/{session_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_session(session_id: DbInt, actor: CurrentActor, db: Db) -> None:
    """Delete a session that has no trials (409 otherwise)."""
    capture_sessions.delete_session(db, actor, session_id)
