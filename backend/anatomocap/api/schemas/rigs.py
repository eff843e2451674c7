"""Rigs, cameras and calibrations."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import Field, StringConstraints

from anatomocap.api.schemas.common import DbInt, In, Label, Notes, Out
from anatomocap.core.camera import MAX_RIG_CAMERAS
from anatomocap.db.enums import CalibrationStatus
from anatomocap.services.rigs import CAMERA_NAME_PATTERN

CameraName = Annotated[str, StringConstraints(strip_whitespace=True, min_length=1, max_length=64,
                                              pattern=CAMERA_NAME_PATTERN)]
RigName = Annotated[Label, Field(min_length=1, max_length=120)]


HARDWARE_SYNCHRONISED = ("The cameras are triggered together (the default for a trial's sync choice is then 'none'; "
                         "otherwise 'auto': the offsets are found from the person's motion).")


class CameraOut(Out):
    id: DbInt
    name: str
    index: int


class RigCreate(In):
    name: RigName
    description: Notes = ""
    cameras: list[CameraName] = Field(default_factory=list, max_length=MAX_RIG_CAMERAS,
                                      description="Camera names in order; empty: taken from the first "
                                                  "calibration uploaded.")
    lab_id: DbInt | None = Field(None, description="Admins only: the lab; others create in their own.")
    hardware_synchronised: bool = Field(True, description=HARDWARE_SYNCHRONISED)


class RigUpdate(In):
    name: RigName | None = None
    description: Notes | None = None
    hardware_synchronised: bool | None = Field(None, description=HARDWARE_SYNCHRONISED)


class RigCamerasIn(In):
    cameras: list[CameraName] = Field(max_length=MAX_RIG_CAMERAS)


class RigOut(Out):
    id: DbInt
    lab_id: DbInt
    name: str
    description: str
    cameras: list[CameraOut]
    created_at: datetime
    retired_at: datetime | None = Field(description="Set: retired, offered for no new trial or calibration.")
    hardware_synchronised: bool = Field(description=HARDWARE_SYNCHRONISED)


class CalibrationCameraOut(Out):
    """One camera: pixels, metres, Rodrigues rotation of cam_from_world (x_cam = R x_world + t)."""

    name: str
    size_px: list[DbInt]
    matrix: list[list[float]]
    distortion: list[float]
    rotation: list[float]
    translation_m: list[float]
    fisheye: bool
    file_name: str | None = Field(None, description=(
        "The camera's name in the imported file where it differs from the rig's (names match without case "
        "and punctuation: cam_01 = cam01)."))


class CalibrationOut(Out):
    id: DbInt
    rig_id: DbInt
    method: str
    status: CalibrationStatus
    cameras: list[CalibrationCameraOut]
    quality: dict[str, Any]
    source_name: str
    checksum: str = Field(description="SHA-256 of the uploaded file.")
    created_by_id: DbInt | None
    created_at: datetime
    activated_at: datetime | None
    retired_at: datetime | None


class ImageCoverageOut(Out):
    """One camera's covered image cells: ``share`` of cells, ``cell_px`` (square cells), ``low`` (below
    half), ``grid`` rows of ``#`` (covered) and ``.``."""

    camera: str
    share: float
    cell_px: float
    low: bool
    grid: list[str]


class CalibrationReportOut(Out):
    """A calibration's review figures (``quality``: the report of the procedure that produced it; empty for
    an imported file), the address of its camera map (every calibration has one) and of its image-coverage
    picture (null when its coverage is unknown), and where that coverage comes from."""

    calibration_id: DbInt
    method: str
    status: CalibrationStatus
    quality: dict[str, Any]
    camera_map_url: str | None
    coverage_url: str | None = None
    coverage_source: Literal["calibration", "detections", "none"] = Field(description=(
        "calibration: the cells that held its own points; detections: an imported file's, from the detections "
        "of trial coverage_trial_id made with it; none: unknown (coverage_note says why)."))
    coverage_trial_id: DbInt | None = None
    coverage_note: str = Field(description="A sentence for the page: what the coverage shows, or why none.")
    image_coverage: list[ImageCoverageOut] = Field(default_factory=list)
