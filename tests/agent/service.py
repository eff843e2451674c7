"""The embedded service (``anatomocap serve``: API + a Celery worker on SQLite) in its own process for the
agent's end-to-end and fault tests, with a lab manager, the pose2sim-demo rig and its calibration; it can
be stopped and started again on the same port. The agent runs as its own process too (``Agent``), and a
TCP proxy between them (``Proxy``) can cut the network."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
from typer.testing import CliRunner

from anatomocap.cli.service import users_app
from anatomocap.db.migrate import upgrade_database
from anatomocap.settings import get_settings
from tests.agent.helpers import CAMERAS
from tests.api.conftest import make_settings
from tests.api.live_server import free_port
from tests.processes import FAST_JOBS, processes_with, serve_process, settings_environment

PASSWORD = "the rig pc's password"
CALIBRATION = "video/pose2sim-demo/calibration/Calib_qualisys.toml"


def wait_until(condition, timeout_s: float, what: str, every_s: float = 0.1):
    deadline = time.monotonic() + timeout_s
    while True:
        value = condition()
        if value:
            return value
        assert time.monotonic() < deadline, f"timed out after {timeout_s} s waiting for {what}"
        time.sleep(every_s)


class Service:
    """``anatomocap serve --no-example`` on a fresh data folder (SQLite database and broker)."""

    def __init__(self, tmp_path: Path, shared_data: Path) -> None:
        self.data_dir = tmp_path / "data"
        self.settings = make_settings(self.data_dir, f"sqlite:///{self.data_dir / 'anatomocap.db'}", **FAST_JOBS)
        self.data_dir.mkdir(parents=True)
        self.log = tmp_path / "serve.log"
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.shared_data = shared_data
        self.process: subprocess.Popen | None = None
        upgrade_database(self.settings.database_url)
        get_settings.cache_clear()
        try:
            for user, lab in (("rigpc", "Gait lab"), ("other", "Other lab")):
                created = CliRunner().invoke(users_app, ["create", user, "--role", "lab_manager", "--lab", lab],
                                             input=f"{PASSWORD}\n", env=settings_environment(self.settings))
                assert created.exit_code == 0, created.output
        finally:
            get_settings.cache_clear()

    def start(self) -> Service:
        self.process = serve_process(self.data_dir, self.port, settings_environment(self.settings), self.log,
                                     "--no-example")

        def healthy() -> bool:
            assert self.process.poll() is None, self.log.read_text()[-4000:]
            try:
                return httpx.get(f"{self.url}/api/v1/health", timeout=2).status_code == 200
            except httpx.TransportError:
                return False

        wait_until(healthy, 90, "the service to answer", every_s=0.2)
        return self

    def stop(self) -> None:
        """SIGTERM (the API stops, then its worker), as an operator stops it."""
        if self.process is not None and self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()
        deadline = time.monotonic() + 15
        while processes_with("ANATOMOCAP_DATA_DIR", str(self.data_dir)):
            if time.monotonic() > deadline:
                for pid in processes_with("ANATOMOCAP_DATA_DIR", str(self.data_dir)):
                    os.kill(pid, signal.SIGKILL)
                break
            time.sleep(0.1)

    def kill(self) -> None:
        """SIGKILL the API and its worker at once (a crash or a power cut of the server)."""
        os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait(timeout=10)
        self.stop()

    def token(self, user: str = "rigpc") -> str:
        response = httpx.post(f"{self.url}/api/v1/auth/token", data={"username": user, "password": PASSWORD})
        assert response.status_code == 200, response.text
        return response.json()["access_token"]

    def client(self, user: str = "rigpc") -> httpx.Client:
        return httpx.Client(base_url=f"{self.url}/api/v1", headers={"Authorization": f"Bearer {self.token(user)}"},
                            timeout=30)

    def make_trial(self, http: httpx.Client) -> tuple[int, int]:
        """(rig id, trial id): subject, session, the demo's rig and activated calibration, a trial."""

        def created(response):
            assert response.status_code == 201, response.text
            return response.json()

        subject = created(http.post("/subjects", json={"code": "P-001"}))
        session = created(http.post("/sessions", json={"subject_id": subject["id"], "date": "2026-12-12"}))
        rig = created(http.post("/rigs", json={"name": "demo ring", "cameras": list(CAMERAS)}))
        calibration = created(http.post("/calibrations", data={"rig_id": str(rig["id"])},
                                        files={"file": ("Calib.toml", (self.shared_data / CALIBRATION).read_bytes(),
                                                        "application/toml")}))
        assert http.post(f"/calibrations/{calibration['id']}/activate").status_code == 200
        trial = created(http.post("/trials", json={"session_id": session["id"], "rig_id": rig["id"],
                                                  "kind": "dynamic", "name": "walk"}))
        return rig["id"], trial["id"]

    def stored_videos(self, trial_id: int) -> list[Path]:
        return sorted((self.data_dir / "storage" / "trials" / str(trial_id) / "videos").rglob("*.avi"))


class Agent:
    """``python -m anatomocap.cli.agent run`` (or another subcommand) as its own process."""

    def __init__(self, config: Path, log: Path, spool: Path) -> None:
        self.config, self.log, self.spool = config, log, spool
        self.process: subprocess.Popen | None = None

    def start(self, *command: str) -> Agent:
        with open(self.log, "ab") as output:
            self.process = subprocess.Popen([sys.executable, "-m", "anatomocap.cli.agent", *(command or ("run",)),
                                             "--config", str(self.config)], stdout=output,
                                            stderr=subprocess.STDOUT, start_new_session=True)
        return self

    def status(self) -> dict:
        path = self.spool / "status.json"
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError):
            return {}

    def output(self) -> str:
        return self.log.read_text(errors="replace") if self.log.exists() else ""

    def kill(self) -> None:
        os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait(timeout=10)

    def stop(self) -> int:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                return self.process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.kill()
        return self.process.returncode


class Proxy:
    """A loopback TCP proxy to ``target_port``. ``cut_after(n)`` drops every connection once ``n`` more bytes
    went towards the server (mid-request) and refuses new ones until ``restore()``; ``delay_s`` slows each
    relayed block (so an upload is still running when a fault is made)."""

    def __init__(self, target_port: int, delay_s: float = 0.0) -> None:
        self.target_port, self.delay_s = target_port, delay_s
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.port = self.listener.getsockname()[1]
        self.url = f"http://127.0.0.1:{self.port}"
        self._lock = threading.Lock()
        self._connections: list[socket.socket] = []
        self._budget: int | None = None
        self.down = False
        self.cuts = 0
        self.upstream_bytes = 0
        threading.Thread(target=self._accept, daemon=True).start()

    def cut_after(self, n_bytes: int) -> None:
        with self._lock:
            self._budget = n_bytes

    def restore(self) -> None:
        with self._lock:
            self.down, self._budget = False, None

    def _cut(self) -> None:
        self.down, self._budget = True, None
        self.cuts += 1
        for connection in self._connections:
            try:
                connection.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            connection.close()
        self._connections.clear()

    def _accept(self) -> None:
        while True:
            try:
                client, _ = self.listener.accept()
            except OSError:
                return
            with self._lock:
                if self.down:
                    client.close()
                    continue
                try:
                    server = socket.create_connection(("127.0.0.1", self.target_port))
                except OSError:
                    client.close()
                    continue
                self._connections += [client, server]
            threading.Thread(target=self._relay, args=(client, server, True), daemon=True).start()
            threading.Thread(target=self._relay, args=(server, client, False), daemon=True).start()

    def _relay(self, source: socket.socket, sink: socket.socket, upstream: bool) -> None:
        try:
            while block := source.recv(65536):
                if self.delay_s:
                    time.sleep(self.delay_s)
                with self._lock:
                    if upstream and self._budget is not None:
                        if len(block) >= self._budget:
                            sink.sendall(block[: self._budget])
                            self._cut()
                            return
                        self._budget -= len(block)
                    if upstream:
                        self.upstream_bytes += len(block)
                sink.sendall(block)
        except OSError:
            pass
        finally:
            for end in (source, sink):
                try:
                    end.close()
                except OSError:
                    pass

    def close(self) -> None:
        self.listener.close()
        with self._lock:
            self._cut()
