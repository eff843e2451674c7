"""Subjects of a lab."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, status

from anatomocap.api.deps import CurrentActor, Db, NewLocation, PageWindow
from anatomocap.api.problems import PROBLEM_RESPONSES
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt, Page, page_of
from anatomocap.api.schemas.subjects import SubjectCreate, SubjectOut, SubjectUpdate
from anatomocap.services import subjects

router = APIRouter(prefix="/subjects", tags=["subjects"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)


@router.get("")
def list_subjects(actor: CurrentActor, db: Db, window: PageWindow,
                  code: Annotated[str | None, Query(max_length=64, description="Substring.")] = None,
                  lab_id: Annotated[DbInt | None, Query(description="Admins: one lab only.")] = None,
                  ) -> Page[SubjectOut]:
    """Subjects ordered by code."""
    page = subjects.list_subjects(db, actor, code=code, lab_id=lab_id, limit=window.limit,
                                  offset=window.offset)
    return page_of(SubjectOut, page)


@router.post("", status_code=status.HTTP_201_CREATED)
def create_subject(body: SubjectCreate, actor: CurrentActor, location: NewLocation, db: Db) -> SubjectOut:
    subject = subjects.create_subject(db, actor, **body.model_dump())
    location.set("get_subject", subject_id=subject.id)
    return SubjectOut.model_validate(subject)


@router.get("/{subject_id}")
def get_subject(subject_id: DbInt, actor: CurrentActor, db: Db) -> SubjectOut:
    return SubjectOut.model_validate(subjects.get_subject(db, actor, subject_id))


@router.patch("/{subject_id}")
def update_subject(subject_id: DbInt, body: SubjectUpdate, actor: CurrentActor, db: Db) -> SubjectOut:
    return SubjectOut.model_validate(subjects.update_subject(db, actor, subject_id, body.changes()))


@router.delete("/{subject_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_subject(subject_id: DbInt, actor: CurrentActor, db: Db) -> None:
    """Delete a subject that has no sessions (409 otherwise)."""
    subjects.delete_subject(db, actor, subject_id)
