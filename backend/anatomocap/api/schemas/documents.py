"""The result documents a trial's routes answer as stored files: the trial report (``GET /trials/{id}/report``,
``anatomocap-trial-report`` version 1, ``core.evaluation.report.TrialReport.to_dict``), the kinematics summary
(``GET /trials/{id}/kinematics``, ``anatomocap-kinematics`` version 1, ``pipeline.kinematics.run``) and
its gait report (``GET /trials/{id}/kinematics/gait.json``, ``pipeline.kinematics.run.gait_report``).

The routes send the files as they are (``FileResponse``); these models only describe them in the OpenAPI
document (``responses={200: {"model": ...}}``), so that the front end's client types are generated. Distances
are mm in the report, angles degrees and times seconds in the kinematics; ``null`` stands for an undefined
value (no sample, NaN). Members added after a document's first version are optional: a stored document of an
earlier job may lack them. ``tests/api/test_documents.py`` and the routes' tests check that each document
validates and dumps back to the same JSON.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, Field

#: Two numbers, [first, last] or [min, max] (a list, not a tuple: the typed client reads tuples as lists).
Pair = Annotated[list[float], Field(min_length=2, max_length=2)]
FramePair = Annotated[list[int], Field(min_length=2, max_length=2)]


class AugmenterOut(BaseModel):
    name: str
    sha256: str


class MarkerSetOut(BaseModel):
    """What the trial's markers are: anatomical landmarks from the detector, anatomical markers augmented from
    wild keypoints (and by which model), or wild keypoints only, with the reason in one sentence and each
    marker's source."""

    kind: Literal["anatomical", "augmented", "wild"]
    detector: str = Field(description="mediapipe, model:ID or uploaded")
    augmenter: AugmenterOut | None
    reason: str
    sources: dict[str, Literal["detected", "augmented"]]


# The trial report.

class ErrorStats(BaseModel):
    """Euclidean errors of one marker (or of several pooled) against the ground truth, mm; ``std_mm`` with
    ddof 0, percentiles with numpy's linear interpolation; null without error samples."""

    count: int = Field(description="Error samples (ground truth and estimate both present).")
    n_ground_truth: int
    coverage: float | None = Field(description="count / n_ground_truth.")
    mean_mm: float | None
    median_mm: float | None
    std_mm: float | None
    p95_mm: float | None
    min_mm: float | None
    q1_mm: float | None
    q3_mm: float | None
    max_mm: float | None
    auc: float | None = Field(description="Area under the accuracy profile, 0 to 1.")


class AccuracyProfile(BaseModel):
    """Share of the ground-truth samples whose error is within each threshold, and its normalised area."""

    thresholds_mm: list[float]
    share: list[float | None]
    auc: float | None
    n_ground_truth: int


class ErrorReport(BaseModel):
    """Errors per marker and pooled, with the accuracy profile."""

    markers: list[str] = Field(description="The markers compared.")
    overall: ErrorStats
    per_marker: dict[str, ErrorStats]
    accuracy_profile: AccuracyProfile
    estimate_only: list[str]
    ground_truth_only: list[str]


class JointCentreErrors(ErrorReport):
    """The 12 joint centres computed with the same rules from the estimate and from the ground truth."""

    config: dict[str, Any] = Field(description="The rules' parameters and their sources.")
    rules: dict[str, str] = Field(description="One sentence per joint centre: its rule.")


class SubsetResult(ErrorStats):
    """Errors of one camera combination, all compared markers pooled."""

    cameras: list[int]
    camera_names: list[str]
    n_cameras: int


class SubsetSize(BaseModel):
    """The best and the worst combination (mean error) among those of ``n_cameras`` cameras."""

    n_cameras: int
    n_combinations: int
    best: SubsetResult
    worst: SubsetResult


class SubsetStudy(BaseModel):
    camera_names: list[str]
    marker_names: list[str]
    ranking: str
    per_size: list[SubsetSize]
    combinations: list[SubsetResult]


class MarkerQuality(BaseModel):
    """Triangulation quality of one marker (or of all markers pooled)."""

    n_samples: int
    reconstructed: int = Field(description="Samples with at least one ray.")
    mean_ray_count: float | None
    mean_max_ray_distance_mm: float | None
    p95_max_ray_distance_mm: float | None
    gap_count: int
    longest_gap_frames: int


class TriangulationQuality(BaseModel):
    overall: MarkerQuality
    per_marker: dict[str, MarkerQuality]


class CalibrationCoverage(BaseModel):
    """Triangulated points with a ray through an image region the calibration points never covered."""

    share_uncovered: float | None
    n_points: int
    n_uncovered: int
    per_marker: dict[str, float | None]
    definition: str
    uncovered_frames: dict[str, list[FramePair]] | None = Field(
        None, description="Per marker with flagged points, their frames as inclusive [first, last] runs (the "
                          "service's reports).")


class TrialReportDocument(BaseModel):
    """The trial report: triangulation quality and, with ground truth, the errors per marker and joint centre."""

    format: Literal["anatomocap-trial-report"]
    version: int
    units: dict[str, str]
    method: dict[str, Any] = Field(description="What produced the estimate (name, triangulation, cameras, "
                                               "detector).")
    config: dict[str, Any] = Field(description="The job's configuration.")
    simulated: bool
    n_frames: int
    frame_rate: float
    markers: ErrorReport | None = Field(description="Null without ground truth.")
    joint_centres: JointCentreErrors | None
    subset_study: SubsetStudy | None
    triangulation_quality: TriangulationQuality | None
    calibration_coverage: CalibrationCoverage | None = Field(
        None, description="Null when the calibration records no image coverage.")
    notes: list[str]
    marker_set: MarkerSetOut | None = None


# The kinematics summary and its gait report.

class Stat(BaseModel):
    """Mean and standard deviation (ddof 0) over ``n`` values."""

    mean: float
    sd: float
    n: int


class SideSpatiotemporal(BaseModel):
    """One side's spatiotemporal parameters over its complete cycles; null without one."""

    cycles: int
    stride_time_s: Stat | None
    cadence_steps_per_min: Stat | None
    speed_m_s: Stat | None
    stride_length_m: Stat | None
    step_length_m: Stat | None
    stance_share_percent: Stat | None


class Spatiotemporal(BaseModel):
    right: SideSpatiotemporal
    left: SideSpatiotemporal


class SideEvents(BaseModel):
    heel_strike_s: list[float]
    toe_off_s: list[float]


class GaitEvents(BaseModel):
    right: SideEvents
    left: SideEvents
    method: str
    direction: list[float] = Field(description="The walking direction, a unit vector in the world frame.")
    pelvis_speed_m_s: float


class CycleCurve(BaseModel):
    """A coordinate over the normalised gait cycle: 101 samples (0, 1, …, 100 %) of the mean and SD, degrees."""

    mean_deg: list[float]
    sd_deg: list[float]
    cycles: int


class SideCurves(BaseModel):
    right: CycleCurve | None = None
    left: CycleCurve | None = None


class GaitCurves(SideCurves):
    ground_truth: SideCurves | None = Field(None, description="The reference's curves over the same cycles.")


class GaitDocument(BaseModel):
    """Gait events (Zeni et al. 2008), spatiotemporal parameters and cycle-normalised curves; a trial that is
    not a walk has ``walking`` false, a ``note``, and no events or curves."""

    walking: bool
    note: str | None
    events: GaitEvents | None
    spatiotemporal: Spatiotemporal | None
    curves: dict[str, GaitCurves] = Field(description="Per gait coordinate (hip_flexion, knee_angle, …).")


class CoordinateSummary(BaseModel):
    range_deg: Pair = Field(description="[min, max]")
    rmse_deg: float | None = Field(description="Against the reference; null without one.")
    bias_deg: float | None = Field(None, description="Mean of (angle − reference); null without one.")


class MarkerResidual(BaseModel):
    mean: float
    rms: float
    max: float


class IkResiduals(BaseModel):
    """Inverse kinematics' marker residuals, mm."""

    per_marker: dict[str, MarkerResidual]
    mean: float | None
    max: float | None


class SegmentPair(BaseModel):
    """One marker pair's length over the dynamic trial's confident frames, metres."""

    length_m: float = Field(description="Trimmed (interquartile) mean distance over the frames.")
    iqr_m: float = Field(description="Interquartile range of the distance.")
    frames: int
    model_m: float = Field(description="The generic model's distance in its default pose.")


class SegmentScale(BaseModel):
    """One measurement of the scaling setup: its factor (null: not measured, generic size kept)."""

    scale: float | None
    pairs: dict[str, SegmentPair] = Field(description='By pair, "A–B".')


class CoordinateError(BaseModel):
    rmse_deg: float
    bias_deg: float


class ScalingError(BaseModel):
    """The expected error of scaling from the dynamic trial, measured on a SIMULATED walk with a static trial
    (dynamic-trial against static-trial scaling, degrees)."""

    mean_rmse_deg: float
    per_coordinate: dict[str, CoordinateError]
    source: str = Field(description="Where the figures come from (docs/benchmarks.md).")


class MeasuredCoordinateError(CoordinateError):
    recording: str = Field(description="The benchmark recording the figure comes from (the one with the larger "
                           "RMSE).")


class ExpectedError(BaseModel):
    """The error to expect of each angle of this marker set against marker-based IK, from the kinematics
    benchmark (SIMULATED video of real marker-based recordings, degrees), with where it comes from."""

    measured: bool = Field(description="false: the benchmark did not measure this marker set (no figures).")
    mean_rmse_deg: float | None
    per_coordinate: dict[str, MeasuredCoordinateError] = Field(description="By model coordinate.")
    source: str = Field(description="Which benchmark, which recordings (docs/benchmarks.md).")
    method: str = Field(description="The triangulation method the figures were measured with.")
    note: str = Field(description="What the figures are (benchmark, not this lab's validation trials).")


class KinematicsWarning(BaseModel):
    """A problem with the pose the model was scaled from: ``bent-static`` (a joint of the static posture
    measured from the markers, or a held joint of the solved static pose, beyond the limit: ``source``,
    ``coordinate``, ``angle_deg``, ``limit_deg``), ``static-not-still`` (the static trial moves: ``marker``,
    ``motion_mm``, ``limit_mm``) or ``static-markers-differ`` (a pelvis width of the static trial is not the
    trial's: ``marker`` the width, ASIS or PSIS, ``difference_mm`` static − trial, ``limit_mm``) or
    ``static-too-short`` (the static trial lasts less than OpenCap's 1 s: ``duration_s``,
    ``limit_s``)."""

    type: Literal["bent-static", "static-not-still", "static-markers-differ", "static-too-short"]
    detail: str = Field(description="The problem and what to do, in a sentence.")
    source: Literal["measured", "solved"] | None = Field(None, description=(
        "bent-static: measured, the static trial's markers show the joint bent (static.measured_deg); solved, "
        "the MarkerPlacer's solved pose is off the held neutral (static.solved_deg)."))
    coordinate: str | None = None
    angle_deg: float | None = None
    limit_deg: float | None = None
    marker: str | None = None
    motion_mm: float | None = None
    difference_mm: float | None = None
    limit_mm: float | None = None
    duration_s: float | None = Field(None, description="static-too-short: the static's length, seconds.")
    limit_s: float | None = Field(None, description="static-too-short: the least length, seconds.")


class StaticLimits(BaseModel):
    """What the warnings check the static pose against (``KinematicsConfig``)."""

    posture_deg: dict[str, float] = Field(description=(
        "bent-static (measured): ± limit by joint (hip_flexion, knee_angle, ankle_angle), degrees."))
    pelvis_mismatch_mm: float = Field(description="static-markers-differ: ± limit of static − trial width, mm.")
    min_duration_s: float = Field(description="static-too-short: the least length of the static, seconds.")


class StaticMotion(BaseModel):
    """How far a static trial's most moving required marker strays from its median place (95th percentile)."""

    marker: str
    p95_mm: float


class LegPlacement(BaseModel):
    """dynamic-trial: where one leg's markers were placed (its most upright frames, the joints held)."""

    frame: int = Field(description="The upright frame (index into the trial).")
    start_s: float
    end_s: float = Field(description="The window the MarkerPlacer averaged, seconds.")
    held_deg: dict[str, float] = Field(description="Model coordinates held while placing, degrees.")
    solved_deg: dict[str, float] = Field(description="Their values in the solved pose, degrees.")


class Heading(BaseModel):
    """The turn about the vertical applied to a trial's markers before scaling and IK, so that it faces the
    model's forward axis and the pelvis angles are relative to its direction of progression
    (``core.heading``)."""

    rotation_deg: float = Field(description="Degrees about the vertical (world +Z, counter-clockwise from above).")
    source: Literal["travel", "facing", "none"] = Field(description=(
        "travel: from the pelvis centre's horizontal travel over the trial (at least 0.5 m); facing: from the "
        "pelvis's mean facing (the horizontal perpendicular of its right-to-left axis); none: neither (a walk "
        "there and back, facing both ways), not turned."))
    travel_m: float = Field(description="The pelvis centre's horizontal travel, first to last known frame, m.")


class StaticPose(BaseModel):
    """How the model was scaled: from the session's static trial, else a still window of the trial, else the
    trial itself (segment lengths over its confident frames, as Pose2Sim scales)."""

    source: Literal["static-trial", "standing-window", "dynamic-trial"]
    description: str = Field(description="The source in a sentence, e.g. 'scaled from the dynamic trial …'.")
    start_s: float
    end_s: float
    mean_speed_m_s: float = Field(description="Mean marker speed of the frames scaled from, m/s.")
    motion: StaticMotion | None = Field(None, description="static-trial: how much it moves.")
    neutral: list[str] | None = Field(None, description=(
        "Model coordinates held at 0° while OpenSim's MarkerPlacer solved the static pose (the static trial "
        "taken as the anatomical neutral); null: the setup files' own coordinate tasks, or no MarkerPlacer "
        "(dynamic-trial)."))
    solved_deg: dict[str, float] | None = Field(None, description=(
        "Hip, knee and ankle flexion (degrees) of the solved static pose: what IK reads when the subject stands "
        "as in the static trial; null for dynamic-trial (no static pose is solved)."))
    measured_deg: dict[str, float | None] | None = Field(None, description=(
        "Hip flexion, knee flexion and ankle dorsiflexion (degrees) of the static frames measured from the "
        "markers before any IK (median over the frames; null per coordinate where its markers are missing): "
        "marker-derived axes, not the model's, so an upright stance reads up to ≈ 20°; null for dynamic-trial "
        "and for a marker set without pelvis, epicondyle and malleolus landmarks."))
    pelvis_widths_mm: dict[str, dict[str, float | None]] | None = Field(None, description=(
        "{static, trial: {ASIS, PSIS: mm}}: the pelvis's marker widths (median) in the static trial and the trial, "
        "which a rigid pelvis keeps unless the markers were placed apart; null without a static trial or for a "
        "marker set without pelvis landmarks."))
    limits: StaticLimits | None = Field(None, description="The limits of the warnings; null for dynamic-trial.")
    trial_id: int | None = Field(description="The static trial's id; null for a standing window or the trial.")
    frames_used: int | None = Field(None, description="dynamic-trial: the confident frames the lengths are from.")
    segments: dict[str, SegmentScale] | None = Field(None, description="dynamic-trial: by measurement.")
    placement: dict[str, LegPlacement] | None = Field(None, description=(
        "dynamic-trial: by side (right, left), where the markers were placed; null: the generic marker "
        "set's places."))
    expected_error: ScalingError | None = Field(None, description="dynamic-trial: its measured error; null where "
                                                "not measured for this marker set.")
    heading: Heading | None = Field(None, description="static-trial: the static trial's own turn (by its facing).")


class KinematicsSubject(BaseModel):
    height_m: float
    mass_kg: float


class KinematicsDocument(BaseModel):
    """OpenSim scaling and inverse kinematics of the trial's markers, shaped for charts."""

    format: Literal["anatomocap-kinematics"]
    version: int
    marker_set: str
    model: str
    subject: KinematicsSubject
    static: StaticPose
    heading: Heading | None = Field(None, description="The trial's turn; null in a summary written before turns.")
    frames: int
    frame_rate: float
    coordinates: dict[str, CoordinateSummary]
    mean_rmse_deg: float | None
    reference: str | None = Field(description="What the RMSE is against; null without a reference.")
    time_s: list[float]
    angles_deg: dict[str, list[float]] = Field(description="Per rotational coordinate, one value a frame.")
    ik_residuals_mm: IkResiduals
    ik_seconds: float
    ik_ms_per_frame: float
    simulated: bool
    gait: GaitDocument
    expected_error: ExpectedError
    warnings: list[KinematicsWarning] = Field(description="Problems with the static pose, each named.")


class GaitFile(GaitDocument):
    """``gait.json``: the summary's ``gait`` with the angles' expected error and the static pose's warnings."""

    expected_error: ExpectedError
    warnings: list[KinematicsWarning]
