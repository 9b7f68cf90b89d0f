"""Experiments count their archive rewrites, so that readers can tell an archive they have seen from a new one."""

import sqlalchemy as sa
from alembic import op

revision = "0005"
down_revision = "0004"


def upgrade() -> None:
    """Add experiments.archive_version (0) to every stored experiment."""
    with op.batch_alter_table("experiments") as table:
        table.add_column(sa.Column("archive_version", sa.Integer, nullable=False, server_default="0"))


def downgrade() -> None:
    """Drop the column."""
    with op.batch_alter_table("experiments") as table:
        table.drop_column("archive_version")
