"""``anatomocap users create`` and ``anatomocap db upgrade``: the password comes from standard input."""

from __future__ import annotations

import pytest
from argon2 import PasswordHasher
from sqlalchemy import inspect, select
from typer.testing import CliRunner

from anatomocap.cli.service import db_app, users_app
from anatomocap.db.enums import Role
from anatomocap.db.models import AuditLog, Lab, User
from anatomocap.db.session import Database
from anatomocap.settings import get_settings

runner = CliRunner()


@pytest.fixture
def env(monkeypatch, tmp_path, empty_database_url):
    """Settings from the environment, as the command reads them, on an empty database."""
    for key, value in {
        "DATA_DIR": str(tmp_path / "data"),
        "DATABASE_URL": empty_database_url,
        "ARGON2_TIME_COST": "1",
        "ARGON2_MEMORY_KIB": "8",
        "ARGON2_PARALLELISM": "1",
    }.items():
        monkeypatch.setenv(f"ANATOMOCAP_{key}", value)
    get_settings.cache_clear()
    yield empty_database_url
    get_settings.cache_clear()


def _users(url: str) -> list[User]:
    database = Database.from_url(url)
    try:
        with database.sessions() as db:
            return list(db.scalars(select(User).order_by(User.id)))
    finally:
        database.dispose()


def test_first_admin_from_piped_password(env):
    result = runner.invoke(users_app, ["create", "Root", "--role", "admin"], input="  a long passphrase \n")
    assert result.exit_code == 0, result.output
    assert "created admin 'root'" in result.output
    [user] = _users(env)
    assert (user.username, user.role, user.lab_id, user.is_active) == ("root", Role.admin, None, True)
    assert user.password_hash.startswith("$argon2id$")
    assert PasswordHasher().verify(user.password_hash, "  a long passphrase ")
    assert "passphrase" not in result.output


def test_lab_members_need_a_lab_which_is_created_once(env):
    result = runner.invoke(users_app, ["create", "clin", "--role", "clinician"], input="a long passphrase\n")
    assert result.exit_code == 1 and "--lab" in result.output
    for name in ("clin", "boss"):
        role = "clinician" if name == "clin" else "lab_manager"
        result = runner.invoke(
            users_app, ["create", name, "--role", role, "--lab", "Gait Lab"], input="a long passphrase\n"
        )
        assert result.exit_code == 0, result.output
    users = _users(env)
    assert [u.role for u in users] == [Role.clinician, Role.lab_manager]
    assert users[0].lab_id == users[1].lab_id is not None
    database = Database.from_url(env)
    try:
        with database.sessions() as db:
            assert [lab.name for lab in db.scalars(select(Lab))] == ["Gait Lab"]
            actions = [
                (e.action, e.target_type, e.user_id)
                for e in db.scalars(select(AuditLog).order_by(AuditLog.id))
            ]
    finally:
        database.dispose()
    assert actions == [("create", "lab", None), ("create", "user", None), ("create", "user", None)]


@pytest.mark.parametrize("password", ["", "   ", "short"])
def test_refuses_empty_or_weak_passwords(env, password):
    result = runner.invoke(users_app, ["create", "root", "--role", "admin"], input=f"{password}\n")
    assert result.exit_code == 1
    assert "password" in result.output and "8 characters" in result.output
    database = Database.from_url(env)
    try:
        assert "users" not in inspect(database.engine).get_table_names()
    finally:
        database.dispose()


@pytest.mark.parametrize("password", ["12345678", "aaaaaaaa", "root12345"])
def test_finding_6_common_passwords_are_refused(env, password):
    """``users create`` refuses common, trivial and username-derived passwords, saying why, before it touches
    the database (the same check as the API's)."""
    result = runner.invoke(users_app, ["create", "root", "--role", "admin"], input=f"{password}\n")
    assert result.exit_code == 1
    assert "too easy to guess" in result.output and password not in result.output
    database = Database.from_url(env)
    try:
        assert "users" not in inspect(database.engine).get_table_names()
    finally:
        database.dispose()


def test_refuses_taken_and_malformed_usernames(env):
    assert (
        runner.invoke(users_app, ["create", "root", "--role", "admin"], input="a long passphrase\n").exit_code
        == 0
    )
    taken = runner.invoke(users_app, ["create", "ROOT", "--role", "admin"], input="another passphrase\n")
    assert taken.exit_code == 1 and "taken" in taken.output
    malformed = runner.invoke(
        users_app, ["create", "no spaces", "--role", "admin"], input="a long passphrase\n"
    )
    assert malformed.exit_code == 1 and "username" in malformed.output
    assert [u.username for u in _users(env)] == ["root"]


def test_db_upgrade(env):
    result = runner.invoke(db_app, ["upgrade"])
    assert result.exit_code == 0, result.output
    database = Database.from_url(env)
    try:
        assert {"users", "trials", "jobs", "alembic_version"} <= set(
            inspect(database.engine).get_table_names()
        )
    finally:
        database.dispose()
