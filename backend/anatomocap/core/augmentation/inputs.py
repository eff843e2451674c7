"""The augmenter's input keypoints from a detector's triangulated keypoints.

Our detectors name keypoints with COCO-WholeBody names (MediaPipe, the wild part of the 67-keypoint model,
OpenPose BODY_25/BODY_25B and HALPE_26 read from JSON folders: ``io/openpose_json.py`` maps them). OpenCap's
augmenter takes OpenPose-style names (``names.LOWER_FEATURES``); Pose2Sim/OpenCap TRC names (``RHip``, …) are
accepted as aliases. Derived inputs (``DERIVED_INPUTS`` documents each):

- ``Neck``: the detector's own neck (BODY_25, HALPE_26 ``Neck``) when present, else mid(shoulders), as
  Pose2Sim's ``add_neck_hip_data`` does.
- mid-hip (the reference point): the detector's own (BODY_25 ``MidHip``, HALPE_26 ``hip``) when present,
  else mid(hips), as Pose2Sim.
- small toes, which MediaPipe lacks: in the foot frame (heel at the origin, f = big toe − heel, the up axis
  given), small toe = heel + ``small_toe_along`` · f + ``small_toe_lateral`` · ‖f‖ · lateral, lateral the
  horizontal unit vector perpendicular to f pointing away from the body's midline. Defaults 0.80 and 0.20:
  on a foot of ≈ 25 cm the small-toe tip lies ≈ 5 cm behind and ≈ 5 cm lateral of the big-toe tip
  (anthropometric round figures: forefoot breadth ≈ 40 % of foot length; a modelling choice, stated in
  every output's metadata as a derived input).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from anatomocap.core.errors import InvalidTrajectories, UnknownMarkers
from anatomocap.core.trajectories import Trajectories

#: OpenCap feature name → our keypoint names that provide it, first found wins.
SOURCES: dict[str, tuple[str, ...]] = {
    "Neck": ("Neck",),
    **{f"{s}{part}": (f"{side}_{ours}", f"{s}{part}") for s, side in (("R", "right"), ("L", "left"))
       for part, ours in (("Shoulder", "shoulder"), ("Elbow", "elbow"), ("Wrist", "wrist"), ("Hip", "hip"),
                          ("Knee", "knee"), ("Ankle", "ankle"), ("Heel", "heel"), ("SmallToe", "small_toe"),
                          ("BigToe", "big_toe"))},
}

#: Detector keypoints that are the mid-hip itself.
MID_HIP_SOURCES: tuple[str, ...] = ("MidHip", "hip", "Hip")

#: How inputs the detector lacks are made.
DERIVED_INPUTS: dict[str, str] = {
    "Neck": "mid(right_shoulder, left_shoulder) (Pose2Sim's add_neck_hip_data)",
    "MidHip": "mid(right_hip, left_hip) (Pose2Sim's add_neck_hip_data)",
    "RSmallToe": "heel + 0.80 (big toe - heel) + 0.20 |big toe - heel| lateral (foot frame, module docstring)",
    "LSmallToe": "heel + 0.80 (big toe - heel) + 0.20 |big toe - heel| lateral (foot frame, module docstring)",
}

#: Plausible median hip-to-knee distance of a person, metres: outside it the keypoints are not in metres.
_THIGH_RANGE_M = (0.15, 0.80)


@dataclass(frozen=True, eq=False)
class AugmenterInputs:
    """The features' keypoints in world coordinates.

    Attributes:
        points: {OpenCap feature name or ``"MidHip"``: (F, 3) metres, NaN where missing}.
        derived: {name: rule} for the inputs made from others.
        sources: {OpenCap feature name: our keypoint name} for those taken from the detector.
    """

    points: dict[str, np.ndarray]
    derived: dict[str, str]
    sources: dict[str, str]


def _first(keypoints: Trajectories, names: Sequence[str]) -> str | None:
    return next((name for name in names if name in keypoints.names), None)


def _small_toe(heel: np.ndarray, big_toe: np.ndarray, other_heel: np.ndarray, up: np.ndarray,
               along: float, lateral: float) -> np.ndarray:
    foot = big_toe - heel
    side = np.cross(foot, up)
    with np.errstate(invalid="ignore", divide="ignore"):
        side /= np.linalg.norm(side, axis=1, keepdims=True)
    # point away from the other foot (the midline)
    away = np.sign(np.sum(side * (heel - other_heel), axis=1, keepdims=True))
    away[away == 0] = 1.0
    return heel + along * foot + lateral * np.linalg.norm(foot, axis=1, keepdims=True) * side * away


def augmenter_inputs(keypoints: Trajectories, features: Sequence[str], up_world: np.ndarray, *,
                     small_toe_along: float = 0.80, small_toe_lateral: float = 0.20) -> AugmenterInputs:
    """Pick or derive every feature keypoint and the mid-hip.

    Args:
        keypoints: (F, K, 3) triangulated keypoints, metres, our names (or Pose2Sim's).
        features: OpenCap feature names needed (``names.LOWER_FEATURES``, ``names.UPPER_FEATURES``).
        up_world: (3,) unit up direction of the keypoints' world.
        small_toe_along, small_toe_lateral: the small-toe rule's coefficients.

    Returns:
        The inputs.

    Raises:
        UnknownMarkers: a keypoint the model needs is absent and cannot be derived; the message names each.
        InvalidTrajectories: the keypoints are not in metres (median hip-to-knee distance outside
            0.15–0.8 m).
    """
    points: dict[str, np.ndarray] = {}
    sources: dict[str, str] = {}
    derived: dict[str, str] = {}
    for feature in ("RShoulder", "LShoulder", "RHip", "LHip", *features):
        if feature in points:
            continue
        found = _first(keypoints, SOURCES[feature])
        if found is not None:
            points[feature], sources[feature] = keypoints.marker(found), found
    missing = [f for f in ("RHip", "LHip", *features) if f not in points
               and not (f == "Neck" and {"RShoulder", "LShoulder"} <= set(points))
               and not (f.endswith("SmallToe") and {f[0] + "Heel", f[0] + "BigToe"} <= set(points))]
    if missing:
        wanted = {f: SOURCES[f][0] for f in missing}
        raise UnknownMarkers(f"the augmenter needs keypoints the input lacks: {', '.join(wanted.values())} "
                             f"(OpenCap inputs {', '.join(missing)}); the input has {list(keypoints.names)[:30]}",
                             missing=list(wanted.values()))
    neck = _first(keypoints, SOURCES["Neck"])
    if neck is None:
        points["Neck"] = 0.5 * (points["RShoulder"] + points["LShoulder"])
        derived["Neck"] = DERIVED_INPUTS["Neck"]
    mid_hip = _first(keypoints, MID_HIP_SOURCES)
    if mid_hip is None:
        points["MidHip"] = 0.5 * (points["RHip"] + points["LHip"])
        derived["MidHip"] = DERIVED_INPUTS["MidHip"]
    else:
        points["MidHip"], sources["MidHip"] = keypoints.marker(mid_hip), mid_hip
    up = np.asarray(up_world, dtype=np.float64)
    for s, other in (("R", "L"), ("L", "R")):
        name = f"{s}SmallToe"
        if name in features and name not in points:
            points[name] = _small_toe(points[f"{s}Heel"], points[f"{s}BigToe"], points[f"{other}Heel"], up,
                                      small_toe_along, small_toe_lateral)
            derived[name] = DERIVED_INPUTS[name]
    thigh_m = np.linalg.norm(points["RHip"] - points.get("RKnee", np.full_like(points["RHip"], np.nan)), axis=1)
    thigh = float(np.median(thigh_m[np.isfinite(thigh_m)])) if np.isfinite(thigh_m).any() else None
    if thigh is not None and not _THIGH_RANGE_M[0] <= thigh <= _THIGH_RANGE_M[1]:
        raise InvalidTrajectories(f"the keypoints do not look like metres: the median hip-to-knee distance is "
                                  f"{thigh:.4g} (expected {_THIGH_RANGE_M[0]}-{_THIGH_RANGE_M[1]} m; a file in mm "
                                  "read as metres gives ~400)", units_check="hip-to-knee", value=float(thigh))
    return AugmenterInputs(points=points, derived=derived, sources=sources)
