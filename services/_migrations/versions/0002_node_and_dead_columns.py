"""Evaluations record the Ray node that ran them; the never-read heartbeat and best_metric columns go."""

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"


def upgrade() -> None:
    """Add evaluations.node; drop experiments.heartbeat_at and experiments.best_metric."""
    with op.batch_alter_table("evaluations") as table:
        table.add_column(sa.Column("node", sa.String(200), nullable=False, server_default=""))
    with op.batch_alter_table("experiments") as table:
        table.drop_column("heartbeat_at")
        table.drop_column("best_metric")


def downgrade() -> None:
    """Restore the two experiment columns (empty) and drop evaluations.node."""
    with op.batch_alter_table("experiments") as table:
        table.add_column(sa.Column("best_metric", sa.Float))
        table.add_column(sa.Column("heartbeat_at", sa.DateTime(timezone=True)))
    with op.batch_alter_table("evaluations") as table:
        table.drop_column("node")
