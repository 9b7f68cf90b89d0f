"""HTTP routers of the coordinator."""

from api.routers import algorithms, experiments, validations

__all__ = ["algorithms", "experiments", "validations"]
