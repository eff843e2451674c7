"""Viewer fixtures: the processed SIMULATED example trial (as ``anatomocap serve`` makes it) on each
database backend, served by a real API and a real viser review viewer (in this process, on its own database
engine, as the viewer process has) on loopback ports."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from anatomocap.api.app import create_app
from anatomocap.db.base import utcnow
from anatomocap.db.enums import JobStatus
from anatomocap.db.session import Database
from anatomocap.services.example import Example, create_example
from anatomocap.services.runner import run_inline
from anatomocap.services.storage import LocalStorage
from anatomocap.settings import Settings, resolve_secret_key
from anatomocap.viewer.server import ReviewViewer
from tests.api.conftest import make_settings
from tests.api.live_server import live_server
from tests.db import databases

backend = databases.backend
database_url = databases.database_url
postgres_server = databases.postgres_server
postgres_template = databases.postgres_template
sqlite_template = databases.sqlite_template


@dataclass
class Reviewed:
    """The example trial, processed, with the API at ``base_url`` and the viewer beside it."""

    base_url: str
    app: object
    viewer: ReviewViewer
    trial_id: int
    admin: str
    password: str
    lab_id: int

    def login(self, username: str, password: str) -> httpx.Client:
        """A browser-like client: the session cookie kept, the CSRF token sent on unsafe methods."""
        client = httpx.Client(base_url=f"{self.base_url}/api/v1", timeout=30)
        response = client.post("/auth/login", json={"username": username, "password": password})
        assert response.status_code == 200, response.text
        client.headers["X-CSRF-Token"] = response.json()["csrf_token"]
        return client


def processed_example(settings: Settings, scratch: Path) -> Example:
    """The SIMULATED example trial created in the database of ``settings`` and processed (inline)."""
    app = create_app(settings)
    try:
        with app.state.database.sessions() as db:
            example = create_example(db, app.state.storage, app.state.passwords, scratch, utcnow())
        job = run_inline(app.state.database, app.state.storage, example.job.id)
        assert job.status is JobStatus.succeeded, job.problem
    finally:
        app.state.database.dispose()
    return example


@pytest.fixture
def reviewed(tmp_path: Path, database_url: str) -> Iterator[Reviewed]:
    settings = make_settings(tmp_path / "data", database_url)
    example = processed_example(settings, tmp_path / "scratch")
    viewer_database = Database.from_settings(settings)
    viewer = ReviewViewer(viewer_database, LocalStorage(settings.storage_dir),
                          resolve_secret_key(settings), settings.cookie_name, port=0)
    app = create_app(settings.model_copy(update={"viewer_port": viewer.port}))
    try:
        with live_server(app) as base_url:
            yield Reviewed(base_url, app, viewer, example.trial_id, example.admin_username,
                           example.admin_password, example.lab_id)
    finally:
        viewer.stop()
        viewer_database.dispose()
        app.state.database.dispose()
