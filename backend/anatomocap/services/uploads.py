"""A trial's inputs: videos (whole, or completed resumable uploads: ``services.resumable_uploads``), 2D
detections and ground truth.

The api streams a request body into a :class:`~anatomocap.services.storage.PendingObject` (constant
memory, size limit, SHA-256 on the way) and hands it here; these use-cases validate the bytes with the
pipeline's readers, and only then commit the object and its database row together. Whatever fails leaves
nothing stored. Files are named by the service (``trials/<id>/inputs/<random>.npz``), never by the client.

Replacing an input invalidates what was derived from it: new detections remove every stage's outputs of
the trial, new ground truth the report's (rows in the same transaction; files right after). While a job
of the trial is queued or running its inputs cannot change (409 ``trial-busy``).
"""

from __future__ import annotations

import math
from typing import Any

from sqlalchemy import delete, select, update
from sqlalchemy.orm import Session

from anatomocap.core.errors import AnatomocapError, InvalidVideo
from anatomocap.db.enums import UploadStatus
from anatomocap.db.models import Artifact, Camera, Trial, Upload, Video
from anatomocap.io._archive import DEFAULT_MAX_UNPACKED_BYTES
from anatomocap.io.detections_npz import read_detections
from anatomocap.io.ground_truth import read_ground_truth
from anatomocap.io.video import VideoInfo, probe_video
from anatomocap.pipeline.detect import check_video_size
from anatomocap.services import audit
from anatomocap.services.calibrations import core_rig
from anatomocap.services.common import Actor
from anatomocap.services.errors import Conflict, InvalidInput, renamed_error
from anatomocap.services.jobs import has_active_job, lock_trial, missing_cameras, refresh_trial_status
from anatomocap.services.stages.base import DETECTIONS, GROUND_TRUTH, UPLOAD_STAGE
from anatomocap.services.stages.detect import camera_video_name
from anatomocap.services.stages.registry import STAGES
from anatomocap.services.storage import PendingObject, Storage, new_key
from anatomocap.services.trials import get_trial

GROUND_TRUTH_FORMATS = ("c3d", "trc", "tsv")
#: Storage suffixes of videos by media type (others are kept as ``.bin``).
VIDEO_SUFFIXES = {"video/mp4": ".mp4", "video/quicktime": ".mov", "video/x-msvideo": ".avi",
                  "video/x-matroska": ".mkv", "video/webm": ".webm", "video/mpeg": ".mpg"}
#: Which stages' outputs an input feeds (and so which are removed when it is replaced).
DERIVED_STAGES = {DETECTIONS: STAGES,
                  GROUND_TRUTH: ("report",)}


def accepting_trial(db: Session, actor: Actor, trial_id: int) -> Trial:
    """The trial, if the actor sees it and its inputs may change now.

    Raises:
        NotFound: another lab's or unknown trial.
        Conflict: a job of the trial is queued or running (``trial-busy``).
    """
    trial = get_trial(db, actor, trial_id)
    if has_active_job(db, trial.id):
        raise Conflict(f"trial {trial.id} is being processed; its inputs cannot change until the job ends "
                       "(or is cancelled)", problem_type="trial-busy", trial_id=trial.id)
    return trial


def trial_camera(db: Session, trial: Trial, name: str) -> Camera:
    """The camera ``name`` of the trial's calibration.

    Raises:
        InvalidInput: the calibration has no such camera (``unknown-camera``, naming the cameras it has).
    """
    names = [c["name"] for c in trial.calibration.cameras]
    camera = None
    if name in names:
        camera = db.scalar(select(Camera).where(Camera.rig_id == trial.calibration.rig_id,
                                                Camera.name == name))
    if camera is None:
        raise InvalidInput(f"trial {trial.id}'s calibration has no camera {name!r}; it has {names}",
                           problem_type="unknown-camera", camera=name, cameras=names)
    return camera


def _replace_input(db: Session, trial: Trial, kind: str) -> list[str]:
    """Delete the trial's previous input of ``kind`` and the outputs derived from it (rows; flushed).

    Returns:
        The storage keys of the deleted rows' files, to delete once the transaction is committed.
    """
    upload = (Artifact.stage == UPLOAD_STAGE) & (Artifact.kind == kind)
    rows = db.scalars(select(Artifact).where(Artifact.trial_id == trial.id,
                                             upload | Artifact.stage.in_(DERIVED_STAGES[kind]))).all()
    keys = [row.path for row in rows]
    if rows:
        db.execute(delete(Artifact).where(Artifact.id.in_([row.id for row in rows])))
    return keys


def _busy_during_upload(trial: Trial) -> Conflict:
    return Conflict(f"trial {trial.id} started processing during the upload; upload again when the job ends",
                    problem_type="trial-busy", trial_id=trial.id)


def _commit_input(db: Session, storage: Storage, actor: Actor, trial: Trial, pending: PendingObject,
                  kind: str, content_type: str, meta: dict[str, Any], changes: dict[str, Any]) -> Artifact:
    stored = pending.commit()
    try:
        lock_trial(db, trial.id)
        if has_active_job(db, trial.id):
            raise _busy_during_upload(trial)
        old_keys = _replace_input(db, trial, kind)
        artifact = Artifact(trial_id=trial.id, stage=UPLOAD_STAGE, kind=kind, path=stored.key,
                            checksum=stored.sha256, size_bytes=stored.size_bytes, content_type=content_type,
                            config_hash="", inputs_hash=stored.sha256, meta=meta)
        db.add(artifact)
        if changes:
            db.execute(update(Trial).where(Trial.id == trial.id).values(**changes))
        db.flush()
        refresh_trial_status(db, trial.id)
        audit.record(db, actor, "upload", "trial", trial.id, trial.session.subject.lab_id, input=kind,
                     checksum=stored.sha256, size_bytes=stored.size_bytes, invalidated=len(old_keys))
        db.commit()
    except BaseException:
        db.rollback()
        storage.delete(stored.key)
        raise
    for key in old_keys:
        storage.delete(key)
    return artifact


def store_detections(db: Session, storage: Storage, actor: Actor, trial_id: int, pending: PendingObject,
                     content_type: str, *, max_unpacked_bytes: int = DEFAULT_MAX_UNPACKED_BYTES) -> Artifact:
    """Validate an uploaded detections ``.npz`` (DESIGN.md contract) against the trial's calibration and
    store it as the trial's detections, replacing any (and the results derived from them).

    Raises:
        InvalidDetections: corrupt file, more than ``max_unpacked_bytes`` once unpacked (checked from the
            headers, before anything is decompressed), broken contract, cameras the calibration lacks or fewer than two
            of its cameras.
        InvalidInput: a frame rate that contradicts the trial's (``frame-rate-mismatch``).
        Conflict: ``trial-busy``.
    """
    trial = accepting_trial(db, actor, trial_id)
    try:
        detections = read_detections(pending.local_path, max_unpacked_bytes=max_unpacked_bytes)
        detections.for_rig(core_rig(trial.calibration))
    except AnatomocapError as exc:
        raise renamed_error(exc, {pending.local_path: "detections.npz"}) from None
    rate = detections.frame_rate
    if trial.frame_rate is not None and not math.isclose(trial.frame_rate, rate, rel_tol=1e-6):
        raise InvalidInput(f"the detections are at {rate:g} frames/s but trial {trial.id} at "
                           f"{trial.frame_rate:g}", problem_type="frame-rate-mismatch",
                           frame_rate=detections.frame_rate, trial_frame_rate=trial.frame_rate)
    meta = {"cameras": list(detections.camera_names), "keypoints": list(detections.keypoint_names),
            "n_frames": detections.n_frames, "frame_rate": detections.frame_rate,
            "simulated": bool(detections.metadata.get("simulated", False)),
            "detector": detections.metadata.get("detector")}
    changes = {"frame_rate": detections.frame_rate} if trial.frame_rate is None else {}
    return _commit_input(db, storage, actor, trial, pending, DETECTIONS, content_type, meta, changes)


def ground_truth_key(trial_id: int, fmt: str) -> str:
    if fmt not in GROUND_TRUTH_FORMATS:
        raise InvalidInput(f"ground-truth format {fmt!r} is not one of {list(GROUND_TRUTH_FORMATS)}",
                           problem_type="unsupported-format", format=fmt, formats=list(GROUND_TRUTH_FORMATS))
    return new_key(f"trials/{trial_id}/inputs", f".{fmt}")


def store_ground_truth(db: Session, storage: Storage, actor: Actor, trial_id: int, pending: PendingObject,
                       content_type: str, *, fmt: str, marker_set: str, strict: bool) -> Artifact:
    """Validate an uploaded marker-based recording (C3D, TRC or Qualisys TSV) with its name map and store
    it as the trial's ground truth, replacing any (and the report derived from it). Knee and ankle labels the
    mocap software exchanged are exchanged back when read, as every reader of ground truth does; ``label_swaps``
    in the meta says which frames.

    Raises:
        InvalidTrajectories: corrupt or unreadable file; UnknownMarkers: no label maps to RRIS40 (or, with
            ``strict``, some label does not), or an unknown ``marker_set``. Conflict: ``trial-busy``.
    """
    trial = accepting_trial(db, actor, trial_id)
    display = f"ground-truth.{fmt}"
    try:
        recording = read_ground_truth(pending.local_path, marker_set, strict=strict)
    except AnatomocapError as exc:
        raise renamed_error(exc, {pending.local_path: display}) from None
    meta = {"format": fmt, "marker_set": recording.metadata["marker_set"], "markers": list(recording.names),
            "unmapped_labels": recording.metadata["unmapped_labels"],
            "approximate": recording.metadata["approximate"], "label_swaps": recording.metadata["label_swaps"],
            "n_frames": recording.n_frames,
            "frame_rate": recording.frame_rate, "simulated": bool(recording.metadata.get("simulated", False))}
    return _commit_input(db, storage, actor, trial, pending, GROUND_TRUTH, content_type, meta, {})


def video_key(trial: Trial, camera: Camera, content_type: str) -> str:
    return new_key(f"trials/{trial.id}/videos/{camera.id}", VIDEO_SUFFIXES.get(content_type, ".bin"))


def probe_camera_video(db: Session, storage: Storage, trial: Trial, camera: Camera, key: str) -> VideoInfo:
    """Probe the stored video ``key`` of ``camera``: a container and codec OpenCV's FFmpeg decodes, frames and
    a frame rate, the camera's calibrated image size, and, on a hardware-synchronised rig, the frame count and
    rate of the trial's other cameras' videos (cameras not started together film different frames: a job
    synchronises them, docs/synchronisation.md).

    Raises:
        InvalidVideo: the first of those it fails, naming the camera (and the other camera it disagrees with).
    """
    path = storage.local_path(key)
    try:
        info = probe_video(path)
        check_video_size(info, camera.name, core_rig(trial.calibration)[camera.name].size_px)
    except InvalidVideo as exc:
        raise renamed_error(exc, {path: camera_video_name(camera.name)}) from None
    if not trial.calibration.rig.hardware_synchronised:
        return info
    others = db.execute(select(Camera.name, Video.path).join(Camera, Camera.id == Video.camera_id)
                        .where(Video.trial_id == trial.id, Video.camera_id != camera.id)
                        .order_by(Camera.name)).all()
    for other_name, other_key in others:
        other = probe_video(storage.local_path(other_key))
        if other.frame_count != info.frame_count or abs(other.frame_rate - info.frame_rate) > 1e-3 * other.frame_rate:
            raise InvalidVideo(f"{camera_video_name(camera.name)} has {info.frame_count} frames at "
                               f"{info.frame_rate:g} fps but {camera_video_name(other_name)} has "
                               f"{other.frame_count} at {other.frame_rate:g} fps; the rig is hardware-synchronised, so "
                               "every camera's video must hold the same frames (a lab manager can mark a rig whose "
                               "cameras are started apart as not hardware-synchronised)", camera=camera.name,
                               other_camera=other_name,
                               frame_counts={camera.name: info.frame_count, other_name: other.frame_count},
                               frame_rates={camera.name: info.frame_rate, other_name: other.frame_rate})
    return info


def put_video(db: Session, storage: Storage, actor: Actor, trial: Trial, camera: Camera, key: str,
               checksum: str, size_bytes: int, content_type: str, upload: Upload | None = None) -> Video:
    """Probe the stored video ``key`` (:func:`probe_camera_video`) and record it as the camera's video of the
    trial (replacing any). On failure the stored file is deleted (and the resumable upload closed)."""
    try:
        info = probe_camera_video(db, storage, trial, camera, key)
        lock_trial(db, trial.id)
        if has_active_job(db, trial.id):
            raise _busy_during_upload(trial)
        old = db.scalar(select(Video).where(Video.trial_id == trial.id, Video.camera_id == camera.id))
        old_key = old.path if old is not None else None
        if old is not None:
            db.delete(old)
            db.flush()
        video = Video(trial_id=trial.id, camera_id=camera.id, path=key, checksum=checksum,
                      size_bytes=size_bytes, content_type=content_type)
        db.add(video)
        if upload is not None:
            db.execute(update(Upload).where(Upload.id == upload.id).values(status=UploadStatus.complete))
        db.flush()
        refresh_trial_status(db, trial.id)
        audit.record(db, actor, "upload", "trial", trial.id, trial.session.subject.lab_id, input="video",
                     camera=camera.name, checksum=checksum, size_bytes=size_bytes, codec=info.codec,
                     frame_count=info.frame_count, frame_rate=info.frame_rate,
                     size_px=[info.width_px, info.height_px])
        db.commit()
    except BaseException:
        db.rollback()
        storage.delete(key)
        if upload is not None:
            db.execute(update(Upload).where(Upload.id == upload.id).values(status=UploadStatus.aborted))
            db.commit()
        raise
    if old_key is not None and old_key != key:
        storage.delete(old_key)
    return video


def store_video(db: Session, storage: Storage, actor: Actor, trial: Trial, camera: Camera,
                pending: PendingObject, content_type: str) -> Video:
    """Store a whole uploaded video as the camera's video of the trial (replacing any)."""
    stored = pending.commit()
    return put_video(db, storage, actor, trial, camera, stored.key, stored.sha256, stored.size_bytes,
                     content_type)


def trial_inputs(db: Session, actor: Actor, trial_id: int) -> dict[str, Any]:
    """The trial's stored inputs: detections, ground truth, videos, open uploads, and the cameras still
    without a video (none needed once 2D detections are stored)."""
    trial = get_trial(db, actor, trial_id)
    uploads = {a.kind: a for a in db.scalars(select(Artifact).where(Artifact.trial_id == trial.id,
                                                                      Artifact.stage == UPLOAD_STAGE))}
    rig_cameras = db.scalars(select(Camera).where(Camera.rig_id == trial.calibration.rig_id))
    cameras = {c.id: c.name for c in rig_cameras}
    videos = db.scalars(select(Video).where(Video.trial_id == trial.id).order_by(Video.camera_id)).all()
    open_uploads = db.scalars(select(Upload).where(Upload.trial_id == trial.id,
                                                   Upload.status == UploadStatus.open)
                              .order_by(Upload.created_at)).all()
    return {"trial": trial, "detections": uploads.get(DETECTIONS), "ground_truth": uploads.get(GROUND_TRUTH),
            "videos": [(cameras[v.camera_id], v) for v in videos],
            "uploads": [(cameras[u.camera_id], u) for u in open_uploads],
            "missing_cameras": [] if DETECTIONS in uploads else missing_cameras(db, trial)}
