"""Joint kinematics, the pure part: subject data, the choice of a standing pose, joint-angle tables and their
comparison. OpenSim's scaling and inverse kinematics, which work through files, live in
``anatomocap.pipeline.kinematics``.

Angles are degrees (OpenSim's ``.mot`` with ``inDegrees=yes``); translations of the pelvis are metres.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from anatomocap.core.errors import InvalidConfig, InvalidSubject, InvalidTrajectories, MissingMarkers, NoStaticPose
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
                raise InvalidSubject(f"the subject's {name} is needed for kinematics (scaling sets the model's "
                                     "mass and reports the height)", field=name)
            if not math.isfinite(value) or not low <= value <= high:
                raise InvalidSubject(f"{name} = {value} is outside {low}–{high}", field=name, value=value)


#: Joints a static trial holds at their anatomical neutral (0°, both sides) while OpenSim's MarkerPlacer solves
#: the static pose: hip flexion, knee and ankle, as OpenCap's scaling setup does (``ALGORITHMS.md`` §9).
STATIC_NEUTRAL_JOINTS = ("hip_flexion", "knee_angle", "ankle_angle")
#: OpenCap's weight of those coordinate tasks (``Setup_scaling_*.xml``: 0.1, against marker weights of 10).
STATIC_NEUTRAL_WEIGHT = 0.1


@dataclass(frozen=True)
class KinematicsConfig:
    """Parameters of the kinematics stage.

    Attributes:
        min_frames: fewest frames of a dynamic trial.
        standing_window_s: length of the standing window sought in a trial without a static trial.
        standing_speed_m_s: largest mean marker speed of a window taken as standing.
        walking_speed_m_s: the pelvis's mean horizontal speed above which the trial is a walk (gait report).
        static_neutral: joints (model coordinates without the ``_r``/``_l`` side) the static pose holds at 0°
            while the MarkerPlacer solves it, so that the static trial is the anatomical neutral of every later
            angle, for every marker set alike (markerless and marker-based); the setup files' own coordinate
            tasks are replaced. Empty: no coordinate task, the static pose is whatever the markers alone give.
            ``None``: the setup files' own tasks (the previous default, preset ``setup-files``: the wheel's
            ``Scaling_Setup_Pose2Sim_LSTM.xml`` leaves hips and knees free, ``Scaling_Setup_RRIS40.xml``
            holds knees and ankles), so that markerless and marker-based trials get different zeros.
        static_neutral_weight: weight of those coordinate tasks (radians², against markers' metres²).
    """

    min_frames: int = 10
    standing_window_s: float = 0.5
    standing_speed_m_s: float = 0.05
    walking_speed_m_s: float = 0.3
    static_neutral: tuple[str, ...] | None = STATIC_NEUTRAL_JOINTS
    static_neutral_weight: float = STATIC_NEUTRAL_WEIGHT

    def __post_init__(self) -> None:
        if self.min_frames < 2 or self.standing_window_s <= 0 or self.standing_speed_m_s <= 0:
            raise InvalidConfig("kinematics: min_frames ≥ 2, standing_window_s > 0 and standing_speed_m_s > 0",
                                field="kinematics")
        if self.static_neutral is not None:
            object.__setattr__(self, "static_neutral", tuple(self.static_neutral))
        unknown = [j for j in self.static_neutral or () if j not in STATIC_NEUTRAL_JOINTS]
        if unknown:
            raise InvalidConfig(f"kinematics: static_neutral joints {unknown} are not among "
                                f"{list(STATIC_NEUTRAL_JOINTS)}", field="static_neutral")
        if not math.isfinite(self.static_neutral_weight) or self.static_neutral_weight <= 0:
            raise InvalidConfig(f"kinematics: static_neutral_weight must be > 0, got {self.static_neutral_weight}",
                                field="static_neutral_weight")

    def neutral_coordinates(self) -> tuple[str, ...] | None:
        """The model coordinates held at 0° in the static pose (both sides of :attr:`static_neutral`), or
        ``None`` for the setup files' own tasks."""
        if self.static_neutral is None:
            return None
        return tuple(f"{joint}_{side}" for joint in self.static_neutral for side in "rl")

    def to_dict(self) -> dict:
        return {"min_frames": self.min_frames, "standing_window_s": self.standing_window_s,
                "standing_speed_m_s": self.standing_speed_m_s, "walking_speed_m_s": self.walking_speed_m_s,
                "static_neutral": None if self.static_neutral is None else list(self.static_neutral),
                "static_neutral_weight": self.static_neutral_weight}


#: ``setup-files``: the previous default (see :attr:`KinematicsConfig.static_neutral`), kept to compare with.
PRESETS = {"default": KinematicsConfig(), "setup-files": KinematicsConfig(static_neutral=None)}


@dataclass(frozen=True)
class StaticPose:
    """The frames the model is scaled from: ``source`` is ``static-trial`` or ``standing-window``."""

    source: str
    start_s: float
    end_s: float
    mean_speed_m_s: float

    def to_dict(self) -> dict:
        return {"source": self.source, "start_s": round(self.start_s, 6), "end_s": round(self.end_s, 6),
                "mean_speed_m_s": round(self.mean_speed_m_s, 6)}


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

    In a dynamic trial the window is ``config.standing_window_s`` long (at least 2 frames); its score is the
    mean speed of the required markers, every one present in every frame of it.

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
        return StaticPose("static-trial", float(markers.time_s[0]), float(markers.time_s[-1]), score)
    window = max(1, int(round(config.standing_window_s * markers.frame_rate)))
    if len(speed) < window:
        raise NoStaticPose(f"{markers.n_frames} frames are too few for a static pose", frames=markers.n_frames)
    sums = np.convolve(np.nan_to_num(speed, nan=np.inf), np.ones(window), mode="valid") / window
    best = int(np.argmin(sums))
    score = float(sums[best])
    if not math.isfinite(score) or score > config.standing_speed_m_s:
        raise NoStaticPose(f"no static pose: in the stillest {config.standing_window_s} s window of the trial "
                           f"the required markers move at {score:.3f} m/s (limit {config.standing_speed_m_s} "
                           "m/s) or are not all present; give a static trial",
                           mean_speed_m_s=score if math.isfinite(score) else None,
                           limit_m_s=config.standing_speed_m_s)
    return StaticPose("standing-window", float(markers.time_s[best]),
                      float(markers.time_s[best + window]), score)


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
