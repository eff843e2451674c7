"""Deployment settings: environment variables, derived defaults, the secret key."""

from __future__ import annotations

import pytest

from anatomocap.settings import SECRET_KEY_FILE, Settings, get_settings, resolve_secret_key


def test_environment_and_derived_defaults(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("ANATOMOCAP_DATA_DIR", "site")
    monkeypatch.setenv("ANATOMOCAP_COOKIE_SECURE", "true")
    get_settings.cache_clear()
    try:
        settings = get_settings()
        assert get_settings() is settings
    finally:
        get_settings.cache_clear()
    assert settings.data_dir == tmp_path / "site"
    assert settings.database_url == f"sqlite:///{tmp_path / 'site' / 'anatomocap.db'}"
    assert settings.broker_url == f"sqla+sqlite:///{tmp_path / 'site' / 'broker.db'}"
    assert settings.cookie_secure is True
    explicit = Settings(
        data_dir=tmp_path, database_url="postgresql+psycopg://db/x", broker_url="redis://r:6379/0"
    )
    assert (explicit.database_url, explicit.broker_url) == ("postgresql+psycopg://db/x", "redis://r:6379/0")


def test_secret_key_is_generated_once_and_kept(tmp_path):
    settings = Settings(data_dir=tmp_path / "data")
    key = resolve_secret_key(settings)
    assert len(key) >= 32 and resolve_secret_key(Settings(data_dir=tmp_path / "data")) == key
    assert (tmp_path / "data" / SECRET_KEY_FILE).stat().st_mode & 0o777 == 0o600
    assert resolve_secret_key(Settings(data_dir=tmp_path / "other")) != key
    assert [p.name for p in (tmp_path / "data").iterdir()] == [SECRET_KEY_FILE]


def test_configured_secret_key_wins_and_must_be_long(tmp_path):
    configured = "k" * 40
    assert resolve_secret_key(Settings(data_dir=tmp_path, secret_key=configured)) == configured.encode()
    assert not (tmp_path / SECRET_KEY_FILE).exists()
    with pytest.raises(ValueError, match="ANATOMOCAP_SECRET_KEY"):
        resolve_secret_key(Settings(data_dir=tmp_path, secret_key="short"))
