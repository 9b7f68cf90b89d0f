"""FastAPI dependencies: the routers reach the coordinator's use cases through these only."""

from types import UnionType
from typing import Annotated, Union, get_args, get_origin

from fastapi import Depends, Request
from fastapi.dependencies.models import Dependant
from fastapi.exceptions import RequestValidationError
from fastapi.routing import APIRoute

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


async def known_query_parameters(request: Request) -> None:
    """422 for a query parameter the endpoint does not take, or a one-valued one given twice.

    FastAPI ignores both: a misspelt ``?cels=3`` gave the default figure, and ``?cell=1&cell=2``
    the last value, with nothing said.
    """
    route = request.scope.get("route")
    if not isinstance(route, APIRoute):
        return
    fields = {field.alias: field for field in _query_fields(route.dependant)}
    problems = []
    for name in dict.fromkeys(request.query_params.keys()):
        field = fields.get(name)
        if field is None:
            takes = ", ".join(sorted(fields)) or "none"
            problems.append({"loc": ("query", name), "msg": f"unknown query parameter (this endpoint takes: {takes})",
                             "type": "extra_forbidden"})  # fmt: skip
        elif len(request.query_params.getlist(name)) > 1 and not _takes_many(field.field_info.annotation):
            problems.append({"loc": ("query", name), "msg": "given more than once; it takes one value", "type": "value_error"})
    if problems:
        raise RequestValidationError(problems)


def _query_fields(dependant: Dependant) -> list:
    """The query parameters of an endpoint and of every dependency it has."""
    fields = list(dependant.query_params)
    for dependency in dependant.dependencies:
        fields.extend(_query_fields(dependency))
    return fields


def _takes_many(annotation: object) -> bool:
    """Whether a parameter's type is a list (or an optional one): its name may repeat."""
    if get_origin(annotation) in (list, tuple, set, frozenset):
        return True
    return get_origin(annotation) in (Union, UnionType) and any(_takes_many(arg) for arg in get_args(annotation))
