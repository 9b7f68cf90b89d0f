"""HTTP routers of the coordinator."""

from api.routers import algorithms, dashboard, experiments, figures, validations

__all__ = ["algorithms", "dashboard", "experiments", "figures", "validations"]
