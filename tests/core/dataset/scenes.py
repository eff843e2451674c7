"""SIMULATED marker-based sessions for the dataset and training tests: the real RRIS walking recording
(../shared/data/mocap) seen by virtual calibrated cameras, frames rendered with drawn marker blobs."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from anatomocap.core.camera import Camera, Rig
from anatomocap.core.dataset.labels import keypoints67_world
from anatomocap.core.dataset.render import render_frame
from anatomocap.core.synthetic.rig import fit_ring_rig
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.ground_truth import read_ground_truth
from anatomocap.io.qualisys_tsv import read_qualisys_tsv

WALKING = "mocap/rris-walking.tsv"


def walking(shared_data: Path) -> tuple[Trajectories, Trajectories]:
    """(RRIS40-labelled markers, every labelled physical marker) of the real walking recording."""
    path = shared_data / WALKING
    return read_ground_truth(path), read_qualisys_tsv(path)


def rig_for(markers: Trajectories, frames: list[int], *, n_cameras: int = 4, size_px=(960, 600),
            focal_px: float = 750.0, distortion=(-0.12, 0.05, 0.0005, -0.0004, 0.0), margin_px: float = 30.0) -> Rig:
    """A ring of cameras fitted so that the subject stays in view over ``frames``."""
    points = keypoints67_world(markers).points[frames]
    return fit_ring_rig(points, n_cameras=n_cameras, size_px=size_px, focal_px=focal_px, margin_px=margin_px,
                        distortion=distortion)


def render_views(camera: Camera, markers: Trajectories, physical: Trajectories, frames: list[int], seed: int = 0,
                 ) -> list[np.ndarray]:
    """SIMULATED RGB frames of one camera at mocap samples ``frames`` (body capsules, marker blobs)."""
    points = keypoints67_world(markers).points
    rng = np.random.default_rng(seed)
    return [render_frame(camera, points[f], physical.points[f], rng) for f in frames]


def write_video(path: Path, frames_rgb: list[np.ndarray], fps: float) -> Path:
    """An MJPEG AVI of the frames (quality 100), for the commands that read videos."""
    height, width = frames_rgb[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (width, height))
    writer.set(cv2.VIDEOWRITER_PROP_QUALITY, 100)
    for frame in frames_rgb:
        writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
    writer.release()
    return path
