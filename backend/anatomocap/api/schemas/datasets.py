"""Training jobs: marker-based sessions → training set → Keypoint R-CNN → a registered detector model."""

from __future__ import annotations

from typing import Any

from pydantic import Field

from anatomocap.api.schemas.common import DbInt, In


class TrainingJobIn(In):
    rig_id: DbInt = Field(description="The rig the sessions were recorded with (its calibrations are the trials').")
    session_ids: list[DbInt] = Field(min_length=1, max_length=200, description="Marker-based sessions: trials with "
                                   "videos of at least two cameras, a calibration and a ground-truth upload.")
    model_name: str = Field(min_length=1, max_length=120, description="Name of the detector model to register.")
    preset: str = Field("small", max_length=32, description="Training preset: small, or paper (needs initial "
                        "weights, which the service does not have: use the command line).")
    iterations: int | None = Field(None, ge=1, le=10_000_000, description="Override the preset's iterations.")
    frame_step: int = Field(1, ge=1, le=10_000, description="Use every n-th video frame.")
    min_keypoints: int = Field(4, ge=1, le=67, description="Skip views with fewer labelled keypoints.")
    occlusion: bool = Field(False, description="Mark markers hidden by the body (visibility 1).")
    trigger_delay_s: float = Field(0.0, ge=0, le=1, description="Trigger pulse to exposure start, s.")
    exposure_s: float = Field(0.0, ge=0, le=1, description="Exposure time, s.")
    time_offset_s: float = Field(0.0, ge=-3600, le=3600, description="Mocap time of video frame 0's trigger, s.")
    required_markers: list[str] | None = Field(None, max_length=40, description="RRIS40 markers every mocap must "
                                               "have (default: RRIS40 without the hand markers).")
    overrides: dict[str, Any] = Field(default_factory=dict, description="Other training parameters "
                                      "(TrainingConfig fields), e.g. batch_size, base_lr.")
