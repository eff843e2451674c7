"""Bad input to detection: each a clear error, and the other cameras' finished work kept for a rerun."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core.detection.keypoint_rcnn import build_keypoint_rcnn
from anatomocap.core.errors import DetectionFailed, InvalidCheckpoint, InvalidConfig, InvalidVideo
from anatomocap.io.keypoint_checkpoint import save_checkpoint
from anatomocap.pipeline.detect import detect_files, parse_detector
from tests.core.detection.conftest import real_frames, write_video

pytestmark = pytest.mark.realdata

N_FRAMES = 12


@pytest.fixture(scope="module")
def short_videos(demo_videos, tmp_path_factory):
    """cam01..cam04.avi: the first 12 real frames of each camera."""
    folder = tmp_path_factory.mktemp("short")
    return [write_video(folder / f"{v.stem}.avi", real_frames(v, N_FRAMES)) for v in demo_videos]


def test_an_unreadable_video_is_named(demo_calibration, short_videos, tmp_path):
    broken = tmp_path / "cam03.mp4"
    broken.write_bytes(b"not a video at all" * 100)
    with pytest.raises(InvalidVideo, match="cam03.mp4: not a readable video"):
        detect_files(demo_calibration, [*short_videos[:2], broken], parse_detector("mediapipe"), tmp_path / "d.npz")
    assert not (tmp_path / "d.npz").exists()


def test_cameras_with_different_frame_counts_are_refused(demo_calibration, demo_videos, short_videos, tmp_path):
    shorter = write_video(tmp_path / "cam04.avi", real_frames(demo_videos[3], N_FRAMES - 3))
    with pytest.raises(InvalidVideo, match="different frame counts") as caught:
        detect_files(demo_calibration, [*short_videos[:3], shorter], parse_detector("mediapipe"), tmp_path / "d.npz")
    assert caught.value.fields["frame_counts"] == {"cam_01": 12, "cam_02": 12, "cam_03": 12, "cam_04": 9}
    assert not (tmp_path / "d.npz").exists()


def test_a_video_for_a_camera_the_calibration_lacks(demo_calibration, short_videos, tmp_path):
    stranger = tmp_path / "cam09.avi"
    stranger.write_bytes(short_videos[0].read_bytes())
    with pytest.raises(InvalidVideo, match=r"cam09.avi: no camera of the calibration is named like 'cam09'"):
        detect_files(demo_calibration, [*short_videos[:2], stranger], parse_detector("mediapipe"), tmp_path / "d.npz")


def test_a_truncated_video_fails_its_camera_and_keeps_the_others(demo_calibration, short_videos, tmp_path):
    """The container announces 12 frames, the stream stops early: that camera fails, the three others are
    kept in the work folder, and the rerun with the whole video detects only the repaired camera (two
    detection processes at once)."""
    truncated = tmp_path / "cam02.avi"
    data = short_videos[1].read_bytes()
    truncated.write_bytes(data[: len(data) * 2 // 3])
    work = tmp_path / "work"
    with pytest.raises(DetectionFailed) as caught:
        detect_files(demo_calibration, [short_videos[0], truncated, *short_videos[2:]], parse_detector("mediapipe"),
                     tmp_path / "d.npz", work_dir=work, workers=2)
    failure = caught.value.fields["failures"]["cam_02"]
    assert failure["type"] == "invalid-video" and "truncated" in failure["detail"]
    assert caught.value.fields["finished"] == ["cam_01", "cam_03", "cam_04"]
    assert len(list(work.glob("*.npz"))) == 3
    assert not (tmp_path / "d.npz").exists()

    kept = {part.name: part.stat().st_mtime_ns for part in work.glob("*.npz")}
    reports: dict[str, list[int]] = {}

    def progress(camera, done, total):
        assert total == N_FRAMES
        reports.setdefault(camera, []).append(done)

    detections = detect_files(demo_calibration, short_videos, parse_detector("mediapipe"), tmp_path / "d.npz",
                              work_dir=work, progress=progress, workers=2)
    assert detections.keypoints.shape[:2] == (4, N_FRAMES)
    # Finished cameras are taken from their parts (not rewritten) and report all their frames from the start;
    # the repaired one counts up to its frame count.
    assert all(work.joinpath(name).stat().st_mtime_ns == mtime for name, mtime in kept.items())
    assert all(set(reports[camera]) == {N_FRAMES} for camera in ("cam_01", "cam_03", "cam_04"))
    assert reports["cam_02"] == sorted(reports["cam_02"]) and reports["cam_02"][-1] == N_FRAMES


def test_no_person_in_view(demo_calibration, short_videos, tmp_path):
    empty = write_video(tmp_path / "cam03.avi", [np.full((1920, 1080, 3), 90, np.uint8)] * N_FRAMES)
    with pytest.raises(DetectionFailed) as caught:
        detect_files(demo_calibration, [*short_videos[:2], empty, short_videos[3]], parse_detector("mediapipe"),
                     tmp_path / "d.npz", work_dir=tmp_path / "work")
    failure = caught.value.fields["failures"]["cam_03"]
    assert failure["type"] == "no-person-detected" and "found nobody" in failure["detail"]
    assert sorted(caught.value.fields["finished"]) == ["cam_01", "cam_02", "cam_04"]


def test_a_checkpoint_with_the_wrong_keypoint_count(demo_calibration, short_videos, tmp_path):
    checkpoint = tmp_path / "coco17.pt"
    save_checkpoint(checkpoint, build_keypoint_rcnn(17), [f"k{i}" for i in range(17)])
    with pytest.raises(InvalidCheckpoint, match="the checkpoint has 17 keypoints but 67 are needed"):
        detect_files(demo_calibration, short_videos[:2], parse_detector(f"rcnn:{checkpoint}"), tmp_path / "d.npz")
    assert not (tmp_path / "d.npz").exists()


def test_a_checkpoint_whose_checksum_changed(tmp_path):
    checkpoint = tmp_path / "model.pt"
    save_checkpoint(checkpoint, build_keypoint_rcnn(17), [f"k{i}" for i in range(17)])
    with pytest.raises(InvalidCheckpoint, match="does not match the registered"):
        parse_detector(f"rcnn:{checkpoint}@{'0' * 64}")


def test_unknown_detector_names_the_choices():
    with pytest.raises(InvalidConfig, match="use 'mediapipe' or 'rcnn:PATH'"):
        parse_detector("openpose")
