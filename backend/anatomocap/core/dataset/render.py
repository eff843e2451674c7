"""SIMULATED frames of a marker-based session: a capsule body with drawn marker blobs.

There is no real video of a subject wearing markers in this project's data, so the marker-removal check and
the training tests draw frames from real mocap projected into a calibrated camera: the body as the capsules
of :func:`anatomocap.core.dataset.labels.body_capsules` (a little wider than the occlusion model, each segment
its own colour), and every physical marker as a bright disc of its imaged size, drawn far to near (painter's
algorithm) on a smooth textured background. Frames made here are SIMULATED and say so wherever they are
stored.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from anatomocap.core.camera import Camera
from anatomocap.core.dataset.labels import OcclusionConfig, body_capsules, project_keypoints
from anatomocap.core.dataset.removal import marker_radius_px

_SHIFT = 4  # cv2 drawing with 1/16-pixel precision


@dataclass(frozen=True)
class RenderConfig:
    """Attributes:
        body_scale: capsule radii over the occlusion model's.
        marker_diameter_m: drawn marker size.
        marker_grey: the markers' brightness (retro-reflective under the LEDs).
        background_grey: mean background level; texture_amplitude: its variation.
    """

    body_scale: float = 1.4
    marker_diameter_m: float = 0.014
    marker_grey: int = 240
    background_grey: int = 70
    texture_amplitude: int = 25


_SEGMENT_COLOURS_RGB = np.array([(150, 110, 80), (120, 150, 190), (60, 140, 60), (60, 110, 150), (40, 60, 120),
                                 (150, 60, 60), (110, 90, 170), (60, 160, 60), (50, 120, 170), (40, 70, 130),
                                 (170, 70, 70), (130, 100, 180)], dtype=np.float64)


def background(size_px: tuple[int, int], rng: np.random.Generator, config: RenderConfig = RenderConfig()) -> np.ndarray:
    """(H, W, 3) uint8 smooth random texture around ``background_grey``."""
    width, height = size_px
    coarse = rng.uniform(-1, 1, size=(max(height // 32, 2), max(width // 32, 2), 3))
    smooth = cv2.resize(coarse, (width, height), interpolation=cv2.INTER_CUBIC)
    return np.clip(config.background_grey + config.texture_amplitude * smooth, 0, 255).astype(np.uint8)


def render_frame(camera: Camera, points67_world: np.ndarray, markers_world: np.ndarray,
                 rng: np.random.Generator, config: RenderConfig = RenderConfig()) -> np.ndarray:
    """One SIMULATED frame.

    Args:
        camera: the camera (its size and projection).
        points67_world: (67, 3) metres, one frame in :data:`KEYPOINTS67` order (for the body).
        markers_world: (M, 3) metres, the physical markers to draw (NaN rows skipped).
        rng: the background's randomness.
        config: looks.

    Returns:
        (H, W, 3) uint8 RGB.
    """
    image = background(camera.size_px, rng, config)
    model = OcclusionConfig()
    starts, ends, radii = body_capsules(np.asarray(points67_world, dtype=np.float64)[None], model)
    a_px, a_z = project_keypoints(starts, camera)
    b_px, b_z = project_keypoints(ends, camera)
    focal = 0.5 * (camera.matrix[0, 0] + camera.matrix[1, 1])
    items = []
    for g in range(radii.size):
        if np.isfinite(a_px[0, g]).all() and np.isfinite(b_px[0, g]).all():
            depth = 0.5 * (a_z[0, g] + b_z[0, g])
            items.append((depth, "capsule", g, config.body_scale * radii[g] * focal / depth))
    m_px, m_z = project_keypoints(np.asarray(markers_world, dtype=np.float64)[None], camera)
    m_r = marker_radius_px(camera, m_z[0], config.marker_diameter_m)
    for m in range(m_px.shape[1]):
        if np.isfinite(m_px[0, m]).all():
            items.append((m_z[0, m], "marker", m, m_r[m]))
    scale = 1 << _SHIFT
    for _, kind, index, radius in sorted(items, key=lambda item: -item[0]):
        if kind == "capsule":
            colour = tuple(float(c) for c in _SEGMENT_COLOURS_RGB[index % len(_SEGMENT_COLOURS_RGB)])
            p0 = tuple(int(round(v * scale)) for v in a_px[0, index])
            p1 = tuple(int(round(v * scale)) for v in b_px[0, index])
            thickness = max(int(round(2 * radius)), 1)
            cv2.line(image, p0, p1, colour, thickness, cv2.LINE_AA, _SHIFT)
            for p in (p0, p1):
                cv2.circle(image, p, int(round(radius * scale)), colour, -1, cv2.LINE_AA, _SHIFT)
        else:
            centre = tuple(int(round(v * scale)) for v in m_px[0, index])
            grey = float(config.marker_grey)
            cv2.circle(image, centre, max(int(round(radius * scale)), scale), (grey, grey, grey), -1,
                       cv2.LINE_AA, _SHIFT)
    return image
