"""The FastAPI coordinator app: routers, a request-body limit, error handlers and a lifespan that owns the job queue."""

from collections.abc import Sequence
from contextlib import asynccontextmanager

from fastapi import Depends, FastAPI, HTTPException, Request, status
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.middleware.trustedhost import TrustedHostMiddleware
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from api._archive_responses import ArchiveResponses
from api._dependencies import known_query_parameters
from api.routers import algorithms, dashboard, experiments, figures, validations
from services import ConfigProblem, Coordinator, JobInUse, NotFoundError, QueueFull, Settings, StoredRecordError

MAX_BODY_BYTES = 4 * 2**20  # the largest request: a validation carrying ~200 maps of 128x128 as text
_MAX_ERRORS = 50  # a 422 lists at most this many problems
_MAX_TEXT = 300  # characters of a message or location part echoed in an error


class RequestBodyLimit:
    """ASGI middleware: a request body beyond ``max_bytes`` is answered 413 before it is parsed.

    A declared Content-Length over the limit is refused without reading the body; a body
    streamed without one is counted as it arrives and refused once it passes the limit.

    Parameters
    ----------
    app : ASGIApp
        The application behind the limit.
    max_bytes : int
        The largest body accepted.
    """

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = dict(scope["headers"]).get(b"content-length", b"")
        if declared.isdigit() and int(declared) > self.max_bytes:
            await self._too_large()(scope, receive, send)
            return
        received = 0

        async def counted() -> Message:
            nonlocal received
            message = await receive()
            received += len(message.get("body", b""))
            if received > self.max_bytes:
                # An HTTPException passes FastAPI's body parsing unchanged and becomes the answer.
                raise HTTPException(status.HTTP_413_CONTENT_TOO_LARGE, self._reason())
            return message

        await self.app(scope, counted, send)

    def _reason(self) -> str:
        return f"the request body is larger than {self.max_bytes} bytes"

    def _too_large(self) -> JSONResponse:
        return JSONResponse({"detail": self._reason()}, status_code=status.HTTP_413_CONTENT_TOO_LARGE)


class SameOriginWrites:
    """ASGI middleware: a request that changes state (POST, PUT, PATCH, DELETE) from a web page of another origin is 403.

    Browsers send such a request without asking first when it carries no JSON (a form
    POST to a cancel endpoint), so any page a user opens could cancel their jobs; they
    also send its ``Origin``, which names the page's origin. Clients that are not
    browsers (the CLI, scripts) send no ``Origin`` and pass.

    Parameters
    ----------
    app : ASGIApp
        The application behind the check.
    """

    _WRITES = frozenset({"POST", "PUT", "PATCH", "DELETE"})

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http" and scope["method"] in self._WRITES:
            headers = dict(scope["headers"])
            origin = headers.get(b"origin")
            if origin is not None and origin.split(b"://", 1)[-1] != headers.get(b"host", b""):
                refused = JSONResponse({"detail": "a request from another origin may not change anything here"},
                                       status_code=status.HTTP_403_FORBIDDEN)  # fmt: skip
                await refused(scope, receive, send)
                return
        await self.app(scope, receive, send)


def _short(text: str) -> str:
    """Text cut to what an error answer may echo."""
    return text if len(text) <= _MAX_TEXT else text[:_MAX_TEXT] + "..."


def _error(location: list, message: str, kind: str) -> dict:
    """One problem of a 422: where, why and its pydantic type, never the input (it may be huge or not JSON)."""
    where = [part if isinstance(part, int) else _short(str(part)) for part in location]
    return {"loc": where, "msg": _short(message), "type": kind}


def _detail_response(code: int):
    """An exception handler that answers ``code`` with the error's message as ``detail``."""

    async def handle(_request: Request, error: Exception) -> JSONResponse:
        return JSONResponse({"detail": str(error)}, status_code=code)

    return handle


def create_app(settings: Settings | None = None, run_queue: bool = True, allowed_hosts: Sequence[str] | None = None) -> FastAPI:
    """Build the app; the queue thread starts and stops with the app's lifespan.

    Parameters
    ----------
    settings : Settings | None
        Defaults to :meth:`Settings.from_env`.
    allowed_hosts : sequence of str | None
        Host names a request may address (its ``Host`` header); others get a 400. A
        server on loopback gives its own names, so that a web page whose name was made
        to resolve to 127.0.0.1 (DNS rebinding) cannot reach it. None: any.
    run_queue : bool
        False serves the API without running experiments or validations (read-only
        replicas, tests): what is submitted stays queued for a coordinator that runs them
        (validations when it starts, experiments from its queue).
    """
    coordinator = Coordinator(settings or Settings.from_env())

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        if run_queue:
            coordinator.start()
        yield
        if run_queue:
            coordinator.stop()

    app = FastAPI(
        title="QD-MAPPER",
        description="Finds the maps on which MAPF algorithms break (CMA-MAE over NCA map generators).",
        version="0.1.0",
        lifespan=lifespan,
        dependencies=[Depends(known_query_parameters)],
    )
    app.state.coordinator = coordinator
    app.state.archive_responses = ArchiveResponses()
    app.add_middleware(RequestBodyLimit, max_bytes=MAX_BODY_BYTES)
    app.add_middleware(SameOriginWrites)
    if allowed_hosts is not None:
        app.add_middleware(TrustedHostMiddleware, allowed_hosts=list(allowed_hosts))

    @app.exception_handler(RequestValidationError)
    async def invalid_request(_request: Request, error: RequestValidationError) -> JSONResponse:
        problems = error.errors()
        if problems and all(tuple(problem["loc"][:1]) == ("path",) for problem in problems):
            # A path whose id is no storable integer names nothing: not found, like any absent id.
            names = ", ".join(sorted({str(problem["loc"][-1]) for problem in problems}))
            return JSONResponse({"detail": f"not found: no resource has that {names}"}, status_code=status.HTTP_404_NOT_FOUND)
        detail = [_error(problem["loc"], problem["msg"], problem["type"]) for problem in problems[:_MAX_ERRORS]]
        return JSONResponse({"detail": detail}, status_code=status.HTTP_422_UNPROCESSABLE_CONTENT)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, error: StarletteHTTPException) -> Response:
        if isinstance(error.__cause__, RecursionError):
            # FastAPI's body parsing answers a JSON nested past Python's recursion limit with
            # a bare 400 ("There was an error parsing the body"): say what is wrong, as for
            # any other body that is no valid JSON.
            detail = [_error(["body"], "the JSON body is nested too deeply to parse", "json_invalid")]
            return JSONResponse({"detail": detail}, status_code=status.HTTP_422_UNPROCESSABLE_CONTENT)
        return await http_exception_handler(request, error)

    @app.exception_handler(ConfigProblem)
    async def config_problem(_request: Request, problem: ConfigProblem) -> JSONResponse:
        # Same shape as pydantic's 422s: the field's location and the reason.
        detail = [_error(["body", *problem.location], problem.reason, "value_error")]
        return JSONResponse({"detail": detail}, status_code=status.HTTP_422_UNPROCESSABLE_CONTENT)

    @app.exception_handler(StoredRecordError)
    async def stored_record(_request: Request, error: StoredRecordError) -> JSONResponse:
        # The record is intact (and returned); this version's limits refuse it.
        body = {"detail": str(error), "problems": error.problems, "stored": error.stored}
        return JSONResponse(body, status_code=status.HTTP_409_CONFLICT)

    # The services' errors whose message is the whole answer.
    for error_type, code in ((JobInUse, status.HTTP_409_CONFLICT), (QueueFull, status.HTTP_429_TOO_MANY_REQUESTS),
                             (NotFoundError, status.HTTP_404_NOT_FOUND)):  # fmt: skip
        app.add_exception_handler(error_type, _detail_response(code))

    app.include_router(experiments.router)
    app.include_router(validations.router)
    app.include_router(algorithms.router)
    app.include_router(figures.router)
    app.include_router(dashboard.router)
    app.mount("/static", dashboard.static_files(), name="static")

    @app.get("/health", tags=["health"])
    def health() -> dict:
        return {"status": "ok"}

    return app
