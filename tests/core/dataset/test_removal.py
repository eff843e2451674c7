"""Marker removal on SIMULATED frames drawn from the real RRIS walking mocap with marker blobs: afterwards the
project's blob detector (core/calibration/blobs.py) finds no marker where there was one, and every pixel
outside the masks keeps its value."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core.calibration.blobs import BLOB_FOUND, NO_BLOB, SEVERAL_BLOBS, BlobConfig, find_blob
from anatomocap.core.dataset.labels import project_keypoints
from anatomocap.core.dataset.removal import (
    MarkerMaskConfig,
    OpenCVInpainter,
    marker_radius_px,
    markers_mask,
    remove_markers,
)
from anatomocap.core.errors import InvalidConfig
from tests.core.dataset.scenes import render_views, rig_for, walking

FRAMES = [120, 360, 600]
BLOBS = BlobConfig(threshold=200, min_area_px=2, max_area_px=10_000, mask_dilation_px=0)


def _window(image: np.ndarray, centre: np.ndarray, half: int) -> np.ndarray:
    x, y = (int(round(v)) for v in centre)
    return image[max(y - half, 0): y + half + 1, max(x - half, 0): x + half + 1]


@pytest.mark.parametrize("method", ["telea", "ns"])
def test_no_marker_blob_survives_and_nothing_outside_the_masks_changes(shared_data, method):
    markers, physical = walking(shared_data)
    rig = rig_for(markers, FRAMES, n_cameras=3)
    found_before = cleared = 0
    for camera in rig:
        images = render_views(camera, markers, physical, FRAMES)
        for image, frame in zip(images, FRAMES, strict=True):
            pixels, depth = project_keypoints(physical.points[frame][None], camera)
            pixels, depth = pixels[0], depth[0]
            mask = markers_mask(camera, pixels, depth)
            cleaned = remove_markers(image, mask, OpenCVInpainter(method=method))
            outside = mask == 0
            assert np.array_equal(cleaned[outside], image[outside])
            assert not np.array_equal(cleaned[~outside], image[~outside])
            static = np.zeros(image.shape[:2], bool)
            assert find_blob(image, static, BLOBS)[1] == SEVERAL_BLOBS          # the markers are there
            assert find_blob(cleaned, static, BLOBS)[1] == NO_BLOB              # and gone from the whole image
            radii = marker_radius_px(camera, depth, 0.014)
            for centre, radius in zip(pixels, radii, strict=True):
                if not np.isfinite(centre).all():
                    continue
                half = int(np.ceil(3 * radius)) + 2
                before = find_blob(_window(image, centre, half), np.zeros_like(_window(static, centre, half)), BLOBS)
                if before[1] in (BLOB_FOUND, SEVERAL_BLOBS):
                    found_before += 1
                    after = find_blob(_window(cleaned, centre, half), np.zeros_like(_window(static, centre, half)),
                                      BLOBS)
                    cleared += after[1] == NO_BLOB
    print(f"{method}: {found_before} marker blobs found before removal, {cleared} of them gone after")
    assert found_before > 100
    assert cleared == found_before


def test_mask_radius_follows_the_markers_distance(shared_data):
    markers, physical = walking(shared_data)
    camera = rig_for(markers, FRAMES, n_cameras=3).cameras[0]
    config = MarkerMaskConfig(marker_diameter_m=0.014, scale=1.5, margin_px=2.0)
    near, far = np.array([[480.0, 300.0]]), np.array([[480.0, 300.0]])
    near_mask = markers_mask(camera, near, np.array([2.0]), config)
    far_mask = markers_mask(camera, far, np.array([6.0]), config)
    focal = 0.5 * (camera.matrix[0, 0] + camera.matrix[1, 1])
    for mask, depth in ((near_mask, 2.0), (far_mask, 6.0)):
        radius = 1.5 * focal * 0.007 / depth + 2.0
        assert abs(np.count_nonzero(mask) - np.pi * radius ** 2) < 2 * np.pi * radius + 4   # area of the disc
    assert np.count_nonzero(near_mask) > 2.5 * np.count_nonzero(far_mask)


def test_plugin_inpainter_cannot_touch_pixels_outside_the_mask():
    rng = np.random.default_rng(3)
    image = rng.integers(0, 255, size=(40, 50, 3), dtype=np.uint8)
    mask = np.zeros((40, 50), np.uint8)
    mask[10:20, 10:20] = 255
    cleaned = remove_markers(image, mask, lambda img, _mask: np.zeros_like(img))
    assert np.array_equal(cleaned[mask == 0], image[mask == 0])
    assert (cleaned[mask > 0] == 0).all()
    with pytest.raises(InvalidConfig, match="returned"):
        remove_markers(image, mask, lambda img, _mask: img[:10])
    with pytest.raises(InvalidConfig, match="do not match"):
        remove_markers(image, mask[:30], None)
