"""Joint centres from anatomical markers (ALGORITHMS.md §4; paper §IV-C).

The paper derives 12 joint centres from its 40 virtual markers, and the ground-truth joint centres from the
marker-based markers with the same formulas. This module is that one set of formulas; it works on any
:class:`Trajectories` carrying RRIS40 labels (``MARKERSET.md``), virtual markers and ground truth alike.

Rules (u(v) = v / ‖v‖, mid(a, b) = (a + b) / 2), per side s ∈ {R, L}:

- Hip (``sHJC``): Bell & Brand regression in the CODA pelvis frame as C-Motion defines it [C-Motion, "Hip
  Joint Landmarks", Visual3D wiki; Bell, Pedersen & Brand, J. Biomech. 23(6):617-621, 1990]:
  S = mid(RPSIS, LPSIS), O = mid(RASIS, LASIS), X = u(RASIS − LASIS) (to the right),
  Z = u(X × (O − S)) (up, normal to the plane of both ASIS and mid-PSIS), Y = Z × X (anterior),
  d = ‖RASIS − LASIS‖; sHJC = O + d(±a X − b Y − c Z), + for the right side, with (a, b, c) the lateral,
  posterior and inferior coefficients of :class:`JointCentreConfig`.
- Shoulder (``sSJC``), after the Rab upper-extremity model [C-Motion, "Tutorial: Rab Upper Extremity Model",
  Visual3D wiki; Rab, Petuskey & Bagley, Gait Posture 15(2):113-119, 2002]: the joint centre lies below the
  acromion marker along the thorax long axis by ``shoulder_fraction`` × ‖RACR − LACR‖. The thorax long axis is
  defined here as T = u(mid(STER, C7) − mid(XPRO, T10)), pointing up (ISB thorax, Wu et al. 2005, with T10 in
  place of ISB's T8 because T10 is the RRIS40 marker); sSJC = sACR − f ‖RACR − LACR‖ T. This rule and its
  0.17 default are the commonly quoted reading of the Rab model; they were NOT verified against Rab et al.
  2002, and :func:`joint_centres` says so in its metadata.
- Knee ``sKJC`` = mid(sFLE, sFME); ankle ``sAJC`` = mid(sFAL, sTAM); elbow ``sEJC`` = mid(sHLE, sHME);
  wrist ``sWJC`` = mid(sRSP, sUSP) (paper §IV-C).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from anatomocap.core.errors import InvalidConfig, InvalidTrajectories
from anatomocap.core.trajectories import Trajectories

#: The 12 joint centres, in output order.
JOINT_CENTRE_NAMES: tuple[str, ...] = (
    "RHJC", "LHJC", "RKJC", "LKJC", "RAJC", "LAJC", "RSJC", "LSJC", "REJC", "LEJC", "RWJC", "LWJC",
)

#: Input markers each joint centre needs.
JOINT_CENTRE_INPUTS: dict[str, tuple[str, ...]] = {
    **{f"{s}HJC": ("RASIS", "LASIS", "RPSIS", "LPSIS") for s in "RL"},
    **{f"{s}KJC": (f"{s}FLE", f"{s}FME") for s in "RL"},
    **{f"{s}AJC": (f"{s}FAL", f"{s}TAM") for s in "RL"},
    **{f"{s}SJC": ("RACR", "LACR", "STER", "C7", "XPRO", "T10") for s in "RL"},
    **{f"{s}EJC": (f"{s}HLE", f"{s}HME") for s in "RL"},
    **{f"{s}WJC": (f"{s}RSP", f"{s}USP") for s in "RL"},
}

#: Every marker some joint centre needs, sorted.
_ALL_INPUTS: tuple[str, ...] = tuple(sorted({label for labels in JOINT_CENTRE_INPUTS.values() for label in labels}))

_HIP_SOURCE_C_MOTION = ("Bell & Brand hip joint centre in the CODA pelvis frame, coefficients of C-Motion's "
                        "Visual3D wiki 'Hip Joint Landmarks' (0.36 lateral, 0.19 posterior, 0.30 inferior "
                        "x ASIS distance); Bell, Pedersen & Brand, J. Biomech. 23(6):617-621, 1990")
_HIP_SOURCE_BELL_1990 = ("Bell, Pedersen & Brand, J. Biomech. 23(6):617-621, 1990, as its abstract is "
                         "quoted: 22 % posterior, 30 % inferior, 14 % medial of the ASIS (= 36 % lateral of "
                         "mid-ASIS) x ASIS distance, applied in the CODA pelvis frame")
_SHOULDER_SOURCE = ("Rab upper-extremity model as commonly quoted (C-Motion's Visual3D wiki 'Tutorial: Rab "
                    "Upper Extremity Model'; Rab, Petuskey & Bagley, Gait Posture 15(2):113-119, 2002): "
                    "joint centre below the acromion marker along the thorax long axis by a fraction of the "
                    "acromion-to-acromion width; rule not verified against Rab et al. 2002")


@dataclass(frozen=True)
class JointCentreConfig:
    """Parameters of the joint-centre rules (see the module docstring for the formulas).

    Attributes:
        hip_lateral: lateral offset of each hip centre from mid-ASIS, × ASIS distance (C-Motion: 0.36).
        hip_posterior: posterior offset, × ASIS distance (C-Motion: 0.19; Bell et al. 1990 abstract: 0.22).
        hip_inferior: inferior offset, × ASIS distance (0.30 in both sources).
        shoulder_fraction: distance of the shoulder centre below the acromion marker, × acromion-to-acromion
            width (0.17, as commonly quoted for the Rab model).
        hip_source, shoulder_source: where the parameters come from, copied into results and reports.

    Presets: :meth:`c_motion` (the default, as in the paper) and :meth:`bell_1990_abstract`.

    Raises:
        InvalidConfig: a coefficient that is not finite or lies outside [0, 1].
    """

    hip_lateral: float = 0.36
    hip_posterior: float = 0.19
    hip_inferior: float = 0.30
    shoulder_fraction: float = 0.17
    hip_source: str = _HIP_SOURCE_C_MOTION
    shoulder_source: str = _SHOULDER_SOURCE

    def __post_init__(self) -> None:
        for name in ("hip_lateral", "hip_posterior", "hip_inferior", "shoulder_fraction"):
            value = float(getattr(self, name))
            if not np.isfinite(value) or not 0.0 <= value <= 1.0:
                raise InvalidConfig(f"joint-centre parameter {name} must lie in [0, 1], got {value}",
                                    parameter=name, value=value)
            object.__setattr__(self, name, value)

    @classmethod
    def c_motion(cls) -> JointCentreConfig:
        """C-Motion's Bell & Brand coefficients (0.36, 0.19, 0.30) and the 0.17 Rab shoulder: the paper's."""
        return cls()

    @classmethod
    def bell_1990_abstract(cls) -> JointCentreConfig:
        """The 22 % posterior offset quoted from the 1990 paper's abstract; other parameters as C-Motion."""
        return cls(hip_posterior=0.22, hip_source=_HIP_SOURCE_BELL_1990)

    def to_dict(self) -> dict:
        """Plain JSON-ready dict of the parameters and their sources."""
        return asdict(self)


#: Named presets of :class:`JointCentreConfig`.
PRESETS: dict[str, JointCentreConfig] = {
    "c-motion": JointCentreConfig.c_motion(),
    "bell-1990-abstract": JointCentreConfig.bell_1990_abstract(),
}


def joint_centre_rules(config: JointCentreConfig) -> dict[str, str]:
    """One sentence per joint centre stating the rule and parameters used, for reports."""
    a, b, c, f = config.hip_lateral, config.hip_posterior, config.hip_inferior, config.shoulder_fraction
    rules = {}
    for s, sign in (("R", "+"), ("L", "-")):
        rules[f"{s}HJC"] = (f"Bell & Brand, CODA pelvis frame: mid-ASIS + ASIS distance x "
                            f"({sign}{a:g} right, -{b:g} anterior, -{c:g} up)")
        rules[f"{s}KJC"] = f"mid({s}FLE, {s}FME)"
        rules[f"{s}AJC"] = f"mid({s}FAL, {s}TAM)"
        rules[f"{s}SJC"] = (f"Rab (not verified against Rab et al. 2002): {s}ACR - {f:g} x |RACR - LACR| "
                            "along the thorax long axis u(mid(STER, C7) - mid(XPRO, T10))")
        rules[f"{s}EJC"] = f"mid({s}HLE, {s}HME)"
        rules[f"{s}WJC"] = f"mid({s}RSP, {s}USP)"
    return {name: rules[name] for name in JOINT_CENTRE_NAMES}


def _unit(v: np.ndarray) -> np.ndarray:
    """Row-wise unit vectors of (F, 3); NaN rows where the norm is zero or NaN."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(norm > 0, v / norm, np.nan)


def _mid(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return 0.5 * (a + b)


def hip_joint_centres(rasis: np.ndarray, lasis: np.ndarray, rpsis: np.ndarray, lpsis: np.ndarray,
                      config: JointCentreConfig) -> tuple[np.ndarray, np.ndarray]:
    """Right and left hip joint centres, Bell & Brand in the CODA pelvis frame (module docstring).

    Args:
        rasis, lasis, rpsis, lpsis: (F, 3) marker positions, metres.
        config: the regression coefficients.

    Returns:
        (F, 3) right and (F, 3) left hip centres, metres. NaN in frames where a marker is missing or the
        pelvis frame is degenerate (coincident ASIS, or mid-PSIS on the ASIS line).
    """
    origin = _mid(rasis, lasis)
    x = _unit(rasis - lasis)
    z = _unit(np.cross(x, origin - _mid(rpsis, lpsis)))
    y = np.cross(z, x)
    width = np.linalg.norm(rasis - lasis, axis=-1, keepdims=True)
    back_down = -config.hip_posterior * y - config.hip_inferior * z
    right = origin + width * (config.hip_lateral * x + back_down)
    left = origin + width * (-config.hip_lateral * x + back_down)
    return right, left


def thorax_long_axis(ster: np.ndarray, c7: np.ndarray, xpro: np.ndarray, t10: np.ndarray) -> np.ndarray:
    """(F, 3) unit thorax long axis u(mid(STER, C7) − mid(XPRO, T10)), pointing up; NaN where undefined."""
    return _unit(_mid(ster, c7) - _mid(xpro, t10))


def shoulder_joint_centres(racr: np.ndarray, lacr: np.ndarray, ster: np.ndarray, c7: np.ndarray,
                           xpro: np.ndarray, t10: np.ndarray,
                           config: JointCentreConfig) -> tuple[np.ndarray, np.ndarray]:
    """Right and left shoulder centres: each acromion marker moved down the thorax long axis.

    Args:
        racr, lacr, ster, c7, xpro, t10: (F, 3) marker positions, metres.
        config: ``shoulder_fraction`` × ‖RACR − LACR‖ is the distance below each acromion marker.

    Returns:
        (F, 3) right and (F, 3) left shoulder centres, metres; NaN where a marker is missing or the thorax
        axis is undefined (coincident upper and lower thorax midpoints).
    """
    down = config.shoulder_fraction * np.linalg.norm(racr - lacr, axis=-1, keepdims=True) \
        * thorax_long_axis(ster, c7, xpro, t10)
    return racr - down, lacr - down


def joint_centres(markers: Trajectories, config: JointCentreConfig | None = None) -> Trajectories:
    """The 12 joint centres of :data:`JOINT_CENTRE_NAMES` from RRIS40-labelled markers.

    Args:
        markers: (F, K, 3) positions in metres with RRIS40 labels (virtual markers or ground truth); extra
            markers are ignored, absent ones count as missing in every frame.
        config: rule parameters; ``None`` means :meth:`JointCentreConfig.c_motion`.

    Returns:
        Trajectories (F, 12, 3), metres, same timing as ``markers``. A joint centre is NaN in every frame
        where one of its inputs (:data:`JOINT_CENTRE_INPUTS`) is missing or its frame is degenerate.
        ``metadata`` is ``markers.metadata`` plus ``"joint_centres"``: ``{"config": ..., "rules": {name:
        sentence}, "absent_inputs": [labels not in markers]}`` so reports can state what was used.
    """
    config = JointCentreConfig.c_motion() if config is None else config
    absent = [label for label in _ALL_INPUTS if label not in markers.names]
    m = markers.select(_ALL_INPUTS, allow_missing=True)

    def p(label: str) -> np.ndarray:
        return m.marker(label)

    rhjc, lhjc = hip_joint_centres(p("RASIS"), p("LASIS"), p("RPSIS"), p("LPSIS"), config)
    rsjc, lsjc = shoulder_joint_centres(p("RACR"), p("LACR"), p("STER"), p("C7"), p("XPRO"), p("T10"), config)
    centres = {"RHJC": rhjc, "LHJC": lhjc, "RSJC": rsjc, "LSJC": lsjc}
    for s in "RL":
        centres[f"{s}KJC"] = _mid(p(f"{s}FLE"), p(f"{s}FME"))
        centres[f"{s}AJC"] = _mid(p(f"{s}FAL"), p(f"{s}TAM"))
        centres[f"{s}EJC"] = _mid(p(f"{s}HLE"), p(f"{s}HME"))
        centres[f"{s}WJC"] = _mid(p(f"{s}RSP"), p(f"{s}USP"))
    points = np.stack([centres[name] for name in JOINT_CENTRE_NAMES], axis=1)
    points[~np.isfinite(points).all(axis=2)] = np.nan
    metadata = dict(markers.metadata)
    metadata["joint_centres"] = {"config": config.to_dict(), "rules": joint_centre_rules(config),
                                 "absent_inputs": absent}
    return Trajectories(points, JOINT_CENTRE_NAMES, markers.frame_rate, markers.time_s, metadata)


#: Joint centre → the wild keypoint (COCO-WholeBody name) a detector places at it.
WILD_JOINT_CENTRE_KEYPOINTS: dict[str, str] = {
    f"{s}{code}": f"{side}_{joint}"
    for s, side in (("R", "right"), ("L", "left"))
    for code, joint in (("HJC", "hip"), ("KJC", "knee"), ("AJC", "ankle"), ("SJC", "shoulder"), ("EJC", "elbow"),
                        ("WJC", "wrist"))
}

#: What a report says of joint centres taken from wild keypoints.
WILD_JOINT_CENTRES_NOTE = (
    "Joint centres are the detector's own joint keypoints (COCO-WholeBody hips, knees, ankles, shoulders, "
    "elbows, wrists), triangulated; they are not derived from anatomical landmarks. Anatomical markers (RRIS40) "
    "and the anatomical joint-centre formulas need the anatomical model (a Keypoint R-CNN checkpoint).")


def has_anatomical_inputs(markers: Trajectories) -> bool:
    """Whether ``markers`` holds any of the RRIS40 landmarks the joint-centre formulas use."""
    return bool(set(_ALL_INPUTS) & set(markers.names))


def wild_joint_centres(markers: Trajectories) -> Trajectories:
    """The 12 joint centres taken directly from triangulated wild keypoints (``left_hip`` → ``LHJC``, …).

    Args:
        markers: (F, K, 3) metres with wild keypoint names (e.g. MediaPipe's); absent ones are NaN.

    Returns:
        Trajectories (F, 12, 3) in :data:`JOINT_CENTRE_NAMES` order; ``metadata["joint_centres"]`` gives the
        source ``"wild-keypoints"``, the mapping, the absent keypoints and :data:`WILD_JOINT_CENTRES_NOTE`.

    Raises:
        InvalidTrajectories: ``markers`` has neither anatomical landmarks nor any wild joint keypoint.
    """
    wanted = [WILD_JOINT_CENTRE_KEYPOINTS[name] for name in JOINT_CENTRE_NAMES]
    absent = [name for name in wanted if name not in markers.names]
    if len(absent) == len(wanted):
        raise InvalidTrajectories(
            f"no joint centre can be computed: the markers have neither RRIS40 landmarks nor wild joint keypoints "
            f"({', '.join(wanted[:4])}, …); they have {list(markers.names)[:8]}", names=list(markers.names)[:40])
    selected = markers.select(wanted, allow_missing=True)
    metadata = dict(markers.metadata)
    metadata["joint_centres"] = {"source": "wild-keypoints", "rules": dict(WILD_JOINT_CENTRE_KEYPOINTS),
                                 "absent_inputs": absent, "note": WILD_JOINT_CENTRES_NOTE}
    return Trajectories(selected.points, JOINT_CENTRE_NAMES, markers.frame_rate, markers.time_s, metadata)


def joint_centres_from(markers: Trajectories, config: JointCentreConfig | None = None) -> Trajectories:
    """Anatomical joint centres (:func:`joint_centres`) when the markers hold RRIS40 landmarks, otherwise the
    detector's wild joint keypoints (:func:`wild_joint_centres`)."""
    if has_anatomical_inputs(markers):
        return joint_centres(markers, config)
    return wild_joint_centres(markers)
