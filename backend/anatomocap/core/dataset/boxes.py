"""The subject's bounding box, covering the whole silhouette (paper §III-B.4, ALGORITHMS.md §7).

"This rectangular bounding box must cover not only the projected marker positions but also the full silhouette
of all body parts. For example, even though there is no marker on the finger, the elbow, wrist, and hand
markers are used to approximate the possible volume that the finger can reach. The 3D points on the surface
of this volume are then projected onto each camera."

Volumes (spheres, points on their surface from a Fibonacci lattice), radii in metres:

- every keypoint known in 3D: a sphere of ``body_m`` (the body around a surface marker or joint centre);
- head: a sphere of ``head_m`` around the mean of the head markers;
- each hand: a sphere of ``hand_m`` centred ``hand_reach_m`` beyond the wrist along elbow → wrist (or around
  the hand markers when present) — where the fingers can reach;
- each foot: a sphere of ``foot_m`` around the mean of heel and metatarsal markers.

The box is the range of the projected surface points, clipped to the image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anatomocap.core.camera import Camera
from anatomocap.core.config import CheckedConfig, integer, number
from anatomocap.core.markerset import KEYPOINTS67


@dataclass(frozen=True)
class BoxConfig(CheckedConfig, what="silhouette box"):
    """Volumes of the silhouette box (module docstring), metres, and surface points per sphere."""

    body_m: float = number(0.06, above=0)
    head_m: float = number(0.14, above=0)
    hand_m: float = number(0.11, above=0)
    hand_reach_m: float = number(0.09, above=0)
    foot_m: float = number(0.09, above=0)
    points_per_sphere: int = integer(64, at_least=1)


def sphere_points(n: int) -> np.ndarray:
    """(n, 3) unit vectors spread evenly over the sphere (Fibonacci lattice)."""
    i = np.arange(n) + 0.5
    polar = np.arccos(1 - 2 * i / n)
    azimuth = np.pi * (1 + 5 ** 0.5) * i
    return np.stack([np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)], axis=1)


def silhouette_volumes(points67_world: np.ndarray, config: BoxConfig = BoxConfig()) -> tuple[np.ndarray, np.ndarray]:
    """Sphere centres and radii of one frame's silhouette volumes.

    Args:
        points67_world: (67, 3) metres in :data:`KEYPOINTS67` order, NaN where unknown.

    Returns:
        ``(centres (S, 3), radii (S,))`` of the spheres whose centre is known.
    """
    points = np.asarray(points67_world, dtype=np.float64)

    def p(name: str) -> np.ndarray:
        return points[KEYPOINTS67.index(name)]

    def mean(names: tuple[str, ...]) -> np.ndarray:
        known = [p(n) for n in names if np.isfinite(p(n)).all()]
        return np.mean(known, axis=0) if known else np.full(3, np.nan)

    centres = [points]
    radii = [np.full(len(points), config.body_m)]
    extra = [(mean(("RTEMP", "RHEAD", "LHEAD", "LTEMP")), config.head_m)]
    for side, s in (("left", "L"), ("right", "R")):
        wrist, elbow = p(f"{side}_wrist"), p(f"{side}_elbow")
        hand = mean((f"{s}CAP", f"{s}HMC2"))
        if not np.isfinite(hand).all():
            forearm = wrist - elbow
            norm = np.linalg.norm(forearm)
            hand = wrist + config.hand_reach_m * forearm / norm if norm > 0 else np.full(3, np.nan)
        extra += [(hand, config.hand_m), (mean((f"{s}FCC", f"{s}FMT1", f"{s}FMT5")), config.foot_m)]
    centres.append(np.array([c for c, _ in extra]))
    radii.append(np.array([r for _, r in extra]))
    centres_all, radii_all = np.concatenate(centres), np.concatenate(radii)
    known = np.isfinite(centres_all).all(axis=1)
    return centres_all[known], radii_all[known]


def silhouette_box(camera: Camera, points67_world: np.ndarray, config: BoxConfig = BoxConfig()) -> np.ndarray | None:
    """The subject's box in one camera's image.

    Args:
        camera: the camera.
        points67_world: (67, 3) metres, one frame.
        config: volumes.

    Returns:
        (4,) x1, y1, x2, y2 pixels clipped to the image, or None when no volume point is in front of the
        camera or the box is empty after clipping.
    """
    centres, radii = silhouette_volumes(points67_world, config)
    if centres.shape[0] == 0:
        return None
    surface = (centres[:, None, :] + radii[:, None, None] * sphere_points(config.points_per_sphere)[None])
    pixels = camera.project(surface.reshape(-1, 3))
    pixels = pixels[np.isfinite(pixels).all(axis=1)]
    if pixels.shape[0] == 0:
        return None
    width, height = camera.size_px
    x1, y1 = np.clip(pixels.min(axis=0), [0, 0], [width - 1, height - 1])
    x2, y2 = np.clip(pixels.max(axis=0), [0, 0], [width - 1, height - 1])
    if x2 - x1 < 1 or y2 - y1 < 1:
        return None
    return np.array([x1, y1, x2, y2])
