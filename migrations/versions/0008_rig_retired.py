"""Rigs can be retired (``rigs.retired_at``): kept for the trials recorded on them, offered for no new
trial or calibration.

Revision ID: 0008_rig_retired
Revises: 0007_viewer_state
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0008_rig_retired"
down_revision: str | None = "0007_viewer_state"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("rigs") as batch:
        batch.add_column(sa.Column("retired_at", sa.DateTime(timezone=True), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("rigs") as batch:
        batch.drop_column("retired_at")
