"""Subjects: pseudonymous codes, unique within a lab, with the anthropometrics the pipeline uses."""

from __future__ import annotations

from typing import Any

from sqlalchemy import exists, select
from sqlalchemy.orm import Session

from anatomocap.db.models import CaptureSession, Subject
from anatomocap.services import audit
from anatomocap.services.common import Actor, Page, conflict_on_integrity, narrowed, one_or_not_found, paginate, scoped
from anatomocap.services.errors import InUse
from anatomocap.services.labs import lab_for_new_record

EDITABLE = frozenset({"code", "sex", "height_m", "mass_kg", "birth_year", "notes"})


def _duplicate_code(db: Session, code: str):
    return conflict_on_integrity(db, f"the lab has a subject with the code {code!r} already",
                                 problem_type="duplicate-code", code=code)


def create_subject(db: Session, actor: Actor, *, lab_id: int | None, **values: Any) -> Subject:
    """A subject in the actor's lab (admins name the lab). Raises ``Conflict`` for a duplicate code."""
    subject = Subject(lab_id=lab_for_new_record(db, actor, lab_id), created_by_id=actor.user_id,
                      **{k: v for k, v in values.items() if k in EDITABLE})
    with _duplicate_code(db, subject.code):
        db.add(subject)
        db.flush()
        audit.record(db, actor, "create", "subject", subject.id, subject.lab_id, code=subject.code)
        db.commit()
    return subject


def get_subject(db: Session, actor: Actor, subject_id: int) -> Subject:
    statement = scoped(select(Subject).where(Subject.id == subject_id), actor, Subject.lab_id)
    return one_or_not_found(db, statement, "subject", subject_id)


def list_subjects(db: Session, actor: Actor, *, code: str | None, lab_id: int | None, limit: int,
                  offset: int) -> Page[Subject]:
    """Subjects ordered by code; ``code`` filters by substring, case-insensitively."""
    statement = narrowed(scoped(select(Subject), actor, Subject.lab_id), {Subject.lab_id: lab_id},
                         containing={Subject.code: code})
    return paginate(db, statement.order_by(Subject.code, Subject.id), limit, offset)


def update_subject(db: Session, actor: Actor, subject_id: int, changes: dict[str, Any]) -> Subject:
    """Apply ``changes`` (only the editable fields given). Raises ``Conflict`` for a duplicate code."""
    subject = get_subject(db, actor, subject_id)
    if audit.updated(db, actor, "subject", subject, subject.lab_id, changes, EDITABLE):
        with _duplicate_code(db, subject.code):
            db.commit()
    return subject


def delete_subject(db: Session, actor: Actor, subject_id: int) -> None:
    """Delete a subject without sessions. Raises ``InUse`` (``in-use``) if it has any."""
    subject = get_subject(db, actor, subject_id)
    if db.scalar(select(exists().where(CaptureSession.subject_id == subject.id))):
        raise InUse("subject", subject.id, f"subject {subject.code!r} has sessions; delete them first")
    audit.record(db, actor, "delete", "subject", subject.id, subject.lab_id, code=subject.code)
    db.delete(subject)
    db.commit()
