"""What every use-case shares: the actor, lab scoping, getting one record, filters, pagination, commits."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from sqlalchemy import ColumnElement, Select, func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from anatomocap.db.enums import Role
from anatomocap.services.errors import Conflict, NotFound, PermissionDenied

T = TypeVar("T")
S = TypeVar("S", bound=Select[Any])


@dataclass(frozen=True)
class Actor:
    """Who asks: a user's id, role and lab (``None`` only for admins without a lab)."""

    user_id: int
    role: Role
    lab_id: int | None

    @property
    def is_admin(self) -> bool:
        return self.role is Role.admin

    def require(self, *roles: Role) -> None:
        """Raise ``PermissionDenied`` unless the actor has one of ``roles``."""
        if self.role not in roles:
            required = [r.value for r in roles]
            raise PermissionDenied(
                f"this action needs the role {' or '.join(required)}; you are {self.role.value}",
                role=self.role.value, required=required,
            )


@dataclass(frozen=True)
class Page(Generic[T]):
    """One page of a list: ``items`` in order, ``total`` matching records, the window asked for."""

    items: Sequence[T]
    total: int
    limit: int
    offset: int


def scoped(statement: S, actor: Actor, lab_column: ColumnElement[Any]) -> S:
    """``statement`` restricted to the actor's lab (admins see every lab)."""
    if actor.is_admin:
        return statement
    return statement.where(lab_column == actor.lab_id)


def one_or_not_found(db: Session, statement: Select[tuple[T]], resource: str, record_id: int) -> T:
    """The record ``statement`` selects (one the actor may see: restricted with :func:`scoped`, and to
    ``record_id``), else ``NotFound(resource, record_id)``: another lab's record is not found, never
    forbidden."""
    record = db.scalar(statement)
    if record is None:
        raise NotFound(resource, record_id)
    return record


def narrowed(statement: S, equal: Mapping[Any, Any] | None = None, *,
             containing: Mapping[Any, str | None] | None = None) -> S:
    """``statement`` with the filters a request gives: ``column == value`` for each item of ``equal`` whose
    value is not None, :func:`contains` for each item of ``containing`` whose text is not empty."""
    for column, value in (equal or {}).items():
        if value is not None:
            statement = statement.where(column == value)
    for column, text in (containing or {}).items():
        if text:
            statement = statement.where(contains(column, text))
    return statement


def paginate(db: Session, statement: Select[tuple[T]], limit: int, offset: int) -> Page[T]:
    """Run ``statement`` (already ordered) for one window, with the total count of its rows: counted by a
    second query only where the window does not tell it (a full window, or an empty one past the start), so
    the first page of a short list, such as the review page's five latest jobs of a trial, is one query."""
    items = db.scalars(statement.limit(limit).offset(offset)).unique().all()
    if len(items) < limit and (items or offset == 0):
        return Page(items=items, total=offset + len(items), limit=limit, offset=offset)
    total = db.scalar(select(func.count()).select_from(statement.order_by(None).subquery())) or 0
    return Page(items=items, total=total, limit=limit, offset=offset)


def contains(column: ColumnElement[str], text: str) -> ColumnElement[bool]:
    """Case-insensitive substring match, with LIKE's wildcards in ``text`` taken literally."""
    escaped = text.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")
    return column.ilike(f"%{escaped}%", escape="\\")


@contextmanager
def conflict_on_integrity(db: Session, conflict_detail: str, **fields: Any) -> Iterator[None]:
    """Within the block, a uniqueness or integrity violation at flush or commit (also one caused by a
    concurrent request) rolls back and becomes ``Conflict(conflict_detail, **fields)``."""
    try:
        yield
    except IntegrityError as exc:
        db.rollback()
        raise Conflict(conflict_detail, **fields) from exc
