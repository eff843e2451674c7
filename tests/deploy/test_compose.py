"""docker-compose.yml and the Dockerfile (Docker cannot run here): the file parses, has the lab deployment's
services, every command names an entry point that exists and works in this repository, and the Compose
client (the plugin, or Debian's docker-compose, which .ci/run installs; neither needs a daemon) validates it."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from sqlalchemy import create_engine, inspect

from anatomocap.cli.serve import viewer_command, worker_command
from anatomocap.services.calibration_jobs import STAGE as CALIBRATION_STAGE
from anatomocap.services.datasets import STAGE as TRAINING_STAGE
from anatomocap.services.stages.registry import STAGES
from tests.processes import services_required

yaml = pytest.importorskip("yaml", reason="PyYAML parses docker-compose.yml")

REPO = Path(__file__).resolve().parents[2]
COMPOSE = yaml.safe_load((REPO / "docker-compose.yml").read_text())
SERVICES = COMPOSE["services"]
APP_SERVICES = ("migrate", "api", "viewer", "worker", "worker-gpu")


def _image_environment(tmp_path: Path) -> dict[str, str]:
    """This machine's environment plus what the image sets (PYTHONPATH=/app/workers is workers/ here)."""
    dockerfile = (REPO / "Dockerfile").read_text()
    assert "PYTHONPATH=/app/workers" in dockerfile
    return {
        **os.environ,
        "PYTHONPATH": str(REPO / "workers"),
        "ANATOMOCAP_DATA_DIR": str(tmp_path / "data"),
        "ANATOMOCAP_DATABASE_URL": f"sqlite:///{tmp_path / 'compose.db'}",
    }


def test_the_lab_deployment_services():
    assert set(SERVICES) == {"migrate", "api", "viewer", "worker", "worker-gpu", "postgres", "redis"}
    assert SERVICES["worker-gpu"]["profiles"] == ["gpu"]
    assert all("profiles" not in SERVICES[name] for name in SERVICES if name != "worker-gpu")
    environments = [SERVICES[name]["environment"] for name in APP_SERVICES]
    assert all(env == environments[0] for env in environments)
    database = environments[0]["ANATOMOCAP_DATABASE_URL"]
    postgres = SERVICES["postgres"]["environment"]
    assert database.startswith(f"postgresql+psycopg://{postgres['POSTGRES_USER']}:")
    assert database.endswith(f"@postgres:5432/{postgres['POSTGRES_DB']}")
    assert environments[0]["ANATOMOCAP_BROKER_URL"].startswith("redis://redis:6379/")
    assert "--appendonly" in SERVICES["redis"]["command"]
    for name in APP_SERVICES:
        assert "data:/data" in SERVICES[name]["volumes"]
    for name in ("api", "viewer", "worker", "worker-gpu"):
        assert SERVICES[name]["depends_on"]["migrate"]["condition"] == "service_completed_successfully"
    assert SERVICES["migrate"]["depends_on"]["postgres"]["condition"] == "service_healthy"
    assert set(COMPOSE["volumes"]) == {"data", "postgres", "redis"}


def test_the_viewer_is_a_service_the_api_points_at():
    """The viewer service runs ``anatomocap viewer`` (as ``anatomocap serve`` does) on the port the api's
    ANATOMOCAP_VIEWER_PORT names and the service publishes; the command exists in this installation."""
    command = SERVICES["viewer"]["command"]
    port = command[command.index("--port") + 1]
    assert command[0] == "anatomocap" and command[1:] == viewer_command("0.0.0.0", int(port))[3:]
    assert SERVICES["api"]["environment"]["ANATOMOCAP_VIEWER_PORT"] == port
    assert SERVICES["viewer"]["ports"] == [f"{port}:{port}"]
    assert port in SERVICES["viewer"]["healthcheck"]["test"][-1]
    assert re.search(rf"^EXPOSE .*\b{port}\b", (REPO / "Dockerfile").read_text(), re.M)
    result = subprocess.run([sys.executable, "-m", "anatomocap.cli", "viewer", "--help"], capture_output=True,
                            text=True, check=True)
    assert "--port" in result.stdout and "database" in result.stdout


def test_migrations_run_at_start_with_the_migrate_command(tmp_path):
    command = SERVICES["migrate"]["command"]
    assert command == ["alembic", "upgrade", "head"]
    env = _image_environment(tmp_path)
    subprocess.run([sys.executable, "-m", *command], cwd=REPO, env=env, check=True, capture_output=True)
    engine = create_engine(env["ANATOMOCAP_DATABASE_URL"])
    try:
        assert {"jobs", "trials", "artifacts", "alembic_version"} <= set(inspect(engine).get_table_names())
    finally:
        engine.dispose()


def test_the_api_command_names_the_app_factory(tmp_path):
    command = SERVICES["api"]["command"]
    assert command[:3] == ["uvicorn", "--factory", "anatomocap.api.app:asgi_app"]
    assert re.search(
        r'CMD \["uvicorn", "--factory", "anatomocap.api.app:asgi_app"', (REPO / "Dockerfile").read_text()
    )
    probe = (
        "import anatomocap.api.app as s; app = s.asgi_app(); "
        "print(sorted(p for p in app.openapi()['paths'] if p.endswith('/process')))"
    )
    result = subprocess.run(
        [sys.executable, "-c", probe],
        env=_image_environment(tmp_path),
        capture_output=True,
        text=True,
        check=True,
    )
    assert result.stdout.strip() == "['/api/v1/trials/{trial_id}/process']"


@pytest.mark.parametrize(("service", "queue"), [("worker", "cpu"), ("worker-gpu", "gpu")])
def test_the_worker_commands_are_the_served_worker_on_their_queue(tmp_path, service, queue):
    command = SERVICES[service]["command"]
    concurrency = command[command.index("--concurrency") + 1]
    expected = worker_command((queue,), int(concurrency))[3:]
    assert command[0] == "celery"
    assert command[1:-2] == expected[:-2] and command[-2] == "--hostname"
    probe = (
        "import anatomocap_workers.app as m; m.app.loader.import_default_modules(); "
        "print(m.app.main, [q.name for q in m.app.conf.task_queues], "
        "sorted(n for n in m.app.tasks if n.startswith('anatomocap.')))"
    )
    result = subprocess.run(
        [sys.executable, "-c", probe],
        env=_image_environment(tmp_path),
        capture_output=True,
        text=True,
        check=True,
    )
    tasks = str(sorted(f"anatomocap.{stage}" for stage in (*STAGES, CALIBRATION_STAGE, TRAINING_STAGE)))
    assert result.stdout.strip() == f"anatomocap ['cpu', 'gpu'] {tasks}"


def test_the_image_builds_the_front_end_in_a_node_stage():
    """Multi-stage build: Node builds frontend/dist from the lockfile; the Python image copies only the result
    to where the api serves it (``anatomocap.api.routes.frontend.FRONTEND_DIST`` under WORKDIR /app)."""
    from anatomocap.api.routes.frontend import FRONTEND_DIST

    dockerfile = (REPO / "Dockerfile").read_text()
    stages = re.findall(r"^FROM (\S+)(?: AS (\S+))?$", dockerfile, re.M)
    assert stages[0][0].startswith("node:") and stages[0][1] == "frontend"
    assert stages[-1][0].startswith("python:3.11")
    assert "npm ci" in dockerfile and "npm run build" in dockerfile
    assert "COPY --from=frontend /build/frontend/dist ./frontend/dist" in dockerfile
    assert re.search(r"^WORKDIR /app$", dockerfile, re.M)
    assert FRONTEND_DIST == REPO / "frontend" / "dist"
    package = (REPO / "package.json").read_text()
    assert '"build": "npm run build --workspace frontend"' in package
    assert (REPO / "package-lock.json").is_file()
    ignored = (REPO / ".dockerignore").read_text().split()
    assert {"**/node_modules", "frontend/dist"} <= set(ignored)


def _compose_client() -> list[str] | None:
    for command in (["docker", "compose"], ["docker-compose"]):
        try:
            if subprocess.run([*command, "version"], capture_output=True, timeout=30).returncode == 0:
                return command
        except (OSError, subprocess.TimeoutExpired):
            continue
    return None


def test_docker_compose_config_validates():
    """``docker compose config`` (no daemon needed) accepts the file, with and without the gpu profile."""
    command = _compose_client()
    if command is None:
        message = "no Docker Compose client (docker compose or docker-compose) on this machine"
        if services_required():
            pytest.fail(f"{message}: .ci/run installs docker-compose")
        pytest.skip(message)
    env = {**os.environ, "POSTGRES_PASSWORD": "compose-config-check"}
    for profile in ([], ["--profile", "gpu"]):
        result = subprocess.run([*command, "-f", str(REPO / "docker-compose.yml"), *profile, "config", "--quiet"],
                                capture_output=True, text=True, env=env, timeout=60)
        assert result.returncode == 0, result.stderr
    missing = subprocess.run([*command, "-f", str(REPO / "docker-compose.yml"), "config", "--quiet"],
                             capture_output=True, text=True, timeout=60,
                             env={k: v for k, v in os.environ.items() if k != "POSTGRES_PASSWORD"})
    assert missing.returncode != 0 and "POSTGRES_PASSWORD" in missing.stderr
