"""Engines and sessions from settings, for SQLite (embedded default) and PostgreSQL alike."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sqlalchemy import Engine, create_engine, event, make_url
from sqlalchemy.orm import Session, sessionmaker

from anatomocap.settings import Settings, private_file


def create_db_engine(url: str, pool_size: int = 5) -> Engine:
    """An engine for ``url`` keeping ``pool_size`` connections (SQLAlchemy's 10 of overflow beyond them).

    SQLite: a missing folder of the file is created owner-only (0700) and the file itself is 0600 (it holds
    password hashes; SQLite gives its -wal and -shm files the same mode), foreign keys are enforced, writers
    wait up to 30 s for the lock (the api and the worker share the file) and the journal is WAL so readers do
    not block the writer.
    Other backends: pooled connections checked before use, so a restarted database server costs one failed
    check, not a failed request.
    """
    parsed = make_url(url)
    if parsed.get_backend_name() != "sqlite":
        return create_engine(url, pool_pre_ping=True, pool_size=pool_size)
    if parsed.database and parsed.database != ":memory:":
        private_file(Path(parsed.database))
    engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30}, pool_size=pool_size)

    @event.listens_for(engine, "connect")
    def _sqlite_pragmas(dbapi_connection, _record) -> None:
        cursor = dbapi_connection.cursor()
        cursor.execute("PRAGMA foreign_keys = ON")
        cursor.execute("PRAGMA journal_mode = WAL")
        cursor.execute("PRAGMA synchronous = NORMAL")
        cursor.close()

    return engine


@dataclass(frozen=True)
class Database:
    """An engine and its session factory. Objects stay readable after commit (responses are built from
    them); call ``dispose`` when done with the database."""

    engine: Engine
    sessions: sessionmaker[Session]

    @classmethod
    def from_url(cls, url: str, pool_size: int = 5) -> Database:
        engine = create_db_engine(url, pool_size)
        return cls(engine=engine, sessions=sessionmaker(engine, expire_on_commit=False))

    @classmethod
    def from_settings(cls, settings: Settings) -> Database:
        """The database that ``settings.database_url`` names, keeping ``settings.database_pool_size``
        connections."""
        return cls.from_url(settings.database_url, settings.database_pool_size)

    def dispose(self) -> None:
        """Close the pooled connections."""
        self.engine.dispose()
