"""Experiments keep how many maps lay beyond the measure ranges (stored in edge cells): the elites' share and all maps'."""

import sqlalchemy as sa
from alembic import op

revision = "0008"
down_revision = "0007"


def upgrade() -> None:
    """Add experiments.clipping_json (NULL for experiments stored before it: not counted then)."""
    with op.batch_alter_table("experiments") as table:
        table.add_column(sa.Column("clipping_json", sa.JSON, nullable=True))


def downgrade() -> None:
    """Drop the column."""
    with op.batch_alter_table("experiments") as table:
        table.drop_column("clipping_json")
