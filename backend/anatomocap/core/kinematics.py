"""Joint kinematics, the pure part: subject data, the choice of a standing pose, joint-angle tables and their
comparison. OpenSim's scaling and inverse kinematics, which work through files, live in
``anatomocap.pipeline.kinematics``.

Angles are degrees (OpenSim's ``.mot`` with ``inDegrees=yes``); translations of the pelvis are metres.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from anatomocap.core.errors import InvalidConfig, InvalidSubject, InvalidTrajectories, MissingMarkers, NoStaticPose
from anatomocap.core.static_posture import POSTURE_JOINTS
from anatomocap.core.trajectories import Trajectories

#: Pelvis translations: in metres, not compared as angles.
TRANSLATIONS = ("pelvis_tx", "pelvis_ty", "pelvis_tz")


@dataclass(frozen=True)
class Subject:
    """Height (m) and mass (kg) of the person; ScaleTool sets the model's mass to ``mass_kg``.

    Raises:
        InvalidSubject: a value missing, not finite or outside 0.5–2.5 m / 10–300 kg.
    """

    height_m: float | None
    mass_kg: float | None

    def __post_init__(self) -> None:
        for name, value, low, high in (("height_m", self.height_m, 0.5, 2.5), ("mass_kg", self.mass_kg, 10, 300)):
            if value is None:
                raise InvalidSubject.missing_measurements([name], "Joint angles", field=name)
            if not math.isfinite(value) or not low <= value <= high:
                raise InvalidSubject.out_of_range(name, value, low, high, "Joint angles")


#: Joints a static trial holds at their anatomical neutral (0°, both sides) while OpenSim's MarkerPlacer solves
#: the static pose: hip flexion, knee and ankle, as OpenCap's scaling setup does (``ALGORITHMS.md`` §9).
STATIC_NEUTRAL_JOINTS = ("hip_flexion", "knee_angle", "ankle_angle")
#: OpenCap's weight of those coordinate tasks (``Setup_scaling_*.xml``: 0.1, against marker weights of 10).
STATIC_NEUTRAL_WEIGHT = 0.1
#: Joint angles (degrees, flexion and dorsiflexion positive) at mid-stance of normal walking, the frame in which
#: the stance knee is straightest: Perry & Burnfield, *Gait Analysis: Normal and Pathological Function* (2nd ed.,
#: 2010), Rancho Los Amigos phases — the hip extends to neutral, the knee to ≈ 5° of flexion, the ankle
#: dorsiflexes to ≈ 5°. Measured as ``dynamic_neutral_deg`` it was worse than 0° (RRIS walk, video path: knee
#: offsets +7.6 / +9.0° against +2.8 / +4.6°, docs/kinematics-static-pose.md), so it is not the default.
MID_STANCE_DEG = (("hip_flexion", 0.0), ("knee_angle", 5.0), ("ankle_angle", 5.0))

#: :attr:`KinematicsConfig.static_posture_limit_deg`'s default (degrees): 1.4× the largest reading of the real
#: upright statics, rounded up to 5°. Those read (``core.static_posture``, the mocap markers and OpenCap's
#: augmented markers of SIMULATED video of them, seeds 0 and 1, both triangulations): hip flexion −10.2 … +21.1°,
#: knee 0.6 … 18.0°, ankle −2.8 … +10.6° (rris-static.tsv: hip 21.1 / 19.3°, knee 13.6 / 11.1°, ankle 8.5°
#: with its own markers, knee 18.0 / 12.9° augmented; biobuddy-static.c3d: hip 3.9 / 2.1°, knee 4.8 / 0.6°,
#: ankle −2.8 / −2.2°, hip −10° augmented; docs/kinematics-static-pose.md, "Bad input").
STATIC_POSTURE_LIMIT_DEG = (("hip_flexion", 30.0), ("knee_angle", 25.0), ("ankle_angle", 15.0))


@dataclass(frozen=True)
class KinematicsConfig:
    """Parameters of the kinematics stage.

    Attributes:
        min_frames: fewest frames of a dynamic trial.
        standing_window_s: length of the standing window sought in a trial without a static trial.
        standing_speed_m_s: largest mean marker speed of a window taken as standing.
        walking_speed_m_s: the pelvis's mean horizontal speed above which the trial is a walk (gait report).
        dynamic_fastest_share: scaling from a dynamic trial: the share of its frames, the fastest, left out
            (motion blur and the detector's worst frames; Pose2Sim leaves out 10 %).
        dynamic_trim_share: scaling from a dynamic trial: the share of each marker distance's values cut from
            each end before the mean (0.25: the interquartile mean; Pose2Sim's ``trimmed_extrema_percent`` 50).
        static_neutral: joints (model coordinates without the ``_r``/``_l`` side) the static pose holds at 0°
            while the MarkerPlacer solves it, so that the static trial is the anatomical neutral of every later
            angle, for every marker set alike (markerless and marker-based); the setup files' own coordinate
            tasks are replaced; a static trial's placement applies the IK setup's own coordinate tasks too
            (lumbar flexion at 0°, weight 0.1), so that the static is solved with the priors of every trial
            frame (the per-leg placement on a dynamic trial does not: ``opensim_tools._hold_neutral``). Empty:
            no coordinate task of the legs, the static pose's legs are whatever the markers alone give.
            ``None``: the setup files' own tasks (the previous default, preset ``setup-files``: the wheel's
            ``Scaling_Setup_Pose2Sim_LSTM.xml`` leaves hips and knees free, ``Scaling_Setup_RRIS40.xml``
            holds knees and ankles), so that markerless and marker-based trials get different zeros.
        static_neutral_weight: weight of those coordinate tasks (radians², against markers' metres²).
        dynamic_placement: scaling from a dynamic trial: place the markers on the scaled model (MarkerPlacer)
            once per side, in that side's most upright frames (:func:`upright_frame`), that side's
            :attr:`static_neutral` joints held at :attr:`dynamic_neutral_deg`; ``False``: no MarkerPlacer,
            the generic marker set's places (Pose2Sim's way).
        dynamic_still_foot_share: the share of the trial's frames, those in which the side's foot moves
            slowest, among which its upright frame is sought (the foot flat on the ground: stance).
        dynamic_window_frames: frames of the window the MarkerPlacer averages around each upright frame, and
            of the moving mean of the knee angle and foot speed that choose it.
        dynamic_search_rate_hz: the rate (frames per second, at most) of the IK with the generic marker places
            whose knee angles choose the upright frames: the trial is solved every ``⌊frame_rate / this⌋``-th
            frame and the knee angle interpolated between (15 Hz: ≈ 16 samples of a 1.1 s stride, the stance
            knee's straightest phase spans ≈ 10 % of it; a 60 fps trial is solved on a quarter of its frames).
        dynamic_neutral_deg: {joint: degrees} the upright frame's joints are held at; joints not listed are
            held at 0° (the default: all; :data:`MID_STANCE_DEG`, the literature's mid-stance angles, measured
            worse).
        static_bent_limit_deg: a held joint of the solved static pose beyond ± this (degrees) is warned about
            (:func:`static_warnings`). 5°: the benchmark's statics solve within 0.6° of the neutral
            (docs/benchmarks.md, kinematics), and 5–10° is what crouch, stiff-knee and recurvatum readings are
            decided on (issue #29), so a neutral off by more changes a clinical reading. It cannot catch a
            static that really is bent: the hold brings that pose to 0° too (``static_posture_limit_deg`` does).
        static_pelvis_mismatch_m: a static trial whose pelvis marker width (RASIS–LASIS or RPSIS–LPSIS,
            median over the frames) differs from the trial's by more than this (metres) is warned about: the
            markers were placed apart between the two recordings (the pelvis is rigid). 0.015 m: RRIS's static
            and walk agree within 1.6 mm (its own markers), 5.4 mm (augmented, SIMULATED video), while
            biobuddy's differ by 32.7 / 20.9 mm (ASIS / PSIS; 28.4 / 10.7 mm augmented), a static whose
            placement gives its trial a +7.4° ankle offset (2026-12-25, issue #29).
        static_posture_limit_deg: {joint: degrees}: a joint of the static trial's posture measured from its
            markers (:mod:`anatomocap.core.static_posture`, before any IK) beyond ± this is warned about
            (``bent-static``, :func:`static_warnings`). Hip 30°, knee 25°, ankle 15°
            (:data:`STATIC_POSTURE_LIMIT_DEG`: margin above what real upright statics read, up to 21° at the
            hip and 18° at the knee, since marker-derived axes are not the model's): a knee bent ≳ 10–25°
            beyond what the person's upright stance reads is caught, a smaller bend is not. Warned, not
            refused: the static is still taken as the neutral, so that joint's angles are offset by about the
            bend, and the warning says so.
        static_min_s: a static trial that lasts less than this (seconds, last frame's time less the first's)
            is warned about (``static-too-short``). 1 s: OpenCap seeks a static window of at least 1 s
            (opencap-core ``utils.getScaleTimeRange``, ``timeRange_min = 1``, ``sf + 1`` frames; ALGORITHMS.md
            §9). Warned, not refused: the pose is still scaled from and taken as the neutral. A standing window
            is not warned about: its length is this configuration's :attr:`standing_window_s`, not the
            recording's, and the summary names it as the source.
        static_still_limit_m: a static trial whose most moving required marker's 95th-percentile distance from
            its median place exceeds this (metres) is warned about as not still. 0.06 m: 1.5× the largest such
            figure of the benchmark's statics seen through the video path (39 mm, an elbow marker of the
            augmented biobuddy static; the mocap statics themselves: ≤ 7 mm).
    """

    min_frames: int = 10
    standing_window_s: float = 0.5
    standing_speed_m_s: float = 0.05
    walking_speed_m_s: float = 0.3
    dynamic_fastest_share: float = 0.1
    dynamic_trim_share: float = 0.25
    static_neutral: tuple[str, ...] | None = STATIC_NEUTRAL_JOINTS
    static_neutral_weight: float = STATIC_NEUTRAL_WEIGHT
    dynamic_placement: bool = True
    dynamic_still_foot_share: float = 0.3
    dynamic_window_frames: int = 9
    dynamic_search_rate_hz: float = 15.0
    dynamic_neutral_deg: tuple[tuple[str, float], ...] = ()
    static_bent_limit_deg: float = 5.0
    static_posture_limit_deg: tuple[tuple[str, float], ...] = STATIC_POSTURE_LIMIT_DEG
    static_pelvis_mismatch_m: float = 0.015
    static_still_limit_m: float = 0.06
    static_min_s: float = 1.0

    def __post_init__(self) -> None:
        if self.min_frames < 2 or self.standing_window_s <= 0 or self.standing_speed_m_s <= 0:
            raise InvalidConfig("kinematics: min_frames ≥ 2, standing_window_s > 0 and standing_speed_m_s > 0",
                                field="kinematics")
        if not (0 <= self.dynamic_fastest_share < 1 and 0 <= self.dynamic_trim_share < 0.5):
            raise InvalidConfig("kinematics: dynamic_fastest_share in [0, 1) and dynamic_trim_share in [0, 0.5)",
                                field="kinematics")
        if self.static_neutral is not None:
            object.__setattr__(self, "static_neutral", tuple(self.static_neutral))
        unknown = [j for j in self.static_neutral or () if j not in STATIC_NEUTRAL_JOINTS]
        if unknown:
            raise InvalidConfig(f"kinematics: static_neutral joints {unknown} are not among "
                                f"{list(STATIC_NEUTRAL_JOINTS)}", field="static_neutral")
        if not 0 < self.dynamic_still_foot_share <= 1 or self.dynamic_window_frames < 1:
            raise InvalidConfig("kinematics: dynamic_still_foot_share in (0, 1] and dynamic_window_frames ≥ 1",
                                field="kinematics")
        if not self.dynamic_search_rate_hz > 0:
            raise InvalidConfig("kinematics: dynamic_search_rate_hz > 0", field="dynamic_search_rate_hz")
        object.__setattr__(self, "dynamic_neutral_deg", tuple((str(j), float(v)) for j, v in
                                                              dict(self.dynamic_neutral_deg).items()))
        unknown = [j for j, v in self.dynamic_neutral_deg if j not in STATIC_NEUTRAL_JOINTS or not math.isfinite(v)]
        if unknown:
            raise InvalidConfig(f"kinematics: dynamic_neutral_deg joints {unknown} are not among "
                                f"{list(STATIC_NEUTRAL_JOINTS)} or their angle is not finite",
                                field="dynamic_neutral_deg")
        object.__setattr__(self, "static_posture_limit_deg", tuple((str(j), float(v)) for j, v in
                                                                   dict(self.static_posture_limit_deg).items()))
        limits = dict(self.static_posture_limit_deg)
        if sorted(limits) != sorted(POSTURE_JOINTS) or not all(math.isfinite(v) and v > 0 for v in limits.values()):
            raise InvalidConfig(f"kinematics: static_posture_limit_deg must give each of {list(POSTURE_JOINTS)} a "
                                f"limit > 0, got {limits}", field="static_posture_limit_deg")
        if not math.isfinite(self.static_neutral_weight) or self.static_neutral_weight <= 0:
            raise InvalidConfig(f"kinematics: static_neutral_weight must be > 0, got {self.static_neutral_weight}",
                                field="static_neutral_weight")
        for name in ("static_bent_limit_deg", "static_still_limit_m", "static_pelvis_mismatch_m", "static_min_s"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                raise InvalidConfig(f"kinematics: {name} must be > 0, got {value}", field=name)

    def neutral_coordinates(self) -> tuple[str, ...] | None:
        """The model coordinates held at 0° in the static pose (both sides of :attr:`static_neutral`), or
        ``None`` for the setup files' own tasks."""
        if self.static_neutral is None:
            return None
        return tuple(f"{joint}_{side}" for joint in self.static_neutral for side in "rl")

    def to_dict(self) -> dict:
        return {"min_frames": self.min_frames, "standing_window_s": self.standing_window_s,
                "standing_speed_m_s": self.standing_speed_m_s, "walking_speed_m_s": self.walking_speed_m_s,
                "dynamic_fastest_share": self.dynamic_fastest_share,
                "dynamic_trim_share": self.dynamic_trim_share,
                "static_neutral": None if self.static_neutral is None else list(self.static_neutral),
                "static_neutral_weight": self.static_neutral_weight, "dynamic_placement": self.dynamic_placement,
                "dynamic_still_foot_share": self.dynamic_still_foot_share,
                "dynamic_window_frames": self.dynamic_window_frames,
                "dynamic_neutral_deg": dict(self.dynamic_neutral_deg),
                "static_bent_limit_deg": self.static_bent_limit_deg,
                "static_posture_limit_deg": dict(self.static_posture_limit_deg),
                "static_still_limit_m": self.static_still_limit_m,
                "static_pelvis_mismatch_m": self.static_pelvis_mismatch_m, "static_min_s": self.static_min_s}

    def static_limits(self) -> dict:
        """The summary's ``static.limits``: what :func:`static_warnings` checks the static pose against, for the
        kinematics page to show beside the measured values: ``posture_deg`` {joint: degrees}
        (:attr:`static_posture_limit_deg`), ``pelvis_mismatch_mm`` and ``min_duration_s``."""
        return {"posture_deg": dict(self.static_posture_limit_deg),
                "pelvis_mismatch_mm": round(self.static_pelvis_mismatch_m * 1000, 1),
                "min_duration_s": self.static_min_s}


#: ``setup-files``: the previous default (see :attr:`KinematicsConfig.static_neutral`), kept to compare with.
PRESETS = {"default": KinematicsConfig(), "setup-files": KinematicsConfig(static_neutral=None)}


#: Where the model's scaling comes from, in the order they are tried, and how the summary says it.
SCALING_SOURCES = {
    "static-trial": "scaled from the session's static trial",
    "standing-window": "scaled from a still window of the trial",
    "dynamic-trial": "scaled from the dynamic trial (no static trial and no still window): segment lengths "
                     "over its confident frames, as Pose2Sim scales",
}


@dataclass(frozen=True)
class StaticPose:
    """The frames the model is scaled from: ``source`` is a key of :data:`SCALING_SOURCES`.

    For ``dynamic-trial`` the span is the whole trial and ``mean_speed_m_s`` the mean speed of the frames
    the segment lengths come from (:func:`dynamic_segment_lengths`).
    """

    source: str
    start_s: float
    end_s: float
    mean_speed_m_s: float
    motion: StaticMotion | None = None

    def to_dict(self) -> dict:
        document = {"source": self.source, "description": SCALING_SOURCES[self.source],
                    "start_s": round(self.start_s, 6), "end_s": round(self.end_s, 6),
                    "mean_speed_m_s": round(self.mean_speed_m_s, 6)}
        if self.motion is not None:
            document["motion"] = self.motion.to_dict()
        return document


@dataclass(frozen=True)
class StaticMotion:
    """How much a static trial moves: the required marker farthest from its median place (the 95th percentile
    of its distance over the frames, so a few jittered frames do not count), metres."""

    marker: str
    p95_m: float

    def to_dict(self) -> dict:
        return {"marker": self.marker, "p95_mm": round(self.p95_m * 1000, 1)}


def static_motion(markers: Trajectories, required: Sequence[str]) -> StaticMotion:
    """:class:`StaticMotion` of ``required`` in ``markers`` (F, K, 3) metres; frames missing a marker are left
    out of that marker's figure (a marker never seen: NaN, not the most moving)."""
    points = markers.select(required, allow_missing=True).points
    with warnings.catch_warnings():   # a marker never seen has an all-NaN column: its figure is NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        distance = np.linalg.norm(points - np.nanmedian(points, axis=0), axis=-1)   # (F, K)
        p95 = np.nanpercentile(distance, 95, axis=0)
    k = int(np.nanargmax(np.where(np.isfinite(p95), p95, -np.inf)))
    return StaticMotion(required[k], float(p95[k]))


#: How a measured joint is named in a warning: (joint, word for positive, word for negative, the angle's name).
_POSTURE_WORDS = {"hip_flexion": ("hip", "flexed", "extended", "flexion"),
                  "knee_angle": ("knee", "flexed", "hyperextended", "flexion"),
                  "ankle_angle": ("ankle", "dorsiflexed", "plantarflexed", "dorsiflexion")}


def _bent_measured(coordinate: str, angle: float, limit: float) -> dict:
    """The ``bent-static`` warning of a joint the static trial's markers show bent (``source`` measured)."""
    joint, flexed, extended, quantity = _POSTURE_WORDS[coordinate[:-2]]
    side = {"_r": "right", "_l": "left"}[coordinate[-2:]]
    more_or_less = "less" if angle > 0 else "more"
    return {"type": "bent-static", "source": "measured", "coordinate": coordinate, "angle_deg": round(angle, 1),
            "limit_deg": limit,
            "detail": f"The static trial stands with the {side} {joint} {flexed if angle > 0 else extended} "
                      f"{abs(angle):.1f}° (measured from its markers; limit ±{limit:g}°, above what upright "
                      f"statics read). The static is taken as the anatomical neutral (0°), so every {side} {joint} "
                      f"angle of this trial is measured from that pose and reads {more_or_less} {quantity} than the "
                      f"joint makes, by about the bend (up to {abs(angle):.0f}°; an upright stance reads some degrees "
                      "too): record the static trial again, the person standing upright, knees straight, feet flat."}


def pelvis_mismatches(widths: dict | None, limit_m: float) -> list[dict]:
    """``static-markers-differ`` warnings of the static's and the trial's pelvis widths ({static, trial: {width:
    mm or None}}, or None) more than ``limit_m`` apart, one per width (``marker``: the width's name)."""
    found = []
    limit_mm = round(limit_m * 1000, 1)
    for name, static_mm in ((widths or {}).get("static") or {}).items():
        trial_mm = widths["trial"].get(name)
        if static_mm is None or trial_mm is None or abs(static_mm - trial_mm) <= limit_mm:
            continue
        found.append({"type": "static-markers-differ", "marker": name,
                      "difference_mm": round(static_mm - trial_mm, 1),
                      "limit_mm": limit_mm,
                      "detail": f"The static trial's pelvis is {static_mm:.0f} mm wide between the {name} markers, "
                                f"the trial's {trial_mm:.0f} mm (limit ±{limit_mm:.0f} mm; the pelvis is rigid): the "
                                "markers were placed apart between the two recordings, so the static places the "
                                "model's markers wrongly and every angle of the trial is offset. Use a static trial "
                                "recorded with the same markers, or none (the model is then scaled from the trial)."})
    return found


def _too_short(static: dict, min_s: float) -> list[dict]:
    """The ``static-too-short`` warning of a static trial (``static`` the summary's member: ``source``,
    ``start_s``, ``end_s``) lasting less than ``min_s`` seconds; none for another source."""
    if static.get("source") != "static-trial":
        return []
    duration_s = static["end_s"] - static["start_s"]
    if duration_s >= min_s - 1e-9:                  # a static of exactly min_s, up to rounding of times
        return []
    return [{"type": "static-too-short", "duration_s": round(duration_s, 3), "limit_s": min_s,
             "detail": f"The static trial lasts {duration_s:.2f} s, shorter than the {min_s:g} s OpenCap takes at "
                       "least: its frames are averaged into the segment lengths and the neutral pose (the zero of "
                       "every angle), so a shorter one averages less of the person's sway and the markers' noise. "
                       "The angles are computed; record a static trial of the person standing still for at least "
                       f"{min_s:g} s."}]


def static_warnings(static: dict, config: KinematicsConfig) -> list[dict]:
    """Warnings about the pose the model was scaled from (the summary's ``static`` member), each naming the
    problem; the angles are computed and shown with them (a warning, not a refusal):

    - ``bent-static`` (``source`` measured): a joint of the static trial's posture measured from its markers
      (``measured_deg``, :func:`anatomocap.core.static_posture.static_posture_deg`) beyond its
      ``config.static_posture_limit_deg``: the person was not standing upright. The static is still taken as
      the neutral, so that joint's angles are offset by about the bend (the warning says by how much);
    - ``bent-static`` (``source`` solved): a held joint of the solved static pose (``solved_deg``) beyond
      ``config.static_bent_limit_deg``, for the coordinates without a measured warning: the markers disagree
      with the model, or nothing was held;
    - ``static-not-still``: a static trial that moves more than ``config.static_still_limit_m``, naming the
      marker and how far;
    - ``static-markers-differ``: a pelvis width of the static trial (``pelvis_widths_mm``) more than
      ``config.static_pelvis_mismatch_m`` from the trial's, naming the width and both values: the markers were
      placed apart between the recordings, so the static places the model's markers wrongly;
    - ``static-too-short``: a static trial (``start_s`` to ``end_s``) shorter than ``config.static_min_s``,
      naming its length and the minimum.

    Returns:
        [{``type``, ``detail`` (a sentence), and ``source``, ``coordinate``, ``angle_deg``, ``limit_deg``, or
        ``marker``, ``motion_mm`` or ``difference_mm``, ``limit_mm``, or ``duration_s``, ``limit_s``}].
    """
    found = _too_short(static, config.static_min_s)
    motion = static.get("motion")
    if motion is not None and motion["p95_mm"] > config.static_still_limit_m * 1000:
        limit_mm = round(config.static_still_limit_m * 1000, 1)
        found.append({"type": "static-not-still", "marker": motion["marker"], "motion_mm": motion["p95_mm"],
                      "limit_mm": limit_mm,
                      "detail": f"The static trial is not still: {motion['marker']} moves up to {motion['p95_mm']:.0f} "
                                f"mm from its median place (95th percentile; limit {limit_mm:.0f} mm). The static "
                                "pose is the zero of every angle: record the static trial again with the person "
                                "standing still."})
    found.extend(pelvis_mismatches(static.get("pelvis_widths_mm"), config.static_pelvis_mismatch_m))
    limits = dict(config.static_posture_limit_deg)
    measured = {coordinate: angle for coordinate, angle in (static.get("measured_deg") or {}).items()
                if angle is not None and abs(angle) > limits[coordinate[:-2]]}
    found.extend(_bent_measured(coordinate, angle, limits[coordinate[:-2]]) for coordinate, angle in measured.items())
    for coordinate, angle in (static.get("solved_deg") or {}).items():
        if angle is not None and abs(angle) > config.static_bent_limit_deg and coordinate not in measured:
            found.append({"type": "bent-static", "source": "solved", "coordinate": coordinate,
                          "angle_deg": round(angle, 1), "limit_deg": config.static_bent_limit_deg,
                          "detail": f"The static pose solved with {coordinate} at {angle:.1f}° (limit "
                                    f"±{config.static_bent_limit_deg:g}°), although the static is taken as the "
                                    "anatomical neutral (0°): the person was probably not standing upright, or the "
                                    f"markers disagree with the model. Every {coordinate} angle of this trial is "
                                    "measured from that pose; check the static trial."})
    return found


def _mean_speed(markers: Trajectories, names: Sequence[str]) -> np.ndarray:
    """(F-1,) mean speed (m/s) of ``names`` between consecutive frames, NaN where one is missing."""
    points = markers.select(names, allow_missing=True).points
    speeds = np.linalg.norm(np.diff(points, axis=0), axis=-1) * markers.frame_rate
    return speeds.mean(axis=1)


def static_pose_of(markers: Trajectories, required: Sequence[str], config: KinematicsConfig, *,
                   static_trial: bool) -> StaticPose:
    """The static pose: the whole static trial, or the stillest window of a dynamic trial.

    Args:
        markers: (F, K, 3) metres.
        required: markers that must all be present in the chosen frames.
        static_trial: ``markers`` is a trial of kind ``static``: the whole trial is used (ScaleTool averages
            it), its mean speed reported, not limited (triangulated markers jitter).

    In a dynamic trial the window is :func:`still_window`'s.

    Raises:
        NoStaticPose: a static trial that never has every required marker; a dynamic trial without a window
            with every required marker, or none slower than ``standing_speed_m_s``.
    """
    speed = _mean_speed(markers, required)
    if static_trial:
        score = float(np.nanmean(speed)) if np.isfinite(speed).any() else math.nan
        if not math.isfinite(score):
            raise NoStaticPose("no static pose: the static trial never has every required marker at once",
                               frames=markers.n_frames)
        return StaticPose("static-trial", float(markers.time_s[0]), float(markers.time_s[-1]), score,
                          static_motion(markers, required))
    pose = still_window(markers, required, config)
    if pose is None:
        sums = _window_speeds(speed, max(1, int(round(config.standing_window_s * markers.frame_rate))))
        if sums.size == 0:
            raise NoStaticPose(f"{markers.n_frames} frames are too few for a static pose", frames=markers.n_frames)
        score = float(sums.min())
        raise NoStaticPose(f"no static pose: in the stillest {config.standing_window_s} s window of the trial "
                           f"the required markers move at {score:.3f} m/s (limit {config.standing_speed_m_s} "
                           "m/s) or are not all present; give a static trial",
                           mean_speed_m_s=score if math.isfinite(score) else None,
                           limit_m_s=config.standing_speed_m_s)
    return pose


def _window_speeds(speed: np.ndarray, window: int) -> np.ndarray:
    """(F-window,) mean of ``speed`` (F-1,) over each run of ``window`` intervals; inf where one is NaN."""
    if len(speed) < window:
        return np.zeros(0)
    return np.convolve(np.nan_to_num(speed, nan=np.inf), np.ones(window), mode="valid") / window


def still_window(markers: Trajectories, required: Sequence[str], config: KinematicsConfig) -> StaticPose | None:
    """The stillest ``config.standing_window_s`` window of a dynamic trial (at least 2 frames), or ``None``
    when no window has every required marker in every frame and a mean speed of at most
    ``config.standing_speed_m_s`` (then the model is scaled from the whole trial,
    :func:`dynamic_segment_lengths`).

    Args:
        markers: (F, K, 3) metres.
        required: markers that must all be present in the window.
    """
    window = max(1, int(round(config.standing_window_s * markers.frame_rate)))
    sums = _window_speeds(_mean_speed(markers, required), window)
    if sums.size == 0:
        return None
    best = int(np.argmin(sums))
    score = float(sums[best])
    if not math.isfinite(score) or score > config.standing_speed_m_s:
        return None
    return StaticPose("standing-window", float(markers.time_s[best]), float(markers.time_s[best + window]), score)


@dataclass(frozen=True)
class SegmentLengths:
    """Distances between marker pairs over a dynamic trial's confident frames (:func:`dynamic_segment_lengths`).

    Attributes:
        pairs: (P,) marker-name pairs, as the scaling setup's measurements list them.
        length_m: (P,) the trimmed mean distance, metres; NaN where a pair has fewer than ``min_frames``.
        spread_m: (P,) the distance's interquartile range over the same frames, metres (NaN likewise).
        frames: (P,) how many frames each distance is from.
        pose: the frames considered: ``dynamic-trial`` over the whole trial, with the mean marker speed of
            the confident frames.
    """

    pairs: tuple[tuple[str, str], ...]
    length_m: np.ndarray
    spread_m: np.ndarray
    frames: np.ndarray
    pose: StaticPose

    def length_of(self, pair: tuple[str, str]) -> float:
        return float(self.length_m[self.pairs.index(pair)])


def dynamic_segment_lengths(markers: Trajectories, pairs: Sequence[tuple[str, str]],
                            config: KinematicsConfig) -> SegmentLengths:
    """Marker distances of a trial in which the person moves, for scaling without a static pose.

    Pose2Sim's way (``Pose2Sim.kinematics.perform_scaling``, read, not copied): the segment lengths are
    robust statistics over the trial instead of one averaged pose. The frames are the confident ones: the
    ``config.dynamic_fastest_share`` fastest (by the mean speed of the pairs' markers, m/s) are left out —
    a detector errs most there; then per pair the distance in every remaining frame where both markers are
    present, its ``config.dynamic_trim_share`` lowest and highest values cut (outliers, and the few frames
    where a pair spanning a joint is far from its usual configuration) and the rest averaged. A pair on one
    rigid body has the same length in every pose, so this is its length; one that spans a joint (e.g. ASIS
    to the lateral epicondyle) gets its length in the trial's typical pose, not in the upright one, which is
    the main error of the method (``docs/benchmarks.md``, "Kinematics without a static trial").

    Args:
        markers: (F, K, 3) metres.
        pairs: (P,) marker-name pairs; pairs with a marker absent from ``markers`` get NaN.

    Raises:
        NoStaticPose: no pair has ``config.min_frames`` confident frames with both markers.
    """
    names = sorted({n for pair in pairs for n in pair if n in markers.names})
    points = markers.select(names, allow_missing=True).points if names else np.zeros((markers.n_frames, 0, 3))
    step = np.linalg.norm(np.diff(points, axis=0), axis=-1) * markers.frame_rate          # (F-1, N)
    padded = np.full((markers.n_frames + 1, len(names)), np.nan)
    padded[1:-1] = step
    with warnings.catch_warnings():   # all-NaN rows (no marker present) are expected: their speed is NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        frame_speed = np.nanmean(np.nanmean(np.stack([padded[:-1], padded[1:]]), axis=0), axis=1)   # (F,)
    known = np.isfinite(frame_speed)
    confident = known.copy()
    if known.any():
        confident &= frame_speed <= np.quantile(frame_speed[known], 1.0 - config.dynamic_fastest_share)
    lengths, spreads, counts = [], [], []
    for a, b in pairs:
        values = np.zeros(0)
        if a in names and b in names:
            d = np.linalg.norm(points[:, names.index(a)] - points[:, names.index(b)], axis=-1)[confident]
            values = np.sort(d[np.isfinite(d)])
        counts.append(len(values))
        if len(values) < config.min_frames:
            lengths.append(math.nan)
            spreads.append(math.nan)
            continue
        cut = int(len(values) * config.dynamic_trim_share)
        lengths.append(float(values[cut:len(values) - cut].mean()))
        q25, q75 = np.quantile(values, [0.25, 0.75])
        spreads.append(float(q75 - q25))
    if not any(c >= config.min_frames for c in counts):
        raise NoStaticPose(f"no static pose: no static trial, no still window, and fewer than {config.min_frames} "
                           "confident frames with the scaling markers to scale from the trial itself",
                           frames=markers.n_frames, confident_frames=int(confident.sum()))
    pose = StaticPose("dynamic-trial", float(markers.time_s[0]), float(markers.time_s[-1]),
                      float(frame_speed[confident].mean()))
    return SegmentLengths(tuple((a, b) for a, b in pairs), np.array(lengths), np.array(spreads),
                          np.array(counts), pose)


def _moving_mean(values: np.ndarray, window: int) -> np.ndarray:
    """(F,) centred moving mean over ``window`` frames of the finite values (NaN where none)."""
    kernel = np.ones(window)
    known = np.isfinite(values)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (np.convolve(np.where(known, values, 0.0), kernel, mode="same")
                / np.convolve(known.astype(float), kernel, mode="same"))


def upright_frame(knee_deg: np.ndarray, foot_speed_m_s: np.ndarray, still_share: float, window: int = 1) -> int:
    """The frame in which one leg is most upright in a trial without a static pose: the straightest knee
    among the frames in which that side's foot moves slowest (its ``still_share`` slowest frames: the foot
    flat on the ground). In a walk that is mid-stance (the knee's stance minimum, ≈ 20–30 % of the gait
    cycle); the foot condition keeps out heel strike, where the knee is as straight but the hip flexed by
    ≈ 25–30°. Only the order of ``knee_deg`` matters, so a constant offset (IK before the markers are placed)
    does not change the choice.

    Args:
        knee_deg: (F,) knee flexion, degrees (NaN where unknown).
        foot_speed_m_s: (F,) the side's foot markers' mean speed, m/s (NaN where unknown).
        still_share: in (0, 1].
        window: both signals are first averaged over this many frames (triangulation noise).

    Raises:
        NoStaticPose: no frame has both values.
    """
    knee_deg, foot_speed_m_s = _moving_mean(knee_deg, window), _moving_mean(foot_speed_m_s, window)
    known = np.isfinite(knee_deg) & np.isfinite(foot_speed_m_s)
    if not known.any():
        raise NoStaticPose("no static pose: no frame of the trial has both the knee angle and the foot's speed "
                           "to choose an upright frame from", frames=int(len(knee_deg)))
    still = known & (foot_speed_m_s <= np.quantile(foot_speed_m_s[known], still_share))
    return int(np.argmin(np.where(still, knee_deg, np.inf)))


def check_trial(markers: Trajectories, required: Sequence[str], config: KinematicsConfig, what: str) -> None:
    """Raise if a trial cannot go through IK: too few frames, or required markers never present.

    Raises:
        InvalidTrajectories: fewer than ``config.min_frames`` frames.
        MissingMarkers: required markers absent or never present (named in ``missing``).
    """
    if markers.n_frames < config.min_frames:
        raise InvalidTrajectories(f"the {what} has {markers.n_frames} frames; kinematics needs at least "
                                  f"{config.min_frames}", frames=markers.n_frames, min_frames=config.min_frames)
    missing = [n for n in required if n not in markers.names
               or not np.isfinite(markers.marker(n)).all(axis=-1).any()]
    if missing:
        raise MissingMarkers(f"the {what} lacks markers the marker set needs: {missing}", missing=missing)


@dataclass(frozen=True)
class JointAngles:
    """Generalised coordinates over time, as IK writes them.

    Attributes:
        time_s: (F,) seconds.
        names: (C,) coordinate names of the model.
        values: (F, C) degrees for rotations, metres for ``TRANSLATIONS``.
        metadata: provenance.
    """

    time_s: np.ndarray
    names: tuple[str, ...]
    values: np.ndarray
    metadata: dict = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        return self.values[:, self.names.index(name)]

    @property
    def rotations(self) -> tuple[str, ...]:
        return tuple(n for n in self.names if n not in TRANSLATIONS)

    def at(self, time_s: np.ndarray) -> np.ndarray:
        """(len(time_s), C) values linearly interpolated at ``time_s``, NaN outside this table's time span."""
        out = np.full((len(time_s), len(self.names)), np.nan)
        inside = (time_s >= self.time_s[0] - 1e-9) & (time_s <= self.time_s[-1] + 1e-9)
        for c in range(len(self.names)):
            out[inside, c] = np.interp(time_s[inside], self.time_s, self.values[:, c])
        return out


def coordinate_summary(angles: JointAngles, reference: JointAngles | None = None) -> dict[str, dict]:
    """Per rotational coordinate: ``range_deg`` [min, max] and, with a reference, ``rmse_deg`` over the
    frames both cover (the reference interpolated at ``angles.time_s``) and ``bias_deg``, the mean of
    (angle − reference); both ``None`` without a reference.

    The RMSE is taken after nothing else: no offset removal, so a static offset counts as error (``bias_deg``
    tells how much of it is one).
    """
    ref = reference.at(angles.time_s) if reference is not None else None
    summary = {}
    for name in angles.rotations:
        values = angles.column(name)
        entry = {"range_deg": [round(float(np.nanmin(values)), 4), round(float(np.nanmax(values)), 4)],
                 "rmse_deg": None, "bias_deg": None}
        if ref is not None and name in reference.names:
            diff = values - ref[:, reference.names.index(name)]
            diff = diff[np.isfinite(diff)]
            if diff.size:
                entry["rmse_deg"] = round(float(np.sqrt(np.mean(diff ** 2))), 4)
                entry["bias_deg"] = round(float(np.mean(diff)), 4)
        summary[name] = entry
    return summary


def mean_rmse_deg(summary: dict[str, dict], names: Sequence[str] | None = None) -> float | None:
    """Mean of the coordinates' ``rmse_deg`` (those in ``names`` when given), ``None`` without any."""
    values = [v["rmse_deg"] for k, v in summary.items() if v["rmse_deg"] is not None
              and (names is None or k in names)]
    return round(float(np.mean(values)), 4) if values else None
