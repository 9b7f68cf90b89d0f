"""FastAPI dependencies: the routers reach the coordinator's use cases through these only."""

from typing import Annotated

from fastapi import Depends, Request

from services import Coordinator


def get_coordinator(request: Request) -> Coordinator:
    """The app's coordinator (created with the app, started by its lifespan)."""
    return request.app.state.coordinator


CoordinatorDep = Annotated[Coordinator, Depends(get_coordinator)]
