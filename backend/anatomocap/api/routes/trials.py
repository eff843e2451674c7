"""Trials of a session."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, status
from sqlalchemy.orm import Session

from anatomocap.api.deps import CurrentActor, Db, NewLocation, PageWindow
from anatomocap.api.problems import PROBLEM_RESPONSES
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt, Page
from anatomocap.api.schemas.trials import TrialCreate, TrialFailureOut, TrialOut, TrialUpdate
from anatomocap.db.enums import TrialKind, TrialStatus
from anatomocap.db.models import Trial
from anatomocap.services import jobs, trials

router = APIRouter(prefix="/trials", tags=["trials"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)


def _out(db: Session, items: list[Trial]) -> list[TrialOut]:
    """The trials as answered, each with its latest failure (one query for all)."""
    failures = jobs.latest_failure_of(db, [trial.id for trial in items])
    return [TrialOut.model_validate(trial).model_copy(update={"latest_failure": (
        TrialFailureOut.model_validate(failures[trial.id]) if trial.id in failures else None)})
        for trial in items]


@router.get("")
def list_trials(actor: CurrentActor, db: Db, window: PageWindow, session_id: DbInt | None = None,
                subject_id: DbInt | None = None, status: TrialStatus | None = None,
                kind: TrialKind | None = None,
                name: Annotated[str | None, Query(max_length=120, description="Substring.")] = None,
                ) -> Page[TrialOut]:
    """Trials newest first."""
    page = trials.list_trials(db, actor, session_id=session_id, subject_id=subject_id, status=status,
                              kind=kind, name=name, limit=window.limit, offset=window.offset)
    return Page[TrialOut](items=_out(db, page.items), total=page.total, limit=page.limit, offset=page.offset)


@router.post("", status_code=status.HTTP_201_CREATED)
def create_trial(body: TrialCreate, actor: CurrentActor, location: NewLocation, db: Db) -> TrialOut:
    """A trial on a rig; it links the rig's active calibration now (409 if the rig has none)."""
    trial = trials.create_trial(db, actor, **body.model_dump())
    location.set("get_trial", trial_id=trial.id)
    return _out(db, [trial])[0]


@router.get("/{trial_id}")
def get_trial(trial_id: DbInt, actor: CurrentActor, db: Db) -> TrialOut:
    return _out(db, [trials.get_trial(db, actor, trial_id, with_calibration=False)])[0]


@router.patch("/{trial_id}")
def update_trial(trial_id: DbInt, body: TrialUpdate, actor: CurrentActor, db: Db) -> TrialOut:
    return _out(db, [trials.update_trial(db, actor, trial_id, body.changes())])[0]


@router.delete("/{trial_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_trial(trial_id: DbInt, actor: CurrentActor, db: Db) -> None:
    """Delete a trial with no videos, uploads, results or jobs (409 otherwise)."""
    trials.delete_trial(db, actor, trial_id)
