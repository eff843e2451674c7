"""The body segments' own frames from wild keypoints: where a lab's residual correction of a marker lives.

A marker's correction is a fixed vector in the frame of the segment that carries it, so it turns with the
segment and holds in motions the lab never recorded. Each frame is built from the keypoints every video
detector of the project gives (``data.INPUT_KEYPOINTS``), u(v) = v / ‖v‖, a ⊥ b = a made orthogonal to the
unit vector b and normalised; columns (x, y, z) with y = z × x (right-handed):

- ``pelvis``: x = u(right_hip − left_hip) (the subject's right), z = world up ⊥ x;
- ``trunk``: z = u(mid-shoulder − mid-hip), x = (right_shoulder − left_shoulder) ⊥ z;
- ``{side}_thigh``: z = u(hip − knee), x = pelvis x ⊥ z; ``{side}_shank``: z = u(knee − ankle), x = pelvis x ⊥ z;
- ``{side}_foot``: y = u(big_toe − heel) (forward), z = (ankle − heel) ⊥ y, x = y × z;
- ``{side}_upper_arm``: z = u(shoulder − elbow), x = trunk x ⊥ z; ``{side}_forearm``: z = u(elbow − wrist),
  x = trunk x ⊥ z.

The thigh, shank and arm frames follow flexion and abduction of their segment but not its rotation about its
own long axis, which joint keypoints cannot see. Degenerate cases: a frame is NaN where a keypoint it needs
is NaN, or where its long axis is parallel to the direction it is made orthogonal to (a thigh lying along the
hip line).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from anatomocap.core.errors import UnknownMarkers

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


def segment_frames(keypoints: np.ndarray, names: Sequence[str], up_world: np.ndarray) -> dict[str, np.ndarray]:
    """Every segment's rotation world_from_segment per frame (module docstring).

    Args:
        keypoints: (F, K, 3) metres, NaN where missing.
        names: (K,) keypoint names; :data:`FRAME_KEYPOINTS` must be among them.
        up_world: (3,) unit up direction of the world.

    Returns:
        {segment: (F, 3, 3) rotation, columns the segment's x, y, z axes in world coordinates; NaN in a
        degenerate frame}.

    Raises:
        UnknownMarkers: a keypoint the frames need is missing (named).
    """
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
        frames[f"{side}_upper_arm"] = _long_axis_frame(joint["shoulder"] - joint["elbow"], trunk_x)
        frames[f"{side}_forearm"] = _long_axis_frame(joint["elbow"] - joint["wrist"], trunk_x)
    return frames
