"""Runs record a batch process's start-up CPU (reported apart, never hidden) and whether they failed for the system's reasons."""

import sqlalchemy as sa
from alembic import op

revision = "0004"
down_revision = "0003"


def upgrade() -> None:
    """Add runs.startup_cpu_seconds (0) and runs.system_failure (false) to every stored run."""
    with op.batch_alter_table("runs") as table:
        table.add_column(sa.Column("startup_cpu_seconds", sa.Float, nullable=False, server_default="0"))
        table.add_column(sa.Column("system_failure", sa.Boolean, nullable=False, server_default=sa.false()))


def downgrade() -> None:
    """Drop the two columns."""
    with op.batch_alter_table("runs") as table:
        table.drop_column("system_failure")
        table.drop_column("startup_cpu_seconds")
