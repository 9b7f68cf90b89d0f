"""HTTP routers of the coordinator."""

from api.routers import algorithms, experiments

__all__ = ["algorithms", "experiments"]
