"""Authentication: bearer tokens, the cookie session with CSRF, personal tokens, deactivation."""

from __future__ import annotations

import hashlib
from datetime import datetime, timedelta

from sqlalchemy import select, update

from anatomocap.api.app import create_app
from anatomocap.db.base import utcnow
from anatomocap.db.models import ApiToken, BrowserSession, User
from tests.api.conftest import API, PASSWORD, TestClient, assert_problem, make_settings


def test_token_flow(world, app):
    response = world.client.post(f"{API}/auth/token", data={"username": "clinician_a", "password": PASSWORD})
    assert response.status_code == 200
    assert response.headers["cache-control"] == "no-store"
    body = response.json()
    assert body["token_type"] == "bearer"
    token = body["access_token"]
    me = world.client.get(f"{API}/auth/me", headers={"Authorization": f"Bearer {token}"})
    assert me.status_code == 200
    expected = {"username": "clinician_a", "role": "clinician", "lab_name": "lab A", "auth": "token"}
    assert expected.items() <= me.json().items()
    with app.state.database.sessions() as db:
        stored = db.scalars(select(ApiToken)).all()
        assert [t.token_hash for t in stored] == [hashlib.sha256(token.encode()).hexdigest()]
        assert all(token not in (t.prefix, t.name, t.token_hash) for t in stored)
        lifetime = stored[0].expires_at - stored[0].created_at
        assert abs(lifetime - timedelta(seconds=app.state.settings.token_lifetime_s)) < timedelta(seconds=5)
        assert stored[0].last_used_at is not None


def test_wrong_credentials_are_one_problem(world):
    for username, password in (("clinician_a", "wrong password"), ("nobody", PASSWORD)):
        response = world.client.post(f"{API}/auth/token", data={"username": username, "password": password})
        problem = assert_problem(response, 401, "invalid-credentials")
        assert response.headers["www-authenticate"] == "Bearer"
        assert password not in response.text
        assert problem["instance"] == f"{API}/auth/token"


def test_missing_invalid_and_expired_tokens(world, app):
    assert_problem(world.client.get(f"{API}/subjects"), 401, "not-authenticated")
    for bad in ("amc_" + "x" * 43, "not-a-token"):
        response = world.client.get(f"{API}/subjects", headers={"Authorization": f"Bearer {bad}"})
        assert_problem(response, 401, "invalid-token")
    headers = world.headers("clinician_a")
    assert world.client.get(f"{API}/subjects", headers=headers).status_code == 200
    with app.state.database.sessions() as db:
        db.execute(update(ApiToken).values(expires_at=utcnow() - timedelta(seconds=1)))
        db.commit()
    problem = assert_problem(world.client.get(f"{API}/subjects", headers=headers), 401, "token-expired")
    assert "expired_at" in problem


def test_logout_with_bearer_revokes_the_token(world):
    headers = world.headers("clinician_a")
    assert world.client.post(f"{API}/auth/logout", headers=headers).status_code == 204
    assert_problem(world.client.get(f"{API}/auth/me", headers=headers), 401, "invalid-token")


def _login(client, username="clinician_a"):
    response = client.post(f"{API}/auth/login", json={"username": username, "password": PASSWORD})
    assert response.status_code == 200, response.text
    return response


def test_cookie_session_needs_csrf_on_unsafe_methods(world, app):
    response = _login(world.client)
    set_cookie = response.headers["set-cookie"].lower()
    assert "httponly" in set_cookie and "samesite=lax" in set_cookie and "path=/" in set_cookie
    csrf = response.json()["csrf_token"]
    assert response.json()["user"]["username"] == "clinician_a"
    me = world.client.get(f"{API}/auth/me")
    assert me.status_code == 200 and me.json()["auth"] == "cookie"

    subject = {"code": "S01"}
    assert_problem(world.client.post(f"{API}/subjects", json=subject), 403, "csrf-failed")
    assert_problem(
        world.client.post(f"{API}/subjects", json=subject, headers={"X-CSRF-Token": csrf[:-1] + "x"}),
        403,
        "csrf-failed",
    )
    assert world.client.get(f"{API}/subjects").json()["total"] == 0
    created = world.client.post(f"{API}/subjects", json=subject, headers={"X-CSRF-Token": csrf})
    assert created.status_code == 201

    assert_problem(world.client.post(f"{API}/auth/logout"), 403, "csrf-failed")
    logout = world.client.post(f"{API}/auth/logout", headers={"X-CSRF-Token": csrf})
    assert logout.status_code == 204
    assert "max-age=0" in logout.headers["set-cookie"].lower()
    with app.state.database.sessions() as db:
        assert db.scalars(select(BrowserSession)).all() == []
    assert_problem(world.client.get(f"{API}/auth/me"), 401, "not-authenticated")


def test_a_second_tab_gets_the_sessions_csrf_token_from_me(world, app):
    """Issue #30: a tab opened after the login (the same cookie, no login answer) could not write."""
    login = _login(world.client).json()["csrf_token"]
    cookie_name = app.state.settings.cookie_name
    with TestClient(app) as second_tab:
        second_tab.cookies.set(cookie_name, world.client.cookies[cookie_name])
        me = second_tab.get(f"{API}/auth/me")
        assert me.status_code == 200 and me.headers["cache-control"] == "no-store"
        assert me.json()["csrf_token"] == login
        assert_problem(second_tab.post(f"{API}/subjects", json={"code": "S01"}), 403, "csrf-failed")
        created = second_tab.post(f"{API}/subjects", json={"code": "S01"}, headers={"X-CSRF-Token": login})
        assert created.status_code == 201, created.text
    # Another session's token is no good for this one; a bearer token is told none.
    other = TestClient(app)
    other_token = _login(other, "clinician_b").json()["csrf_token"]
    assert other_token != login
    assert_problem(world.client.post(f"{API}/subjects", json={"code": "S02"}, headers={"X-CSRF-Token": other_token}),
                   403, "csrf-failed")
    assert world.client.get(f"{API}/auth/me", headers=world.headers("clinician_a")).json()["csrf_token"] is None


def test_forged_and_expired_session_cookies(world, app):
    _login(world.client)
    cookie_name = app.state.settings.cookie_name
    cookie = world.client.cookies[cookie_name]
    session_id, signature = cookie.rsplit(".", 1)
    world.client.cookies.set(cookie_name, f"{session_id}x.{signature}")
    assert_problem(world.client.get(f"{API}/auth/me"), 401, "invalid-session")
    world.client.cookies.set(cookie_name, cookie)
    assert world.client.get(f"{API}/auth/me").status_code == 200
    with app.state.database.sessions() as db:
        db.execute(update(BrowserSession).values(expires_at=utcnow() - timedelta(seconds=1)))
        db.commit()
    assert_problem(world.client.get(f"{API}/auth/me"), 401, "session-expired")


def test_generated_secret_key_outlives_a_restart(world, app, settings, tmp_path):
    _login(world.client)
    cookie = world.client.cookies[settings.cookie_name]
    key_file = settings.data_dir / "secret_key"
    assert key_file.is_file() and key_file.stat().st_mode & 0o077 == 0
    for data_dir, expected in ((settings.data_dir, 200), (tmp_path / "other", 401)):
        restarted = create_app(make_settings(data_dir, settings.database_url))
        with TestClient(restarted) as client:
            client.cookies.set(settings.cookie_name, cookie)
            assert client.get(f"{API}/auth/me").status_code == expected
        restarted.state.database.dispose()


def test_personal_tokens(world, app):
    created = world.call(
        "clinician_a", "POST", "/auth/tokens", json={"name": "gait script", "expires_in_days": 7}
    )
    assert created.status_code == 201
    body = created.json()
    secret = body["token"]
    assert secret.startswith(body["prefix"]) and len(secret) > 40
    lifetime = datetime.fromisoformat(body["expires_at"]) - datetime.fromisoformat(body["created_at"])
    assert abs(lifetime - timedelta(days=7)) < timedelta(seconds=5)
    listed = world.call("clinician_a", "GET", "/auth/tokens").json()
    assert {t["kind"] for t in listed["items"]} == {"login", "personal"}
    assert secret not in str(listed)
    tool = {"Authorization": f"Bearer {secret}"}
    assert world.client.get(f"{API}/auth/me", headers=tool).json()["username"] == "clinician_a"
    assert_problem(world.call("clinician_b", "GET", f"/auth/tokens/{body['id']}"), 404, "not-found")
    assert_problem(world.call("clinician_b", "DELETE", f"/auth/tokens/{body['id']}"), 404, "not-found")
    too_long = world.call(
        "clinician_a", "POST", "/auth/tokens", json={"name": "x", "expires_in_days": 10_000}
    )
    assert_problem(too_long, 422, "token-lifetime")
    assert world.call("clinician_a", "DELETE", f"/auth/tokens/{body['id']}").status_code == 204
    assert_problem(world.client.get(f"{API}/auth/me", headers=tool), 401, "invalid-token")


def test_deactivation_ends_every_credential(world, app):
    clinician = world.headers("clinician_a")
    _login(world.client)
    deactivated = world.call("manager_a", "POST", f"/users/{world.user_ids['clinician_a']}/deactivate")
    assert deactivated.status_code == 200 and deactivated.json()["is_active"] is False
    assert_problem(world.client.get(f"{API}/auth/me", headers=clinician), 401, "invalid-token")
    assert_problem(world.client.get(f"{API}/auth/me"), 401, "invalid-session")
    response = world.client.post(f"{API}/auth/token", data={"username": "clinician_a", "password": PASSWORD})
    assert_problem(response, 401, "invalid-credentials")
    assert (
        world.call("manager_a", "POST", f"/users/{world.user_ids['clinician_a']}/activate").status_code == 200
    )
    assert (
        world.client.post(
            f"{API}/auth/token", data={"username": "clinician_a", "password": PASSWORD}
        ).status_code
        == 200
    )
    with app.state.database.sessions() as db:
        assert db.get_one(User, world.user_ids["clinician_a"]).is_active
