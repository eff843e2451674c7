"""Real processes for the tests: Celery workers and ``anatomocap serve`` started as the deployment starts
them, Redis (a database number of the machine's server per test run, flushed; or a private server the test
may stop and start), and the settings that make the job timing short enough to test."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import redis

from anatomocap.cli.serve import viewer_command, worker_command, worker_environment
from anatomocap.settings import Settings
from tests.api.live_server import free_port

REDIS_URL = os.environ.get("ANATOMOCAP_TEST_REDIS_URL", "redis://127.0.0.1:6379")

#: Job timing for tests: beats every 0.2 s, a claim is stale after 2 s, lost messages are sent again after
#: 2 s, the sweeper runs every 0.5 s, transient errors are retried after 0.5, 1, 2, 2… s.
FAST_JOBS = {
    "job_heartbeat_s": 0.2,
    "job_heartbeat_timeout_s": 2.0,
    "job_dispatch_timeout_s": 2.0,
    "sweep_interval_s": 0.5,
    "task_retry_backoff_s": 0.5,
    "task_retry_backoff_max_s": 2.0,
    "task_retry_max": 30,
}


def services_required() -> bool:
    return os.environ.get("ANATOMOCAP_REQUIRE_SERVICES") == "1"


def redis_database_url() -> Iterator[str]:
    """A Redis database of the machine's server for this test run (a number from the process id), flushed
    before and after; skips (or fails under ANATOMOCAP_REQUIRE_SERVICES=1) if Redis is unreachable."""
    url = f"{REDIS_URL}/{os.getpid() % 15 + 1}"
    client = redis.Redis.from_url(url, socket_connect_timeout=2)
    try:
        client.ping()
    except redis.RedisError as exc:
        message = f"Redis not reachable at {url}: {exc}"
        if services_required():
            pytest.fail(message)
        pytest.skip(message)
    client.flushdb()
    try:
        yield url
    finally:
        client.flushdb()
        client.close()


def settings_environment(settings: Settings) -> dict[str, str]:
    """``ANATOMOCAP_*`` variables that give a process the same settings."""
    env = {}
    for name, value in settings.model_dump().items():
        if value is None:
            continue
        if hasattr(value, "get_secret_value"):
            value = value.get_secret_value()
        env[f"ANATOMOCAP_{name.upper()}"] = str(value)
    return env


class Worker:
    """A Celery worker started with the command ``anatomocap serve`` uses, in its own process group."""

    def __init__(self, settings: Settings, log: Path) -> None:
        self.settings = settings
        self.log = log
        self.process: subprocess.Popen | None = None

    def start(self) -> Worker:
        env = worker_environment(self.settings) | settings_environment(self.settings)
        with open(self.log, "ab") as log:
            self.process = subprocess.Popen(
                worker_command(), env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
            )
        return self

    @property
    def alive(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def kill(self) -> None:
        """SIGKILL the worker and its pool's children at once."""
        os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait(timeout=10)

    def stop(self) -> None:
        if self.alive:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.kill()
        if self.process is not None:
            try:
                os.killpg(self.process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

    def output(self) -> str:
        return self.log.read_text(errors="replace") if self.log.exists() else ""


class RedisServer:
    """A private redis-server on a free loopback port, persisting to an append-only file so that a restart
    keeps the queued messages (as a production broker must)."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.port = free_port()
        self.process: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> RedisServer:
        binary = shutil.which("redis-server")
        if binary is None:
            message = "redis-server is not installed"
            if services_required():
                pytest.fail(message)
            pytest.skip(message)
        self.process = subprocess.Popen(
            [
                binary,
                "--port",
                str(self.port),
                "--bind",
                "127.0.0.1",
                "--dir",
                str(self.folder),
                "--save",
                "",
                "--appendonly",
                "yes",
                "--appendfsync",
                "always",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        client = redis.Redis(port=self.port, socket_connect_timeout=1)
        deadline = time.monotonic() + 10
        while True:
            try:
                client.ping()
                break
            except redis.ConnectionError:
                assert time.monotonic() < deadline, "redis-server did not start"
                time.sleep(0.05)
        client.close()
        return self

    def stop(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            self.process.wait(timeout=10)


def serve_process(
    data_dir: Path, port: int, env: dict[str, str], log: Path, *example: str
) -> subprocess.Popen:
    """``anatomocap serve`` in a new process group, output to ``log``."""
    command = [
        sys.executable,
        "-m",
        "anatomocap.cli",
        "serve",
        "--host",
        "127.0.0.1",
        "--port",
        str(port),
        "--data-dir",
        str(data_dir),
        "--viewer-port",
        "0",
        *example,
    ]
    with open(log, "ab") as output:
        return subprocess.Popen(
            command,
            env={**os.environ, **env},
            stdout=output,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )


def api_process(env: dict[str, str], port: int, log: Path) -> subprocess.Popen:
    """The API as the lab deployment runs it (uvicorn on ``anatomocap.api.app:asgi_app``, docker-compose.yml's
    api command) with the ``ANATOMOCAP_*`` variables ``env``, on a loopback port, output to ``log``."""
    with open(log, "ab") as output:
        return subprocess.Popen([sys.executable, "-m", "uvicorn", "--factory", "anatomocap.api.app:asgi_app",
                                 "--no-server-header", "--no-proxy-headers", "--host", "127.0.0.1",
                                  "--port", str(port)], env={**os.environ, **env},
                                stdout=output, stderr=subprocess.STDOUT, start_new_session=True)


def viewer_process(env: dict[str, str], port: int, log: Path) -> subprocess.Popen:
    """``anatomocap viewer`` as ``anatomocap serve`` and docker-compose.yml start it, on a loopback port."""
    with open(log, "ab") as output:
        return subprocess.Popen(viewer_command("127.0.0.1", port), env={**os.environ, **env}, stdout=output,
                                stderr=subprocess.STDOUT, start_new_session=True)


def processes_with(variable: str, value: str) -> list[int]:
    """Ids of this user's processes whose environment has ``variable=value``."""
    found = []
    needle = f"{variable}={value}".encode()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if needle in (entry / "environ").read_bytes().split(b"\0"):
                    found.append(int(entry.name))
            except OSError:
                continue
    return found
