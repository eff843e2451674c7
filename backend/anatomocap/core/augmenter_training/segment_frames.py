"""The body segments' own frames from wild keypoints: where a lab's residual correction of a marker lives.

A marker's correction is a fixed vector in the frame of the segment that carries it, so it turns with the
segment and holds in motions the lab never recorded. Each frame is built from the keypoints every video
detector of the project gives (``data.INPUT_KEYPOINTS``), u(v) = v / ‖v‖, a ⊥ b = a made orthogonal to the
unit vector b and normalised; columns (x, y, z) with y = z × x (right-handed):

- ``pelvis``: x = u(right_hip − left_hip) (the subject's right), z = world up ⊥ x;
- ``trunk``: z = u(mid-shoulder − mid-hip), x = (right_shoulder − left_shoulder) ⊥ z;
- ``{side}_thigh``: z = u(hip − knee), x = pelvis x ⊥ z; ``{side}_shank``: z = u(knee − ankle), x = pelvis x ⊥ z;
- ``{side}_foot``: y = u(big_toe − heel) (forward), z = (ankle − heel) ⊥ y, x = y × z;
- ``{side}_upper_arm``: z = u(shoulder − elbow); ``{side}_forearm``: z = u(elbow − wrist); their x depends on
  the frame definition (:data:`FRAME_DEFINITIONS`, stored with every lab model):

  - ``"trunk-x"`` (every lab model trained before the definitions existed): x = trunk x ⊥ z, for both;
  - ``"elbow-plane"`` (the default since): both arm segments take as x the normal of the elbow's flexion
    plane where the elbow is bent enough for that plane to be seen: a = w n + (1 − w) trunk x, the upper
    arm's x = a ⊥ z and the forearm's x = a ⊥ its z, with n = u((wrist − elbow) × (shoulder − elbow)) (the
    forearm direction made orthogonal to the humerus axis, then turned a quarter about it: the subject's
    right for either arm flexing forward; ISB's humerus frame, Wu et al. 2005, is perpendicular to the plane
    of shoulder, elbow and wrist; n is the elbow's hinge axis, which the ulna turns about, so it is the
    forearm's x at zero pronation) and w = :func:`elbow_plane_weight` of the elbow's flexion angle (between
    shoulder → elbow and elbow → wrist): 0 below :data:`ELBOW_PLANE_FROM_DEG`, 1 above
    :data:`ELBOW_PLANE_FULL_DEG`, a smoothstep between.

The thigh, shank and arm frames follow flexion and abduction of their segment but not its rotation about its
own long axis, which joint keypoints cannot see; ``"elbow-plane"`` sees the humerus's where the elbow is bent
(the forearm's pronation stays unseen: it needs hand keypoints, and the benchmark's recordings cannot
synthesise them, ``core.synthetic.wild_keypoints``). Degenerate cases: a frame is NaN where a keypoint it
needs is NaN, or where its long axis is parallel to the direction it is made orthogonal to (a thigh lying
along the hip line).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from anatomocap.core.errors import InvalidConfig, UnknownMarkers

#: RRIS40 marker → the segment whose frame carries its correction (the landmarks OpenCap's augmenter gives).
MARKER_SEGMENTS: dict[str, str] = {
    "C7": "trunk",
    **{f"{s}{landmark}": segment.format(side=side) for s, side in (("R", "right"), ("L", "left"))
       for landmark, segment in (("ASIS", "pelvis"), ("PSIS", "pelvis"), ("FLE", "{side}_thigh"),
                                 ("FME", "{side}_thigh"), ("FAL", "{side}_shank"), ("TAM", "{side}_shank"),
                                 ("FCC", "{side}_foot"), ("FMT1", "{side}_foot"), ("FMT5", "{side}_foot"),
                                 ("ACR", "trunk"), ("HLE", "{side}_upper_arm"), ("HME", "{side}_upper_arm"),
                                 ("RSP", "{side}_forearm"), ("USP", "{side}_forearm"))},
}

#: The keypoints the frames are built from.
FRAME_KEYPOINTS: tuple[str, ...] = tuple(f"{side}_{joint}" for side in ("left", "right") for joint in (
    "shoulder", "elbow", "wrist", "hip", "knee", "ankle", "heel", "big_toe"))


#: The ways the arm frames can be built (module docstring); the first is every older lab model's.
FRAME_DEFINITIONS: tuple[str, ...] = ("trunk-x", "elbow-plane")

#: Elbow flexion (degrees) below which the flexion plane is not used, and above which it alone sets the upper
#: arm's x. A nearly straight elbow has no flexion plane: the normal's direction error is about the forearm
#: direction's error over sin(flexion), and the keypoint errors of training (6 mm noise, 10 mm slow offset at
#: elbow and wrist, a 25 cm forearm) put that direction's error near 4°, so 8° at 30° of flexion against 23°
#: at 10°. The carrying angle (10–15° of valgus at extension) also tilts the plane most at small flexion.
ELBOW_PLANE_FROM_DEG = 15.0
ELBOW_PLANE_FULL_DEG = 30.0


def elbow_plane_weight(flexion_deg: np.ndarray) -> np.ndarray:
    """(…) in [0, 1]: the share of the elbow's flexion plane in the upper arm's x (smoothstep, module docstring);
    NaN where the flexion is NaN."""
    t = np.clip((flexion_deg - ELBOW_PLANE_FROM_DEG) / (ELBOW_PLANE_FULL_DEG - ELBOW_PLANE_FROM_DEG), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def _unit(v: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _orthogonal(a: np.ndarray, b_unit: np.ndarray) -> np.ndarray:
    return _unit(a - np.sum(a * b_unit, axis=-1, keepdims=True) * b_unit)


def _long_axis_frame(z: np.ndarray, across: np.ndarray) -> np.ndarray:
    """(F, 3, 3) columns x = across ⊥ z, y = z × x, z."""
    z = _unit(z)
    x = _orthogonal(across, z)
    return np.stack([x, np.cross(z, x), z], axis=-1)


def _upper_arm_x(shoulder: np.ndarray, elbow: np.ndarray, wrist: np.ndarray, trunk_x: np.ndarray) -> np.ndarray:
    """(F, 3) the ``"elbow-plane"`` arm segments' x before it is made orthogonal to their long axes."""
    humerus = _unit(shoulder - elbow)
    forearm = _unit(wrist - elbow)
    flexion = np.degrees(np.arccos(np.clip(-np.sum(humerus * forearm, axis=-1), -1.0, 1.0)))
    weight = elbow_plane_weight(flexion)[:, None]
    normal = _unit(np.cross(forearm, humerus))
    return np.where(weight > 0, weight * normal, 0.0) + (1 - weight) * trunk_x


def segment_frames(keypoints: np.ndarray, names: Sequence[str], up_world: np.ndarray,
                   definition: str = "trunk-x") -> dict[str, np.ndarray]:
    """Every segment's rotation world_from_segment per frame (module docstring).

    Args:
        keypoints: (F, K, 3) metres, NaN where missing.
        names: (K,) keypoint names; :data:`FRAME_KEYPOINTS` must be among them.
        up_world: (3,) unit up direction of the world.
        definition: one of :data:`FRAME_DEFINITIONS`.

    Returns:
        {segment: (F, 3, 3) rotation, columns the segment's x, y, z axes in world coordinates; NaN in a
        degenerate frame}.

    Raises:
        UnknownMarkers: a keypoint the frames need is missing (named).
        InvalidConfig: an unknown definition.
    """
    if definition not in FRAME_DEFINITIONS:
        raise InvalidConfig(f"unknown segment frame definition {definition!r}; known: {list(FRAME_DEFINITIONS)}",
                            field="segment_frames")
    missing = [n for n in FRAME_KEYPOINTS if n not in names]
    if missing:
        raise UnknownMarkers(f"the segment frames need the keypoints {missing}", missing=missing)
    p = {name: np.asarray(keypoints[:, list(names).index(name)], dtype=np.float64) for name in FRAME_KEYPOINTS}
    across_hips = _unit(p["right_hip"] - p["left_hip"])
    across_shoulders = p["right_shoulder"] - p["left_shoulder"]
    mid_hip = 0.5 * (p["right_hip"] + p["left_hip"])
    mid_shoulder = 0.5 * (p["right_shoulder"] + p["left_shoulder"])
    up = np.broadcast_to(np.asarray(up_world, dtype=np.float64), across_hips.shape)
    pelvis_z = _orthogonal(up, across_hips)
    frames = {"pelvis": np.stack([across_hips, np.cross(pelvis_z, across_hips), pelvis_z], axis=-1),
              "trunk": _long_axis_frame(mid_shoulder - mid_hip, across_shoulders)}
    trunk_x = frames["trunk"][..., 0]
    for side in ("right", "left"):
        joint = {j: p[f"{side}_{j}"] for j in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle", "heel",
                                                "big_toe")}
        frames[f"{side}_thigh"] = _long_axis_frame(joint["hip"] - joint["knee"], across_hips)
        frames[f"{side}_shank"] = _long_axis_frame(joint["knee"] - joint["ankle"], across_hips)
        forward = _unit(joint["big_toe"] - joint["heel"])
        foot_z = _orthogonal(joint["ankle"] - joint["heel"], forward)
        frames[f"{side}_foot"] = np.stack([np.cross(forward, foot_z), forward, foot_z], axis=-1)
        arm_x = (trunk_x if definition == "trunk-x" else
                 _upper_arm_x(joint["shoulder"], joint["elbow"], joint["wrist"], trunk_x))
        frames[f"{side}_upper_arm"] = _long_axis_frame(joint["shoulder"] - joint["elbow"], arm_x)
        frames[f"{side}_forearm"] = _long_axis_frame(joint["elbow"] - joint["wrist"], arm_x)
    return frames
