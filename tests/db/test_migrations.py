"""The migrations give exactly the models' schema, on SQLite and PostgreSQL."""

from __future__ import annotations

from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Column, Index, Integer, MetaData, String, Table, inspect, text

from anatomocap.db.migrate import alembic_config, upgrade_database
from anatomocap.db.models import Base
from anatomocap.db.session import Database


def _diffs(url: str, metadata: MetaData) -> list:
    database = Database.from_url(url)
    try:
        with database.engine.connect() as connection:
            context = MigrationContext.configure(
                connection, opts={"compare_type": True, "compare_server_default": True}
            )
            return compare_metadata(context, metadata)
    finally:
        database.dispose()


def test_upgrade_head_gives_the_models_schema(empty_database_url):
    upgrade_database(empty_database_url)
    assert _diffs(empty_database_url, Base.metadata) == []
    database = Database.from_url(empty_database_url)
    try:
        tables = set(inspect(database.engine).get_table_names())
        with database.engine.connect() as connection:
            revision = connection.execute(text("SELECT version_num FROM alembic_version")).scalar_one()
    finally:
        database.dispose()
    assert tables == set(Base.metadata.tables) | {"alembic_version"}
    assert revision == ScriptDirectory.from_config(alembic_config(empty_database_url)).get_current_head()
    assert revision == "0010_rig_sync"


def test_comparison_detects_a_schema_that_differs(database_url):
    # The oracle above could pass vacuously; the same comparison must see a missing table, a missing index
    # and a changed column type.
    changed = MetaData(naming_convention=Base.metadata.naming_convention)
    for table in Base.metadata.sorted_tables:
        table.to_metadata(changed)
    Table("not_migrated", changed, Column("id", Integer, primary_key=True))
    Index("ix_subjects_notes", changed.tables["subjects"].c.notes)
    changed.tables["labs"].c.name.type = String(7)
    kinds = {diff[0] if isinstance(diff, tuple) else diff[0][0] for diff in _diffs(database_url, changed)}
    assert {"add_table", "add_index", "modify_type"} <= kinds


def test_upgrade_is_idempotent_and_downgrade_removes_everything(empty_database_url):
    upgrade_database(empty_database_url)
    upgrade_database(empty_database_url)
    command.downgrade(alembic_config(empty_database_url), "base")
    database = Database.from_url(empty_database_url)
    try:
        assert set(inspect(database.engine).get_table_names()) == {"alembic_version"}
    finally:
        database.dispose()
