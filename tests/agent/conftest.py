"""The agent tests reuse the API fixtures (an app per test on SQLite and PostgreSQL, two labs)."""

from tests.api.conftest import (  # noqa: F401  (fixtures)
    app,
    backend,
    client,
    database_url,
    empty_database_url,
    postgres_server,
    postgres_template,
    scene,
    settings,
    sqlite_template,
    storage,
    world,
)
