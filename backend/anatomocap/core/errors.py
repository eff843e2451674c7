"""Typed, expected failures: the one hierarchy of the project.

Every error carries a stable ``type`` slug (used as the problem+json ``type`` by the API and stored with a
failed job), a short ``title``, the HTTP ``status`` the API answers it with and structured ``fields`` naming
what was wrong, so that a caller can show the problem without parsing the message. The pipeline's errors are
here; the use-cases add theirs (not found, conflict, ...) in ``anatomocap.services.errors`` and the capture
agent its own in ``anatomocap.agent.errors``, all subclasses of :class:`AnatomocapError`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


class AnatomocapError(Exception):
    """Base of all expected failures.

    A subclass declares its ``type``, ``title`` and ``status`` as class keywords
    (``class InvalidVideo(AnatomocapError, type="invalid-video", title="Invalid video")``); what it leaves out
    it inherits.

    Args:
        detail: human-readable explanation naming the offending input.
        problem_type: a more specific ``type`` slug than the class's.
        **fields: structured facts (camera names, frame indices, shapes, ...), JSON-serialisable.
    """

    type: str = "anatomocap-error"
    title: str = "Processing error"
    #: 422: the request is well-formed but its content cannot be used (a corrupt calibration, ...).
    status: int = 422

    def __init_subclass__(cls, *, type: str | None = None, title: str | None = None, status: int | None = None,
                          **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        for name, value in (("type", type), ("title", title), ("status", status)):
            if value is not None:
                setattr(cls, name, value)

    def __init__(self, detail: str, *, problem_type: str | None = None, **fields: Any) -> None:
        super().__init__(detail)
        self.detail = detail
        self.fields = fields
        if problem_type is not None:
            self.type = problem_type

    def to_problem(self) -> dict[str, Any]:
        """RFC 9457 problem document (without ``instance``/``status``, which the API adds)."""
        return {"type": self.type, "title": self.title, "detail": self.detail, **self.fields}


class InvalidCalibration(AnatomocapError, type="invalid-calibration", title="Invalid calibration"):
    """A calibration that cannot be used: singular camera, bad shapes, too few cameras, unreadable file."""


class InvalidDetections(AnatomocapError, type="invalid-detections", title="Invalid detections"):
    """2D detections that break the ``.npz`` contract or do not match the calibration."""


class InvalidTrajectories(AnatomocapError, type="invalid-trajectories", title="Invalid marker trajectories"):
    """3D marker data (ground truth or estimates) that cannot be read or used."""


class UnknownMarkers(InvalidTrajectories, type="unknown-markers", title="Unknown marker names"):
    """Marker names that neither belong to the expected marker set nor map to it."""


class InvalidConfig(AnatomocapError, type="invalid-config", title="Invalid configuration"):
    """Scientific parameters outside their valid range."""


class CalibrationFailed(AnatomocapError, type="calibration-failed", title="Calibration failed"):
    """Calibration input that cannot give a trustworthy calibration: no blob or several, a wand or board never
    seen by a camera, too few correspondences, mismatched frame counts, a fit that does not converge."""


class InvalidVideo(AnatomocapError, type="invalid-video", title="Invalid video"):
    """A video that cannot be used: unreadable, truncated, without frames, or not matching the other cameras
    (frame count, frame rate) or the calibration (no camera of that name, another image size)."""


class InvalidCheckpoint(AnatomocapError, type="invalid-checkpoint", title="Invalid checkpoint"):
    """A detector or augmenter checkpoint that cannot be loaded: not a checkpoint of this project or of the
    kind asked for, a checksum that does not match the registered one, or another keypoint set than needed."""


class NoPersonDetected(AnatomocapError, type="no-person-detected", title="No person in view"):
    """The detector found nobody in a camera's frames, so that camera has no keypoints to give."""


class ExtraNotInstalled(AnatomocapError, type="extra-not-installed", title="Not installed", status=501):
    """A feature needs an optional part of the install (a pyproject extra, e.g. ``torch``) that this one lacks;
    ``extra`` names it, ``missing`` the packages that are not there."""


class InvalidDataset(AnatomocapError, type="invalid-dataset", title="Invalid training dataset"):
    """Training-data input that cannot make a labelled dataset or feed a training run: a session without a
    calibration, cameras with different frame counts, markers the dataset needs missing from the mocap, a
    dataset without any labelled keypoint, a wild-image file that is not COCO-WholeBody."""


class DetectionFailed(AnatomocapError, type="detection-failed", title="Detection failed for some cameras"):
    """Detection failed for one or more cameras (``failures``: each camera's problem document); the other
    cameras' results are kept and are not redone when the trial is detected again."""


class MissingMarkers(InvalidTrajectories, type="missing-markers", title="Markers missing for kinematics"):
    """Markers the kinematic marker set needs are absent from the trajectories (``missing`` names them)."""


#: The subject's measurements in the words of a sentence, with their units (the structured fields of
#: :class:`InvalidSubject` keep the names ``height_m`` and ``mass_kg``).
MEASUREMENT_WORDS = {"height_m": ("height", "m"), "mass_kg": ("mass", "kg")}


class InvalidSubject(AnatomocapError, type="invalid-subject", title="Missing or invalid subject measurements"):
    """Subject measurements a stage needs that are missing or implausible (the augmenter's and kinematics'
    height and mass). Its detail names the measurement in words with its unit ("the subject's mass (kg)"), not
    where to enter it (the service's subject page, the CLI's options); ``missing`` or ``field`` (and
    ``value``) name the measurements for scripts."""

    @classmethod
    def missing_measurements(cls, names: Sequence[str], needed_for: str, **fields: Any) -> InvalidSubject:
        """``names`` (``height_m``, ``mass_kg``) not recorded, for ``needed_for`` (a plural: "Joint angles")."""
        words = " and ".join(f"{MEASUREMENT_WORDS[name][0]} ({MEASUREMENT_WORDS[name][1]})" for name in names)
        return cls(f"{needed_for} need the subject's {words}, which {'are' if len(names) > 1 else 'is'} not "
                   "recorded", **fields)

    @classmethod
    def out_of_range(cls, name: str, value: float, low: float, high: float, needed_for: str,
                     **fields: Any) -> InvalidSubject:
        """``name``'s ``value`` outside ``low``–``high`` (its unit), for ``needed_for`` (a plural)."""
        words, unit = MEASUREMENT_WORDS[name]
        hint = " (heights are in metres, not centimetres)" if unit == "m" and value > high else ""
        return cls(f"{needed_for} need a {words} between {low:g} and {high:g} {unit}; the subject's is "
                   f"{value:g} {unit}{hint}", field=name, value=value, **fields)


class InvalidAugmenterModel(AnatomocapError, type="invalid-augmenter-model", title="Invalid augmenter model"):
    """Augmenter model files that are missing, fail their SHA-256 pin, or do not fit the model's layout."""


class NoStaticPose(AnatomocapError, type="no-static-pose", title="No static pose"):
    """No static pose to scale the model from: no static trial, and no standing window in the trial."""


class KinematicsFailed(AnatomocapError, type="kinematics-failed", title="Kinematics failed"):
    """OpenSim's scaling or inverse kinematics failed or did not write its outputs (``step`` names which)."""


class SynchronisationFailed(AnatomocapError, type="synchronisation-failed", title="Cameras not synchronised"):
    """Cameras whose time offsets cannot be found from the person's motion, or offsets that cannot be used:
    a camera that never sees the person, too little motion, an offset beyond the search limit, offsets that
    contradict each other, clocks that drift apart (``camera`` names the camera, ``reason`` says which)."""
