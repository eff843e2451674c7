"""A rig declares whether its cameras are hardware-synchronised (``rigs.hardware_synchronised``): true for the
rigs that exist (and capture-agent rigs); a trial of a rig that is not is synchronised from the person's motion
by default (docs/synchronisation.md).

Revision ID: 0010_rig_sync
Revises: 0009_session_report
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0010_rig_sync"
down_revision: str | None = "0009_session_report"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("rigs") as batch:
        batch.add_column(sa.Column("hardware_synchronised", sa.Boolean(), nullable=False,
                                   server_default=sa.text("true")))


def downgrade() -> None:
    with op.batch_alter_table("rigs") as batch:
        batch.drop_column("hardware_synchronised")
