"""Simulated benchmark scenes on files: ground truth (a recording or the procedural subject) projected into a
virtual ring rig and corrupted by the documented detector model, every output labelled SIMULATED."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from anatomocap.core.trajectories import Trajectories
from anatomocap.core.vertical import to_z_up
from anatomocap.io._files import atomic_path
from anatomocap.io.calibration_toml import write_calibration_toml
from anatomocap.io.detections_npz import write_detections
from anatomocap.io.trc import write_trc

if TYPE_CHECKING:
    from anatomocap.core.synthetic.scene import Scene

#: The procedural subject's source name on the command line and in reports.
PROCEDURAL = "procedural"


def source_trajectories(source: str | os.PathLike, *, n_frames: int = 720, seed: int = 0) -> Trajectories:
    """Ground truth for a simulated scene: a marker-based recording, or ``"procedural"`` (the built-in subject).

    A recording is turned Z-up first (``core.vertical.to_z_up``; Y-up files such as OpenSim TRCs are rotated), since
    the virtual rig stands on the XY floor.
    """
    from anatomocap.core.synthetic.procedural import procedural_walk
    from anatomocap.io.ground_truth import read_ground_truth

    if str(source) == PROCEDURAL:
        return procedural_walk(n_frames, frame_rate=200.0, rng=np.random.default_rng(seed))
    return to_z_up(read_ground_truth(source))[0]


def simulate_scene_from(source: str | os.PathLike, *, n_cameras: int = 8, seed: int = 0,
                        corruption: str = "default", frame_rate: float = 50.0) -> Scene:
    """A simulated benchmark scene (labelled simulated): ground truth projected into a ring rig and corrupted."""
    from anatomocap.core.synthetic.corruption import CorruptionModel
    from anatomocap.core.synthetic.rig import fit_ring_rig
    from anatomocap.core.synthetic.scene import simulate_scene

    truth = source_trajectories(source, seed=seed)
    rig = fit_ring_rig(truth.points, n_cameras=n_cameras)
    return simulate_scene(truth, rig, CorruptionModel.preset(corruption), np.random.default_rng(seed),
                          frame_rate=frame_rate)


@dataclass(frozen=True)
class SceneFiles:
    """Where ``write_scene`` put a simulated scene."""

    calibration: Path
    detections: Path
    ground_truth: Path
    description: Path


def write_scene(scene: Scene, folder: str | os.PathLike, description: dict) -> SceneFiles:
    """Write a scene: ``calibration.toml``, ``detections.npz``, ``ground_truth.trc`` (on the video frames, times
    k / frame rate like the triangulated markers), and ``scene.json`` (how it was made, ``simulated: true``, and
    ``evaluate_time_offset_s``: the recording's time of frame 0's mid-exposure)."""
    folder = Path(folder)
    files = SceneFiles(folder / "calibration.toml", folder / "detections.npz", folder / "ground_truth.trc",
                       folder / "scene.json")
    truth = scene.ground_truth
    frame_truth = Trajectories(truth.points, truth.names, truth.frame_rate,
                               np.arange(truth.n_frames) / truth.frame_rate, dict(truth.metadata))
    write_calibration_toml(scene.rig, files.calibration, metadata={"simulated": True})
    write_detections(scene.detections, files.detections)
    write_trc(frame_truth, files.ground_truth)
    timing = {"evaluate_time_offset_s": float(truth.time_s[0]),
              "note": "ground_truth.trc is on the video frames; to evaluate against the original recording, "
                      "pass evaluate --time-offset-s evaluate_time_offset_s (the recording's time of frame 0's "
                      "mid-exposure)"}
    with atomic_path(files.description) as tmp:
        tmp.write_text(json.dumps({"simulated": True, **description, **timing}, indent=2), encoding="utf-8")
    return files

