"""Every error is an RFC 9457 problem document; the OpenAPI document and the health route."""

from __future__ import annotations

import pytest

from anatomocap import __version__
from anatomocap.api.app import create_app
from anatomocap.services import subjects
from tests.api.conftest import API, PASSWORD, TestClient, assert_problem, make_settings


def test_validation_problem_names_the_fields_and_echoes_no_input(world):
    body = {"code": "S01", "height_m": 17.5, "birth_year": 3000, "colour": "blue"}
    problem = assert_problem(
        world.call("clinician_a", "POST", "/subjects", json=body), 422, "validation-error"
    )
    by_field = {e["field"]: e for e in problem["errors"]}
    assert set(by_field) == {"height_m", "birth_year", "colour"}
    assert by_field["colour"]["type"] == "extra_forbidden"
    assert by_field["height_m"]["loc"] == ["body", "height_m"]
    assert "height_m" in problem["detail"]
    assert all("input" not in e for e in problem["errors"])

    secret = "s3cret-but-short"
    response = world.call(
        "admin", "POST", "/users", json={"username": "someone", "password": secret, "role": "superuser"}
    )
    assert_problem(response, 422, "validation-error")
    assert secret not in response.text


def test_validation_issues_carry_their_constraint_for_the_page_to_word(world):
    """Issue 30: a height of 172 gave only "Input should be less than 3"; the issue now carries its bound
    (``ctx``) so that the page can say "Height is in metres: between 0.3 and 3 m"; an empty code its length."""
    problem = assert_problem(world.call("clinician_a", "POST", "/subjects", json={"code": "", "height_m": 172}),
                             422, "validation-error")
    by_field = {e["field"]: e for e in problem["errors"]}
    assert by_field["height_m"]["type"] == "less_than" and by_field["height_m"]["ctx"] == {"lt": 3.0}
    assert by_field["code"]["type"] == "string_too_short" and by_field["code"]["ctx"] == {"min_length": 1}
    assert "172" not in str(problem["errors"])


def test_query_and_path_validation(world):
    problem = assert_problem(
        world.call("clinician_a", "GET", "/subjects", params={"limit": 0}), 422, "validation-error"
    )
    assert problem["errors"][0]["loc"] == ["query", "limit"]
    problem = assert_problem(world.call("clinician_a", "GET", "/subjects/abc"), 422, "validation-error")
    assert problem["errors"][0]["loc"] == ["path", "subject_id"]
    assert_problem(
        world.call(
            "clinician_a",
            "POST",
            "/subjects",
            content=b"{not json",
            headers={"Content-Type": "application/json"},
        ),
        422,
        "validation-error",
    )


def test_http_level_problems(world):
    problem = assert_problem(world.call("clinician_a", "GET", "/no-such-thing"), 404, "not-found")
    assert "/no-such-thing" in problem["detail"]
    assert_problem(world.call("clinician_a", "GET", "/subjects/987654"), 404, "not-found")
    assert_problem(world.call("clinician_a", "PUT", "/subjects"), 405, "method-not-allowed")
    problem = assert_problem(
        world.call(
            "clinician_a", "POST", "/subjects", content=b"code=S01", headers={"Content-Type": "text/plain"}
        ),
        415,
        "unsupported-media-type",
    )
    assert problem["accepted"] == ["application/json"] and problem["content_type"] == "text/plain"
    assert world.call("clinician_a", "GET", "/subjects").json()["total"] == 0


def test_oversized_bodies_are_refused_before_reading(world, app):
    limit = app.state.settings.max_request_bytes
    huge = {"code": "S01", "notes": "n" * (limit + 1)}
    problem = assert_problem(
        world.call("clinician_a", "POST", "/subjects", json=huge), 413, "content-too-large"
    )
    assert problem["limit_bytes"] == limit

    def chunks():
        yield b'{"code": "S02", "notes": "'
        for _ in range(limit // 65536 + 1):
            yield b"n" * 65536
        yield b'"}'

    chunked = world.call(
        "clinician_a", "POST", "/subjects", content=chunks(), headers={"Content-Type": "application/json"}
    )
    assert_problem(chunked, 413, "content-too-large")
    assert world.call("clinician_a", "GET", "/subjects").json()["total"] == 0


def test_unreachable_database_is_503(tmp_path):
    app = create_app(make_settings(tmp_path, "postgresql+psycopg://postgres@127.0.0.1:9/anatomocap"))
    with TestClient(app) as client:
        for response in (
            client.get(f"{API}/health"),
            client.post(f"{API}/auth/token", data={"username": "a", "password": PASSWORD}),
        ):
            assert_problem(response, 503, "database-unavailable")
            assert response.headers["retry-after"] == "5"


def test_unexpected_errors_are_500_without_internals(world, app, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("internal detail /secret/path")

    monkeypatch.setattr(subjects, "list_subjects", broken)
    with TestClient(app, raise_server_exceptions=False) as client:
        response = client.get(f"{API}/subjects", headers=world.headers("clinician_a"))
    assert_problem(response, 500, "internal-error")
    assert "secret" not in response.text


@pytest.mark.parametrize("backend", ["sqlite"], indirect=True)
def test_openapi_document_and_health(client):
    assert client.get(f"{API}/health").json() == {"status": "ok", "database": "ok", "version": __version__}
    document = client.get(f"{API}/openapi.json").json()
    paths = document["paths"]
    for path in (
        "/api/v1/auth/token",
        "/api/v1/subjects",
        "/api/v1/sessions",
        "/api/v1/rigs",
        "/api/v1/calibrations",
        "/api/v1/trials",
        "/api/v1/calibrations/{calibration_id}/activate",
    ):
        assert path in paths
    assert "application/problem+json" in paths["/api/v1/subjects"]["get"]["responses"]["404"]["content"]
    upload = paths["/api/v1/calibrations"]["post"]["requestBody"]["content"]
    assert list(upload) == ["multipart/form-data"]
    assert "OAuth2PasswordBearer" in document["components"]["securitySchemes"]
