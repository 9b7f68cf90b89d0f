"""FastAPI dependencies: the routers reach the coordinator's use cases through these only."""

from typing import Annotated

from fastapi import Depends, Request

from api._archive_responses import ArchiveResponses
from services import Coordinator


# The getters are coroutines only so that FastAPI calls them on the event loop instead
# of handing each to a worker thread: they just read the app's state.
async def get_coordinator(request: Request) -> Coordinator:
    """The app's coordinator (created with the app, started by its lifespan)."""
    return request.app.state.coordinator


CoordinatorDep = Annotated[Coordinator, Depends(get_coordinator)]


async def get_archive_responses(request: Request) -> ArchiveResponses:
    """The app's store of serialised archive answers."""
    return request.app.state.archive_responses


ArchiveResponsesDep = Annotated[ArchiveResponses, Depends(get_archive_responses)]
