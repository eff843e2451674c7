"""Recording without the server: file sources replaying the real pose2sim-demo videos as triggered cameras,
the sync check on real streams and on a camera that drops frames, the spool's segments assembling into one
AVI per camera, a spool size limit, a recording a killed agent left, a camera that cannot be opened."""

from __future__ import annotations

import hashlib
import json
import threading

import numpy as np
import pytest

from anatomocap.agent import avi
from anatomocap.agent.errors import AgentError, CameraUnavailable, InvalidAgentSettings
from anatomocap.agent.recorder import record
from anatomocap.agent.runner import CaptureAgent
from anatomocap.agent.settings import load_settings
from anatomocap.agent.sources import FileSource, OpenCVCamera
from anatomocap.agent.spool import MANIFEST, Spool, read_json, read_parts, video_parts
from anatomocap.agent.sync import check_sync
from tests.agent.helpers import (
    CAMERAS,
    FRAME_RATE,
    JPEG_QUALITY,
    N_FRAMES,
    VIDEOS,
    decoded_frame_count,
    reference_video,
    write_settings,
)


def _sources(shared_data, drop=None, cameras=("cam_01", "cam_02")):
    return [FileSource(name, shared_data / VIDEOS / CAMERAS[name], FRAME_RATE,
                       drop_frames=[drop] if drop and name == "cam_02" else []) for name in cameras]


def _record(sources, spool, trial_id=7, **kwargs):
    for source in sources:
        source.open(1000.0)
    try:
        return record(sources, spool, trial_id, frame_rate=FRAME_RATE, segment_frames=30, jpeg_quality=JPEG_QUALITY,
                      tolerance_s=0.001, process=False, t0_s=1000.0, stop=threading.Event(), **kwargs)
    finally:
        for source in sources:
            source.close()


def _video_bytes(spool, manifest, camera):
    folder = spool.trial_dir(manifest["trial_id"])
    parts = video_parts(folder, camera, manifest["videos"][camera]["segments"])
    return b"".join(read_parts(parts, 0, sum(size for _, size in parts)))


def test_a_file_source_replays_a_video_with_trigger_timestamps(shared_data):
    source = FileSource("cam_02", shared_data / VIDEOS / "cam02.mp4", FRAME_RATE)  # the VP9 one
    source.open(500.0)
    frames = []
    while (frame := source.read()) is not None:
        frames.append(frame)
    source.close()
    assert len(frames) == N_FRAMES
    assert [f.index for f in frames] == list(range(N_FRAMES))
    np.testing.assert_allclose([f.timestamp_s for f in frames], 500.0 + np.arange(N_FRAMES) / FRAME_RATE)
    assert frames[0].image.shape == (1920, 1080, 3)


def test_the_sync_check_names_the_camera_and_frames_it_dropped():
    indices = np.arange(100)
    stamps = 10 + indices / 50.0
    good = {"a": (indices, stamps), "b": (indices, stamps + 0.0002)}
    report = check_sync(good, 50.0, 0.001)
    assert report["ok"] and report["problems"] == [] and report["max_skew_s"] == pytest.approx(0.0002)
    kept = np.r_[0:40, 45:100]
    dropped = check_sync({"a": (indices, stamps), "b": (kept, stamps[kept])}, 50.0, 0.001)
    assert not dropped["ok"]
    assert dropped["cameras"]["b"]["missing"] == [[40, 44]] and dropped["cameras"]["b"]["n_missing"] == 5
    assert dropped["cameras"]["a"]["missing"] == []
    assert dropped["frame_counts"] == {"a": 100, "b": 95}
    assert any("camera b dropped 5 frame(s): 40–44" in p for p in dropped["problems"])
    assert dropped["cameras"]["b"]["gaps"][0][:2] == [39, 45]
    late = stamps.copy()
    late[60:] += 0.004  # camera a's clock jumps: every frame from 60 is 4 ms late
    skewed = check_sync({"a": (indices, late), "b": (indices, stamps), "c": (indices, stamps)}, 50.0, 0.001)
    assert not skewed["ok"] and skewed["n_skewed"] == 40
    assert skewed["skewed_frames"][0] == {"index": 60, "skew_s": pytest.approx(0.004), "camera": "a"}


def test_segments_make_one_avi_per_camera_equal_to_an_independent_encoding(shared_data, tmp_path):
    spool = Spool(tmp_path / "spool", 10 << 30)
    manifest = _record(_sources(shared_data), spool)
    assert manifest["stopped_reason"] == "sources-ended" and manifest["sync"]["ok"], manifest["sync"]
    assert manifest["sync"]["frame_counts"] == {"cam_01": N_FRAMES, "cam_02": N_FRAMES}
    for camera in ("cam_01", "cam_02"):
        video = manifest["videos"][camera]
        assert video["segments"] == [0, 1, 2, 3]  # 100 frames in segments of 30
        data = _video_bytes(spool, manifest, camera)
        assert len(data) == video["size_bytes"] and hashlib.sha256(data).hexdigest() == video["sha256"]
        assert (video["sha256"], video["n_frames"]) == reference_video(shared_data, CAMERAS[camera])
        path = tmp_path / f"{camera}.avi"
        path.write_bytes(data)
        assert decoded_frame_count(path) == N_FRAMES
        assert len(avi.read_frames(data)) == N_FRAMES


def test_a_camera_that_drops_frames_is_flagged_by_name_and_frames(shared_data, tmp_path):
    spool = Spool(tmp_path / "spool", 10 << 30)
    manifest = _record(_sources(shared_data, drop=(40, 45)), spool)
    sync = manifest["sync"]
    assert not sync["ok"]
    assert sync["frame_counts"] == {"cam_01": 100, "cam_02": 95}
    assert sync["cameras"]["cam_02"]["missing"] == [[40, 44]]
    assert "camera cam_02 dropped 5 frame(s): 40–44" in sync["problems"]
    assert (manifest["videos"]["cam_02"]["sha256"], 95) == reference_video(shared_data, "cam02.mp4", drop=(40, 45))


def test_recording_stops_at_the_spool_limit_with_equal_whole_frame_sets(shared_data, tmp_path):
    limit = 12 << 20
    spool = Spool(tmp_path / "spool", limit)
    manifest = _record(_sources(shared_data), spool)
    assert manifest["stopped_reason"] == "spool-full"
    counts = manifest["sync"]["frame_counts"]
    assert 0 < counts["cam_01"] == counts["cam_02"] < N_FRAMES and manifest["sync"]["ok"]
    assert spool.rescan() <= limit
    for camera in counts:
        data = _video_bytes(spool, manifest, camera)
        assert len(avi.read_frames(data)) == counts[camera]
        assert hashlib.sha256(data).hexdigest() == manifest["videos"][camera]["sha256"]


def test_a_recording_a_killed_agent_left_keeps_its_whole_segments(shared_data, tmp_path):
    spool = Spool(tmp_path / "spool", 10 << 30)
    manifest = _record(_sources(shared_data), spool, max_frames=70)
    folder = spool.trial_dir(7)
    # What a kill while writing frame 70.. leaves: the manifest still says recording, the third segment of
    # cam_02 was renamed but not that of cam_01, and a part file.
    state = read_json(folder / MANIFEST)
    state["state"] = "recording"
    (folder / MANIFEST).write_text(json.dumps(state))
    for camera in ("cam_01", "cam_02"):
        (folder / camera / "head.bin").unlink()
        (folder / camera / "index.bin").unlink()
    (folder / "cam_01" / "seg-00002.dat").rename(folder / "cam_01" / "seg-00002.dat.part")
    recovered = spool.recover(folder)
    assert recovered["stopped_reason"] == "agent-interrupted"
    assert recovered["sync"]["frame_counts"] == {"cam_01": 60, "cam_02": 60} and recovered["sync"]["ok"]
    assert not list(folder.rglob("*.part")) and not (folder / "cam_02" / "seg-00002.dat").exists()
    data = _video_bytes(spool, recovered, "cam_01")
    assert len(avi.read_frames(data)) == 60
    assert manifest["videos"]["cam_01"]["n_frames"] == 70


def test_a_camera_that_cannot_be_opened_is_named(shared_data, tmp_path):
    with pytest.raises(CameraUnavailable, match="camera cam_09: OpenCV cannot open device 57") as raised:
        OpenCVCamera("cam_09", 57, 50.0, None).open(0.0)
    assert raised.value.fields["camera"] == "cam_09"
    with pytest.raises(CameraUnavailable, match="camera cam_03: cannot open .*missing.mp4 .no such file"):
        FileSource("cam_03", tmp_path / "missing.mp4", 50.0).open(0.0)
    not_video = tmp_path / "notes.mp4"
    not_video.write_text("not a video")
    with pytest.raises(CameraUnavailable, match="not a readable video"):
        FileSource("cam_03", not_video, 50.0).open(0.0)


def test_settings_files_are_checked_with_the_field_named(shared_data, tmp_path):
    path = write_settings(tmp_path / "agent.toml", shared_data, server_url="http://127.0.0.1:1", token="sekrit-4711",
                          rig_id=1, spool=tmp_path / "spool")
    settings = load_settings(path)
    assert [c.name for c in settings.cameras] == list(CAMERAS) and settings.frame_rate == FRAME_RATE
    assert settings.api_token.get_secret_value() == "sekrit-4711" and "sekrit-4711" not in repr(settings)
    bad = path.read_text().replace("frame_rate = 60.0", "frame_rate = -5")
    (tmp_path / "bad.toml").write_text(bad)
    with pytest.raises(InvalidAgentSettings, match="bad.toml: frame_rate: Input should be greater than 0"):
        load_settings(tmp_path / "bad.toml")
    (tmp_path / "both.toml").write_text(path.read_text() + "device = 0\n")
    with pytest.raises(InvalidAgentSettings, match="exactly one of device"):
        load_settings(tmp_path / "both.toml")


def test_a_recording_cannot_start_on_a_full_spool_or_over_a_spooled_trial(shared_data, tmp_path):
    path = write_settings(tmp_path / "agent.toml", shared_data, server_url="http://127.0.0.1:1", token="t",
                          rig_id=1, spool=tmp_path / "spool", spool_max_bytes=30 << 20)
    agent = CaptureAgent(load_settings(path), log=lambda line: None)
    agent.spool.start(5, ["cam_01"], FRAME_RATE, 30, process=False, tolerance_s=0.001)
    with pytest.raises(AgentError, match="already holds a recording of trial 5") as raised:
        agent.check_can_record(5)
    assert raised.value.type == "trial-already-recorded"
    agent.spool.grew(29 << 20)
    with pytest.raises(AgentError, match="wait for the backlog to be delivered") as raised:
        agent.check_can_record(6)
    assert raised.value.type == "spool-full"
