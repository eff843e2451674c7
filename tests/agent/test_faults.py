"""Faults on loopback, each on the embedded service in its own process with the agent in its own: the server
killed during an upload and started again, the network cut mid-chunk (a TCP proxy between them), the agent
killed mid-upload and restarted, the spool's size limit reached while recording. Each time the trial ends
with every frame once: each camera's video has the SHA-256 of an independent encoding of the frames the
report counts, and decodes to that many frames; the agent's status says what happens at each step."""

from __future__ import annotations

import re

import pytest

from tests.agent.helpers import CAMERAS, N_FRAMES, decoded_frame_count, reference_video, write_settings
from tests.agent.service import Agent, Proxy, Service, wait_until

pytestmark = pytest.mark.slow
CHUNK_BYTES = 1 << 20


@pytest.fixture
def service(tmp_path, shared_data):
    service = Service(tmp_path, shared_data).start()
    yield service
    service.stop()


@pytest.fixture
def proxy(service):
    proxy = Proxy(service.port, delay_s=0.01)  # about 6 MB/s: the upload lasts seconds
    yield proxy
    proxy.close()


def _start(service, proxy, tmp_path, http, **values):
    rig_id, trial_id = service.make_trial(http)
    spool = tmp_path / "spool"
    config = write_settings(tmp_path / "agent.toml", service.shared_data, server_url=proxy.url,
                            token=service.token(), rig_id=rig_id, spool=spool, upload_chunk_bytes=CHUNK_BYTES,
                            **values)
    agent = Agent(config, tmp_path / "agent.log", spool).start()
    agent_id = wait_until(lambda: http.get("/agents").json()["items"], 60,
                          f"the agent to register\n{agent.output()[-3000:]}")[0]["id"]
    queued = http.post(f"/agents/{agent_id}/commands", json={"action": "start", "trial_id": trial_id})
    assert queued.status_code == 201, queued.text
    return agent, trial_id


def _uploading(agent, proxy, n_bytes):
    wait_until(lambda: proxy.upstream_bytes > n_bytes and "delivering trial" in agent.status().get("message", ""),
               120, f"the upload to be under way\n{agent.output()[-3000:]}", every_s=0.02)


def _assert_delivered_whole(service, http, agent, trial_id, n_frames=N_FRAMES):
    """Every camera's video arrived once, with every frame once (checksum and decoded count)."""
    wait_until(lambda: len(http.get(f"/trials/{trial_id}/inputs").json()["videos"]) == len(CAMERAS), 180,
               f"every video\n{agent.output()[-4000:]}", every_s=0.25)
    report = http.get(f"/trials/{trial_id}/capture").json()["report"]
    assert report["frame_counts"] == dict.fromkeys(CAMERAS, n_frames), report
    for video in http.get(f"/trials/{trial_id}/inputs").json()["videos"]:
        assert (video["checksum"], n_frames) == reference_video(service.shared_data, CAMERAS[video["camera"]],
                                                                limit=n_frames), video["camera"]
    assert [decoded_frame_count(p) for p in service.stored_videos(trial_id)] == [n_frames] * len(CAMERAS)
    wait_until(lambda: agent.status().get("spool_trials") == [], 30, "the spool to be emptied")
    return report


def test_the_server_killed_during_an_upload_and_started_again(service, proxy, tmp_path):
    with service.client() as http:
        agent, trial_id = _start(service, proxy, tmp_path, http)
        try:
            _uploading(agent, proxy, 8 << 20)
            service.kill()
            waiting = wait_until(lambda: (s := agent.status()).get("status") == "waiting-for-server" and s, 60,
                                 f"the agent to wait for the server\n{agent.output()[-3000:]}")
            assert "server unreachable" in waiting["message"] or "failed" in waiting["message"]
            assert waiting["spool_trials"] == [trial_id]
            service.start()
            report = _assert_delivered_whole(service, http, agent, trial_id)
        finally:
            assert agent.stop() == 0, agent.output()[-3000:]
    assert report["ok"]
    assert "server reachable again" in agent.output()


def test_the_network_cut_mid_chunk(service, proxy, tmp_path):
    with service.client() as http:
        agent, trial_id = _start(service, proxy, tmp_path, http)
        try:
            _uploading(agent, proxy, 4 << 20)
            proxy.cut_after(CHUNK_BYTES + CHUNK_BYTES // 2)  # inside the second chunk from now
            wait_until(lambda: proxy.down, 60, "the cut")
            waiting = wait_until(lambda: (s := agent.status()).get("status") == "waiting-for-server" and s, 30,
                                 f"the agent to notice\n{agent.output()[-3000:]}")
            assert "retry" in waiting["message"]
            proxy.restore()
            _assert_delivered_whole(service, http, agent, trial_id)
        finally:
            assert agent.stop() == 0, agent.output()[-3000:]
    assert proxy.cuts == 1


def test_the_agent_killed_mid_upload_resumes_where_it_stopped(service, proxy, tmp_path):
    with service.client() as http:
        agent, trial_id = _start(service, proxy, tmp_path, http)
        _uploading(agent, proxy, 8 << 20)
        agent.kill()
        open_uploads = http.get(f"/trials/{trial_id}/inputs").json()["uploads"]
        assert len(open_uploads) == 1 and open_uploads[0]["offset"] > 0, open_uploads
        interrupted = open_uploads[0]
        restarted = Agent(agent.config, tmp_path / "agent-2.log", agent.spool).start()
        try:
            _assert_delivered_whole(service, http, restarted, trial_id)
            again = http.get(f"/trials/{trial_id}/videos/{interrupted['camera']}/uploads/{interrupted['id']}")
            assert again.json()["status"] == "complete"  # the same upload, resumed, not sent again
            assert "delivering trial" in restarted.output()
        finally:
            assert restarted.stop() == 0, restarted.output()[-3000:]


def test_the_spool_full_stops_the_recording_with_whole_frame_sets(service, proxy, tmp_path):
    with service.client() as http:
        agent, trial_id = _start(service, proxy, tmp_path, http, spool_max_bytes=24 << 20)
        try:
            report = wait_until(lambda: http.get(f"/trials/{trial_id}/capture").json().get("report"), 120,
                                f"the capture report\n{agent.output()[-3000:]}")
            n_frames = report["frame_counts"]["cam_01"]
            assert report["stopped_reason"] == "spool-full" and 0 < n_frames < N_FRAMES, report
            _assert_delivered_whole(service, http, agent, trial_id, n_frames)
            # the line's status is the agent's at that moment: spool-full, or delivering where the delivery
            # loop's heartbeat picked the stopped trial up before the recorder logged its stop (a race seen
            # in CI)
            stopped = rf"\[(spool-full|delivering)\] trial {trial_id} stopped \(the spool reached its limit of " \
                      rf"{24 << 20} bytes\)"
            assert re.search(stopped, agent.output()), agent.output()[-3000:]
        finally:
            assert agent.stop() == 0, agent.output()[-3000:]
