"""Users (admins: everyone; lab managers: their lab) and labs."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, status

from anatomocap.api.deps import AdminActor, CurrentActor, Db, ManagerActor, NewLocation, PageWindow, PasswordsDep
from anatomocap.api.problems import PROBLEM_RESPONSES
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt, Page, page_of
from anatomocap.api.schemas.users import LabCreate, LabOut, UserCreate, UserOut
from anatomocap.db.enums import Role
from anatomocap.services import labs, users

router = APIRouter(tags=["users"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)


@router.get("/users")
def list_users(actor: ManagerActor, db: Db, window: PageWindow, lab_id: DbInt | None = None,
               role: Role | None = None, active: bool | None = None,
               username: Annotated[str | None, Query(max_length=64, description="Substring.")] = None,
               ) -> Page[UserOut]:
    page = users.list_users(db, actor, lab_id=lab_id, role=role, active=active, username=username,
                            limit=window.limit, offset=window.offset)
    return page_of(UserOut, page)


@router.post("/users", status_code=status.HTTP_201_CREATED)
def create_user(body: UserCreate, actor: ManagerActor, location: NewLocation, db: Db,
                passwords: PasswordsDep) -> UserOut:
    """Admins create anyone; lab managers clinicians and lab managers of their own lab."""
    user = users.create_user(db, passwords, actor, username=body.username, password=body.password,
                             role=body.role, lab_id=body.lab_id)
    location.set("get_user", user_id=user.id)
    return UserOut.model_validate(user)


@router.get("/users/{user_id}")
def get_user(user_id: DbInt, actor: ManagerActor, db: Db) -> UserOut:
    return UserOut.model_validate(users.get_user(db, actor, user_id))


@router.post("/users/{user_id}/deactivate")
def deactivate_user(user_id: DbInt, actor: ManagerActor, db: Db) -> UserOut:
    """Deactivate an account; its tokens and browser sessions end at once."""
    return UserOut.model_validate(users.set_active(db, actor, user_id, False))


@router.post("/users/{user_id}/activate")
def activate_user(user_id: DbInt, actor: ManagerActor, db: Db) -> UserOut:
    return UserOut.model_validate(users.set_active(db, actor, user_id, True))


@router.get("/labs")
def list_labs(actor: CurrentActor, db: Db, window: PageWindow,
              name: Annotated[str | None, Query(max_length=120, description="Substring.")] = None,
              ) -> Page[LabOut]:
    """Every lab for admins; your own lab for everyone else."""
    return page_of(LabOut, labs.list_labs(db, actor, name=name, limit=window.limit, offset=window.offset))


@router.post("/labs", status_code=status.HTTP_201_CREATED)
def create_lab(body: LabCreate, actor: AdminActor, location: NewLocation, db: Db) -> LabOut:
    lab = labs.create_lab(db, actor, body.name)
    location.set("get_lab", lab_id=lab.id)
    return LabOut.model_validate(lab)


@router.get("/labs/{lab_id}")
def get_lab(lab_id: DbInt, actor: CurrentActor, db: Db) -> LabOut:
    return LabOut.model_validate(labs.get_lab(db, actor, lab_id))
