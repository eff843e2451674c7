"""Bad input to the agent, against a real server (the app on a loopback port, SQLite and PostgreSQL): a
camera that cannot be opened, a camera that drops frames, a wrong token, another lab's rig. Each is one
clear line (``error [type]: …``, exit status 2) or, for the dropped frames, a sync report naming the camera
and frames; nothing is half-delivered."""

from __future__ import annotations

import json
import threading

from typer.testing import CliRunner

from anatomocap.agent.runner import CaptureAgent
from anatomocap.agent.settings import load_settings
from anatomocap.cli.agent import agent_app
from tests.agent.helpers import CAMERAS, calibration_for_videos, write_settings
from tests.api.live_server import live_server, wait_for
from tests.api.trial_files import make_trial


def _setup(world, scene, tmp_path, base_url, user="clinician_a", **kwargs):
    shared_data = kwargs.pop("shared_data")
    cameras = dict(zip(scene.camera_names, CAMERAS.values(), strict=False))
    trial = make_trial(world, scene, calibration_toml=calibration_for_videos(scene.files.calibration, shared_data,
                                                                             cameras))
    rig_id = world.call("manager_a", "GET", f"/calibrations/{trial['calibration_id']}").json()["rig_id"]
    config = write_settings(tmp_path / "agent.toml", shared_data, server_url=base_url,
                            token=kwargs.pop("token", None) or world.token(user), rig_id=rig_id,
                            spool=tmp_path / "spool", cameras=cameras, **kwargs)
    return trial, rig_id, config


def _record(config, trial_id):
    return CliRunner().invoke(agent_app, ["record", "--config", str(config), "--trial", str(trial_id)])


def test_a_camera_that_cannot_be_opened_is_named_and_nothing_is_recorded(world, app, scene, tmp_path,
                                                                        shared_data):
    broken = scene.camera_names[2]
    with live_server(app) as base_url:
        trial, _, config = _setup(world, scene, tmp_path, base_url, shared_data=shared_data,
                                  camera_extra={broken: ["device = 57"]})
        config.write_text(config.read_text().replace(f'name = "{broken}"\nsource', f'name = "{broken}"\n#source'))
        result = _record(config, trial["id"])
    assert result.exit_code == 2, result.output
    assert f"error [camera-unavailable]: camera {broken}: OpenCV cannot open device 57" in result.output
    assert not list((tmp_path / "spool").glob("trial-*"))
    assert world.call("clinician_a", "GET", f"/trials/{trial['id']}/inputs").json()["videos"] == []


def test_a_start_command_with_a_broken_camera_fails_with_the_problem(world, app, scene, tmp_path, shared_data):
    broken = scene.camera_names[1]
    with live_server(app) as base_url:
        trial, _, config = _setup(world, scene, tmp_path, base_url, shared_data=shared_data)
        config.write_text(config.read_text().replace("cam02.mp4", "no-such-camera.mp4"))
        agent = CaptureAgent(load_settings(config), log=lambda line: None)
        runner = threading.Thread(target=agent.run)
        runner.start()
        try:
            agent_id = wait_for(lambda: agent.agent_id, 20, "registration")
            world.call("manager_a", "POST", f"/agents/{agent_id}/commands",
                       json={"action": "start", "trial_id": trial["id"]})
            command = wait_for(lambda: (c := world.call("manager_a", "GET", f"/agents/{agent_id}/commands")
                                        .json()["items"][0])["status"] == "failed" and c, 20, "the failure")
            assert command["result"]["problem"]["type"] == "camera-unavailable"
            assert command["result"]["problem"]["camera"] == broken
            assert "no-such-camera.mp4 (no such file)" in command["result"]["detail"]
            shown = wait_for(lambda: (a := world.call("manager_a", "GET", f"/agents/{agent_id}").json())["state"]
                             ["status"] == "error" and a, 20, "the error state")
            camera = next(c for c in shown["state"]["cameras"] if c["name"] == broken)
            assert camera["ok"] is False and "no such file" in camera["error"]
        finally:
            agent.shutdown.set()
            runner.join(timeout=30)
    assert not runner.is_alive()


def test_frames_dropped_by_one_camera_are_named_in_the_trials_sync_report(world, app, scene, tmp_path,
                                                                         shared_data):
    """The sync report names the camera and frames; the server then refuses that camera's video (its frame
    count differs from the others', so the trial could not be processed), naming the camera, and the
    recording stays in the spool."""
    faulty = scene.camera_names[1]
    with live_server(app) as base_url:
        trial, _, config = _setup(world, scene, tmp_path, base_url, shared_data=shared_data,
                                  camera_extra={faulty: ["drop_frames = [[40, 45]]"]})
        result = _record(config, trial["id"])
        report = world.call("manager_a", "GET", f"/trials/{trial['id']}/capture").json()["report"]
        inputs = world.call("manager_a", "GET", f"/trials/{trial['id']}/inputs").json()
    assert result.exit_code == 2, result.output
    assert "NOT in sync: camera" in result.output
    assert (f"error [invalid-video]: POST /trials/{trial['id']}/videos/{faulty}/uploads/" in result.output
            and f"the video of camera {faulty} has 95 frames" in result.output)
    assert report["ok"] is False
    assert report["cameras"][faulty]["missing"] == [[40, 44]]
    assert f"camera {faulty} dropped 5 frame(s): 40–44" in report["problems"]
    assert report["frame_counts"][faulty] == 95 and report["frame_counts"][scene.camera_names[0]] == 100
    assert faulty not in {video["camera"] for video in inputs["videos"]}
    status = CliRunner().invoke(agent_app, ["status", "--config", str(config)])
    assert status.exit_code == 0, status.output
    assert json.loads(status.stdout)["spool_trials"] == [trial["id"]]


def test_a_wrong_token_is_refused_clearly(world, app, scene, tmp_path, shared_data):
    with live_server(app) as base_url:
        trial, _, config = _setup(world, scene, tmp_path, base_url, shared_data=shared_data, token="not-a-token")
        result = _record(config, trial["id"])
    assert result.exit_code == 2, result.output
    assert "error [invalid-token]: the server refused the agent's API token: the API token is not valid" \
        in result.output


def test_a_rig_the_tokens_lab_does_not_own_is_refused_clearly(world, app, scene, tmp_path, shared_data):
    with live_server(app) as base_url:
        trial, rig_id, config = _setup(world, scene, tmp_path, base_url, user="manager_b", shared_data=shared_data)
        result = _record(config, trial["id"])
    assert result.exit_code == 2, result.output
    assert (f"error [rig-not-found]: rig {rig_id} is not a rig of the lab of the API token's user"
            in result.output)
    assert world.call("manager_a", "GET", "/agents").json()["total"] == 0
