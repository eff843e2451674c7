"""A lab's default augmenter: ``detector_models.is_default`` (lab augmenter models share the table, kind
``lab-augmenter``).

Revision ID: 0005_lab_augmenter
Revises: 0004
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0005_lab_augmenter"
down_revision: str | None = "0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("detector_models") as batch:
        batch.add_column(sa.Column("is_default", sa.Boolean(), nullable=False, server_default=sa.text("false")))


def downgrade() -> None:
    with op.batch_alter_table("detector_models") as batch:
        batch.drop_column("is_default")
