"""Experiments keep how close their repairs came to the fewest changes: the elites' and all maps' proved shares and gaps."""

import sqlalchemy as sa
from alembic import op

revision = "0009"
down_revision = "0008"


def upgrade() -> None:
    """Add experiments.repair_quality_json (NULL for experiments stored before it: counted in full with their next map)."""
    with op.batch_alter_table("experiments") as table:
        table.add_column(sa.Column("repair_quality_json", sa.JSON, nullable=True))


def downgrade() -> None:
    """Drop the column."""
    with op.batch_alter_table("experiments") as table:
        table.drop_column("repair_quality_json")
