"""A trial's inputs (detections, ground truth, videos) and resumable uploads."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import Field

from anatomocap.api.schemas.common import DbInt, In, Out
from anatomocap.db.enums import UploadStatus

SHA256_PATTERN = r"^[0-9a-f]{64}$"


class InputOut(Out):
    """An uploaded input file: detections or ground truth, with what was read from it."""

    kind: str
    checksum: str = Field(description="SHA-256 of the stored file.")
    size_bytes: int
    content_type: str
    meta: dict[str, Any]
    created_at: datetime


class VideoOut(Out):
    camera: str
    checksum: str = Field(description="SHA-256 of the stored file.")
    size_bytes: int
    content_type: str
    created_at: datetime


class UploadCreate(In):
    size_bytes: int = Field(gt=0, description="Size of the whole video.")
    content_type: str = Field("application/octet-stream",
                              pattern=r"^(video/[a-z0-9.+\-]+|application/octet-stream)$")
    sha256: str | None = Field(None, pattern=SHA256_PATTERN,
                               description="SHA-256 of the file (hex) if known now, else at completion.")


class UploadComplete(In):
    sha256: str | None = Field(None, pattern=SHA256_PATTERN,
                               description="SHA-256 of the whole file (hex), unless given at the start.")


class UploadOut(Out):
    """A resumable upload: send chunks from ``offset`` (the bytes committed) until ``size_bytes``."""

    id: str
    camera: str
    status: UploadStatus
    size_bytes: int
    offset: int = Field(description="Bytes committed: the next chunk starts here.")
    content_type: str
    expires_at: datetime
    created_at: datetime


class TrialInputsOut(Out):
    trial_id: DbInt
    detections: InputOut | None
    ground_truth: InputOut | None
    videos: list[VideoOut]
    uploads: list[UploadOut] = Field(description="Open resumable uploads.")
    missing_cameras: list[str] = Field(description="Cameras of the trial's calibration without a video; the "
                                       "trial can be processed when this is empty (or 2D detections are "
                                       "stored, which makes it empty).")
