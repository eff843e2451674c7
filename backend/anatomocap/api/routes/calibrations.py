"""Calibrations: upload (Pose2Sim/anipose TOML or Qualisys .qca.txt) as a draft, or compute one from a wand
recording (a job); review (the report, camera map and coverage), activate one per rig, retire."""

from __future__ import annotations

import re
from pathlib import PurePosixPath
from typing import Annotated

from fastapi import APIRouter, File, Form, Query, Request, Response, UploadFile, status
from fastapi.responses import FileResponse
from starlette.concurrency import run_in_threadpool

from anatomocap.api.bodies import ClientGone, binary_body, declared_length, media_type, stream_body
from anatomocap.api.deps import CurrentActor, CurrentSettings, Db, ManagerActor, NewLocation, PageWindow
from anatomocap.api.problems import PROBLEM_RESPONSES, ApiProblem
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt, Page, page_of
from anatomocap.api.schemas.jobs import JobOut
from anatomocap.api.schemas.rigs import CalibrationOut, CalibrationReportOut
from anatomocap.db.base import utcnow
from anatomocap.db.enums import CalibrationStatus
from anatomocap.services import calibration_coverage, calibration_jobs, calibrations
from anatomocap.services.storage import new_key

router = APIRouter(prefix="/calibrations", tags=["calibrations"], route_class=ApiRoute,
                   responses=PROBLEM_RESPONSES)
#: ``POST /rigs/{id}/calibrations/mocap`` (a calibration job of the rig).
rig_router = APIRouter(prefix="/rigs", tags=["calibrations"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)

#: Media types a calibration file part may be sent as (clients label TOML and Qualisys XML variously, or
#: not at all); the file's name picks the format.
CALIBRATION_MEDIA_TYPES = frozenset({"", "application/toml", "application/x-toml", "text/toml", "text/x-toml",
                                     "text/plain", "application/octet-stream", "application/xml", "text/xml"})
TOML_MEDIA_TYPE = "application/toml"
WAND_MEDIA_TYPES = frozenset({"application/octet-stream", "application/x-npz", "application/zip"})


def display_name(filename: str | None) -> str:
    """The client's file name reduced to a safe display name: no folders, no control characters."""
    name = PurePosixPath((filename or "").replace("\\", "/")).name
    name = re.sub(r"[\x00-\x1f\x7f]", "", name).strip()[:200]
    return name if name not in ("", ".", "..") else "calibration.toml"


@router.post("", status_code=status.HTTP_201_CREATED)
def upload_calibration(rig_id: Annotated[DbInt, Form()],
                       file: Annotated[UploadFile, File(description=(
                           "Pose2Sim/anipose calibration .toml, or a Qualisys export .qca.txt (by its name)."))],
                       actor: CurrentActor, location: NewLocation, db: Db,
                       settings: CurrentSettings) -> CalibrationOut:
    """Store a calibration of a rig as a draft: a Pose2Sim/anipose ``.toml`` or a Qualisys ``.qca.txt`` (told
    apart by the file's name). The file's cameras must be the rig's, matched as ``detect`` matches video names
    (case and punctuation ignored: ``cam_01`` is rig camera ``cam01``; each stored camera keeps the file's name
    as ``file_name`` where it differs); a rig without cameras takes them from the file. A corrupt file is a 422
    problem naming the fault; a retired rig a 409; nothing is stored."""
    media_type = (file.content_type or "").split(";")[0].strip().lower()
    if media_type not in CALIBRATION_MEDIA_TYPES:
        raise ApiProblem(415, "unsupported-media-type",
                         f"the calibration file is {media_type}, not TOML or Qualisys XML",
                         content_type=media_type, accepted=sorted(t for t in CALIBRATION_MEDIA_TYPES if t))
    data = file.file.read(settings.max_calibration_bytes + 1)
    if len(data) > settings.max_calibration_bytes:
        raise ApiProblem(413, "content-too-large",
                         f"a calibration file has at most {settings.max_calibration_bytes} bytes",
                         limit_bytes=settings.max_calibration_bytes)
    calibration = calibrations.create_from_file(db, actor, rig_id=rig_id, data=data,
                                                source=display_name(file.filename))
    location.set("get_calibration", calibration_id=calibration.id)
    return CalibrationOut.model_validate(calibration)


@router.get("")
def list_calibrations(actor: CurrentActor, db: Db, window: PageWindow, rig_id: DbInt | None = None,
                      status: CalibrationStatus | None = None) -> Page[CalibrationOut]:
    """Calibrations newest first."""
    page = calibrations.list_calibrations(db, actor, rig_id=rig_id, status=status, limit=window.limit,
                                          offset=window.offset)
    return page_of(CalibrationOut, page)


@router.get("/{calibration_id}")
def get_calibration(calibration_id: DbInt, actor: CurrentActor, db: Db) -> CalibrationOut:
    return CalibrationOut.model_validate(calibrations.get_calibration(db, actor, calibration_id))


@router.get("/{calibration_id}/toml", response_class=Response,
            responses={200: {"content": {TOML_MEDIA_TYPE: {}}, "description": "Pose2Sim/anipose TOML."}})
def download_calibration(calibration_id: DbInt, actor: CurrentActor, db: Db) -> Response:
    """The calibration as a Pose2Sim/anipose TOML file."""
    calibration = calibrations.get_calibration(db, actor, calibration_id)
    disposition = f'attachment; filename="calibration-{calibration.id}.toml"'
    return Response(calibrations.calibration_toml(calibration), media_type=TOML_MEDIA_TYPE,
                    headers={"Content-Disposition": disposition})


@router.post("/{calibration_id}/activate")
def activate_calibration(calibration_id: DbInt, actor: ManagerActor, db: Db) -> CalibrationOut:
    """Make it the rig's active calibration (new trials link it); the previous one is retired."""
    return CalibrationOut.model_validate(calibrations.activate(db, actor, calibration_id, utcnow()))


@router.post("/{calibration_id}/retire")
def retire_calibration(calibration_id: DbInt, actor: ManagerActor, db: Db) -> CalibrationOut:
    return CalibrationOut.model_validate(calibrations.retire(db, actor, calibration_id, utcnow()))


@router.delete("/{calibration_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_calibration(calibration_id: DbInt, request: Request, actor: ManagerActor, db: Db) -> None:
    """Delete a draft (409 for a calibration that has been active)."""
    calibrations.delete_draft(db, request.app.state.storage, actor, calibration_id)


@rig_router.post("/{rig_id}/calibrations/mocap", status_code=status.HTTP_202_ACCEPTED,
                 openapi_extra=binary_body("application/octet-stream"))
async def calibrate_rig_from_wand(
    rig_id: DbInt, request: Request, location: NewLocation, actor: ManagerActor, db: Db, settings: CurrentSettings,
    fit_fraction: Annotated[float | None, Query(gt=0, le=1, description=(
        "Fit on this leading share of the frames, hold out the rest for the 3D error."))] = None,
    interleave: Annotated[int | None, Query(ge=1, description=(
        "Alternate blocks of this many frames: fit, hold out, fit, ... (instead of fit_fraction)."))] = None,
    preset: Annotated[str, Query(max_length=64, description="Calibration preset: default, paper or plain.")]
        = "default",
) -> JobOut:
    """Mocap-assisted calibration of the rig from a wand recording (the body: a ``.npz`` with centroids_px
    (F, C, 2), mocap_marker_mm (M, 3), camera_ids (the rig's camera names), image_size_px, frame_period_s,
    trigger_to_exposure_start_s, exposure_s, mocap_rate_hz). 202 with the job (``GET /jobs/{id}``); once it
    has succeeded, its ``calibration_id`` is a draft calibration (method ``mocap``, mocap frame, metres) with
    its report. A corrupt file, or cameras that are not the rig's, is a 422 problem; nothing is stored."""
    media_type(request, WAND_MEDIA_TYPES, "a wand recording")
    limit = settings.max_wand_bytes
    declared_length(request, limit, "the wand recording")
    options = calibration_jobs.MocapOptions(fit_fraction=fit_fraction, interleave=interleave, preset=preset)
    await run_in_threadpool(calibration_jobs.check_request, db, actor, rig_id, options)
    db.close()  # hold no transaction while the body streams
    storage = request.app.state.storage
    with storage.create(new_key(f"rigs/{rig_id}/wand", ".npz")) as pending:
        try:
            size = await stream_body(request, pending.write, limit, "the wand recording")
        except ClientGone:
            return Response(status_code=status.HTTP_400_BAD_REQUEST)  # nothing stored; for the access log
        if size == 0:
            raise ApiProblem(422, "empty-body", "the wand recording is empty")
        job, dispatch = await run_in_threadpool(calibration_jobs.create_job, db, storage, actor, rig_id,
                                                pending, options, utcnow(),
                                                max_unpacked_bytes=settings.max_unpacked_bytes)
    request.app.state.dispatcher.send(dispatch)
    location.set("get_job", job_id=job.id)
    return JobOut.of(job)


@router.get("/{calibration_id}/report")
def get_calibration_report(calibration_id: DbInt, request: Request, actor: CurrentActor,
                           db: Db) -> CalibrationReportOut:
    """The calibration's quality figures: per camera reprojection RMS and inliers, the held-out 3D wand
    error (mean, median, p95, mm), the coverage of the capture volume and of each image (``quality.cameras[]
    .image_coverage``: share of covered cells, the grid, ``low``; warnings in ``quality.notes``); the
    addresses of the camera map (every calibration) and of the coverage picture; where that coverage comes
    from (``coverage_source``: the calibration's own points, or for an imported file a trial's detections
    made with it, or none) and a sentence saying so (``coverage_note``)."""
    calibration = calibrations.get_calibration(db, actor, calibration_id)
    coverage = calibration_coverage.calibration_coverage(db, request.app.state.storage, calibration)
    camera_map = str(request.url_for("get_calibration_camera_map", calibration_id=calibration.id))
    coverage_url = (str(request.url_for("get_calibration_coverage", calibration_id=calibration.id))
                    if coverage.cameras else None)
    return CalibrationReportOut(calibration_id=calibration.id, method=calibration.method,
                                status=calibration.status, quality=calibration.quality,
                                camera_map_url=camera_map, coverage_url=coverage_url,
                                coverage_source=coverage.source, coverage_trial_id=coverage.trial_id,
                                coverage_note=coverage.note,
                                image_coverage=[{"camera": c.camera, **c.to_dict()} for c in coverage.cameras])


@router.get("/{calibration_id}/report/camera-map.png", response_class=FileResponse,
            responses={200: {"content": {"image/png": {}}, "description": "The cameras seen from above."}})
def get_calibration_camera_map(calibration_id: DbInt, request: Request, actor: CurrentActor,
                               db: Db) -> Response:
    """The cameras and the wand samples seen from above (world x–y), as PNG; for a calibration without a
    stored map (an imported file) the cameras alone, drawn from its extrinsics."""
    calibration = calibrations.get_calibration(db, actor, calibration_id)
    if not calibration.camera_map_path:
        return Response(calibrations.camera_map_png(calibration),
                        media_type=calibration_jobs.CAMERA_MAP_MEDIA_TYPE)
    path = request.app.state.storage.local_path(calibration.camera_map_path)
    return FileResponse(path, media_type=calibration_jobs.CAMERA_MAP_MEDIA_TYPE,
                        filename=f"calibration-{calibration.id}-camera-map.png")


@router.get("/{calibration_id}/report/coverage.png", response_class=Response,
            responses={200: {"content": {"image/png": {}},
                             "description": "Each camera's image cells that held calibration points."}})
def get_calibration_coverage(calibration_id: DbInt, request: Request, actor: CurrentActor, db: Db) -> Response:
    """Each camera's image, the covered cells shaded (the calibration's points, or for an imported file the
    detections of a trial made with it: ``coverage_source`` of the report), the covered share in each title
    (in red below 50 %). 404 when neither is known."""
    return Response(calibration_coverage.coverage_png(db, request.app.state.storage, actor, calibration_id),
                    media_type=calibration_jobs.CAMERA_MAP_MEDIA_TYPE)
