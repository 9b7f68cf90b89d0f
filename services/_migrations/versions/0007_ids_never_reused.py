"""Ids never reused: experiments, evaluations, runs and validations become AUTOINCREMENT tables.

Experiments can be deleted (0007 came with deletion). Without AUTOINCREMENT SQLite
gives a new row the largest id + 1, so deleting the newest experiment would hand its
id, and with it its checkpoint file, result folder and cached HTTP answers, to the next
one. Other databases' sequences never reuse ids: nothing to do there.
"""

from alembic import op

revision = "0007"
down_revision = "0006"

_TABLES = ("experiments", "evaluations", "runs", "validations")


def upgrade() -> None:
    """Rebuild the four tables with AUTOINCREMENT (SQLite only; rows and ids kept)."""
    _rebuild(autoincrement=True)


def downgrade() -> None:
    """Rebuild them without it."""
    _rebuild(autoincrement=False)


def _rebuild(autoincrement: bool) -> None:
    if op.get_bind().dialect.name != "sqlite":
        return
    for table in _TABLES:
        with op.batch_alter_table(table, recreate="always", table_kwargs={"sqlite_autoincrement": autoincrement}):
            pass
