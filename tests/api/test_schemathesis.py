"""Property-based tests of the API against its own OpenAPI document (Schemathesis, issue 16): on the
embedded default (SQLite, local storage), every operation gets generated requests, valid and invalid, as a
lab manager; none may answer 5xx, and every status answered must be documented for that operation.

Bounded in time: a few examples per operation (``MAX_EXAMPLES``), no shrinking, no deadline."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, Phase, settings
from schemathesis.checks import not_a_server_error, status_code_conformance

from anatomocap.api.app import create_app
from anatomocap.db.enums import Role
from anatomocap.db.migrate import upgrade_database
from anatomocap.services import labs, users
from tests.api.conftest import API, PASSWORD, TestClient, make_settings

MAX_EXAMPLES = 5


#: The app's data and database; removed when the module's tests are done, or at exit when none ran (the
#: schema must exist when the module is collected, before any fixture: Schemathesis' ``from_fixture`` does not
#: run under pytest 9).
FOLDER = tempfile.TemporaryDirectory(prefix="anatomocap-schemathesis-")


def _app():
    folder = Path(FOLDER.name)
    app_settings = make_settings(folder / "data", f"sqlite:///{folder / 'api.db'}",
                                 login_pair_attempts=10_000, login_account_attempts=10_000,
                                 login_address_attempts=10_000)
    upgrade_database(app_settings.database_url)
    app = create_app(app_settings)
    with app.state.database.sessions() as db:
        lab = labs.create_lab(db, None, "lab A").id
        users.create_user(db, app.state.passwords, None, username="manager_a", password=PASSWORD,
                          role=Role.lab_manager, lab_id=lab)
    return app


APP = _app()
with TestClient(APP) as _client:
    TOKEN = _client.post(f"{API}/auth/token", data={"username": "manager_a", "password": PASSWORD}
                         ).json()["access_token"]
schema = schemathesis.openapi.from_asgi(f"{API}/openapi.json", APP)
schemathesis.serializer.alias("video/*", "application/octet-stream")  # whole videos: raw bytes


@pytest.fixture(scope="module", autouse=True)
def _remove_folder():
    yield
    APP.state.database.dispose()
    FOLDER.cleanup()


@schema.parametrize()
@settings(max_examples=MAX_EXAMPLES, deadline=None, phases=[Phase.explicit, Phase.generate],
          suppress_health_check=list(HealthCheck))
def test_no_input_answers_a_server_error_or_an_undocumented_status(case):
    case.call_and_validate(headers={"Authorization": f"Bearer {TOKEN}"},
                           checks=[not_a_server_error, status_code_conformance])


def test_finding_9_the_module_leaves_no_temporary_folder(tmp_path):
    """Importing this module (what collecting it does) and exiting leaves nothing in the temporary directory
    (an ``anatomocap-schemathesis-*`` folder was left at each run)."""
    environment = {**os.environ, "TMPDIR": str(tmp_path)}
    subprocess.run([sys.executable, "-c", "import tests.api.test_schemathesis"], env=environment,
                   cwd=Path(__file__).parents[2], check=True, timeout=120)
    assert list(tmp_path.iterdir()) == []
