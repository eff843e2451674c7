"""What the viewer draws for one trial, read through the service layer: the virtual markers and joint
centres of the trial's latest succeeded job, the cameras of its calibration and, when the trial has one,
the ground truth aligned to the same frames.

Every read goes through ``services.results`` / ``services.trials`` with the caller's ``Actor``, so a trial
of another lab is a ``NotFound`` here exactly as in the API.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from anatomocap.core.camera import Camera
from anatomocap.core.trajectories import Trajectories
from anatomocap.db.models import Artifact
from anatomocap.io.ground_truth import read_ground_truth
from anatomocap.io.markers_f32 import read_markers_f32
from anatomocap.pipeline.evaluate import align_ground_truth
from anatomocap.services import results
from anatomocap.services.calibrations import core_rig
from anatomocap.services.common import Actor
from anatomocap.services.stages.base import GROUND_TRUTH, JOINT_CENTRES, MARKERS, UPLOAD_STAGE
from anatomocap.services.storage import Storage

_RIGHT_EDGES = (
    ("ACR", "HLE"), ("ACR", "HME"), ("HLE", "HME"), ("HLE", "RSP"), ("HME", "USP"), ("RSP", "USP"),
    ("RSP", "HMC2"), ("USP", "CAP"), ("CAP", "HMC2"),
    ("FLE", "FME"), ("FLE", "FAL"), ("FME", "TAM"), ("FAL", "TAM"), ("FAL", "FCC"), ("TAM", "FCC"),
    ("FAL", "FMT5"), ("TAM", "FMT1"), ("FMT1", "FMT5"),
)
#: RRIS40 stick figure: pairs of labels drawn as bones.
MARKER_EDGES: tuple[tuple[str, str], ...] = (
    ("RTEMP", "RHEAD"), ("RHEAD", "LHEAD"), ("LHEAD", "LTEMP"),
    ("STER", "XPRO"), ("C7", "T10"), ("STER", "RACR"), ("STER", "LACR"), ("C7", "RACR"), ("C7", "LACR"),
    ("RASIS", "LASIS"), ("LASIS", "LPSIS"), ("LPSIS", "RPSIS"), ("RPSIS", "RASIS"),
    ("RASIS", "RFLE"), ("LASIS", "LFLE"), ("XPRO", "RASIS"), ("XPRO", "LASIS"),
    *((side + a, side + b) for side in "RL" for a, b in _RIGHT_EDGES),
)
#: Joint-centre stick figure.
JOINT_CENTRE_EDGES: tuple[tuple[str, str], ...] = (
    ("RHJC", "LHJC"), ("RSJC", "LSJC"),
    *((f"{s}HJC", f"{s}KJC") for s in "RL"), *((f"{s}KJC", f"{s}AJC") for s in "RL"),
    *((f"{s}SJC", f"{s}EJC") for s in "RL"), *((f"{s}EJC", f"{s}WJC") for s in "RL"),
)


@dataclass(frozen=True)
class PointSet:
    """Named 3D trajectories: ``points_m`` (F, K, 3) metres in the calibration's world frame, NaN where
    missing; ``edges`` (E, 2) index pairs into ``names`` drawn as bones."""

    names: tuple[str, ...]
    points_m: np.ndarray
    edges: np.ndarray


@dataclass(frozen=True)
class TrialScene:
    """One trial's scene: F frames at ``frame_rate`` Hz; ``ground_truth`` only for trials with one."""

    trial_id: int
    frame_rate: float
    markers: PointSet
    joint_centres: PointSet | None
    ground_truth: PointSet | None
    cameras: tuple[Camera, ...]
    simulated: bool

    @property
    def n_frames(self) -> int:
        return int(self.markers.points_m.shape[0])


def edge_indices(names: tuple[str, ...], edges: tuple[tuple[str, str], ...]) -> np.ndarray:
    """(E, 2) index pairs of the ``edges`` whose two ends are both in ``names``."""
    index = {name: i for i, name in enumerate(names)}
    pairs = [(index[a], index[b]) for a, b in edges if a in index and b in index]
    return np.asarray(pairs, dtype=int).reshape(-1, 2)


def _point_set(trajectories: Trajectories, edges: tuple[tuple[str, str], ...]) -> PointSet:
    return PointSet(trajectories.names, trajectories.points, edge_indices(trajectories.names, edges))


def _read_f32(document: Path | bytes) -> Trajectories:
    return read_markers_f32(document if isinstance(document, bytes) else document.read_bytes()).trajectories


def load_trial_scene(db: Session, storage: Storage, actor: Actor, trial_id: int) -> TrialScene:
    """The scene of ``trial_id`` as ``actor`` may see it.

    Raises:
        NotFound: unknown trial or another lab's.
        ResultNotAvailable: the trial has no succeeded job, or its job made no markers.
    """
    found, document = results.f32_document(db, storage, actor, trial_id, MARKERS, "markers")
    markers = _read_f32(document)
    centres = None
    if JOINT_CENTRES in found.artifacts:
        _, centres_document = results.f32_document(db, storage, actor, trial_id, JOINT_CENTRES, "joint centres")
        centres = _point_set(_read_f32(centres_document), JOINT_CENTRE_EDGES)
    truth = None
    truth_artifact = db.scalar(select(Artifact).where(Artifact.trial_id == found.trial.id,
                                                      Artifact.stage == UPLOAD_STAGE,
                                                      Artifact.kind == GROUND_TRUTH))
    if truth_artifact is not None:
        recording = read_ground_truth(storage.local_path(truth_artifact.path),
                                      truth_artifact.meta.get("marker_set", "auto"))
        offset_s = float(found.job.config.get("report", {}).get("time_offset_s", 0.0))
        truth = _point_set(align_ground_truth(markers, recording, offset_s), MARKER_EDGES)
    rig = core_rig(found.trial.calibration)
    return TrialScene(trial_id=found.trial.id, frame_rate=markers.frame_rate,
                      markers=_point_set(markers, MARKER_EDGES), joint_centres=centres, ground_truth=truth,
                      cameras=tuple(rig), simulated=bool(markers.metadata.get("simulated")))

