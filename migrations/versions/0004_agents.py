"""Capture agents, their command queue, and the capture (synchronisation) report of a trial.

Revision ID: 0004
Revises: 0003
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0004"
down_revision: str | None = "0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "agents",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("rig_id", sa.Integer(), nullable=False),
        sa.Column("lab_id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(length=120), nullable=False),
        sa.Column("version", sa.String(length=32), nullable=False),
        sa.Column("heartbeat_s", sa.Double(), nullable=False),
        sa.Column("state", sa.JSON(), nullable=False),
        sa.Column("registered_by_id", sa.Integer(), nullable=True),
        sa.Column("last_seen_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(["rig_id"], ["rigs.id"], name=op.f("fk_agents_rig_id_rigs"), ondelete="CASCADE"),
        sa.ForeignKeyConstraint(["lab_id"], ["labs.id"], name=op.f("fk_agents_lab_id_labs")),
        sa.ForeignKeyConstraint(["registered_by_id"], ["users.id"], name=op.f("fk_agents_registered_by_id_users"),
                                ondelete="SET NULL"),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_agents")),
        sa.UniqueConstraint("rig_id", "name", name=op.f("uq_agents_rig_id_name")),
    )
    op.create_index(op.f("ix_agents_rig_id"), "agents", ["rig_id"])
    op.create_index(op.f("ix_agents_lab_id"), "agents", ["lab_id"])
    op.create_table(
        "agent_commands",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("agent_id", sa.Integer(), nullable=False),
        sa.Column("action", sa.Enum("start", "stop", name="agent_action", native_enum=False,
                                    create_constraint=True, length=5), nullable=False),
        sa.Column("status", sa.Enum("queued", "delivered", "done", "failed", name="command_status",
                                    native_enum=False, create_constraint=True, length=9), nullable=False),
        sa.Column("params", sa.JSON(), nullable=False),
        sa.Column("result", sa.JSON(), nullable=False),
        sa.Column("created_by_id", sa.Integer(), nullable=True),
        sa.Column("delivered_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("finished_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(["agent_id"], ["agents.id"], name=op.f("fk_agent_commands_agent_id_agents"),
                                ondelete="CASCADE"),
        sa.ForeignKeyConstraint(["created_by_id"], ["users.id"],
                                name=op.f("fk_agent_commands_created_by_id_users"), ondelete="SET NULL"),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_agent_commands")),
    )
    op.create_index(op.f("ix_agent_commands_agent_id"), "agent_commands", ["agent_id"])
    op.create_index(op.f("ix_agent_commands_status"), "agent_commands", ["status"])
    op.create_table(
        "trial_captures",
        sa.Column("trial_id", sa.Integer(), nullable=False),
        sa.Column("agent_id", sa.Integer(), nullable=True),
        sa.Column("report", sa.JSON(), nullable=False),
        sa.Column("updated_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(["trial_id"], ["trials.id"], name=op.f("fk_trial_captures_trial_id_trials"),
                                ondelete="CASCADE"),
        sa.ForeignKeyConstraint(["agent_id"], ["agents.id"], name=op.f("fk_trial_captures_agent_id_agents"),
                                ondelete="SET NULL"),
        sa.PrimaryKeyConstraint("trial_id", name=op.f("pk_trial_captures")),
    )
    op.create_index(op.f("ix_trial_captures_agent_id"), "trial_captures", ["agent_id"])


def downgrade() -> None:
    op.drop_index(op.f("ix_trial_captures_agent_id"), table_name="trial_captures")
    op.drop_table("trial_captures")
    op.drop_index(op.f("ix_agent_commands_status"), table_name="agent_commands")
    op.drop_index(op.f("ix_agent_commands_agent_id"), table_name="agent_commands")
    op.drop_table("agent_commands")
    op.drop_index(op.f("ix_agents_lab_id"), table_name="agents")
    op.drop_index(op.f("ix_agents_rig_id"), table_name="agents")
    op.drop_table("agents")
