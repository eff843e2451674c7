"""Marker removal from training images (paper §III-B.2, ALGORITHMS.md §7).

"The pixels occupied by the marker must be identified ... by taking the 2D projection and drawing a 2D radius
around it. The radius size depends on the distance between the camera and the marker with an additional
margin to cover the base and the shadow of the marker." The disc's radius in pixels is

    r_px = scale · f_px · (d / 2) / z + margin_px

with d the marker's diameter (m), z its depth in the camera (m), f_px the mean focal length, ``scale`` (> 1)
covering the base and the shadow and ``margin_px`` the blur of the edge. The masked pixels are inpainted; the
paper used DeepFillv2, here OpenCV's Telea inpainting is the dependency-free default and any callable
following :class:`Inpainter` is a plug-in (a learned model). Whatever the inpainter returns, pixels outside
the mask are copied back from the input, so they are never changed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np

from anatomocap.core.camera import Camera
from anatomocap.core.config import CheckedConfig, number
from anatomocap.core.errors import InvalidConfig


@dataclass(frozen=True)
class MarkerMaskConfig(CheckedConfig, what="marker mask"):
    """Size of the disc masked around each projected marker.

    Attributes:
        marker_diameter_m: the physical markers' diameter (14 mm is common for full-body sets).
        scale: the disc's radius over the marker's imaged radius (base and shadow).
        margin_px: added to the radius (the blurred edge, projection error of a pixel or two).
    """

    marker_diameter_m: float = number(0.014, above=0)
    scale: float = number(1.5, at_least=1)
    margin_px: float = number(2.0, at_least=0)


def marker_radius_px(camera: Camera, depth_m: np.ndarray, marker_diameter_m: float) -> np.ndarray:
    """Imaged radius of a marker, pixels: ``f_px · (d / 2) / z`` (NaN where ``depth_m`` is NaN or <= 0)."""
    focal = 0.5 * (camera.matrix[0, 0] + camera.matrix[1, 1])
    depth = np.asarray(depth_m, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(depth > 0, focal * 0.5 * marker_diameter_m / depth, np.nan)


def marker_mask(size_px: tuple[int, int], markers_px: np.ndarray, radii_px: np.ndarray) -> np.ndarray:
    """The union of discs around the projected markers.

    Args:
        size_px: image (width, height).
        markers_px: (M, 2) pixels, NaN rows ignored.
        radii_px: (M,) disc radii, pixels.

    Returns:
        (H, W) uint8, 255 inside a disc, 0 elsewhere. A pixel is inside when its centre lies within the
        radius of the marker's projection (sub-pixel centres).
    """
    width, height = size_px
    mask = np.zeros((height, width), np.uint8)
    points = np.asarray(markers_px, dtype=np.float64).reshape(-1, 2)
    radii = np.asarray(radii_px, dtype=np.float64).reshape(-1)
    ok = np.isfinite(points).all(axis=1) & np.isfinite(radii) & (radii > 0)
    for (x, y), r in zip(points[ok], radii[ok], strict=True):
        x0, x1 = max(int(np.floor(x - r)), 0), min(int(np.ceil(x + r)), width - 1)
        y0, y1 = max(int(np.floor(y - r)), 0), min(int(np.ceil(y + r)), height - 1)
        if x0 > x1 or y0 > y1:
            continue
        ys, xs = np.mgrid[y0: y1 + 1, x0: x1 + 1]
        inside = (xs - x) ** 2 + (ys - y) ** 2 <= r * r
        mask[y0: y1 + 1, x0: x1 + 1][inside] = 255
    return mask


def markers_mask(camera: Camera, markers_px: np.ndarray, depth_m: np.ndarray,
                 config: MarkerMaskConfig = MarkerMaskConfig()) -> np.ndarray:
    """The removal mask of one image: a disc per marker, sized by its depth (module docstring).

    Args:
        camera: the camera that took the image.
        markers_px: (M, 2) projected physical markers, NaN where not in view.
        depth_m: (M,) their depths, metres.

    Returns:
        (H, W) uint8 mask, 255 where a marker may show.
    """
    radii = config.scale * marker_radius_px(camera, depth_m, config.marker_diameter_m) + config.margin_px
    return marker_mask(camera.size_px, markers_px, radii)


class Inpainter(Protocol):
    """Fills the masked pixels of an image: ``(image (H, W, 3) uint8, mask (H, W) uint8) → (H, W, 3) uint8``."""

    def __call__(self, image: np.ndarray, mask: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class OpenCVInpainter:
    """OpenCV's inpainting (Telea's fast marching method by default, or Navier–Stokes).

    Attributes:
        radius_px: neighbourhood each filled pixel looks at.
        method: ``"telea"`` or ``"ns"``.
    """

    radius_px: float = 3.0
    method: str = "telea"

    def __post_init__(self) -> None:
        if self.method not in ("telea", "ns") or not self.radius_px > 0:
            raise InvalidConfig(f"inpainting method must be telea or ns with a positive radius, got "
                                f"{self.method!r}, {self.radius_px}", field="inpainter")

    def __call__(self, image: np.ndarray, mask: np.ndarray) -> np.ndarray:
        flag = cv2.INPAINT_TELEA if self.method == "telea" else cv2.INPAINT_NS
        return cv2.inpaint(image, mask, self.radius_px, flag)


def remove_markers(image: np.ndarray, mask: np.ndarray, inpainter: Inpainter | None = None) -> np.ndarray:
    """Inpaint the masked pixels; every pixel outside the mask keeps its value exactly.

    Args:
        image: (H, W, 3) uint8.
        mask: (H, W) uint8, non-zero where to fill.
        inpainter: the filling method; :class:`OpenCVInpainter` by default.

    Returns:
        A new (H, W, 3) uint8 image.

    Raises:
        InvalidConfig: image and mask of different sizes, or an inpainter returning another shape.
    """
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[:2] != mask.shape or image.dtype != np.uint8:
        raise InvalidConfig(f"image {image.shape} {image.dtype} and mask {mask.shape} do not match (need "
                            f"(H, W, 3) uint8 and (H, W))", field="image")
    if not mask.any():
        return image.copy()
    filled = (inpainter or OpenCVInpainter())(image, mask)
    if filled.shape != image.shape:
        raise InvalidConfig(f"the inpainter returned {filled.shape} for a {image.shape} image", field="inpainter")
    return np.where(mask[..., None] > 0, filled, image).astype(np.uint8)
