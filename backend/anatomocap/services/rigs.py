"""Rigs and their cameras, managed by lab managers; every lab member reads them."""

from __future__ import annotations

import re
from collections.abc import Sequence
from datetime import datetime

from sqlalchemy import exists, func, select
from sqlalchemy.orm import Session

from anatomocap.db.enums import Role
from anatomocap.db.models import Agent, Calibration, Camera, Rig, Trial
from anatomocap.services import audit
from anatomocap.services.common import Actor, Page, conflict_on_integrity, narrowed, one_or_not_found, paginate, scoped
from anatomocap.services.errors import Conflict, InUse, InvalidInput
from anatomocap.services.labs import lab_for_new_record

#: A camera name: what ``PUT /rigs/{id}/cameras`` accepts, and a calibration file that names a new rig's
#: cameras must follow (1 to 64 of A-Z a-z 0-9 _ . -, first a letter or digit).
CAMERA_NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.\-]{0,63}$"

EDITABLE = frozenset({"name", "description", "hardware_synchronised"})


def validate_camera_names(names: Sequence[str]) -> None:
    """Refuse names that break :data:`CAMERA_NAME_PATTERN` (``invalid-camera-name``) or repeat
    (``duplicate-camera``), with ``InvalidInput``."""
    bad = [n for n in names if not re.fullmatch(CAMERA_NAME_PATTERN, n)]
    if bad:
        shown = [n[:70] for n in bad[:5]]
        raise InvalidInput(f"camera names must be 1 to 64 of A-Z a-z 0-9 _ . -, first a letter or digit: {shown}",
                           problem_type="invalid-camera-name", cameras=shown, pattern=CAMERA_NAME_PATTERN)
    duplicates = sorted({n for n in names if list(names).count(n) > 1})
    if duplicates:
        raise InvalidInput(f"camera names must be unique within a rig; repeated: {duplicates}",
                           problem_type="duplicate-camera", cameras=duplicates)


def _duplicate_name(db: Session, name: str):
    return conflict_on_integrity(db, f"the lab has a rig named {name!r} already",
                                 problem_type="duplicate-name", name=name)


def _has_calibrations(db: Session, rig: Rig) -> bool:
    return bool(db.scalar(select(exists().where(Calibration.rig_id == rig.id))))


def create_rig(db: Session, actor: Actor, *, lab_id: int | None, name: str, description: str,
               camera_names: Sequence[str], hardware_synchronised: bool = True) -> Rig:
    """A rig with cameras in the given order (may be empty: the first calibration then names them)."""
    actor.require(Role.admin, Role.lab_manager)
    validate_camera_names(camera_names)
    rig = Rig(lab_id=lab_for_new_record(db, actor, lab_id), name=name, description=description,
              hardware_synchronised=hardware_synchronised,
              cameras=[Camera(name=n, index=i) for i, n in enumerate(camera_names)])
    with _duplicate_name(db, name):
        db.add(rig)
        db.flush()
        audit.record(db, actor, "create", "rig", rig.id, rig.lab_id, name=name, cameras=list(camera_names))
        db.commit()
    return rig


def get_rig(db: Session, actor: Actor, rig_id: int) -> Rig:
    return one_or_not_found(db, scoped(select(Rig).where(Rig.id == rig_id), actor, Rig.lab_id), "rig", rig_id)


def list_rigs(db: Session, actor: Actor, *, name: str | None, lab_id: int | None, include_retired: bool = False,
              limit: int, offset: int) -> Page[Rig]:
    """The lab's rigs by name; retired ones only with ``include_retired`` (what a trial may be recorded on is
    the default list)."""
    statement = narrowed(scoped(select(Rig), actor, Rig.lab_id), {Rig.lab_id: lab_id}, containing={Rig.name: name})
    if not include_retired:
        statement = statement.where(Rig.retired_at.is_(None))
    return paginate(db, statement.order_by(Rig.name, Rig.id), limit, offset)


def check_not_retired(rig: Rig) -> None:
    """Nothing for a rig in use; ``Conflict`` (``rig-retired``) for a retired one, which takes no new trial or
    calibration."""
    if rig.retired_at is not None:
        raise Conflict(f"rig {rig.name!r} is retired: it takes no new trials or calibrations; choose another "
                       f"rig, or ask a lab manager to bring it back into use", problem_type="rig-retired",
                       rig_id=rig.id)


def set_retired(db: Session, actor: Actor, rig_id: int, retired: bool, now: datetime) -> Rig:
    """Retire the rig (hidden from new trials, kept with its calibrations for the trials recorded on it) or
    bring it back into use; audited (``retire``, ``restore``). No change: no entry."""
    actor.require(Role.admin, Role.lab_manager)
    rig = get_rig(db, actor, rig_id)
    if (rig.retired_at is not None) != retired:
        rig.retired_at = now if retired else None
        audit.record(db, actor, "retire" if retired else "restore", "rig", rig.id, rig.lab_id, name=rig.name)
        db.commit()
    return rig


def update_rig(db: Session, actor: Actor, rig_id: int, *, name: str | None, description: str | None,
               hardware_synchronised: bool | None = None) -> Rig:
    actor.require(Role.admin, Role.lab_manager)
    rig = get_rig(db, actor, rig_id)
    changes = {key: value for key, value in (("name", name), ("description", description),
                                             ("hardware_synchronised", hardware_synchronised)) if value is not None}
    if audit.updated(db, actor, "rig", rig, rig.lab_id, changes, EDITABLE):
        with _duplicate_name(db, rig.name):
            db.commit()
    return rig


def set_cameras(db: Session, actor: Actor, rig_id: int, camera_names: Sequence[str]) -> Rig:
    """Replace the rig's cameras. Only while the rig has no calibration (calibrations and trials refer to
    its cameras); a changed rig after that is a new rig. Raises ``Conflict`` (``rig-calibrated``)."""
    actor.require(Role.admin, Role.lab_manager)
    rig = get_rig(db, actor, rig_id)
    validate_camera_names(camera_names)
    if _has_calibrations(db, rig):
        raise Conflict(f"rig {rig.name!r} has calibrations, so its cameras are fixed; create a new rig",
                       problem_type="rig-calibrated", rig_id=rig.id)
    rig.cameras.clear()
    db.flush()
    rig.cameras.extend(Camera(name=n, index=i) for i, n in enumerate(camera_names))
    audit.record(db, actor, "update", "rig", rig.id, rig.lab_id, cameras=list(camera_names))
    db.commit()
    return rig


def _references(db: Session, rig: Rig) -> dict[str, int]:
    """{what: count} of the records that refer to the rig (its calibrations, their trials, its capture
    agents), those with a count only."""
    counts = {
        "calibrations": db.scalar(select(func.count()).where(Calibration.rig_id == rig.id)),
        "trials": db.scalar(select(func.count()).select_from(Trial).join(Trial.calibration)
                            .where(Calibration.rig_id == rig.id)),
        "capture agents": db.scalar(select(func.count()).where(Agent.rig_id == rig.id)),
    }
    return {what: count for what, count in counts.items() if count}


def delete_rig(db: Session, actor: Actor, rig_id: int) -> None:
    """Delete a rig that nothing refers to. Raises ``InUse`` (``in-use``, ``references``: {what: count})
    naming what does (a rig with trials is retired instead)."""
    actor.require(Role.admin, Role.lab_manager)
    rig = get_rig(db, actor, rig_id)
    references = _references(db, rig)
    if references:
        named = ", ".join(f"{count} {what}" for what, count in references.items())
        raise InUse("rig", rig.id, f"rig {rig.name!r} cannot be deleted: {named} refer to it; retire it "
                                   f"instead (it is then offered for no new trial)", references=references)
    audit.record(db, actor, "delete", "rig", rig.id, rig.lab_id, name=rig.name)
    db.delete(rig)
    db.commit()
