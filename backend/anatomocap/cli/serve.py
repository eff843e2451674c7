"""``anatomocap serve``: the whole embedded service from one command.

It migrates the database, starts one Celery worker in its own process (queues ``cpu`` and ``gpu``, prefork
pool of one, so that time limits hold; on the embedded SQLite broker unless ``ANATOMOCAP_BROKER_URL`` is
set) and serves the API with uvicorn in this process. Ctrl-C or SIGTERM stops the API, then the worker
(warm shutdown: the running stage is given back to the queue, or finished), killing it after a grace
period. A worker that exits on its own is started again.

With ``--example`` (the default) on a fresh data folder — no users yet — it creates an admin with a
random password, printed once (there is no default password), and a trial SIMULATED from the built-in
procedural subject (``anatomocap.services.example``), processed by the worker as soon as it is up.

The 3D review viewer (``anatomocap viewer``: one viser server) runs in a process of its own beside the API,
on ``--viewer-port`` (0: a free port), started again like the worker if it exits; the API drives it through
the database and serves the built front end at ``/``.
"""

from __future__ import annotations

import importlib.util
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import typer
import uvicorn

from anatomocap.api.app import API_SERVER_OPTIONS, create_app, ready_to_serve
from anatomocap.db.base import utcnow
from anatomocap.db.migrate import REPO_ROOT, upgrade_database
from anatomocap.db.models import Job
from anatomocap.db.session import Database
from anatomocap.services.auth import Passwords
from anatomocap.services.example import create_example, is_fresh
from anatomocap.services.queue import REQUEST_PUBLISH_RETRY, Dispatcher, celery_app
from anatomocap.services.storage import LocalStorage
from anatomocap.settings import Settings, get_settings

WORKER_QUEUES = ("cpu", "gpu")
#: Seconds the worker (or the viewer) is given to stop before it is killed.
WORKER_STOP_GRACE_S = 20.0


def worker_command(queues: tuple[str, ...] = WORKER_QUEUES, concurrency: int = 1) -> list[str]:
    """The command that starts a Celery worker of this installation.

    Gossip, mingle and remote control need broadcast messages, which the SQLite broker does not carry; the
    job state lives in the database, so the workers need none of them.
    """
    return [sys.executable, "-m", "celery", "-A", "anatomocap_workers.app", "worker",
            "--queues", ",".join(queues), "--pool", "prefork", "--concurrency", str(concurrency),
            "--loglevel", "INFO", "--without-gossip", "--without-mingle", "--without-heartbeat",
            "--hostname", "anatomocap@%h"]


def viewer_command(host: str, port: int) -> list[str]:
    """The command that starts the 3D review viewer of this installation (``anatomocap viewer``)."""
    return [sys.executable, "-m", "anatomocap.cli", "viewer", "--host", host, "--port", str(port)]


def worker_environment(settings: Settings) -> dict[str, str]:
    """This process's environment, with the settings the worker (and the viewer) must share with the api
    spelled out.

    The workers' package lives in the repository's ``workers/`` folder; when it is not installed, that
    folder is put on the worker's ``PYTHONPATH``.
    """
    env = dict(os.environ)
    env.update(ANATOMOCAP_DATA_DIR=str(settings.data_dir), ANATOMOCAP_DATABASE_URL=settings.database_url,
               ANATOMOCAP_BROKER_URL=settings.broker_url)
    if importlib.util.find_spec("anatomocap_workers") is None:
        paths = (str(REPO_ROOT / "workers"), env.get("PYTHONPATH"))
        env["PYTHONPATH"] = os.pathsep.join(p for p in paths if p)
    return env


class ChildProcess:
    """A worker or the viewer in its own process group, started again if it exits while it should run."""

    def __init__(self, name: str, command: list[str], env: dict[str, str]) -> None:
        self.name = name
        self._command = command
        self._env = env
        self._process: subprocess.Popen | None = None
        self._stopping = threading.Event()
        self._monitor = threading.Thread(target=self._watch, name=f"{name}-monitor", daemon=True)

    def start(self) -> None:
        self._process = subprocess.Popen(self._command, env=self._env, start_new_session=True)
        self._monitor.start()

    def _watch(self) -> None:
        while not self._stopping.wait(1.0):
            if self._process is not None and self._process.poll() is not None and not self._stopping.is_set():
                typer.echo(f"{self.name} exited with status {self._process.returncode}; starting it again",
                           err=True)
                time.sleep(2.0)
                if not self._stopping.is_set():
                    self._process = subprocess.Popen(self._command, env=self._env, start_new_session=True)

    def stop(self, grace_s: float = WORKER_STOP_GRACE_S) -> int | None:
        """Warm shutdown (SIGTERM), then SIGKILL of the whole process group after ``grace_s``."""
        self._stopping.set()
        process = self._process
        if process is None or process.poll() is not None:
            return None if process is None else process.returncode
        process.send_signal(signal.SIGTERM)
        try:
            return process.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            return process.wait()


def _prepare_example(settings: Settings) -> tuple[list[str], int | None]:
    """Create the example on a fresh database; the lines to print about it, and its job's id."""
    database = Database.from_settings(settings)
    try:
        with database.sessions() as db:
            if not is_fresh(db):
                return ["example: not created (the database has users already)"], None
        passwords = Passwords(settings.argon2_time_cost, settings.argon2_memory_kib,
                              settings.argon2_parallelism)
        storage = LocalStorage(settings.storage_dir)
        with tempfile.TemporaryDirectory() as scratch, database.sessions() as db:
            example = create_example(db, storage, passwords, Path(scratch), utcnow())
    finally:
        database.dispose()
    if example.dispatch is not None:
        dispatcher = Dispatcher(celery_app(settings), REQUEST_PUBLISH_RETRY)
        dispatcher.send(example.dispatch)
        dispatcher.close()
    return [
        f"example: trial {example.trial_id} (SIMULATED procedural walk) queued as job {example.job.id}",
        f"log in as {example.admin_username!r} with the password {example.admin_password!r}"
        " (shown only now; add users with `anatomocap users create NAME --role ROLE`)",
    ], example.job.id


def _announce_when_processed(settings: Settings, base_url: str, job_id: int) -> None:
    database = Database.from_settings(settings)
    try:
        while True:
            time.sleep(1.0)
            with database.sessions() as db:
                job = db.get(Job, job_id)
                if job is None or job.finished_at is not None:
                    break
        if job is not None:
            trial_url = f"{base_url}/api/v1/trials/{job.trial_id}"
            typer.echo(f"example: job {job.id} {job.status.value}; results: {trial_url}/report and "
                       f"{trial_url}/markers?format=trc")
    finally:
        database.dispose()


class _Terminated(Exception):
    """SIGTERM arrived (uvicorn hands the signal on once it has shut down)."""


def _terminated(_signum, _frame) -> None:
    raise _Terminated


def _free_port(host: str) -> int:
    with socket.socket() as probe:
        probe.bind((host, 0))
        return probe.getsockname()[1]


def serve(host: str = "127.0.0.1", port: int = 8000, data_dir: Path | None = None, *,
          example: bool = True, viewer_port: int = 8001) -> None:
    """Run the embedded service until Ctrl-C or SIGTERM (see the module docstring); returns once the API, the
    viewer and the worker have stopped."""
    previous = signal.signal(signal.SIGTERM, _terminated)
    children: list[ChildProcess] = []
    try:
        settings = Settings(data_dir=data_dir) if data_dir is not None else get_settings()
        upgrade_database(settings.database_url)
        lines, job_id = _prepare_example(settings) if example else ([], None)
        environment = worker_environment(settings)
        viewer_port = viewer_port or _free_port(host)
        settings = settings.model_copy(update={"viewer_port": viewer_port})
        children = [ChildProcess("worker", worker_command(), environment),
                    ChildProcess("viewer", viewer_command(host, viewer_port), environment)]
        for child in children:
            child.start()
        base_url = f"http://{host}:{port}"
        typer.echo(f"anatomocap: data in {settings.data_dir}; API {base_url}/api/v1 "
                   f"(docs {base_url}/api/v1/docs); review pages {base_url}/; 3D viewer on port {viewer_port}")
        for line in lines:
            typer.echo(line)
        if job_id is not None:
            threading.Thread(target=_announce_when_processed, args=(settings, base_url, job_id),
                             daemon=True).start()
        uvicorn.Server(uvicorn.Config(ready_to_serve(create_app(settings)), host=host, port=port, log_level="info",
                                     **API_SERVER_OPTIONS)).run()
    except (KeyboardInterrupt, _Terminated):
        pass
    finally:
        for child in reversed(children):
            typer.echo(f"stopping the {child.name}")
            child.stop()
        signal.signal(signal.SIGTERM, previous)
