"""End to end over HTTP, as an external tool scripts it, against ``anatomocap serve`` (API and a real Celery
worker in their own processes): on the embedded SQLite database and broker, and on PostgreSQL with Redis.
And the README's command: ``serve`` on a fresh folder makes a processed SIMULATED example trial."""

from __future__ import annotations

import re
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from typer.testing import CliRunner

from anatomocap.cli.service import users_app
from anatomocap.db.migrate import upgrade_database
from anatomocap.io.trc import parse_trc
from anatomocap.settings import Settings, get_settings
from tests.api.conftest import make_settings
from tests.api.live_server import free_port
from tests.processes import FAST_JOBS, processes_with, redis_database_url, serve_process, settings_environment

pytestmark = pytest.mark.slow
PASSWORD = "an external tool's password"


@pytest.fixture
def broker_url(backend: str) -> Iterator[str | None]:
    if backend == "sqlite":
        yield None
        return
    yield from redis_database_url()


def _wait_healthy(base_url: str, process: subprocess.Popen, log: Path) -> None:
    deadline = time.monotonic() + 60
    while True:
        assert process.poll() is None, log.read_text()[-4000:]
        try:
            if httpx.get(f"{base_url}/api/v1/health", timeout=2).status_code == 200:
                return
        except httpx.TransportError:
            pass
        assert time.monotonic() < deadline, log.read_text()[-4000:]
        time.sleep(0.2)


def _stop(process: subprocess.Popen, data_dir: Path, log: Path) -> None:
    process.send_signal(signal.SIGTERM)
    try:
        assert process.wait(timeout=60) == 0, log.read_text()[-4000:]
    finally:
        if process.poll() is None:
            process.kill()
    deadline = time.monotonic() + 10
    while processes_with("ANATOMOCAP_DATA_DIR", str(data_dir)):
        assert time.monotonic() < deadline, "the worker outlived anatomocap serve"
        time.sleep(0.1)


def _wait_job(http: httpx.Client, job_id: int) -> dict:
    deadline = time.monotonic() + 120
    while True:
        job = http.get(f"/jobs/{job_id}").json()
        if job["status"] not in ("queued", "running"):
            return job
        assert time.monotonic() < deadline, job
        time.sleep(0.25)


def _serve(settings: Settings, tmp_path: Path, *flags: str):
    port = free_port()
    log = tmp_path / "serve.log"
    process = serve_process(settings.data_dir, port, settings_environment(settings), log, *flags)
    return f"http://127.0.0.1:{port}", process, log


def test_an_external_tool_processes_a_trial_over_http(tmp_path, database_url, broker_url, scene):
    settings = make_settings(
        tmp_path / "data", database_url, **FAST_JOBS, **({"broker_url": broker_url} if broker_url else {})
    )
    upgrade_database(settings.database_url)
    get_settings.cache_clear()
    try:
        created = CliRunner().invoke(
            users_app,
            ["create", "tool", "--role", "lab_manager", "--lab", "Gait lab"],
            input=f"{PASSWORD}\n",
            env=settings_environment(settings),
        )
    finally:
        get_settings.cache_clear()
    assert created.exit_code == 0, created.output
    base_url, process, log = _serve(settings, tmp_path, "--no-example")
    try:
        _wait_healthy(base_url, process, log)
        token = httpx.post(
            f"{base_url}/api/v1/auth/token", data={"username": "tool", "password": PASSWORD}
        ).json()["access_token"]
        with httpx.Client(
            base_url=f"{base_url}/api/v1", headers={"Authorization": f"Bearer {token}"}, timeout=30
        ) as http:

            def created_201(response):
                assert response.status_code == 201, response.text
                return response.json()

            subject = created_201(http.post("/subjects", json={"code": "P-001", "height_m": 1.7}))
            session = created_201(
                http.post("/sessions", json={"subject_id": subject["id"], "date": "2024-06-01"})
            )
            rig = created_201(http.post("/rigs", json={"name": "lab ring", "cameras": scene.camera_names}))
            calibration = created_201(
                http.post(
                    "/calibrations",
                    data={"rig_id": str(rig["id"])},
                    files={
                        "file": ("calibration.toml", scene.files.calibration.read_bytes(), "application/toml")
                    },
                )
            )
            assert http.post(f"/calibrations/{calibration['id']}/activate").status_code == 200
            trial = created_201(
                http.post(
                    "/trials",
                    json={
                        "session_id": session["id"],
                        "rig_id": rig["id"],
                        "kind": "validation",
                        "name": "walk 1",
                    },
                )
            )
            detections = http.put(
                f"/trials/{trial['id']}/detections",
                content=scene.files.detections.read_bytes(),
                headers={"Content-Type": "application/octet-stream"},
            )
            assert detections.status_code == 200, detections.text
            truth = http.put(
                f"/trials/{trial['id']}/ground-truth",
                params={"format": "trc"},
                content=scene.files.ground_truth.read_bytes(),
                headers={"Content-Type": "text/plain"},
            )
            assert truth.status_code == 200, truth.text
            accepted = http.post(f"/trials/{trial['id']}/process", headers={"Idempotency-Key": "walk-1"})
            assert accepted.status_code == 202, accepted.text
            job = _wait_job(http, accepted.json()["id"])
            assert job["status"] == "succeeded", job
            assert job["progress"] == 1.0 and set(job["timings"]) == set(job["stages"])

            markers = http.get(f"/trials/{trial['id']}/markers", params={"format": "trc"})
            assert markers.status_code == 200 and markers.headers["content-type"].startswith("text/plain")
            trc = parse_trc(markers.text)
            assert trc.n_frames == scene.n_frames and len(trc.names) == 40
            report = http.get(f"/trials/{trial['id']}/report")
            assert report.status_code == 200 and report.json()["simulated"] is True
            assert report.json()["markers"]["overall"]["mean_mm"] < 30
            assert http.get(f"/trials/{trial['id']}").json()["status"] == "processed"
    finally:
        _stop(process, settings.data_dir, log)


def test_serve_on_a_fresh_folder_shows_a_processed_simulated_example(tmp_path):
    settings = make_settings(
        tmp_path / "fresh", f"sqlite:///{tmp_path / 'fresh' / 'anatomocap.db'}", **FAST_JOBS
    )
    base_url, process, log = _serve(settings, tmp_path)
    try:
        _wait_healthy(base_url, process, log)
        match = re.search(r"log in as 'admin' with the password '([^']+)'", log.read_text())
        assert match, log.read_text()
        token = httpx.post(
            f"{base_url}/api/v1/auth/token", data={"username": "admin", "password": match.group(1)}
        ).json()["access_token"]
        with httpx.Client(
            base_url=f"{base_url}/api/v1", headers={"Authorization": f"Bearer {token}"}, timeout=30
        ) as http:
            [trial] = http.get("/trials").json()["items"]
            assert "SIMULATED" in trial["name"] and "SIMULATED" in trial["notes"]
            [job] = http.get("/jobs", params={"trial_id": trial["id"]}).json()["items"]
            assert _wait_job(http, job["id"])["status"] == "succeeded"
            assert (
                "SIMULATED"
                in http.get(f"/trials/{trial['id']}/markers", params={"format": "trc"}).text.split("\n")[0]
            )
            report = http.get(f"/trials/{trial['id']}/report").json()
            assert report["simulated"] is True and report["markers"] is not None
        deadline = time.monotonic() + 10
        while "example: job" not in log.read_text():
            assert time.monotonic() < deadline, log.read_text()[-2000:]
            time.sleep(0.2)
        assert f"{base_url}/api/v1/trials/{trial['id']}/report" in log.read_text()
    finally:
        _stop(process, settings.data_dir, log)
