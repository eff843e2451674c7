"""The session report (``GET /sessions/{id}/report``, ``anatomocap-session-report`` version 1) and the routes
that shape it: leaving a trial out, marking a session as one of the lab's reference group.

Units: parameters in the unit their ``unit`` names (m, s, m/s, steps/min, %), angles in degrees, cycle curves
101 samples at 0, 1, …, 100 % of the gait cycle; a mean ± SD is over the gait cycles (ddof 0), pooled over the
walking trials used; ``null`` stands for an undefined value (no cycle, no reference, not recorded).
"""

from __future__ import annotations

import datetime as dt
from typing import Literal

from pydantic import BaseModel, Field

from anatomocap.api.schemas.common import DbInt, In
from anatomocap.api.schemas.documents import CycleCurve, MarkerSetOut, Stat

ReportTrialStatus = Literal["used", "left-out", "static", "not-processed", "not-a-walk"]
MdcSource = Literal["lab-repeated-trials", "benchmark", "unavailable"]
MdcSourceOverall = Literal["lab-repeated-trials", "benchmark", "unavailable", "mixed"]
Plane = Literal["sagittal", "frontal", "transverse"]


class ReportLab(BaseModel):
    id: int
    name: str


class ReportSubject(BaseModel):
    id: int
    code: str
    sex: str | None
    birth_year: int | None
    age_years: int | None = Field(description="The session's year minus the birth year; null without one.")
    height_m: float | None
    mass_kg: float | None


class ReportSession(BaseModel):
    id: int
    date: dt.date
    condition: str
    assistive_device: str
    notes: str
    in_reference_group: bool


class ReportTrial(BaseModel):
    """A trial of the session and whether the report uses it: ``used`` (a walk with kinematics), ``left-out``
    (a clinician left it out), ``static`` (the scaling pose, no cycles), ``not-processed`` (no kinematics yet),
    ``not-a-walk`` (kinematics, but no gait cycle)."""

    id: int
    name: str
    kind: str
    status: ReportTrialStatus
    left_out: bool
    reason: str | None = Field(description="Why it is not used, in a sentence; null when used.")
    job_id: int | None = Field(description="The job whose kinematics the report reads; null without one.")
    cycles: dict[str, int] = Field(description="Complete gait cycles used, by side (right, left).")


class ParameterRow(BaseModel):
    """One spatiotemporal parameter per side, mean ± SD over the cycles of the trials used, and its left/right
    symmetry index, 100 × (right − left) / ((right + left) / 2) %, null where a side has no value."""

    name: str = Field(description="cadence_steps_per_min, speed_m_s, stride_time_s, stride_length_m, "
                                  "step_length_m, stance_share_percent")
    label: str
    unit: str
    right: Stat | None
    left: Stat | None
    symmetry_index_percent: float | None


class ReferenceBand(BaseModel):
    """The lab's reference group's cycles of one coordinate: mean ± SD per cycle point."""

    mean_deg: list[float]
    sd_deg: list[float]
    cycles: int
    sessions: int


class CurveSet(BaseModel):
    """One gait coordinate over the cycle, right and left (mean ± SD over the cycles), with the band."""

    coordinate: str = Field(description="pelvis_tilt, hip_flexion, knee_angle, … (the gait report's names)")
    label: str
    joint: Literal["pelvis", "hip", "knee", "ankle"]
    plane: Plane
    right: CycleCurve | None
    left: CycleCurve | None
    reference_band: ReferenceBand | None = Field(description=(
        "Hip, knee and ankle: the group's cycles of both sides pooled; null without a reference group, and for "
        "the pelvis, whose right and left cycles are the same signal from different heel strikes (see "
        "reference_band_by_side)."))
    reference_band_by_side: dict[str, ReferenceBand] = Field(default_factory=dict, description=(
        "The group's right cycles and left cycles apart (keys right, left; empty without a group)."))


class ReferenceGroupOut(BaseModel):
    """The lab's reference group the bands come from; ``exists`` false (and a ``note``) where it has none."""

    exists: bool
    sessions: int
    subjects: int
    cycles: int
    includes_this_session: bool
    note: str


class ReportCalibration(BaseModel):
    id: int
    method: str
    status: str
    reprojection_rms_px: float | None = Field(description="Mean over cameras of the recorded RMS; null when the "
                                                          "calibration records none (an imported file).")
    held_out_error_mm: float | None = Field(description="Mean 3D wand error on held-out frames; null without.")


class ExpectedAngleError(BaseModel):
    """The expected error of the angles where they come from video, degrees, and where the figure comes from."""

    mean_rmse_deg: float
    source: str


class TrialQuality(BaseModel):
    """Data quality of one trial the report uses."""

    trial_id: int
    marker_set: MarkerSetOut | None = Field(description="anatomical, augmented or wild keypoints; null where "
                                                        "the trial's report predates it.")
    kinematics_marker_set: str = Field(description="The OpenSim marker set IK used (rris40, lstm, body25b).")
    reconstructed_share: float | None = Field(description="Marker samples with at least one ray / samples.")
    share_uncovered: float | None = Field(description="Points with a ray outside the calibration's coverage.")
    ik_residual_mean_mm: float | None
    ik_residual_max_mm: float | None
    scaling: str = Field(description="How the model was scaled: static-trial, standing-window, dynamic-trial.")
    scaling_description: str
    calibration: ReportCalibration
    expected_angle_error: ExpectedAngleError | None = Field(description="Null where not measured for this "
                                                                        "marker set and scaling.")
    simulated: bool


class ParameterDifference(BaseModel):
    """This session minus the compared one, per parameter and side; whether it exceeds the minimal detectable
    change (MDC95 = 1.96 × √2 × SEM)."""

    name: str
    side: Literal["right", "left"]
    unit: str
    this: float | None
    other: float | None
    difference: float | None
    mdc: float | None
    mdc_source: MdcSource
    exceeds_mdc: bool | None = Field(description="|difference| > mdc; null without either.")


class ComparedSession(BaseModel):
    """The earlier (or other) visit: its session, trials, parameters and curves (no band: the band is the
    lab's, shown once)."""

    session: ReportSession
    trials: list[ReportTrial]
    parameters: list[ParameterRow]
    curves: list[CurveSet]


class Comparison(BaseModel):
    other: ComparedSession
    differences: list[ParameterDifference]
    mdc_source: MdcSourceOverall = Field(description="The rows' source where they share one, else mixed.")
    mdc_note: str = Field(description="Where the MDCs come from, in a sentence.")


class SessionReportOut(BaseModel):
    """A session's gait report: who, when, which trials, parameters, curves with the lab's band, data quality,
    and optionally another session of the same subject compared."""

    format: Literal["anatomocap-session-report"]
    version: int
    generated_at: dt.datetime
    lab: ReportLab
    subject: ReportSubject
    session: ReportSession
    trials: list[ReportTrial]
    parameters: list[ParameterRow]
    curves: list[CurveSet]
    reference_group: ReferenceGroupOut
    quality: list[TrialQuality]
    comparison: Comparison | None
    notes: list[str]


class LeftOutTrials(In):
    trial_ids: list[DbInt] = Field(description="The session's trials the report leaves out (replaces the list).")


class LeftOutTrialsOut(BaseModel):
    session_id: int
    trial_ids: list[int]


class ReferenceMembership(In):
    in_reference_group: bool

