"""Detector models: register a Keypoint R-CNN checkpoint by upload, list, read, enable and disable (lab
managers and admins change them; every lab member reads its lab's and the bundled ones). Processing a trial
with ``detector=model:<id>`` uses one."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request, Response, status
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from anatomocap.api.bodies import ClientGone, binary_body, declared_length, media_type, stream_body
from anatomocap.api.deps import CurrentActor, CurrentSettings, Db, ManagerActor, NewLocation, PageWindow
from anatomocap.api.problems import NEEDS_EXTRA_RESPONSES, PROBLEM_RESPONSES, ApiProblem
from anatomocap.api.routes.calibrations import display_name
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt, Page, page_of
from anatomocap.api.schemas.detector_models import DetectorModelOut
from anatomocap.core.extras import require_torch
from anatomocap.db.models import DetectorModel
from anatomocap.services import detector_models
from anatomocap.services.common import Actor
from anatomocap.services.storage import new_key

router = APIRouter(prefix="/detector-models", tags=["detector-models"], route_class=ApiRoute,
                   responses=PROBLEM_RESPONSES)

CHECKPOINT_MEDIA_TYPES = frozenset({"application/octet-stream"})


async def receive_checkpoint(request: Request, db: Session, actor: Actor, *, name: str, lab_id: int | None,
                             limit: int, display: str, kind: str = detector_models.KIND) -> DetectorModel | None:
    """Stream a checkpoint body (at most ``limit`` bytes) into storage and register it as a model of ``kind``
    (``services.detector_models.register_pending``: validated first, nothing stored otherwise); None when the
    client went away mid-body (nothing stored). An installation without the checkpoint readers (the ``torch``
    extra) refuses before the body is read."""
    require_torch(f"registering a {detector_models.LABELS[kind]}")
    media_type(request, CHECKPOINT_MEDIA_TYPES, "a checkpoint")
    declared_length(request, limit, "the checkpoint")
    await run_in_threadpool(detector_models.check_registration, db, actor, name, lab_id)
    db.close()  # hold no transaction while the body streams
    storage = request.app.state.storage
    with storage.create(new_key(detector_models.KEY_PREFIX, ".pt")) as pending:
        try:
            size = await stream_body(request, pending.write, limit, "the checkpoint")
        except ClientGone:
            return None
        if size == 0:
            raise ApiProblem(422, "empty-body", "the checkpoint is empty")
        return await run_in_threadpool(detector_models.register_pending, db, storage, actor, pending, name=name,
                                       lab_id=lab_id, display_name=display_name(display), kind=kind,
                                       max_unpacked_bytes=limit)


@router.post("", status_code=status.HTTP_201_CREATED, openapi_extra=binary_body("application/octet-stream"),
             responses=NEEDS_EXTRA_RESPONSES)
async def register_detector_model(
    request: Request, location: NewLocation, actor: ManagerActor, db: Db, settings: CurrentSettings,
    name: Annotated[str, Query(min_length=1, max_length=120, description="Unique within the lab.")],
    lab_id: Annotated[DbInt | None, Query(description="Admins: the lab; none registers a bundled model.")] = None,
    filename: Annotated[str | None, Query(max_length=200, description="The file's name, for the audit log.")]
        = None,
) -> DetectorModelOut:
    """Register a Keypoint R-CNN checkpoint (the body, ``application/octet-stream``: a file written by
    ``anatomocap train``) after validating it: the project's format, the 67 keypoints, weights that fit the
    model. Anything else is a 422 ``invalid-checkpoint`` problem and nothing is stored; an installation without
    the ``torch`` extra answers 501 ``extra-not-installed``."""
    model = await receive_checkpoint(request, db, actor, name=name, lab_id=lab_id,
                                     limit=settings.max_checkpoint_bytes, display=filename or "checkpoint.pt")
    if model is None:
        return Response(status_code=status.HTTP_400_BAD_REQUEST)  # nothing stored; for the access log
    location.set("get_detector_model", model_id=model.id)
    return DetectorModelOut.model_validate(model)


@router.get("")
def list_detector_models(actor: CurrentActor, db: Db, window: PageWindow,
                         enabled: bool | None = None) -> Page[DetectorModelOut]:
    """The lab's models and the bundled ones, newest first."""
    page = detector_models.list_models(db, actor, enabled=enabled, limit=window.limit, offset=window.offset)
    return page_of(DetectorModelOut, page)


@router.get("/{model_id}")
def get_detector_model(model_id: DbInt, actor: CurrentActor, db: Db) -> DetectorModelOut:
    return DetectorModelOut.model_validate(detector_models.get_model(db, actor, model_id))


@router.post("/{model_id}/enable")
def enable_detector_model(model_id: DbInt, actor: ManagerActor, db: Db) -> DetectorModelOut:
    return DetectorModelOut.model_validate(detector_models.set_enabled(db, actor, model_id, True))


@router.post("/{model_id}/disable")
def disable_detector_model(model_id: DbInt, actor: ManagerActor, db: Db) -> DetectorModelOut:
    """New jobs cannot choose it; queued jobs pinned to it fail with ``inputs-changed``."""
    return DetectorModelOut.model_validate(detector_models.set_enabled(db, actor, model_id, False))
