"""Resumable chunked uploads of a camera's video: opened with the declared size (and SHA-256, if known), its
chunks appended at the committed offset, completed once the size and SHA-256 match (then the video is stored
as a whole upload is, ``services.uploads``), or aborted; the sweeper discards expired ones
(``services.sweeps``)."""

from __future__ import annotations

import uuid
from datetime import datetime, timedelta

from sqlalchemy import update
from sqlalchemy.orm import Session

from anatomocap.db.enums import UploadStatus, UploadTarget
from anatomocap.db.models import Camera, Upload, Video
from anatomocap.services import audit, uploads
from anatomocap.services.common import Actor
from anatomocap.services.errors import Conflict, InvalidInput, NotFound
from anatomocap.services.storage import ChecksumMismatch, Storage
from anatomocap.services.trials import get_trial


def open_upload(db: Session, actor: Actor, trial_id: int, camera_name: str, *, size_bytes: int,
                content_type: str, sha256: str | None, now: datetime, lifetime_s: int) -> Upload:
    """Start a resumable upload of a camera's video of ``size_bytes`` (its SHA-256, if known now)."""
    trial = uploads.accepting_trial(db, actor, trial_id)
    camera = uploads.trial_camera(db, trial, camera_name)
    upload_id = uuid.uuid4().hex
    upload = Upload(id=upload_id, trial_id=trial.id, target=UploadTarget.video, camera_id=camera.id,
                    status=UploadStatus.open, size_bytes=size_bytes, received_bytes=0,
                    expected_checksum=sha256, content_type=content_type,
                    temp_path=f"uploads/{upload_id}.part", created_by_id=actor.user_id,
                    expires_at=now + timedelta(seconds=lifetime_s))
    db.add(upload)
    audit.record(db, actor, "open-upload", "trial", trial.id, trial.session.subject.lab_id,
                 upload_id=upload_id, camera=camera.name, size_bytes=size_bytes)
    db.commit()
    return upload


def get_upload(db: Session, actor: Actor, trial_id: int, camera_name: str, upload_id: str) -> Upload:
    """An upload of the camera's video of a trial the actor sees (anything else is not found)."""
    trial = get_trial(db, actor, trial_id)
    upload = db.get(Upload, upload_id)
    camera = db.get(Camera, upload.camera_id) if upload is not None and upload.camera_id is not None else None
    if upload is None or upload.trial_id != trial.id or camera is None or camera.name != camera_name:
        raise NotFound("upload", upload_id)
    return upload


def open_part_for(db: Session, actor: Actor, trial_id: int, camera_name: str, upload_id: str, *, start: int,
                  length: int, total: int | None, now: datetime) -> Upload:
    """The open upload a chunk ``[start, start + length)`` may be appended to.

    Raises:
        Conflict: the upload is complete, aborted or expired (``upload-closed``), or ``start`` is not the
            committed offset (``offset-mismatch``, with ``offset``: where to resume).
        InvalidInput: the chunk runs past the declared size, or ``total`` contradicts it (``bad-range``).
    """
    upload = get_upload(db, actor, trial_id, camera_name, upload_id)
    if upload.status is not UploadStatus.open or upload.expires_at <= now:
        state = upload.status.value if upload.expires_at > now else "expired"
        raise Conflict(f"upload {upload.id} is {state}; start a new one", problem_type="upload-closed",
                       upload_id=upload.id)
    if start != upload.received_bytes:
        raise Conflict(f"upload {upload.id} has {upload.received_bytes} bytes committed; send the chunk from "
                       f"that offset, not {start}", problem_type="offset-mismatch",
                       offset=upload.received_bytes)
    if (total is not None and total != upload.size_bytes) or start + length > upload.size_bytes or length < 1:
        declared = total if total is not None else "*"
        raise InvalidInput(f"bytes {start}-{start + length - 1}/{declared} do not fit upload {upload.id} of "
                           f"{upload.size_bytes} bytes", problem_type="bad-range",
                           size_bytes=upload.size_bytes, offset=upload.received_bytes)
    return upload


def commit_chunk(db: Session, upload: Upload, start: int, end: int, now: datetime) -> Upload:
    """Record that the bytes up to ``end`` are on disk (the chunk written from ``start``). Commits."""
    result = db.execute(update(Upload).where(Upload.id == upload.id, Upload.received_bytes == start,
                                             Upload.status == UploadStatus.open)
                        .values(received_bytes=end, updated_at=now))
    db.commit()
    if result.rowcount != 1:
        offset = db.get_one(Upload, upload.id, populate_existing=True).received_bytes
        raise Conflict(f"upload {upload.id} changed while the chunk was written",
                       problem_type="offset-mismatch", offset=offset)
    return db.get_one(Upload, upload.id, populate_existing=True)


def complete_upload(db: Session, storage: Storage, actor: Actor, trial_id: int, camera_name: str,
                    upload_id: str, *, sha256: str | None, now: datetime) -> Video:
    """Check the complete upload's size and SHA-256 and make it the camera's video of the trial.

    The upload is claimed before its part is touched: one conditional UPDATE moves it from ``open`` to
    ``complete``, so of concurrent completions exactly one proceeds and the others are ``upload-closed``
    (as are chunks and aborts arriving meanwhile). A completion that fails for a reason the client can retry
    (the storage failing to move the part, which stays where it was) gives the claim back: the upload is
    ``open`` again with its bytes. A checksum mismatch or a video the service cannot use discards it.

    Raises:
        Conflict: ``upload-closed``, ``upload-incomplete`` (with ``offset``), ``trial-busy``.
        InvalidInput: ``checksum-required`` (none given at start or now), ``checksum-mismatch`` (the upload
            is discarded: send it again).
    """
    upload = get_upload(db, actor, trial_id, camera_name, upload_id)
    if upload.status is not UploadStatus.open or upload.expires_at <= now:
        raise _closed(upload)
    if upload.received_bytes != upload.size_bytes:
        raise Conflict(f"upload {upload.id} has {upload.received_bytes} of {upload.size_bytes} bytes",
                       problem_type="upload-incomplete", offset=upload.received_bytes)
    if sha256 is not None and upload.expected_checksum is not None and sha256 != upload.expected_checksum:
        raise InvalidInput(f"the SHA-256 given now differs from the one given when upload {upload.id} "
                           "started", problem_type="checksum-mismatch", expected=upload.expected_checksum,
                           given=sha256)
    expected = sha256 or upload.expected_checksum
    if expected is None:
        raise InvalidInput(f"complete upload {upload.id} with the file's SHA-256",
                           problem_type="checksum-required")
    trial = uploads.accepting_trial(db, actor, trial_id)
    camera = db.get_one(Camera, upload.camera_id)
    key = uploads.video_key(trial, camera, upload.content_type)
    temp_path, content_type = upload.temp_path, upload.content_type
    _claim(db, upload, now)
    try:
        stored = storage.finish_part(temp_path, key, expected)
    except ChecksumMismatch as exc:
        db.execute(update(Upload).where(Upload.id == upload.id).values(status=UploadStatus.aborted))
        db.commit()
        storage.delete(temp_path)
        raise InvalidInput(f"upload {upload.id}: the bytes received have SHA-256 {exc.actual}, not "
                           f"{expected}; it was discarded, upload the file again",
                           problem_type="checksum-mismatch",
                           expected=expected, actual=exc.actual) from None
    except BaseException:
        db.rollback()
        db.execute(update(Upload).where(Upload.id == upload.id, Upload.status == UploadStatus.complete)
                   .values(status=UploadStatus.open))
        db.commit()
        raise
    return uploads.put_video(db, storage, actor, trial, camera, stored.key, stored.sha256, stored.size_bytes,
                             content_type, upload)


def _closed(upload: Upload) -> Conflict:
    return Conflict(f"upload {upload.id} is not open", problem_type="upload-closed", upload_id=upload.id)


def _claim(db: Session, upload: Upload, now: datetime) -> None:
    """Take the open, unexpired, fully received upload for this completion (``complete``; commits), or raise
    ``upload-closed`` if another request changed it since it was read."""
    result = db.execute(update(Upload).where(Upload.id == upload.id, Upload.status == UploadStatus.open,
                                             Upload.expires_at > now,
                                             Upload.received_bytes == Upload.size_bytes)
                        .values(status=UploadStatus.complete, updated_at=now))
    db.commit()
    if result.rowcount != 1:
        raise _closed(upload)


def abort_upload(db: Session, storage: Storage, actor: Actor, trial_id: int, camera_name: str,
                 upload_id: str) -> None:
    """Discard an open upload and its bytes (one being completed is left to its completion)."""
    upload = get_upload(db, actor, trial_id, camera_name, upload_id)
    temp_path = upload.temp_path
    result = db.execute(update(Upload).where(Upload.id == upload.id, Upload.status == UploadStatus.open)
                        .values(status=UploadStatus.aborted))
    db.commit()
    if result.rowcount == 1:
        storage.delete(temp_path)
