"""The session report: a session can be one of its lab's reference group (``sessions.in_reference_group``), and
a trial can be left out of its session's report (``trials.left_out_of_report``).

Revision ID: 0009_session_report
Revises: 0008_rig_retired
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0009_session_report"
down_revision: str | None = "0008_rig_retired"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("sessions") as batch:
        batch.add_column(sa.Column("in_reference_group", sa.Boolean(), nullable=False,
                                   server_default=sa.text("false")))
    with op.batch_alter_table("trials") as batch:
        batch.add_column(sa.Column("left_out_of_report", sa.Boolean(), nullable=False,
                                   server_default=sa.text("false")))


def downgrade() -> None:
    with op.batch_alter_table("trials") as batch:
        batch.drop_column("left_out_of_report")
    with op.batch_alter_table("sessions") as batch:
        batch.drop_column("in_reference_group")
