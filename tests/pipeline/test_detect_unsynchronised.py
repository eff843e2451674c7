"""Detection of cameras that were not started together: different frame counts accepted when they are to be
synchronised, padded with NaN, each camera's length and rate kept (real frames of the pose2sim demo)."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core.synchronisation import camera_tracks
from anatomocap.io.calibration import read_calibration
from anatomocap.io.detections_npz import read_detections
from anatomocap.pipeline.detect import detect_files, parse_detector
from tests.core.detection.conftest import real_frames, write_video

pytestmark = pytest.mark.realdata


def test_different_lengths_accepted_for_synchronising(demo_calibration, demo_videos, tmp_path):
    lengths = (8, 6, 8, 5)
    videos = [write_video(tmp_path / f"{v.stem}.avi", real_frames(v, n)) for v, n in zip(demo_videos, lengths,
                                                                                            strict=True)]
    detections = detect_files(demo_calibration, videos, parse_detector("mediapipe"), tmp_path / "d.npz",
                              synchronised=False)
    counts = dict(zip(detections.camera_names, lengths, strict=True))
    assert detections.metadata["frame_counts"] == counts and detections.n_frames == 8
    assert set(detections.metadata["frame_rates"]) == set(counts)
    assert np.isnan(detections.keypoints[3, 5:, :, 0]).all()  # cam_04 padded after its 5 frames
    assert np.isfinite(detections.keypoints[3, :5, :, 0]).any()
    tracks = camera_tracks(read_calibration(demo_calibration), read_detections(tmp_path / "d.npz"))
    assert [t.n_frames for t in tracks] == list(lengths)
