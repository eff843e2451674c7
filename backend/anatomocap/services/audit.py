"""The audit log: one entry per create, update, delete, activation, in the same transaction as the change."""

from __future__ import annotations

from collections.abc import Collection, Mapping
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from anatomocap.db.enums import Role
from anatomocap.db.models import AuditLog
from anatomocap.services.common import Actor, Page, narrowed, paginate, scoped


def record(db: Session, actor: Actor | None, action: str, target_type: str, target_id: int | None,
           lab_id: int | None, **details: Any) -> None:
    """Add an entry (committed with the caller's change). ``actor`` None: the command line, no user."""
    db.add(AuditLog(user_id=actor.user_id if actor else None, lab_id=lab_id, action=action,
                    target_type=target_type, target_id=target_id, details=details))


def updated(db: Session, actor: Actor, target_type: str, target: Any, lab_id: int | None,
            changes: Mapping[str, Any], editable: Collection[str]) -> list[str]:
    """Set the fields of ``changes`` that are ``editable`` and differ from ``target``'s, with an ``update``
    entry naming them (committed with the caller's change). Returns their names, sorted; none changed: no
    entry."""
    applied = sorted(key for key, value in changes.items() if key in editable and getattr(target, key) != value)
    for key in applied:
        setattr(target, key, changes[key])
    if applied:
        record(db, actor, "update", target_type, target.id, lab_id, fields=applied)
    return applied


def list_entries(db: Session, actor: Actor, *, target_type: str | None = None, target_id: int | None = None,
                 user_id: int | None = None, limit: int, offset: int) -> Page[AuditLog]:
    """Entries newest first; lab managers see their lab's, admins every entry."""
    actor.require(Role.admin, Role.lab_manager)
    statement = narrowed(scoped(select(AuditLog), actor, AuditLog.lab_id),
                         {AuditLog.target_type: target_type, AuditLog.target_id: target_id, AuditLog.user_id: user_id})
    return paginate(db, statement.order_by(AuditLog.id.desc()), limit, offset)
