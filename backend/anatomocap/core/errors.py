"""Typed, expected failures of the pipeline.

Every error carries a stable ``type`` slug (used as the problem+json ``type`` by the API and stored with a
failed job), a short ``title`` and structured ``fields`` naming what was wrong, so that a caller can show
the problem without parsing the message.
"""

from __future__ import annotations

from typing import Any


class AnatomocapError(Exception):
    """Base of all expected pipeline failures.

    Args:
        detail: human-readable explanation naming the offending input.
        **fields: structured facts (camera names, frame indices, shapes, ...), JSON-serialisable.
    """

    type: str = "anatomocap-error"
    title: str = "Processing error"

    def __init__(self, detail: str, **fields: Any) -> None:
        super().__init__(detail)
        self.detail = detail
        self.fields = fields

    def to_problem(self) -> dict[str, Any]:
        """RFC 9457 problem document (without ``instance``/``status``, which the API adds)."""
        return {"type": self.type, "title": self.title, "detail": self.detail, **self.fields}


class InvalidCalibration(AnatomocapError):
    """A calibration that cannot be used: singular camera, bad shapes, too few cameras, unreadable file."""

    type = "invalid-calibration"
    title = "Invalid calibration"


class InvalidDetections(AnatomocapError):
    """2D detections that break the ``.npz`` contract or do not match the calibration."""

    type = "invalid-detections"
    title = "Invalid detections"


class InvalidTrajectories(AnatomocapError):
    """3D marker data (ground truth or estimates) that cannot be read or used."""

    type = "invalid-trajectories"
    title = "Invalid marker trajectories"


class UnknownMarkers(InvalidTrajectories):
    """Marker names that neither belong to the expected marker set nor map to it."""

    type = "unknown-markers"
    title = "Unknown marker names"


class InvalidConfig(AnatomocapError):
    """Scientific parameters outside their valid range."""

    type = "invalid-config"
    title = "Invalid configuration"


class CalibrationFailed(AnatomocapError):
    """Calibration input that cannot give a trustworthy calibration: no blob or several, a wand or board never
    seen by a camera, too few correspondences, mismatched frame counts, a fit that does not converge."""

    type = "calibration-failed"
    title = "Calibration failed"


class InvalidVideo(AnatomocapError):
    """A video that cannot be used: unreadable, truncated, without frames, or not matching the other cameras
    (frame count, frame rate) or the calibration (no camera of that name, another image size)."""

    type = "invalid-video"
    title = "Invalid video"


class InvalidCheckpoint(AnatomocapError):
    """A detector checkpoint that cannot be loaded: not a checkpoint of this project, a checksum that does not
    match the registered one, or another keypoint set than the one asked for."""

    type = "invalid-checkpoint"
    title = "Invalid detector checkpoint"


class NoPersonDetected(AnatomocapError):
    """The detector found nobody in a camera's frames, so that camera has no keypoints to give."""

    type = "no-person-detected"
    title = "No person in view"


class InvalidDataset(AnatomocapError):
    """Training-data input that cannot make a labelled dataset or feed a training run: a session without a
    calibration, cameras with different frame counts, markers the dataset needs missing from the mocap, a
    dataset without any labelled keypoint, a wild-image file that is not COCO-WholeBody."""

    type = "invalid-dataset"
    title = "Invalid training dataset"


class DetectionFailed(AnatomocapError):
    """Detection failed for one or more cameras (``failures``: each camera's problem document); the other
    cameras' results are kept and are not redone when the trial is detected again."""

    type = "detection-failed"
    title = "Detection failed for some cameras"


class MissingMarkers(InvalidTrajectories):
    """Markers the kinematic marker set needs are absent from the trajectories (``missing`` names them)."""

    type = "missing-markers"
    title = "Markers missing for kinematics"


class InvalidSubject(AnatomocapError):
    """Subject measurements a stage needs that are missing or implausible (the augmenter's and kinematics'
    height and mass)."""

    type = "invalid-subject"
    title = "Missing or invalid subject measurements"


class InvalidAugmenterModel(AnatomocapError):
    """Augmenter model files that are missing, fail their SHA-256 pin, or do not fit the model's layout."""

    type = "invalid-augmenter-model"
    title = "Invalid augmenter model"


class NoStaticPose(AnatomocapError):
    """No static pose to scale the model from: no static trial, and no standing window in the trial."""

    type = "no-static-pose"
    title = "No static pose"


class KinematicsFailed(AnatomocapError):
    """OpenSim's scaling or inverse kinematics failed or did not write its outputs (``step`` names which)."""

    type = "kinematics-failed"
    title = "Kinematics failed"
