"""End to end: the agent (its own process, file sources replaying the real pose2sim-demo videos) and the
embedded service (``anatomocap serve`` on SQLite, its own process). A start command queued by a lab manager
reaches the agent through its long poll; the agent records, spools, uploads and asks for processing; the
trial ends with one video per camera, equal frame counts and the sync report, and its processing job
(detection from those videos onwards) succeeds; a stop command ends a recording early with equal frame
sets."""

from __future__ import annotations

import pytest

from tests.agent.helpers import CAMERAS, N_FRAMES, decoded_frame_count, reference_video, write_settings
from tests.agent.service import Agent, Service, wait_until

pytestmark = pytest.mark.slow


@pytest.fixture
def service(tmp_path, shared_data):
    service = Service(tmp_path, shared_data).start()
    yield service
    service.stop()


def _agent(service, tmp_path, rig_id, **values) -> Agent:
    spool = tmp_path / "spool"
    config = write_settings(tmp_path / "agent.toml", service.shared_data, server_url=service.url,
                            token=service.token(), rig_id=rig_id, spool=spool, **values)
    return Agent(config, tmp_path / "agent.log", spool).start()


def _online(http, agent):
    def check():
        items = http.get("/agents").json()["items"]
        return items[0] if items and items[0]["online"] else None

    return wait_until(check, 60, f"the agent to come online\n{agent.output()[-3000:]}")


def test_a_trial_recorded_by_the_agent_arrives_whole_and_processing_starts(service, tmp_path):
    with service.client() as http:
        rig_id, trial_id = service.make_trial(http)
        agent = _agent(service, tmp_path, rig_id, upload_chunk_bytes=4 << 20)
        try:
            shown = _online(http, agent)
            assert [c["name"] for c in shown["state"]["cameras"]] == list(CAMERAS)
            assert shown["state"]["free_disk_bytes"] > 0 and shown["rig_id"] == rig_id
            command = http.post(f"/agents/{shown['id']}/commands",
                                json={"action": "start", "trial_id": trial_id, "process": True})
            assert command.status_code == 201, command.text

            def delivered():
                jobs = http.get("/jobs", params={"trial_id": trial_id}).json()["items"]
                return jobs[0] if jobs else None

            job = wait_until(delivered, 180, f"the processing job\n{agent.output()[-3000:]}", every_s=0.5)
            inputs = http.get(f"/trials/{trial_id}/inputs").json()
            assert sorted(v["camera"] for v in inputs["videos"]) == sorted(CAMERAS)
            assert inputs["uploads"] == []
            for video in inputs["videos"]:
                checksum, n_frames = reference_video(service.shared_data, CAMERAS[video["camera"]])
                assert video["checksum"] == checksum and n_frames == N_FRAMES
                assert video["content_type"] == "video/x-msvideo"
            stored = service.stored_videos(trial_id)
            assert [decoded_frame_count(path) for path in stored] == [N_FRAMES] * len(CAMERAS)
            capture = http.get(f"/trials/{trial_id}/capture").json()
            report = capture["report"]
            assert capture["agent_id"] == shown["id"]
            assert report["ok"] and report["problems"] == [] and report["stopped_reason"] == "sources-ended"
            assert report["frame_counts"] == dict.fromkeys(CAMERAS, N_FRAMES)
            assert report["max_skew_s"] == pytest.approx(0.0, abs=1e-9)
            # Processing was requested: the job detects keypoints in the delivered videos and runs to the end.
            assert job["stages"][0] == "detect" and job["idempotency_key"] == f"agent-{shown['id']}-trial-{trial_id}"
            ended = wait_until(lambda: (j := http.get(f"/jobs/{job['id']}").json())["status"] not in
                               ("queued", "running") and j, 400, "the job to end", every_s=1.0)
            assert ended["status"] == "succeeded", ended
            assert "detections" in ended["outputs"] and "markers" in ended["outputs"]
            done = http.get(f"/agents/{shown['id']}/commands").json()["items"][0]
            assert done["status"] == "done" and done["params"] == {"trial_id": trial_id, "process": True}
            idle = wait_until(lambda: (s := agent.status()).get("status") == "idle" and not s["spool_trials"] and s,
                              30, "the agent to be idle with an empty spool")
            assert idle["spool_bytes"] < 10_000 and f"trial {trial_id} delivered" in idle["message"]
        finally:
            assert agent.stop() == 0, agent.output()[-3000:]
    assert not list((tmp_path / "spool").glob("trial-*"))


def test_a_stop_command_ends_the_recording_with_equal_frame_sets(service, tmp_path):
    with service.client() as http:
        rig_id, trial_id = service.make_trial(http)
        agent = _agent(service, tmp_path, rig_id, realtime=True)  # 100 frames at 60 Hz: 1.7 s
        try:
            shown = _online(http, agent)
            http.post(f"/agents/{shown['id']}/commands", json={"action": "start", "trial_id": trial_id})
            wait_until(lambda: agent.status().get("status") == "recording" and agent.status()["frames_recorded"] > 5,
                       60, f"the recording\n{agent.output()[-3000:]}", every_s=0.02)
            assert http.get(f"/agents/{shown['id']}").json()["state"]["status"] in ("recording", "idle")
            stop = http.post(f"/agents/{shown['id']}/commands", json={"action": "stop"})
            assert stop.status_code == 201
            capture = wait_until(lambda: http.get(f"/trials/{trial_id}/capture").json().get("report"), 60,
                                 f"the capture report\n{agent.output()[-3000:]}")
            counts = set(capture["frame_counts"].values())
            assert len(counts) == 1 and 0 < counts.pop() < N_FRAMES, capture
            assert capture["stopped_reason"] == "stopped" and capture["ok"]
            wait_until(lambda: len(http.get(f"/trials/{trial_id}/inputs").json()["videos"]) == len(CAMERAS), 120,
                       "the videos")
            n = capture["frame_counts"]["cam_01"]
            assert [decoded_frame_count(p) for p in service.stored_videos(trial_id)] == [n] * len(CAMERAS)
        finally:
            assert agent.stop() == 0, agent.output()[-3000:]
