"""Rigs, cameras and calibrations."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any

from pydantic import Field, StringConstraints

from anatomocap.api.schemas.common import In, Label, Notes, Out
from anatomocap.db.enums import CalibrationStatus

CameraName = Annotated[str, StringConstraints(strip_whitespace=True, min_length=1, max_length=64,
                                              pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")]
RigName = Annotated[Label, Field(min_length=1, max_length=120)]


class CameraOut(Out):
    id: int
    name: str
    index: int


class RigCreate(In):
    name: RigName
    description: Notes = ""
    cameras: list[CameraName] = Field(default_factory=list, max_length=64,
                                      description="Camera names in order; empty: taken from the first "
                                                  "calibration uploaded.")
    lab_id: int | None = Field(None, description="Admins only: the lab; others create in their own.")


class RigUpdate(In):
    name: RigName | None = None
    description: Notes | None = None


class RigCamerasIn(In):
    cameras: list[CameraName] = Field(max_length=64)


class RigOut(Out):
    id: int
    lab_id: int
    name: str
    description: str
    cameras: list[CameraOut]
    created_at: datetime


class CalibrationCameraOut(Out):
    """One camera: pixels, metres, Rodrigues rotation of cam_from_world (x_cam = R x_world + t)."""

    name: str
    size_px: list[int]
    matrix: list[list[float]]
    distortion: list[float]
    rotation: list[float]
    translation_m: list[float]
    fisheye: bool


class CalibrationOut(Out):
    id: int
    rig_id: int
    method: str
    status: CalibrationStatus
    cameras: list[CalibrationCameraOut]
    quality: dict[str, Any]
    source_name: str
    checksum: str = Field(description="SHA-256 of the uploaded file.")
    created_by_id: int | None
    created_at: datetime
    activated_at: datetime | None
    retired_at: datetime | None


class CalibrationReportOut(Out):
    """A calibration's review figures (``quality``: the report of the procedure that produced it; empty for
    an imported file), the address of its camera map (every calibration has one) and of its image-coverage
    picture (null when the calibration points are unknown)."""

    calibration_id: int
    method: str
    status: CalibrationStatus
    quality: dict[str, Any]
    camera_map_url: str | None
    coverage_url: str | None = None
