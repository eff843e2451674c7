"""The service tests reuse the workers' test world: the API fixtures (an app per test on SQLite and
PostgreSQL, two labs) with a broker (the embedded SQLite broker with SQLite, Redis with PostgreSQL) and the
workers' fast job timing."""

from tests.workers.conftest import (  # noqa: F401  (fixtures)
    app,
    backend,
    broker_url,
    client,
    database_url,
    postgres_server,
    postgres_template,
    scene,
    settings,
    sqlite_template,
    storage,
    world,
)
