"""Property-based tests of the API against its own OpenAPI document (Schemathesis, issue 16): on the
embedded default (SQLite, local storage), every operation gets generated requests, valid and invalid, as a
lab manager; none may answer 5xx, and every status answered must be documented for that operation.

Bounded in time: a few examples per operation (``MAX_EXAMPLES``), no shrinking, no deadline."""

from __future__ import annotations

import tempfile
from pathlib import Path

import schemathesis
from hypothesis import HealthCheck, Phase, settings
from schemathesis.checks import not_a_server_error, status_code_conformance

from anatomocap.api.app import create_app
from anatomocap.db.enums import Role
from anatomocap.db.migrate import upgrade_database
from anatomocap.services import labs, users
from tests.api.conftest import API, PASSWORD, TestClient, make_settings

MAX_EXAMPLES = 5


def _app():
    folder = Path(tempfile.mkdtemp(prefix="anatomocap-schemathesis-"))
    app_settings = make_settings(folder / "data", f"sqlite:///{folder / 'api.db'}",
                                 login_account_attempts=10_000, login_address_attempts=10_000)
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


@schema.parametrize()
@settings(max_examples=MAX_EXAMPLES, deadline=None, phases=[Phase.explicit, Phase.generate],
          suppress_health_check=list(HealthCheck))
def test_no_input_answers_a_server_error_or_an_undocumented_status(case):
    case.call_and_validate(headers={"Authorization": f"Bearer {TOKEN}"},
                           checks=[not_a_server_error, status_code_conformance])
