"""Lab augmenter models: register a checkpoint of ``anatomocap augmenter train`` by upload, list, read, enable,
disable, make the lab's default (lab managers and admins change them; every lab member reads its lab's).
Processing a trial with ``augmenter=model:<id>`` (or ``default``) uses one; they live beside the detector
models (same table, kind ``lab-augmenter``)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request, Response, status

from anatomocap.api.bodies import binary_body
from anatomocap.api.deps import CurrentActor, Db, ManagerActor, NewLocation, PageWindow
from anatomocap.api.problems import NEEDS_EXTRA_RESPONSES, PROBLEM_RESPONSES
from anatomocap.api.routes.detector_models import receive_checkpoint
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt, Page, page_of
from anatomocap.api.schemas.detector_models import DetectorModelOut
from anatomocap.services import detector_models
from anatomocap.services.detector_models import AUGMENTER_KIND

router = APIRouter(prefix="/augmenter-models", tags=["augmenter-models"], route_class=ApiRoute,
                   responses=PROBLEM_RESPONSES)

#: Largest augmenter checkpoint accepted (the default network is under 1 MB).
MAX_AUGMENTER_BYTES = 64 << 20


@router.post("", status_code=status.HTTP_201_CREATED, openapi_extra=binary_body("application/octet-stream"),
             responses=NEEDS_EXTRA_RESPONSES)
async def register_augmenter_model(
    request: Request, location: NewLocation, actor: ManagerActor, db: Db,
    name: Annotated[str, Query(min_length=1, max_length=120, description="Unique within the lab.")],
    lab_id: Annotated[DbInt | None, Query(description="Admins: the lab; none registers a bundled model.")] = None,
    filename: Annotated[str | None, Query(max_length=200, description="The file's name, for the audit log.")]
        = None,
) -> DetectorModelOut:
    """Register a lab augmenter checkpoint (the body: a file written by ``anatomocap augmenter train``) after
    validating it; a detector checkpoint or any other file is a 422 ``invalid-checkpoint`` problem naming what
    it is, and nothing is stored; an installation without the ``torch`` extra answers 501
    ``extra-not-installed``."""
    model = await receive_checkpoint(request, db, actor, name=name, lab_id=lab_id, limit=MAX_AUGMENTER_BYTES,
                                     display=filename or "augmenter.pt", kind=AUGMENTER_KIND)
    if model is None:
        return Response(status_code=status.HTTP_400_BAD_REQUEST)  # nothing stored; for the access log
    location.set("get_augmenter_model", model_id=model.id)
    return DetectorModelOut.model_validate(model)


@router.get("")
def list_augmenter_models(actor: CurrentActor, db: Db, window: PageWindow,
                          enabled: bool | None = None) -> Page[DetectorModelOut]:
    """The lab's augmenter models and the bundled ones, newest first."""
    page = detector_models.list_models(db, actor, enabled=enabled, limit=window.limit, offset=window.offset,
                                       kind=AUGMENTER_KIND)
    return page_of(DetectorModelOut, page)


@router.get("/{model_id}")
def get_augmenter_model(model_id: DbInt, actor: CurrentActor, db: Db) -> DetectorModelOut:
    return DetectorModelOut.model_validate(detector_models.get_model(db, actor, model_id, AUGMENTER_KIND))


@router.post("/{model_id}/enable")
def enable_augmenter_model(model_id: DbInt, actor: ManagerActor, db: Db) -> DetectorModelOut:
    return DetectorModelOut.model_validate(detector_models.set_enabled(db, actor, model_id, True, AUGMENTER_KIND))


@router.post("/{model_id}/disable")
def disable_augmenter_model(model_id: DbInt, actor: ManagerActor, db: Db) -> DetectorModelOut:
    """New jobs cannot choose it and it stops being the lab's default; queued jobs pinned to it fail with
    ``inputs-changed``."""
    return DetectorModelOut.model_validate(detector_models.set_enabled(db, actor, model_id, False, AUGMENTER_KIND))


@router.post("/{model_id}/default")
def make_default_augmenter_model(model_id: DbInt, actor: ManagerActor, db: Db) -> DetectorModelOut:
    """The lab's default augmenter: jobs with ``augmenter: default`` (the default) use it instead of OpenCap's."""
    return DetectorModelOut.model_validate(detector_models.set_default_augmenter(db, actor, model_id))
