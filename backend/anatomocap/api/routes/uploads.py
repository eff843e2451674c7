"""A trial's inputs: videos (whole, or resumable in chunks), 2D detections (.npz) and ground truth.

Bodies are the raw files (no multipart), streamed to storage in constant memory; the size limits hold while
streaming (413, nothing stored); the wrong media type is a 415; a file the pipeline cannot read is a 422
problem naming the fault, and nothing is stored. Resumable video upload (for large files)::

    POST  /trials/{id}/videos/{camera}/uploads  {"size_bytes": N, "sha256": …}  → 201 {id, offset: 0}
    PATCH …/uploads/{upload_id}  Content-Range: bytes a-b/N, the bytes          → {offset: b + 1}
    HEAD  …/uploads/{upload_id}                                                 → Upload-Offset
    POST  …/uploads/{upload_id}/complete  {"sha256": …}                         → the video

A chunk is committed whole or not at all: a client that disconnects mid-chunk resumes from the offset that
HEAD reports, having lost only that chunk.
"""

from __future__ import annotations

import re
from typing import Annotated

from fastapi import APIRouter, Query, Request, Response, status
from starlette.concurrency import run_in_threadpool

from anatomocap.api.bodies import (
    ClientGone,
    binary_body,
    declared_length,
    media_type,
    stream_body,
    too_large,
)
from anatomocap.api.deps import CurrentActor, CurrentSettings, Db, NewLocation
from anatomocap.api.problems import PROBLEM_RESPONSES, ApiProblem
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt
from anatomocap.api.schemas.uploads import (
    InputOut,
    TrialInputsOut,
    UploadComplete,
    UploadCreate,
    UploadOut,
    VideoOut,
)
from anatomocap.db.base import utcnow
from anatomocap.db.models import Upload, Video
from anatomocap.services import resumable_uploads, uploads
from anatomocap.services.storage import PartBusy, new_key

router = APIRouter(prefix="/trials", tags=["trial inputs"], route_class=ApiRoute,
                   responses={**PROBLEM_RESPONSES, 413: {"description": "Content too large"},
                              415: {"description": "Unsupported media type"}})

DETECTIONS_MEDIA_TYPES = frozenset({"application/octet-stream", "application/x-npz", "application/zip"})
GROUND_TRUTH_MEDIA_TYPES = frozenset({"application/octet-stream", "text/plain", "text/tab-separated-values",
                                      "application/x-c3d"})
VIDEO_MEDIA_TYPES = frozenset({"video/*", "application/octet-stream"})
CHUNK_MEDIA_TYPES = frozenset({"application/octet-stream", "application/offset+octet-stream"})
_CONTENT_RANGE = re.compile(r"^bytes (\d+)-(\d+)/(\d+|\*)$")
_FILENAME_SUFFIX = re.compile(r'filename="?[^"]*\.([A-Za-z0-9]+)"?\s*$')
_NO_STORE = {"Cache-Control": "no-store"}


def _disconnected() -> Response:
    # The client is gone: nothing was stored; the status is for the access log only.
    return Response(status_code=status.HTTP_400_BAD_REQUEST)


def _video_out(camera: str, video: Video) -> VideoOut:
    return VideoOut(camera=camera, checksum=video.checksum, size_bytes=video.size_bytes,
                    content_type=video.content_type, created_at=video.created_at)


def _upload_out(camera: str, upload: Upload) -> UploadOut:
    return UploadOut(id=upload.id, camera=camera, status=upload.status, size_bytes=upload.size_bytes,
                     offset=upload.received_bytes, content_type=upload.content_type,
                     expires_at=upload.expires_at, created_at=upload.created_at)


async def _receive(request: Request, pending, limit: int, what: str) -> int:
    """Stream the body into ``pending``; refuse an empty body."""
    size = await stream_body(request, pending.write, limit, what)
    if size == 0:
        raise ApiProblem(422, "empty-body", f"{what} is empty")
    return size


@router.get("/{trial_id}/inputs")
def get_inputs(trial_id: DbInt, actor: CurrentActor, db: Db) -> TrialInputsOut:
    """What has been uploaded for the trial: detections, ground truth, videos, open resumable uploads."""
    found = uploads.trial_inputs(db, actor, trial_id)
    return TrialInputsOut(
        trial_id=trial_id,
        detections=InputOut.model_validate(found["detections"]) if found["detections"] else None,
        ground_truth=InputOut.model_validate(found["ground_truth"]) if found["ground_truth"] else None,
        videos=[_video_out(camera, video) for camera, video in found["videos"]],
        uploads=[_upload_out(camera, upload) for camera, upload in found["uploads"]],
        missing_cameras=found["missing_cameras"],
    )


@router.put("/{trial_id}/detections", openapi_extra=binary_body("application/octet-stream"))
async def put_detections(trial_id: DbInt, request: Request, actor: CurrentActor, db: Db,
                         settings: CurrentSettings) -> InputOut:
    """The trial's 2D detections (``.npz``: keypoints (C, F, K, 3), camera_names matching the calibration,
    keypoint_names, frame_rate). Replaces earlier detections and removes the results derived from them."""
    content_type = media_type(request, DETECTIONS_MEDIA_TYPES, "a detections file")
    limit = settings.max_detections_bytes
    declared_length(request, limit, "the detections file")
    await run_in_threadpool(uploads.accepting_trial, db, actor, trial_id)
    db.close()  # hold no transaction while the body streams
    storage = request.app.state.storage
    with storage.create(new_key(f"trials/{trial_id}/inputs", ".npz")) as pending:
        try:
            await _receive(request, pending, limit, "the detections file")
        except ClientGone:
            return _disconnected()
        artifact = await run_in_threadpool(uploads.store_detections, db, storage, actor, trial_id, pending,
                                           content_type, max_unpacked_bytes=settings.max_unpacked_bytes)
    return InputOut.model_validate(artifact)


def _ground_truth_format(request: Request, fmt: str | None) -> str:
    if fmt is not None:
        return fmt.lower()
    if request.headers.get("content-type", "").startswith("text/tab-separated-values"):
        return "tsv"
    match = _FILENAME_SUFFIX.search(request.headers.get("content-disposition", ""))
    if match:
        return match.group(1).lower()
    raise ApiProblem(422, "format-required", "name the ground-truth format: ?format=c3d, trc or tsv",
                     formats=list(uploads.GROUND_TRUTH_FORMATS))


@router.put("/{trial_id}/ground-truth", openapi_extra=binary_body("application/octet-stream"))
async def put_ground_truth(
    trial_id: DbInt, request: Request, actor: CurrentActor, db: Db, settings: CurrentSettings,
    format: Annotated[str | None, Query(description="c3d, trc or tsv (Qualisys); else from the "
                                                    "Content-Disposition file name's suffix")] = None,
    marker_set: Annotated[str, Query(max_length=64, description="Name map to RRIS40 labels (auto, rris, "
                                                                "plug-in-gait, ...).")] = "auto",
    strict: Annotated[bool, Query(description="Refuse labels that do not map (default: dropped).")] = False,
) -> InputOut:
    """The trial's marker-based recording, for the error report. Its labels are mapped to RRIS40 (unknown
    markers only: 422 ``unknown-markers``). Replaces earlier ground truth and the report derived from it."""
    content_type = media_type(request, GROUND_TRUTH_MEDIA_TYPES, "a ground-truth file")
    fmt = _ground_truth_format(request, format)
    key = uploads.ground_truth_key(trial_id, fmt)
    limit = settings.max_ground_truth_bytes
    declared_length(request, limit, "the ground-truth file")
    await run_in_threadpool(uploads.accepting_trial, db, actor, trial_id)
    db.close()
    storage = request.app.state.storage
    with storage.create(key) as pending:
        try:
            await _receive(request, pending, limit, "the ground-truth file")
        except ClientGone:
            return _disconnected()
        artifact = await run_in_threadpool(uploads.store_ground_truth, db, storage, actor, trial_id, pending,
                                           content_type, fmt=fmt, marker_set=marker_set, strict=strict)
    return InputOut.model_validate(artifact)


@router.put("/{trial_id}/videos/{camera}", openapi_extra=binary_body("video/*"))
async def put_video(trial_id: DbInt, camera: str, request: Request, actor: CurrentActor, db: Db,
                    settings: CurrentSettings) -> VideoOut:
    """The whole video of one camera of the trial's calibration (replacing any). For large files use the
    resumable upload (``POST …/uploads``)."""
    content_type = media_type(request, VIDEO_MEDIA_TYPES, "a video")
    limit = settings.max_video_bytes
    declared_length(request, limit, "the video")

    def check():
        trial = uploads.accepting_trial(db, actor, trial_id)
        return trial, uploads.trial_camera(db, trial, camera)

    trial, camera_row = await run_in_threadpool(check)
    db.close()
    storage = request.app.state.storage
    with storage.create(uploads.video_key(trial, camera_row, content_type)) as pending:
        try:
            await _receive(request, pending, limit, "the video")
        except ClientGone:
            return _disconnected()
        video = await run_in_threadpool(uploads.store_video, db, storage, actor, trial, camera_row, pending,
                                        content_type)
    return _video_out(camera_row.name, video)


@router.post("/{trial_id}/videos/{camera}/uploads", status_code=status.HTTP_201_CREATED)
def open_upload(trial_id: DbInt, camera: str, body: UploadCreate, location: NewLocation,
                actor: CurrentActor, db: Db, settings: CurrentSettings) -> UploadOut:
    """Start a resumable upload of the camera's video; send chunks with PATCH, then complete it."""
    if body.size_bytes > settings.max_video_bytes:
        raise too_large(settings.max_video_bytes, "the video")
    upload = resumable_uploads.open_upload(db, actor, trial_id, camera, size_bytes=body.size_bytes,
                                 content_type=body.content_type, sha256=body.sha256, now=utcnow(),
                                 lifetime_s=settings.upload_lifetime_s)
    location.set("get_upload", trial_id=trial_id, camera=camera, upload_id=upload.id)
    return _upload_out(camera, upload)


@router.get("/{trial_id}/videos/{camera}/uploads/{upload_id}")
def get_upload(trial_id: DbInt, camera: str, upload_id: str, actor: CurrentActor, db: Db,
               response: Response) -> UploadOut:
    upload = resumable_uploads.get_upload(db, actor, trial_id, camera, upload_id)
    response.headers.update({**_NO_STORE, "Upload-Offset": str(upload.received_bytes)})
    return _upload_out(camera, upload)


@router.head("/{trial_id}/videos/{camera}/uploads/{upload_id}", response_class=Response)
def head_upload(trial_id: DbInt, camera: str, upload_id: str, actor: CurrentActor, db: Db) -> Response:
    """The committed offset (``Upload-Offset``) and the declared size (``Upload-Length``)."""
    upload = resumable_uploads.get_upload(db, actor, trial_id, camera, upload_id)
    return Response(headers={**_NO_STORE, "Upload-Offset": str(upload.received_bytes),
                             "Upload-Length": str(upload.size_bytes)})


def _chunk_range(request: Request) -> tuple[int, int | None, int | None]:
    """(start, end exclusive or None, total or None) from ``Content-Range`` or ``Upload-Offset``."""
    content_range = request.headers.get("content-range")
    if content_range is not None:
        match = _CONTENT_RANGE.fullmatch(content_range.strip())
        if not match or int(match.group(2)) < int(match.group(1)):
            raise ApiProblem(400, "bad-range",
                             f"Content-Range {content_range!r} is not 'bytes first-last/total'")
        total = None if match.group(3) == "*" else int(match.group(3))
        return int(match.group(1)), int(match.group(2)) + 1, total
    offset = request.headers.get("upload-offset")
    if offset is None or not offset.isdigit():
        raise ApiProblem(400, "bad-range", "send the chunk's position: Content-Range: bytes "
                         "first-last/total, or Upload-Offset: first")
    return int(offset), None, None


@router.patch("/{trial_id}/videos/{camera}/uploads/{upload_id}",
              openapi_extra=binary_body("application/octet-stream"))
async def put_chunk(trial_id: DbInt, camera: str, upload_id: str, request: Request, response: Response,
                    actor: CurrentActor, db: Db, settings: CurrentSettings) -> UploadOut:
    """Append a chunk at the committed offset (``Content-Range`` or ``Upload-Offset``; at most
    ``upload_chunk_bytes``). 409 ``offset-mismatch`` names the offset to resume from.

    The part's lock is held from before the offset is checked until the new offset is committed, so the
    part's bytes and the committed offset change together or not at all: a chunk refused with 409 never
    touches the part."""
    media_type(request, CHUNK_MEDIA_TYPES, "a chunk")
    start, end, total = _chunk_range(request)
    length = declared_length(request, settings.upload_chunk_bytes, "a chunk")
    if end is not None and length is not None and end - start != length:
        raise ApiProblem(400, "bad-range", f"Content-Range covers {end - start} bytes, the body has {length}")
    length = end - start if end is not None else length
    if length is None:
        raise ApiProblem(411, "length-required", "a chunk needs a Content-Length or a Content-Range")
    if length > settings.upload_chunk_bytes:
        raise too_large(settings.upload_chunk_bytes, "a chunk")
    upload = await run_in_threadpool(resumable_uploads.open_part_for, db, actor, trial_id, camera, upload_id,
                                     start=start, length=length, total=total, now=utcnow())
    db.close()
    storage = request.app.state.storage
    try:
        writer = await run_in_threadpool(storage.open_part, upload.temp_path, start)
    except PartBusy:
        raise ApiProblem(409, "upload-busy", f"another chunk of upload {upload_id} is being received; retry "
                         "after it", upload_id=upload_id) from None
    try:
        # Under the lock: the offset another chunk may have committed meanwhile.
        upload = await run_in_threadpool(resumable_uploads.open_part_for, db, actor, trial_id, camera, upload_id,
                                         start=start, length=length, total=total, now=utcnow())
        db.close()
        received = await stream_body(request, writer.write, length, "the chunk")
        if received != length:
            raise ApiProblem(400, "bad-range", f"the chunk has {received} bytes, its range says {length}")
        committed = await run_in_threadpool(writer.commit)
        upload = await run_in_threadpool(resumable_uploads.commit_chunk, db, upload, start, committed, utcnow())
    except ClientGone:
        await run_in_threadpool(writer.abort)
        return _disconnected()
    except BaseException:
        await run_in_threadpool(writer.abort)
        raise
    finally:
        await run_in_threadpool(writer.release)
    response.headers.update({**_NO_STORE, "Upload-Offset": str(upload.received_bytes)})
    return _upload_out(camera, upload)


@router.post("/{trial_id}/videos/{camera}/uploads/{upload_id}/complete")
def complete_upload(trial_id: DbInt, camera: str, upload_id: str, request: Request, actor: CurrentActor, db: Db,
                    body: UploadComplete | None = None) -> VideoOut:
    """Verify the size and SHA-256 of the complete upload and make it the camera's video (a mismatch
    discards the upload: 422 ``checksum-mismatch``)."""
    video = resumable_uploads.complete_upload(db, request.app.state.storage, actor, trial_id, camera, upload_id,
                                    sha256=body.sha256 if body else None, now=utcnow())
    return _video_out(camera, video)


@router.delete("/{trial_id}/videos/{camera}/uploads/{upload_id}", status_code=status.HTTP_204_NO_CONTENT)
def abort_upload(trial_id: DbInt, camera: str, upload_id: str, request: Request, actor: CurrentActor,
                 db: Db) -> None:
    """Abandon an upload and its bytes."""
    resumable_uploads.abort_upload(db, request.app.state.storage, actor, trial_id, camera, upload_id)
