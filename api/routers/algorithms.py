"""GET /algorithms: what this coordinator can run."""

from fastapi import APIRouter, Request

from api.schemas import AlgorithmOut

router = APIRouter(tags=["algorithms"])


@router.get("/algorithms", response_model=list[AlgorithmOut])
def list_algorithms(request: Request) -> list[AlgorithmOut]:
    """Registered algorithms, with the reason any of them cannot run here."""
    registry = request.app.state.coordinator.registry
    out = []
    for name in registry.names():
        info, problem = registry.info(name), registry.problem(name)
        out.append(AlgorithmOut(name=name, metric=info.metric, makespan_limit=info.makespan_limit,
                                description=info.description, available=problem is None, problem=problem))
    return out
