"""Process requests and jobs."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import Field

from anatomocap.api.schemas.common import DbInt, In, Out
from anatomocap.core.joint_centres import PRESETS as JOINT_CENTRE_PRESETS
from anatomocap.core.triangulation import DEFAULT_METHOD, METHODS
from anatomocap.db.enums import JobStatus
from anatomocap.services.choices import (
    AUGMENT_MODES,
    AUGMENTERS,
    DETECTORS,
    EXPORT_FORMATS,
    model_choice_pattern,
)
from anatomocap.services.options import ProcessOptions
from anatomocap.services.stages.registry import DEFAULT_STAGES, STAGES

Stage = Literal[STAGES]
ExportFormat = Literal[EXPORT_FORMATS]


class SyncOffsetsIn(In):
    """Offsets given by a lab manager (overriding the automatic ones)."""

    offsets_s: dict[str, float] = Field(
        max_length=64, description="{camera: the exposure time of its frame 0 minus the reference camera's, "
        "seconds} for every camera of the rig; the reference's is 0; each within ± 2 s.")


class ProcessIn(In):
    """What to run; every field has a default (the triangulation method: ``DEFAULT_METHOD``, the paper's
    strategic method by name). The stages a stage needs are added."""

    stages: list[Stage] = Field(default_factory=lambda: list(DEFAULT_STAGES), min_length=1)
    method: Literal[METHODS] = Field(
        DEFAULT_METHOD, description="temporal (the default: strategic, then gated re-triangulation and a robust "
        "smoother; filled samples flagged), strategic (the paper's method, §III-D) or weighted (all cameras, eq. 2).")
    preset: str = Field("paper", max_length=64, description="Triangulation preset.")
    triangulation: dict[str, float | int] = Field(
        default_factory=dict, description="Overrides of the preset: acceptance_limit_m, two_ray_multiplier, "
        "min_rays, chunk_frames.")
    temporal: dict[str, float | int] = Field(
        default_factory=dict, description="temporal method only: overrides of the robust-smoother preset: "
        "gate_cutoff_hz, cutoff_hz, gate_rad, huber_m, huber_iterations, max_gap_s.")
    joint_centre_preset: Literal[tuple(JOINT_CENTRE_PRESETS)] = "c-motion"
    joint_centres: dict[str, float] = Field(
        default_factory=dict,
        description="Overrides: hip_lateral, hip_posterior, hip_inferior, shoulder_fraction.")
    time_offset_s: Annotated[float, Field(ge=-60, le=60)] = Field(
        0.0, description="Ground-truth time of a video frame minus its nominal time (trigger delay + "
        "exposure/2), seconds.")
    export_formats: list[ExportFormat] = Field(default_factory=lambda: list(EXPORT_FORMATS), min_length=1)
    y_up: bool = Field(False, description="TRC in OpenSim's Y-up axes, not the calibration's world frame.")
    detector: str = Field("mediapipe", pattern=model_choice_pattern(DETECTORS), description="Detection from "
                          "video: 'mediapipe' (bundled, wild keypoints only) or 'model:<id>' (a registered "
                          "anatomical Keypoint R-CNN model of the lab).")
    augment: Literal[AUGMENT_MODES] = Field(
        "auto", description="Anatomical markers from wild keypoints with OpenCap's LSTM augmenter v0.3: 'auto' "
        "when the markers are wild keypoints and the subject has height and mass (else the report says why), "
        "'yes' (refused while the subject lacks height or mass), 'no'.")
    augmenter: str = Field("default", pattern=model_choice_pattern(AUGMENTERS), description="Which "
                           "augmenter: 'default' (the lab's default augmenter model, else OpenCap's), 'opencap', "
                           "or 'model:<id>' (a registered augmenter model of the lab, /augmenter-models).")
    sync: Literal["auto", "none"] | SyncOffsetsIn | None = Field(
        None, description="Cameras not started together: 'auto' (offsets from the person's motion), 'none' "
        "(frame k of every camera exposed together), or given offsets (lab managers only); null: 'none' for a "
        "hardware-synchronised rig, else 'auto'.")

    def options(self) -> ProcessOptions:
        return ProcessOptions(stages=tuple(self.stages), method=self.method, preset=self.preset,
                              triangulation=dict(self.triangulation), temporal=dict(self.temporal),
                              joint_centre_preset=self.joint_centre_preset,
                              joint_centres=dict(self.joint_centres), time_offset_s=self.time_offset_s,
                              export_formats=tuple(self.export_formats), y_up=self.y_up, detector=self.detector,
                              augment=self.augment, augmenter=self.augmenter,
                              sync=self.sync.offsets_s if isinstance(self.sync, SyncOffsetsIn) else self.sync)


class CameraProgressOut(Out):
    """One camera's detection: ``frames_done`` of its video's ``frame_count`` frames."""

    camera: str
    frames_done: int = Field(ge=0)
    frame_count: int = Field(ge=0)


class DetectionProgressOut(Out):
    """How far detection from video is, per camera, written by the worker while the detect stage runs (at
    most every ``job_progress_interval_s``; the job's ``heartbeat_at`` says when)."""

    cameras: list[CameraProgressOut]
    frames_per_s: float | None = Field(description="Frames detected per second so far, all cameras together "
                                       "(null until about a second of detection has passed).")
    seconds_left: float | None = Field(description="Estimated seconds of detection left at that pace, when "
                                       "the job's heartbeat_at was written (null with frames_per_s).")


class JobOut(Out):
    """A processing job. ``progress`` runs from 0 to 1 over its stages; ``problem`` is the RFC 9457 document
    of a failure; ``config`` the full snapshot (parameters and input checksums) that reproduces the result.
    A job processes a trial (``trial_id``) or calibrates a rig (``rig_id``; ``calibration_id``: the draft
    calibration it made, once succeeded)."""

    id: DbInt
    trial_id: DbInt | None
    rig_id: DbInt | None
    calibration_id: DbInt | None
    status: JobStatus
    stage: str | None = Field(description="The stage queued or running (null once finished successfully).")
    stages: list[str]
    progress: float
    attempts: int = Field(description="Starts of the current stage (a stage whose worker died starts again).")
    problem: dict[str, Any] | None
    config: dict[str, Any]
    timings: dict[str, float] = Field(description="Seconds per finished stage.")
    outputs: list[str] = Field(description="Kinds of the outputs stored so far.")
    idempotency_key: str | None
    created_by_id: DbInt | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    heartbeat_at: datetime | None
    detection_progress: DetectionProgressOut | None = Field(description=(
        "Per-camera progress and time left of the running detect stage (detection from video); null in "
        "other stages, and once detection is done (a job that failed in detection keeps the last one)."))

    @classmethod
    def of(cls, job: Any) -> JobOut:
        fields = {name: getattr(job, name) for name in cls.model_fields
                  if name not in ("outputs", "detection_progress")}
        return cls.model_validate({**fields, "outputs": sorted(job.outputs or {}),
                                   "detection_progress": job.progress_detail})

