"""Regression tests of the second independent probe of the service (issue #34), each named after its finding."""

from __future__ import annotations

import json
import os
import re

import pytest

from anatomocap.api.app import create_app
from tests.api.conftest import API, TestClient, assert_problem, make_settings

#: Beyond PostgreSQL's INTEGER (the id columns) and beyond 64 bits (SQLite's).
HUGE = (2**40, 2**70)
DB_INT_BOUNDS = {"minimum": -(2**31), "maximum": 2**31 - 1}


def _id_parameters(document: dict) -> list[tuple[str, str, dict]]:
    """(method, path, parameter) of every path or query parameter that names a record (``id``, ``*_id``)."""
    found = []
    for path, operations in document["paths"].items():
        for method, operation in operations.items():
            for parameter in operation.get("parameters", []):
                if parameter["in"] in ("path", "query") and re.fullmatch(r"(\w+_)?id", parameter["name"]):
                    found.append((method, path, parameter))
    return found


def _integer_schema(parameter: dict) -> dict | None:
    schema = parameter["schema"]
    for candidate in (schema, *schema.get("anyOf", [])):
        if candidate.get("type") == "integer":
            return candidate
    return None


def test_finding_2_every_id_parameter_is_a_bounded_integer(app):
    """One type for every id: each path and query parameter naming a record is an integer the id columns hold
    (PostgreSQL's INTEGER, 32 bits), so a larger one is a validation error, never an overflow in the database."""
    parameters = _id_parameters(app.openapi())
    assert len(parameters) > 50
    unbounded = [(method, path, p["name"]) for method, path, p in parameters
                 if p["name"] != "upload_id" and {k: (_integer_schema(p) or {}).get(k) for k in DB_INT_BOUNDS}
                 != DB_INT_BOUNDS]
    assert unbounded == []


def test_finding_2_ids_beyond_64_bits_are_validation_errors_on_every_read(world, app):
    """Every GET with an id in its path, and every id filter of a list, answers an id beyond the id columns
    (2⁴⁰: PostgreSQL's INTEGER; 2⁷⁰: 64 bits) with 422 ``validation-error`` (was 500 on the coverage map, the
    kinematics files and ``GET /rigs?lab_id=`` on SQLite, and on every id between 2³¹ and 2⁶³ on PostgreSQL)."""
    calls = set()
    for method, path, parameter in _id_parameters(app.openapi()):
        if method != "get" or _integer_schema(parameter) is None:
            continue
        for huge in HUGE:
            concrete = re.sub(r"\{[^}]+\}", str(huge), path.removeprefix(API))
            params = {parameter["name"]: huge} if parameter["in"] == "query" else None
            calls.add((concrete, tuple((params or {}).items())))
    assert any("coverage.png" in path for path, _ in calls) and any(q == (("lab_id", 2**40),) for _, q in calls)
    for path, query in sorted(calls):
        assert_problem(world.call("admin", "GET", path, params=dict(query) or None), 422, "validation-error")


@pytest.mark.parametrize("password", ["12345678", "aaaaaaaa", "password1", "qwertyuiop", "new.clinician2024"])
def test_finding_6_common_passwords_are_refused(world, password):
    """Common, trivial and username-derived passwords are a 422 ``weak-password`` saying why (zxcvbn's
    feedback), and the password is not echoed; a passphrase is accepted."""
    body = {"username": "new.clinician", "password": password, "role": "clinician"}
    problem = assert_problem(world.call("manager_a", "POST", "/users", json=body), 422, "weak-password")
    assert "too easy to guess" in problem["detail"] and problem["warning"] + "".join(problem["suggestions"])
    assert password not in json.dumps(problem)
    body["password"] = "ledger ferry spoon quietly"
    assert world.call("manager_a", "POST", "/users", json=body).status_code == 201


def test_finding_7_answers_carry_security_headers(world):
    """The API, its errors and the front end's pages say nosniff, may not be framed, and carry a
    Content-Security-Policy that keeps the page to its own origin (framing only the 3D viewer's port); the
    API's documentation page may load Swagger UI from its CDN."""
    answers = [world.call("admin", "GET", "/labs"), world.client.get(f"{API}/health"),
               world.client.get(f"{API}/no-such-route"), world.client.get("/trials/1/review")]
    for response in answers:
        assert response.headers["x-content-type-options"] == "nosniff"
        assert response.headers["x-frame-options"] == "DENY"
        policy = response.headers["content-security-policy"]
        assert "default-src 'self'" in policy and "script-src 'self';" in policy
        assert "frame-ancestors 'none'" in policy and "frame-src 'none'" in policy
    docs = world.client.get(f"{API}/docs").headers["content-security-policy"]
    assert "https://cdn.jsdelivr.net" in docs and "frame-ancestors 'none'" in docs


def test_finding_7_the_viewer_may_be_framed(tmp_path, database_url):
    """With a viewer port, the pages' policy frames that port on any host (the viewer's address is the
    page's host: ``routes.review.viewer_url``) and nothing else."""
    app = create_app(make_settings(tmp_path / "data", database_url, viewer_port=8123))
    try:
        with TestClient(app) as client:
            assert "frame-src http://*:8123;" in client.get("/").headers["content-security-policy"]
    finally:
        app.state.database.dispose()


@pytest.mark.parametrize("body", [b'{"code": "S\xff\xfe01"}', '{"code": "S01"}'.encode("utf-16"),
                                  '{"code": "S01"}'.encode("utf-32")])
def test_finding_7_a_body_that_is_not_json_is_invalid_json(world, body):
    """A JSON body that is not UTF-8 text (invalid bytes; UTF-16 or UTF-32, with their byte-order
    marks) is 400 ``invalid-json`` (UTF-16 and UTF-32 were read as JSON), and nothing is created."""
    response = world.call("clinician_a", "POST", "/subjects", content=body,
                          headers={"Content-Type": "application/json"})
    assert "not acceptable JSON" in assert_problem(response, 400, "invalid-json")["detail"]
    assert world.call("clinician_a", "GET", "/subjects").json()["total"] == 0


@pytest.mark.parametrize(("route", "filename", "shown"), [("/detector-models", "lab model.pt", "lab model.pt"),
                                                          ("/augmenter-models", "lab augmenter.pt", "lab augmenter.pt"),
                                                          ("/augmenter-models", None, "augmenter.pt")])
def test_finding_7_a_refused_checkpoint_is_named_as_uploaded(world, route, filename, shown):
    """A refused checkpoint's 422 names the uploaded file (or the route's default name), never the temporary
    file it was written to, and its title fits both kinds of checkpoint."""
    params = {"name": "junk"} | ({"filename": filename} if filename else {})
    response = world.call("manager_a", "POST", route, params=params, content=b"not a zip" * 10,
                          headers={"Content-Type": "application/octet-stream"})
    problem = assert_problem(response, 422, "invalid-checkpoint")
    assert problem["source"] == shown and problem["detail"].startswith(f"{shown}: ")
    assert problem["title"] == "Invalid checkpoint" and "obj-" not in response.text


def test_finding_7_the_embedded_broker_is_owner_only(tmp_path):
    """The embedded broker's SQLite file is 0600 like the database (its messages name jobs), however wide
    the umask."""
    import stat

    from anatomocap.services.queue import celery_app
    from anatomocap.settings import Settings

    settings = Settings(data_dir=tmp_path / "data")
    settings.data_dir.mkdir(mode=0o700)
    previous = os.umask(0o022)
    try:
        app = celery_app(settings)
        with app.connection_for_write() as connection:
            connection.default_channel.queue_declare("probe")  # kombu creates its tables
    finally:
        os.umask(previous)
    assert stat.S_IMODE((settings.data_dir / "broker.db").stat().st_mode) == 0o600
