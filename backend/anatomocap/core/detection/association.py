"""The target subject across cameras: in each frame, the person in each camera that is consistent with the
subject's 3D pose in the previous frame.

When a detector finds several people (the anatomical model, OpenPose JSON), choosing per camera (the largest
box, then the best overlap) can pick a bystander in one view, and its rays then pull the triangulation. Here
the choice is made with the other cameras:

1. Start (no 3D pose yet): the reference camera is the one whose largest person is the largest of all; that
   person is the subject there. In each other camera the subject is the candidate whose keypoint rays pass
   closest to the reference person's rays (median closest-approach distance over shared keypoints), if that is
   under ``start_gate_m``.
2. Then: the subject's keypoints are triangulated (confidence-weighted, paper eq. 2) from the chosen cameras;
   in the next frame each camera's candidates are compared with that pose projected into it (median pixel
   distance over shared keypoints) and the nearest is taken if it is within ``track_gate`` of its box
   diagonal. A camera with no candidate within the gate gives no keypoints in that frame (the subject is
   hidden there; a bystander is not taken instead).
3. When fewer than two cameras agree with the pose, it is dropped and step 1 starts again at the next frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anatomocap.core.camera import Rig
from anatomocap.core.triangulation.weighted import triangulate_rays


@dataclass(frozen=True)
class AssociationConfig:
    """Gates of the cross-camera choice.

    Attributes:
        start_gate_m: largest median distance between two people's keypoint rays that counts as one person.
        track_gate: largest median distance to the projected previous pose, as a fraction of the candidate's
            box diagonal.
        min_keypoints: keypoints two people must share for a comparison.
    """

    start_gate_m: float = 0.15
    track_gate: float = 0.25
    min_keypoints: int = 3


@dataclass(frozen=True)
class Candidates:
    """Every camera's people in every frame, padded.

    Attributes:
        keypoints: (C, F, P, K, 3) x_px, y_px, confidence; NaN x/y for a missing keypoint or padding.
        boxes_px: (C, F, P, 4) x1, y1, x2, y2; NaN rows are padding (no person).
    """

    keypoints: np.ndarray
    boxes_px: np.ndarray


def _areas(boxes: np.ndarray) -> np.ndarray:
    areas = (boxes[..., 2] - boxes[..., 0]) * (boxes[..., 3] - boxes[..., 1])
    return np.where(np.isfinite(areas), areas, -1.0)


def _closest_approach_m(c1: np.ndarray, d1: np.ndarray, c2: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """(K,) distance between the rays c1 + s d1 and c2 + t d2 of each keypoint (NaN where a ray is missing)."""
    normal = np.cross(d1, d2)
    length = np.linalg.norm(normal, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        distance = np.abs(np.einsum("...i,...i", c2 - c1, normal)) / length
    return np.where(length > 1e-9, distance, np.nan)


def _median_or_inf(values: np.ndarray, min_count: int) -> float:
    finite = values[np.isfinite(values)]
    return float(np.median(finite)) if len(finite) >= min_count else np.inf


def associate_subject(rig: Rig, candidates: Candidates, config: AssociationConfig | None = None) -> np.ndarray:
    """The subject's keypoints in every camera and frame.

    Args:
        rig: the cameras, in the candidates' camera order.
        candidates: every camera's people per frame.
        config: the gates.

    Returns:
        (C, F, K, 3) float32 x_px, y_px, confidence; NaN x/y (confidence 0) where the subject is not chosen.
    """
    config = config or AssociationConfig()
    keypoints, boxes = candidates.keypoints, candidates.boxes_px
    n_cameras, n_frames, _, n_keypoints, _ = keypoints.shape
    centres = rig.centers_world
    # Rays of every candidate keypoint: (C, F, P, K, 3).
    directions = rig.rays(keypoints[..., :2])
    out = np.full((n_cameras, n_frames, n_keypoints, 3), np.nan, np.float32)
    out[..., 2] = 0.0
    pose: np.ndarray | None = None
    for f in range(n_frames):
        choice = _track(rig, keypoints[:, f], boxes[:, f], pose, config) if pose is not None else None
        if choice is None or sum(c is not None for c in choice) < 2:
            choice = _start(centres, directions[:, f], keypoints[:, f], boxes[:, f], config)
        chosen = [c for c in range(n_cameras) if choice[c] is not None]
        for c in chosen:
            out[c, f] = keypoints[c, f, choice[c]]
        pose = None
        if len(chosen) >= 2:
            weights = np.stack([np.where(np.isfinite(out[c, f, :, 0]), out[c, f, :, 2], 0.0) for c in chosen], 1)
            rays = np.stack([directions[c, f, choice[c]] for c in chosen], axis=1)
            points, _ = triangulate_rays(centres[chosen][None], rays, weights)
            if np.isfinite(points).all(axis=1).sum() >= config.min_keypoints:
                pose = points
    return out


def _track(rig: Rig, keypoints: np.ndarray, boxes: np.ndarray, pose: np.ndarray,
           config: AssociationConfig) -> list[int | None]:
    """Per camera, the candidate nearest the projected pose within the gate (or None)."""
    choice: list[int | None] = []
    known = np.isfinite(pose).all(axis=1)
    for c, camera in enumerate(rig.cameras):
        expected = np.full((len(pose), 2), np.nan)
        expected[known] = camera.project(pose[known])
        best, best_distance = None, np.inf
        for p in np.flatnonzero(np.isfinite(boxes[c, :, 0])):
            distance = _median_or_inf(np.linalg.norm(keypoints[c, p, :, :2] - expected, axis=1),
                                      config.min_keypoints)
            diagonal = float(np.hypot(boxes[c, p, 2] - boxes[c, p, 0], boxes[c, p, 3] - boxes[c, p, 1]))
            if distance <= config.track_gate * diagonal and distance < best_distance:
                best, best_distance = int(p), distance
        choice.append(best)
    return choice


def _start(centres: np.ndarray, directions: np.ndarray, keypoints: np.ndarray, boxes: np.ndarray,
           config: AssociationConfig) -> list[int | None]:
    """The largest person of the camera with the largest one, and the ray-consistent person elsewhere."""
    n_cameras = len(boxes)
    areas = _areas(boxes)
    if (areas < 0).all():
        return [None] * n_cameras
    reference, person = np.unravel_index(int(np.argmax(areas)), areas.shape)
    choice: list[int | None] = [None] * n_cameras
    choice[reference] = int(person)
    for c in range(n_cameras):
        if c == reference:
            continue
        best, best_distance = None, config.start_gate_m
        for p in np.flatnonzero(np.isfinite(boxes[c, :, 0])):
            both = np.isfinite(keypoints[reference, person, :, 0]) & np.isfinite(keypoints[c, p, :, 0])
            if both.sum() < config.min_keypoints:
                continue
            distance = _median_or_inf(_closest_approach_m(centres[reference], directions[reference, person],
                                                          centres[c], directions[c, p]), config.min_keypoints)
            if distance < best_distance:
                best, best_distance = int(p), distance
        choice[c] = best
    return choice
