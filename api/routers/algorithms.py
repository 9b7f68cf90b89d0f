"""GET /algorithms: what this coordinator can run."""

from fastapi import APIRouter

from api._dependencies import CoordinatorDep
from api.schemas import AlgorithmOut

router = APIRouter(tags=["algorithms"])


@router.get("/algorithms", response_model=list[AlgorithmOut])
def list_algorithms(coordinator: CoordinatorDep) -> list[AlgorithmOut]:
    """Registered algorithms, with the reason any of them cannot run here."""
    return [AlgorithmOut(**entry) for entry in coordinator.algorithms()]
