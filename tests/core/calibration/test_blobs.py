"""Blob detection on rendered short-exposure frames: centre accuracy, static mask, rejected frames."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core.calibration.blobs import (
    BLOB_FOUND,
    BLOB_TOO_LARGE,
    NO_BLOB,
    SEVERAL_BLOBS,
    BlobConfig,
    detect_blobs,
    find_blob,
    static_mask,
)
from anatomocap.core.calibration.synthetic import render_blob_frame
from anatomocap.core.errors import CalibrationFailed, InvalidConfig

SIZE = (160, 120)


def test_centre_of_a_gaussian_blob_is_sub_pixel_accurate():
    rng = np.random.default_rng(1)
    truth = rng.uniform([20, 20], [140, 100], (30, 2))
    clean = [find_blob(render_blob_frame(SIZE, [c]), np.zeros(SIZE[::-1], bool))[0] for c in truth]
    noisy = [find_blob(render_blob_frame(SIZE, [c], noise=3.0, rng=rng), np.zeros(SIZE[::-1], bool))[0]
             for c in truth]
    # Rounding to 8 bits alone moves an intensity-weighted centre by a few hundredths of a pixel.
    assert np.abs(np.array(clean) - truth).max() < 0.03
    assert np.sqrt(np.mean(np.sum((np.array(noisy) - truth) ** 2, axis=1))) < 0.1


def test_static_reflection_is_masked_and_frames_are_classified():
    rng = np.random.default_rng(2)
    lamp = (30.0, 30.0)
    path = np.c_[np.linspace(60, 140, 40), np.linspace(20, 100, 40)]
    frames = [render_blob_frame(SIZE, [lamp, p], noise=2.0, rng=rng) for p in path]
    frames[5] = render_blob_frame(SIZE, [lamp], noise=2.0, rng=rng)  # the marker left the view
    frames[9] = render_blob_frame(SIZE, [lamp, path[9], (100.0, 20.0)], noise=2.0, rng=rng)  # a second blob
    frames[12] = render_blob_frame(SIZE, [lamp, path[12]], sigma_px=30.0, peak=250.0)  # a flash of light
    result = detect_blobs(np.stack(frames), BlobConfig(max_area_px=400), camera="cam1")
    assert result.static_mask[30, 30] and not result.static_mask[60, 100]
    assert result.reasons[5] == NO_BLOB and result.reasons[9] == SEVERAL_BLOBS
    assert result.reasons[12] == BLOB_TOO_LARGE and result.n_blobs[9] == 2
    ok = result.reasons == BLOB_FOUND
    assert ok.sum() == 37 and result.counts()[BLOB_FOUND] == 37
    assert np.isnan(result.centroids_px[~ok]).all()
    assert np.abs(result.centroids_px[ok] - path[ok]).max() < 0.3


def test_static_mask_counts_the_share_of_bright_frames():
    dark = np.zeros((4, 5), np.uint8)
    frames = [dark.copy() for _ in range(10)]
    for i in range(6):
        frames[i][1, 1] = 200  # bright in 60 % of the frames: static
    for i in range(4):
        frames[i][2, 3] = 200  # 40 %: not static
    mask = static_mask(frames, BlobConfig(mask_dilation_px=0))
    assert mask.sum() == 1 and mask[1, 1]
    grown = static_mask(frames, BlobConfig(mask_dilation_px=1))
    assert grown.sum() == 9 and grown[0:3, 0:3].all()


def test_a_stream_needs_a_mask_and_frames_must_match_it():
    frames = (render_blob_frame(SIZE, [(50.0, 50.0)]) for _ in range(3))
    with pytest.raises(InvalidConfig, match="twice"):
        detect_blobs(frames)
    with pytest.raises(CalibrationFailed, match="cam7.*frame 1"):
        detect_blobs([np.zeros((120, 160)), np.zeros((100, 160))], mask=np.zeros((120, 160), bool),
                     camera="cam7")
    with pytest.raises(CalibrationFailed, match="no frames"):
        static_mask([], camera="cam7")
