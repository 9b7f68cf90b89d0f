"""Environments: what made an experiment's or a validation's results (source, library versions, solver files, machine)."""

import sqlalchemy as sa
from alembic import op

revision = "0006"
down_revision = "0005"


def upgrade() -> None:
    """Add the environments table, evaluations.environment, experiments.coordinator_environments_json and
    validations.environments_json."""
    op.create_table(
        "environments",
        sa.Column("fingerprint", sa.String(16), primary_key=True),
        sa.Column("record_json", sa.JSON, nullable=False),
    )
    with op.batch_alter_table("evaluations") as table:
        table.add_column(sa.Column("environment", sa.String(16), sa.ForeignKey("environments.fingerprint",
                                                                               name="fk_evaluations_environment"),
                                   nullable=True))  # fmt: skip
    with op.batch_alter_table("experiments") as table:
        table.add_column(sa.Column("coordinator_environments_json", sa.JSON, nullable=False, server_default="[]"))
    with op.batch_alter_table("validations") as table:
        table.add_column(sa.Column("environments_json", sa.JSON, nullable=False, server_default="[]"))


def downgrade() -> None:
    """Drop them."""
    with op.batch_alter_table("validations") as table:
        table.drop_column("environments_json")
    with op.batch_alter_table("experiments") as table:
        table.drop_column("coordinator_environments_json")
    with op.batch_alter_table("evaluations") as table:
        table.drop_constraint("fk_evaluations_environment", type_="foreignkey")
        table.drop_column("environment")
    op.drop_table("environments")
