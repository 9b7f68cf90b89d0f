"""HTTP API and command line of the QD-MAPPER coordinator."""

from api.app import create_app

__all__ = ["create_app"]
