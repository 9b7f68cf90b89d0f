"""The FastAPI coordinator app: routers plus a lifespan that owns the job queue."""

from contextlib import asynccontextmanager

from fastapi import FastAPI, Request, status
from fastapi.responses import JSONResponse

from api.routers import algorithms, dashboard, experiments, figures, validations
from services import ConfigProblem, Coordinator, NotFoundError, Settings


def create_app(settings: Settings | None = None, run_queue: bool = True) -> FastAPI:
    """Build the app; the queue thread starts and stops with the app's lifespan.

    Parameters
    ----------
    settings : Settings | None
        Defaults to :meth:`Settings.from_env`.
    run_queue : bool
        False serves the API without running experiments (read-only replicas, tests).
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
    )
    app.state.coordinator = coordinator

    @app.exception_handler(ConfigProblem)
    async def config_problem(_request: Request, problem: ConfigProblem) -> JSONResponse:
        # Same shape as pydantic's 422s: the field's location and the reason.
        detail = [{"loc": ["body", *problem.location], "msg": problem.reason, "type": "value_error"}]
        return JSONResponse({"detail": detail}, status_code=status.HTTP_422_UNPROCESSABLE_CONTENT)

    @app.exception_handler(NotFoundError)
    async def not_found(_request: Request, error: NotFoundError) -> JSONResponse:
        return JSONResponse({"detail": str(error)}, status_code=status.HTTP_404_NOT_FOUND)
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
