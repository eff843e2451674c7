"""The 3D views' state in the database (``ViewerState``): written by the review page through any API process,
followed by the viewer process, which writes the selections made by clicking in 3D back.

Every write is one ``INSERT … ON CONFLICT DO UPDATE`` (PostgreSQL and SQLite alike), so that API processes
and the viewer writing the same row at once neither lose a count nor fail on a row the other just created.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from datetime import datetime
from typing import Any

from sqlalchemy import case, select, tuple_, update
from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.orm import Session

from anatomocap.db.models import ViewerState
from anatomocap.services import trials
from anatomocap.services.common import Actor

_COLUMNS = ViewerState.__table__.c
_INSERTS = {"postgresql": postgresql.insert, "sqlite": sqlite.insert}

#: (user id, trial id): whose view of which trial.
ViewKey = tuple[int, int]


def _upsert(db: Session, key: ViewKey, inserted: dict[str, Any], updated: dict[str, Any]) -> ViewerState:
    """Insert the row of ``key`` with ``inserted`` (other columns at their defaults) or update it with
    ``updated`` (column expressions see the stored row); the row as stored, committed."""
    insert = _INSERTS[db.get_bind().dialect.name]
    user_id, trial_id = key
    db.execute(insert(ViewerState).values(user_id=user_id, trial_id=trial_id, **inserted)
               .on_conflict_do_update(index_elements=["user_id", "trial_id"], set_=updated))
    state = db.get(ViewerState, key, populate_existing=True)
    db.commit()
    return state


def write_view(db: Session, actor: Actor, trial_id: int, *, frame: int, selected: Sequence[str],
               show_ground_truth: bool, now: datetime) -> ViewerState:
    """What the review page shows: the actor's 3D views of the trial follow (``version`` counts up).

    Raises:
        NotFound: the trial does not exist or is another lab's.
    """
    trials.get_trial(db, actor, trial_id)
    values = {"frame": frame, "selected": list(selected), "show_ground_truth": show_ground_truth,
              "updated_at": now}
    return _upsert(db, (actor.user_id, trial_id), {**values, "version": 1},
                   {**values, "version": _COLUMNS.version + 1})


def read_view(db: Session, actor: Actor, trial_id: int) -> ViewerState | None:
    """The actor's view of the trial, None before the page or the viewer wrote one.

    Raises:
        NotFound: the trial does not exist or is another lab's.
    """
    trials.get_trial(db, actor, trial_id)
    return db.get(ViewerState, (actor.user_id, trial_id))


def open_view(db: Session, key: ViewKey, now: datetime) -> ViewerState:
    """The viewer opened a 3D view (its client already authorised): one more in ``viewers``."""
    return _upsert(db, key, {"viewers": 1, "updated_at": now}, {"viewers": _COLUMNS.viewers + 1, "updated_at": now})


def close_view(db: Session, key: ViewKey, now: datetime) -> None:
    """The viewer's client of ``key`` went away: one fewer in ``viewers`` (never below 0)."""
    db.execute(update(ViewerState).where(_COLUMNS.user_id == key[0], _COLUMNS.trial_id == key[1])
               .values(viewers=case((_COLUMNS.viewers > 0, _COLUMNS.viewers - 1), else_=0), updated_at=now))
    db.commit()


def record_pick(db: Session, key: ViewKey, selected: Sequence[str], now: datetime) -> ViewerState:
    """A click in the 3D view made ``selected`` the selection: stored, ``picks`` and ``version`` count up
    (the page adopts it; the user's other views of the trial follow)."""
    values = {"selected": list(selected), "updated_at": now}
    return _upsert(db, key, {**values, "picks": 1, "version": 1},
                   {**values, "picks": _COLUMNS.picks + 1, "version": _COLUMNS.version + 1})


def views(db: Session, keys: Collection[ViewKey]) -> dict[ViewKey, ViewerState]:
    """The stored views of ``keys`` (those written so far), by key: one query, for the viewer's polling."""
    if not keys:
        return {}
    rows = db.scalars(select(ViewerState).where(tuple_(ViewerState.user_id, ViewerState.trial_id)
                                                .in_(list(keys)))).all()
    return {(row.user_id, row.trial_id): row for row in rows}


def reset_viewers(db: Session) -> None:
    """No 3D view is open (the viewer starts): every ``viewers`` count to 0; the rest stays stored."""
    db.execute(update(ViewerState).where(_COLUMNS.viewers != 0).values(viewers=0))
    db.commit()
