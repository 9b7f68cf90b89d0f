"""Alembic migrations of the coordinator's database (run by services._storage.upgrade_schema)."""
