"""Camera rigs and their cameras (lab managers change them; every lab member reads them)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, status

from anatomocap.api.deps import CurrentActor, Db, ManagerActor, NewLocation, PageWindow
from anatomocap.api.problems import PROBLEM_RESPONSES
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt, Page, page_of
from anatomocap.api.schemas.rigs import RigCamerasIn, RigCreate, RigOut, RigUpdate
from anatomocap.services import rigs

router = APIRouter(prefix="/rigs", tags=["rigs"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)


@router.get("")
def list_rigs(actor: CurrentActor, db: Db, window: PageWindow,
              name: Annotated[str | None, Query(max_length=120, description="Substring.")] = None,
              lab_id: Annotated[DbInt | None, Query(description="Admins: one lab only.")] = None,
              ) -> Page[RigOut]:
    page = rigs.list_rigs(db, actor, name=name, lab_id=lab_id, limit=window.limit, offset=window.offset)
    return page_of(RigOut, page)


@router.post("", status_code=status.HTTP_201_CREATED)
def create_rig(body: RigCreate, actor: ManagerActor, location: NewLocation, db: Db) -> RigOut:
    rig = rigs.create_rig(db, actor, lab_id=body.lab_id, name=body.name, description=body.description,
                          camera_names=body.cameras)
    location.set("get_rig", rig_id=rig.id)
    return RigOut.model_validate(rig)


@router.get("/{rig_id}")
def get_rig(rig_id: DbInt, actor: CurrentActor, db: Db) -> RigOut:
    return RigOut.model_validate(rigs.get_rig(db, actor, rig_id))


@router.patch("/{rig_id}")
def update_rig(rig_id: DbInt, body: RigUpdate, actor: ManagerActor, db: Db) -> RigOut:
    return RigOut.model_validate(rigs.update_rig(db, actor, rig_id, name=body.name,
                                                 description=body.description))


@router.put("/{rig_id}/cameras")
def set_cameras(rig_id: DbInt, body: RigCamerasIn, actor: ManagerActor, db: Db) -> RigOut:
    """Replace the cameras, in order; only before the rig's first calibration (409 after)."""
    return RigOut.model_validate(rigs.set_cameras(db, actor, rig_id, body.cameras))


@router.delete("/{rig_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_rig(rig_id: DbInt, actor: ManagerActor, db: Db) -> None:
    """Delete a rig that has no calibrations (409 otherwise)."""
    rigs.delete_rig(db, actor, rig_id)
