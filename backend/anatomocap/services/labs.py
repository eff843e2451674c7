"""Labs: created by admins (or the command line); everyone else sees only their own."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from anatomocap.db.enums import Role
from anatomocap.db.models import Lab
from anatomocap.services import audit
from anatomocap.services.common import Actor, Page, conflict_on_integrity, narrowed, one_or_not_found, paginate, scoped
from anatomocap.services.errors import InvalidInput


def create_lab(db: Session, actor: Actor | None, name: str) -> Lab:
    """A new lab (``actor`` None: the command line). Raises ``Conflict`` if the name is taken."""
    if actor is not None:
        actor.require(Role.admin)
    with conflict_on_integrity(db, f"a lab named {name!r} exists already", problem_type="lab-exists",
                               name=name):
        lab = Lab(name=name)
        db.add(lab)
        db.flush()
        audit.record(db, actor, "create", "lab", lab.id, lab.id, name=name)
        db.commit()
    return lab


def lab_by_name(db: Session, name: str) -> Lab | None:
    return db.scalar(select(Lab).where(Lab.name == name))


def list_labs(db: Session, actor: Actor, *, name: str | None, limit: int, offset: int) -> Page[Lab]:
    statement = narrowed(scoped(select(Lab), actor, Lab.id), containing={Lab.name: name})
    return paginate(db, statement.order_by(Lab.id), limit, offset)


def get_lab(db: Session, actor: Actor, lab_id: int) -> Lab:
    return one_or_not_found(db, scoped(select(Lab).where(Lab.id == lab_id), actor, Lab.id), "lab", lab_id)


def lab_for_new_record(db: Session, actor: Actor, lab_id: int | None) -> int:
    """The lab a record the actor creates belongs to.

    Members create in their own lab (naming another is not found); admins name the lab, or get their own.

    Raises:
        NotFound: the lab does not exist or is not the member's.
        InvalidInput: an admin without a lab named none (type ``lab-required``).
    """
    if lab_id is None:
        if actor.lab_id is None:
            raise InvalidInput("name the lab (lab_id) the record belongs to", problem_type="lab-required")
        return actor.lab_id
    return get_lab(db, actor, lab_id).id
