"""A recording's heading: the horizontal direction it progresses in, and the turn about the vertical that
makes it the model's forward axis.

OpenSim's pelvis angles (``ground_pelvis``: rotation Z-X-Y, tilt about Z, list about X, rotation about Y) are
the clinical sagittal tilt, frontal obliquity and transverse rotation only when the subject faces the
model's +X, which is world +Y in the project's Z-up frame (``io.trc.Y_UP_AXES``). A walk along world X reads
``pelvis_rotation`` ≈ −90° with tilt and list exchanged. As a gait laboratory's progression frame does (Plug-in
Gait: from the pelvis's travel), each trial is turned about the vertical before scaling and IK: joint angles
between segments do not change, the pelvis angles become relative to the direction of progression.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from anatomocap.core.errors import MissingMarkers
from anatomocap.core.trajectories import Trajectories

#: The world direction the model faces (OpenSim +X, ``io.trc.Y_UP_AXES``).
FORWARD = np.array([0.0, 1.0, 0.0])
#: A trial whose pelvis travels at least this far (metres, horizontal, first to last known frame) is turned
#: by its travel; a shorter one (a static trial, treadmill, a turn on the spot) by the pelvis's facing.
MIN_TRAVEL_M = 0.5
#: The facing gives the heading only where it is this consistent (the mean of the frames' unit facings at
#: least this long): a walk there and back again ends where it began and faces both ways, and has no one
#: heading; it is not turned.
MIN_FACING_CONSISTENCY = 0.5


@dataclass(frozen=True)
class Heading:
    """The turn applied to a trial: ``rotation_deg`` about world +Z (counter-clockwise seen from above) that
    takes its direction of progression onto the model's forward axis, found by ``source``: ``travel`` (the
    pelvis centre's horizontal displacement, ``travel_m`` long), ``facing`` (the pelvis's mean facing,
    the horizontal perpendicular of its right-to-left axis) or ``none`` (neither: a walk there and back,
    not turned, ``rotation_deg`` 0)."""

    rotation_deg: float
    source: str
    travel_m: float

    def to_dict(self) -> dict:
        return {"rotation_deg": round(self.rotation_deg, 4), "source": self.source,
                "travel_m": round(self.travel_m, 4)}


def find_heading(markers: Trajectories, pelvis: Sequence[str], min_travel_m: float = MIN_TRAVEL_M) -> Heading:
    """The turn that faces ``markers`` along the model's forward axis.

    Args:
        markers: (F, K, 3) metres, Z up.
        pelvis: the pelvis markers, right and left alternating (``GaitMarkers.pelvis``: RASIS, LASIS, RPSIS,
            LPSIS, or RHip, LHip); their mean is the pelvis centre, right-to-left their lateral axis.
        min_travel_m: the least travel that gives the heading.

    Raises:
        UnknownMarkers: a name of ``pelvis`` is not among the markers.
        MissingMarkers: no frame has all of ``pelvis``.
    """
    points = markers.select(pelvis).points                     # (F, P, 3)
    centre = points.mean(axis=1)
    known = np.flatnonzero(np.isfinite(centre).all(axis=1))
    if known.size == 0:
        raise MissingMarkers(f"no frame has all the pelvis markers {list(pelvis)} to find the trial's heading",
                             missing=list(pelvis))
    travel = (centre[known[-1]] - centre[known[0]])[:2]
    distance = float(np.linalg.norm(travel))
    if distance >= min_travel_m:
        direction, source = travel, "travel"
    else:
        lateral = (points[:, 1::2].mean(axis=1) - points[:, 0::2].mean(axis=1))[known]
        facing = np.cross(lateral, [0.0, 0.0, 1.0])[:, :2]
        facing = (facing / np.linalg.norm(facing, axis=1, keepdims=True)).mean(axis=0)
        if np.linalg.norm(facing) < MIN_FACING_CONSISTENCY:
            return Heading(0.0, "none", distance)
        direction, source = facing, "facing"
    angle = np.degrees(np.arctan2(FORWARD[1], FORWARD[0]) - np.arctan2(direction[1], direction[0]))
    return Heading(float((angle + 180.0) % 360.0 - 180.0), source, distance)


def turned(markers: Trajectories, rotation_deg: float) -> Trajectories:
    """``markers`` rotated by ``rotation_deg`` about world +Z through the origin (NaN stays NaN)."""
    c, s = np.cos(np.radians(rotation_deg)), np.sin(np.radians(rotation_deg))
    matrix = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return markers.with_points(markers.points @ matrix.T)
