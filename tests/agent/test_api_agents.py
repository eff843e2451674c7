"""The server side of the capture agent: registration scoped to the token's lab, heartbeat and the
online/offline view for lab managers, the command queue behind the long poll, the capture report."""

from __future__ import annotations

import threading
import time
from datetime import timedelta

from anatomocap.db.base import utcnow
from anatomocap.db.models import Agent
from tests.api.conftest import assert_problem
from tests.api.trial_files import make_trial

STATE = {"status": "idle", "message": "", "cameras": [{"name": "cam01", "source": "0", "ok": True}],
         "free_disk_bytes": 10 << 30, "spool_bytes": 0, "spool_trials": []}
REPORT = {"ok": True, "frame_rate": 60.0, "tolerance_s": 0.001, "frame_counts": {"cam01": 100},
          "problems": [], "cameras": {"cam01": {"n_frames": 100, "missing": []}}}


def _rig_id(world, trial) -> int:
    calibration = world.call("manager_a", "GET", f"/calibrations/{trial['calibration_id']}").json()
    return calibration["rig_id"]


def _register(world, user: str, rig_id: int, name: str = "rig-pc", heartbeat_s: float = 5.0):
    return world.call(user, "POST", "/agents", json={"rig_id": rig_id, "name": name, "version": "1",
                                                     "heartbeat_s": heartbeat_s, "state": STATE})


def test_an_agent_registers_on_its_labs_rig_only(world, scene):
    trial = make_trial(world, scene)
    rig_id = _rig_id(world, trial)
    first = _register(world, "clinician_a", rig_id)
    assert first.status_code == 201, first.text
    again = _register(world, "clinician_a", rig_id)
    assert again.status_code == 200 and again.json()["id"] == first.json()["id"]
    problem = assert_problem(_register(world, "clinician_b", rig_id), 404, "not-found")
    assert problem["resource"] == "rig" and problem["id"] == rig_id
    wrong = world.client.post("/api/v1/agents", headers={"Authorization": "Bearer not-a-token"},
                              json={"rig_id": rig_id, "name": "x", "state": STATE})
    assert_problem(wrong, 401, "invalid-token")
    bad_state = world.call("clinician_a", "POST", "/agents",
                           json={"rig_id": rig_id, "name": "x", "state": {**STATE, "status": "dancing"}})
    assert_problem(bad_state, 422, "validation-error")


def test_lab_managers_see_agents_online_then_offline(world, scene, app):
    trial = make_trial(world, scene)
    agent = _register(world, "clinician_a", _rig_id(world, trial), heartbeat_s=1.0).json()
    listed = world.call("manager_a", "GET", "/agents").json()
    assert listed["total"] == 1 and listed["items"][0]["online"] is True
    assert listed["items"][0]["state"]["free_disk_bytes"] == 10 << 30
    assert_problem(world.call("clinician_a", "GET", "/agents"), 403, "forbidden")
    assert world.call("manager_b", "GET", "/agents").json()["total"] == 0
    assert_problem(world.call("manager_b", "GET", f"/agents/{agent['id']}"), 404, "not-found")
    beat = world.call("clinician_a", "PUT", f"/agents/{agent['id']}/state",
                      json={**STATE, "status": "delivering", "spool_bytes": 1234, "spool_trials": [trial["id"]]})
    assert beat.status_code == 200, beat.text
    shown = world.call("manager_a", "GET", f"/agents/{agent['id']}").json()
    assert shown["state"]["status"] == "delivering" and shown["state"]["spool_bytes"] == 1234
    with app.state.database.sessions() as db:
        row = db.get(Agent, agent["id"])
        row.last_seen_at = utcnow() - timedelta(seconds=3.5)
        db.commit()
    assert world.call("manager_a", "GET", f"/agents/{agent['id']}").json()["online"] is False


def test_commands_queue_and_are_delivered_once_by_the_long_poll(world, scene):
    trial = make_trial(world, scene)
    agent = _register(world, "clinician_a", _rig_id(world, trial)).json()
    base = f"/agents/{agent['id']}/commands"
    started = time.monotonic()
    empty = world.call("clinician_a", "GET", f"{base}/next", params={"wait_s": 0.6})
    assert empty.status_code == 204 and time.monotonic() - started >= 0.6

    results = {}

    def poll():
        results["response"] = world.call("clinician_a", "GET", f"{base}/next", params={"wait_s": 10})

    poller = threading.Thread(target=poll)
    poller.start()
    time.sleep(0.5)
    queued = world.call("manager_a", "POST", base, json={"action": "start", "trial_id": trial["id"],
                                                         "process": True})
    assert queued.status_code == 201, queued.text
    poller.join(timeout=10)
    delivered = results["response"]
    assert delivered.status_code == 200, delivered.text
    command = delivered.json()
    assert command["id"] == queued.json()["id"] and command["status"] == "delivered"
    assert command["params"] == {"trial_id": trial["id"], "process": True}
    assert world.call("clinician_a", "GET", f"{base}/next", params={"wait_s": 0}).status_code == 204
    done = world.call("clinician_a", "POST", f"{base}/{command['id']}/result",
                      json={"status": "done", "detail": "recorded 100 frames"})
    assert done.status_code == 200 and done.json()["status"] == "done"
    assert_problem(world.call("clinician_a", "POST", f"{base}/{command['id']}/result",
                              json={"status": "failed"}), 409, "command-finished")
    listed = world.call("manager_a", "GET", base).json()
    assert [c["status"] for c in listed["items"]] == ["done"]


def test_bad_commands_are_refused_with_the_reason(world, scene):
    trial = make_trial(world, scene)
    agent = _register(world, "clinician_a", _rig_id(world, trial)).json()
    base = f"/agents/{agent['id']}/commands"
    assert_problem(world.call("manager_a", "POST", base, json={"action": "start"}), 422, "trial-required")
    assert_problem(world.call("clinician_a", "POST", base, json={"action": "stop"}), 403, "forbidden")
    other = make_trial(world, scene, code="S02", rig_name="second ring")
    assert_problem(world.call("manager_a", "POST", base, json={"action": "start", "trial_id": other["id"]}),
                   422, "trial-not-on-rig")
    assert_problem(world.call("manager_b", "POST", base, json={"action": "stop"}), 404, "not-found")


def test_the_capture_report_is_attached_to_the_trial(world, scene):
    trial = make_trial(world, scene)
    agent = _register(world, "clinician_a", _rig_id(world, trial)).json()
    path = f"/trials/{trial['id']}/capture"
    assert_problem(world.call("clinician_a", "GET", path), 404, "not-found")
    put = world.call("clinician_a", "PUT", path, json={"agent_id": agent["id"], "report": REPORT})
    assert put.status_code == 200, put.text
    got = world.call("manager_a", "GET", path).json()
    assert got["agent_id"] == agent["id"] and got["report"]["cameras"]["cam01"]["n_frames"] == 100
    assert_problem(world.call("clinician_b", "GET", path), 404, "not-found")
    assert_problem(world.call("clinician_a", "PUT", path, json={"agent_id": agent["id"],
                                                                "report": {"ok": True}}),
                   422, "validation-error")
