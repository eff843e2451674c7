"""Each user's 3D view of a trial (``viewer_states``), so that the viewer runs in a process of its own and
any API process can drive it through the database.

Revision ID: 0007_viewer_state
Revises: 0006_job_progress_detail
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0007_viewer_state"
down_revision: str | None = "0006_job_progress_detail"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "viewer_states",
        sa.Column("user_id", sa.Integer(), nullable=False),
        sa.Column("trial_id", sa.Integer(), nullable=False),
        sa.Column("frame", sa.Integer(), nullable=False),
        sa.Column("selected", sa.JSON(), nullable=False),
        sa.Column("show_ground_truth", sa.Boolean(), nullable=False),
        sa.Column("version", sa.Integer(), nullable=False),
        sa.Column("picks", sa.Integer(), nullable=False),
        sa.Column("viewers", sa.Integer(), nullable=False),
        sa.Column("updated_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(["user_id"], ["users.id"], name=op.f("fk_viewer_states_user_id_users"),
                                ondelete="CASCADE"),
        sa.ForeignKeyConstraint(["trial_id"], ["trials.id"], name=op.f("fk_viewer_states_trial_id_trials"),
                                ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("user_id", "trial_id", name=op.f("pk_viewer_states")),
    )
    op.create_index(op.f("ix_viewer_states_trial_id"), "viewer_states", ["trial_id"])


def downgrade() -> None:
    op.drop_index(op.f("ix_viewer_states_trial_id"), table_name="viewer_states")
    op.drop_table("viewer_states")
