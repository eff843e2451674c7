"""Detector models (registered Keypoint R-CNN checkpoints)."""

from __future__ import annotations

from datetime import datetime

from pydantic import Field

from anatomocap.api.schemas.common import Out


class DetectorModelOut(Out):
    id: int
    lab_id: int | None = Field(description="The lab; null for a bundled model every lab may use.")
    name: str
    kind: str = Field(description="keypoint-rcnn (a detector) or lab-augmenter (a lab's own augmenter)")
    keypoint_names: list[str] = Field(description="A detector's keypoints; an augmenter's output markers.")
    is_default: bool = Field(description="The lab's default augmenter (lab-augmenter models only).")
    checksum: str = Field(description="SHA-256 of the checkpoint file; checked whenever the file is used.")
    is_enabled: bool
    created_by_id: int | None
    created_at: datetime
