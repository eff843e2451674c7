"""Camera rigs and their cameras (lab managers change them; every lab member reads them)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, status

from anatomocap.api.deps import CurrentActor, Db, ManagerActor, NewLocation, PageWindow
from anatomocap.api.problems import PROBLEM_RESPONSES
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt, Page, page_of
from anatomocap.api.schemas.rigs import RigCamerasIn, RigCreate, RigOut, RigUpdate
from anatomocap.db.base import utcnow
from anatomocap.services import rigs

router = APIRouter(prefix="/rigs", tags=["rigs"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)


@router.get("")
def list_rigs(actor: CurrentActor, db: Db, window: PageWindow,
              name: Annotated[str | None, Query(max_length=120, description="Substring.")] = None,
              lab_id: Annotated[DbInt | None, Query(description="Admins: one lab only.")] = None,
              include_retired: Annotated[bool, Query(description=(
                  "Retired rigs too (the default lists the rigs a new trial may be recorded on)."))] = False,
              ) -> Page[RigOut]:
    page = rigs.list_rigs(db, actor, name=name, lab_id=lab_id, include_retired=include_retired,
                          limit=window.limit, offset=window.offset)
    return page_of(RigOut, page)


@router.post("", status_code=status.HTTP_201_CREATED)
def create_rig(body: RigCreate, actor: ManagerActor, location: NewLocation, db: Db) -> RigOut:
    rig = rigs.create_rig(db, actor, lab_id=body.lab_id, name=body.name, description=body.description,
                          camera_names=body.cameras, hardware_synchronised=body.hardware_synchronised)
    location.set("get_rig", rig_id=rig.id)
    return RigOut.model_validate(rig)


@router.get("/{rig_id}")
def get_rig(rig_id: DbInt, actor: CurrentActor, db: Db) -> RigOut:
    return RigOut.model_validate(rigs.get_rig(db, actor, rig_id))


@router.patch("/{rig_id}")
def update_rig(rig_id: DbInt, body: RigUpdate, actor: ManagerActor, db: Db) -> RigOut:
    return RigOut.model_validate(rigs.update_rig(db, actor, rig_id, name=body.name, description=body.description,
                                                 hardware_synchronised=body.hardware_synchronised))


@router.put("/{rig_id}/cameras")
def set_cameras(rig_id: DbInt, body: RigCamerasIn, actor: ManagerActor, db: Db) -> RigOut:
    """Replace the cameras, in order; only before the rig's first calibration (409 after)."""
    return RigOut.model_validate(rigs.set_cameras(db, actor, rig_id, body.cameras))


@router.post("/{rig_id}/retire")
def retire_rig(rig_id: DbInt, actor: ManagerActor, db: Db) -> RigOut:
    """Retire the rig: kept, with its calibrations, for the trials recorded on it; no new trial or calibration
    takes it and the default rig list leaves it out."""
    return RigOut.model_validate(rigs.set_retired(db, actor, rig_id, True, utcnow()))


@router.post("/{rig_id}/restore")
def restore_rig(rig_id: DbInt, actor: ManagerActor, db: Db) -> RigOut:
    """Bring a retired rig back into use."""
    return RigOut.model_validate(rigs.set_retired(db, actor, rig_id, False, utcnow()))


@router.delete("/{rig_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_rig(rig_id: DbInt, actor: ManagerActor, db: Db) -> None:
    """Delete a rig that nothing refers to (409 ``in-use`` naming its calibrations, trials and capture agents
    otherwise: retire it instead)."""
    rigs.delete_rig(db, actor, rig_id)
