"""HTTP API and command line of the QD-MAPPER coordinator.

``create_app`` is loaded on first use, so that the command line's HTTP commands
(``qdmapper status``, ``cancel``) start without importing the service.
"""

__all__ = ["create_app"]


def __getattr__(name: str):
    if name == "create_app":
        from api.app import create_app

        return create_app
    raise AttributeError(f"module 'api' has no attribute {name!r}")
