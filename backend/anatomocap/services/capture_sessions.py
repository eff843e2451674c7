"""Capture sessions (``/sessions``): a subject's visit, with its date and conditions."""

from __future__ import annotations

import datetime as dt
from typing import Any

from sqlalchemy import exists, select
from sqlalchemy.orm import Session

from anatomocap.db.models import CaptureSession, Subject, Trial
from anatomocap.services import audit
from anatomocap.services.common import Actor, Page, narrowed, one_or_not_found, paginate, scoped
from anatomocap.services.errors import InUse
from anatomocap.services.subjects import get_subject

EDITABLE = frozenset({"date", "condition", "assistive_device", "notes"})


def _visible(actor: Actor):
    return scoped(select(CaptureSession).join(CaptureSession.subject), actor, Subject.lab_id)


def create_session(db: Session, actor: Actor, *, subject_id: int, **values: Any) -> CaptureSession:
    """A session of a subject the actor sees (another lab's subject is not found)."""
    subject = get_subject(db, actor, subject_id)
    session = CaptureSession(subject=subject, created_by_id=actor.user_id,
                             **{k: v for k, v in values.items() if k in EDITABLE})
    db.add(session)
    db.flush()
    audit.record(db, actor, "create", "session", session.id, subject.lab_id, subject_id=subject.id,
                 date=session.date.isoformat())
    db.commit()
    return session


def get_session(db: Session, actor: Actor, session_id: int) -> CaptureSession:
    return one_or_not_found(db, _visible(actor).where(CaptureSession.id == session_id), "session", session_id)


def list_sessions(db: Session, actor: Actor, *, subject_id: int | None, date_from: dt.date | None,
                  date_to: dt.date | None, condition: str | None, limit: int, offset: int,
                  in_reference_group: bool | None = None) -> Page[CaptureSession]:
    """Sessions newest date first, filtered by subject, date range (inclusive), condition substring and
    membership of the lab's reference group."""
    statement = narrowed(_visible(actor), {CaptureSession.subject_id: subject_id,
                                           CaptureSession.in_reference_group: in_reference_group},
                         containing={CaptureSession.condition: condition})
    if date_from is not None:
        statement = statement.where(CaptureSession.date >= date_from)
    if date_to is not None:
        statement = statement.where(CaptureSession.date <= date_to)
    statement = statement.order_by(CaptureSession.date.desc(), CaptureSession.id.desc())
    return paginate(db, statement, limit, offset)


def update_session(db: Session, actor: Actor, session_id: int, changes: dict[str, Any]) -> CaptureSession:
    session = get_session(db, actor, session_id)
    if audit.updated(db, actor, "session", session, session.subject.lab_id, changes, EDITABLE):
        db.commit()
    return session


def delete_session(db: Session, actor: Actor, session_id: int) -> None:
    """Delete a session without trials. Raises ``InUse`` (``in-use``) if it has any."""
    session = get_session(db, actor, session_id)
    if db.scalar(select(exists().where(Trial.session_id == session.id))):
        raise InUse("session", session.id, f"session {session.id} has trials; delete them first")
    audit.record(db, actor, "delete", "session", session.id, session.subject.lab_id)
    db.delete(session)
    db.commit()
