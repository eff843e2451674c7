"""Several API processes behind one viewer process (issue 16): the lab deployment's processes as
docker-compose.yml runs them — two ``uvicorn anatomocap.api.app:asgi_app`` and one ``anatomocap viewer`` on the
same database — and a browser's session used on both APIs (as behind a load balancer). What the page sets
through either API reaches the viewer's client; what is clicked in the viewer is read back through either;
a viewer killed and started again shows the stored state."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from contextlib import ExitStack
from pathlib import Path

import httpx
import msgspec
import numpy as np
from viser import _messages

from anatomocap.core.markerset import RRIS40_LABELS
from anatomocap.viewer.probe import Received, cookie_header, open_viewer, receive, selected_position
from tests.api.conftest import make_settings
from tests.api.live_server import free_port, wait_for
from tests.processes import api_process, settings_environment, viewer_process
from tests.viewer.conftest import processed_example


def _listening(port: int) -> bool:
    try:
        return httpx.get(f"http://127.0.0.1:{port}/", timeout=5).status_code == 200
    except httpx.TransportError:
        return False


def _wait_api(base_url: str, process: subprocess.Popen, log: Path) -> None:
    def healthy() -> bool:
        assert process.poll() is None, log.read_text()
        try:
            return httpx.get(f"{base_url}/api/v1/health", timeout=5).status_code == 200
        except httpx.TransportError:
            return False

    wait_for(healthy, 90, f"the API at {base_url}")


def _start_viewer(env: dict[str, str], port: int, log: Path) -> subprocess.Popen:
    process = viewer_process(env, port, log)

    def ready() -> bool:
        assert process.poll() is None, log.read_text()
        return _listening(port)

    wait_for(ready, 60, "the viewer process")
    return process


def _stop(process: subprocess.Popen, how: signal.Signals = signal.SIGTERM) -> None:
    if process.poll() is None:
        os.killpg(process.pid, how)
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=30)
            raise


def _browser(base_url: str, cookies: httpx.Cookies, csrf: str) -> httpx.Client:
    return httpx.Client(base_url=f"{base_url}/api/v1", cookies=cookies, headers={"X-CSRF-Token": csrf},
                        timeout=30)


def _shows(received: Received, label: str, point_m: np.ndarray) -> bool:
    return any((p := selected_position(m, label)) is not None and np.allclose(p, point_m, atol=1e-6)
               for _, m in received.messages)


def test_two_apis_drive_one_viewer_through_the_database(tmp_path, database_url):
    viewer_port = free_port()
    settings = make_settings(tmp_path / "data", database_url, viewer_port=viewer_port)
    example = processed_example(settings, tmp_path / "scratch")
    env = settings_environment(settings)
    ports = free_port(), free_port()
    apis = [api_process(env, port, tmp_path / f"api-{i}.log") for i, port in enumerate(ports)]
    viewer = None
    try:
        bases = [f"http://127.0.0.1:{port}" for port in ports]
        for base, process, i in zip(bases, apis, range(2), strict=True):
            _wait_api(base, process, tmp_path / f"api-{i}.log")
        viewer = _start_viewer(env, viewer_port, tmp_path / "viewer.log")
        login = httpx.post(f"{bases[0]}/api/v1/auth/login", json={"username": example.admin_username,
                                                                  "password": example.admin_password})
        assert login.status_code == 200, login.text
        a, b = (_browser(base, login.cookies, login.json()["csrf_token"]) for base in bases)
        trial = f"/trials/{example.trial_id}"
        for api in (a, b):
            assert api.get(f"{trial}/viewer").json()["url"].endswith(
                f":{viewer_port}/trials/{example.trial_id}&hideViserLogo")
        markers = a.get(f"{trial}/markers", params={"format": "json"}).json()
        points_m = np.array([[p if p is not None else [np.nan] * 3 for p in frame]
                             for frame in markers["positions_mm"]]) / 1e3

        def point(frame: int, label: str) -> np.ndarray:
            return points_m[frame, RRIS40_LABELS.index(label)]

        with open_viewer(viewer_port, trial, cookie_header(a)) as websocket:
            received = receive(websocket, lambda r: "/markers/pickable" in r.names(), 30)
            assert "/markers/pickable" in received.names(), "the viewer sent the trial's scene"
            wait_for(lambda: b.get(f"{trial}/viewer/state").json()["open"], 10, "the view counted as open")

            for api, frame, label in ((a, 17, "RASIS"), (b, 42, "LASIS")):
                sent = time.perf_counter()
                answer = api.put(f"{trial}/viewer/state", json={"frame": frame, "selected": [label]})
                assert answer.status_code == 200 and answer.json() == {"clients": 1}, answer.text
                update = receive(websocket, lambda r, f=frame, k=label: _shows(r, k, point(f, k)), 10)
                assert _shows(update, label, point(frame, label)), f"frame {frame} set through {api.base_url}"
                other = b if api is a else a
                assert other.get(f"{trial}/viewer/state").json() == {"open": True, "picks": 0, "selected": [label],
                                                                 "frame": frame}
                arrived = next(t for t, m in update.messages if selected_position(m, label) is not None)
                print(f"PUT through {api.base_url} to the scene update: {(arrived - sent) * 1e3:.0f} ms")

            eye = point(42, "RTEMP") + np.array([0.0, -2.0, 0.0])
            click = _messages.SceneNodeClickMessage(
                name="/markers/pickable", instance_index=0, ray_origin=tuple(eye),
                ray_direction=tuple(point(42, "RTEMP") - eye), screen_pos=(0.5, 0.5), modifier=None, owner="0")
            websocket.send(msgspec.msgpack.encode(click.as_serializable_dict()))
            picked = wait_for(lambda: (s := a.get(f"{trial}/viewer/state").json())["picks"] == 1 and s, 10,
                              "the click stored")
            assert picked == {"open": True, "picks": 1, "selected": ["LASIS", "RTEMP"], "frame": 42}
            assert b.get(f"{trial}/viewer/state").json() == picked
            _stop(viewer, signal.SIGKILL)  # with the view open: it cannot count itself closed

        for api in (a, b):
            assert api.get(f"{trial}/viewer/state").json()["selected"] == ["LASIS", "RTEMP"]
        viewer = _start_viewer(env, viewer_port, tmp_path / "viewer.log")
        assert b.get(f"{trial}/viewer/state").json() == {"open": False, "picks": 1,
                                                         "selected": ["LASIS", "RTEMP"], "frame": 42}
        with open_viewer(viewer_port, trial, cookie_header(b)) as websocket:
            again = receive(websocket, lambda r: _shows(r, "RTEMP", point(42, "RTEMP")), 30)
            assert _shows(again, "LASIS", point(42, "LASIS")) and _shows(again, "RTEMP", point(42, "RTEMP")), \
                "the restarted viewer shows the stored frame and selection"
            wait_for(lambda: a.get(f"{trial}/viewer/state").json()["open"], 10, "the view counted as open")
        a.close()
        b.close()
    finally:
        with ExitStack() as stopping:  # each is stopped even if stopping another fails
            for process in [*apis, *([viewer] if viewer is not None else [])]:
                stopping.callback(_stop, process)
