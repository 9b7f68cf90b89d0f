"""Alembic environment: migrations run on the connection the store hands over, never on a URL of their own."""

from alembic import context

connection = context.config.attributes["connection"]
# SQLite cannot alter most columns in place: batch mode copies the table instead.
context.configure(connection=connection, render_as_batch=True)
with context.begin_transaction():
    context.run_migrations()
