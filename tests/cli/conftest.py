from tests.db import databases

# The database fixtures of the service commands' tests: each test on SQLite and on PostgreSQL (see
# tests/db/databases.py).
backend = databases.backend
database_url = databases.database_url
empty_database_url = databases.empty_database_url
postgres_server = databases.postgres_server
postgres_template = databases.postgres_template
sqlite_template = databases.sqlite_template
