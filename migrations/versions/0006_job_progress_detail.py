"""A job's per-camera detection progress: ``jobs.progress_detail`` (JSON, written by the worker while its detect
stage runs; ``services.detection_progress``).

Revision ID: 0006_job_progress_detail
Revises: 0005_lab_augmenter
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0006_job_progress_detail"
down_revision: str | None = "0005_lab_augmenter"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("jobs") as batch:
        batch.add_column(sa.Column("progress_detail", sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("jobs") as batch:
        batch.drop_column("progress_detail")
