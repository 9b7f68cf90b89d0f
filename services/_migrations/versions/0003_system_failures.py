"""Evaluations record whether they failed for the system's reasons (not a result about the map)."""

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"


def upgrade() -> None:
    """Add evaluations.system_failure (false for every stored evaluation)."""
    with op.batch_alter_table("evaluations") as table:
        table.add_column(sa.Column("system_failure", sa.Boolean, nullable=False, server_default=sa.false()))


def downgrade() -> None:
    """Drop evaluations.system_failure."""
    with op.batch_alter_table("evaluations") as table:
        table.drop_column("system_failure")
