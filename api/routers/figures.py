"""The paper's figures of an experiment as PNG, and the data behind them as JSON."""

from fastapi import APIRouter, Response

from api._dependencies import CoordinatorDep
from api.schemas import CellQuery, CellsQuery, ExperimentId
from services import ExperimentFigures

router = APIRouter(prefix="/experiments/{experiment_id}/figures", tags=["figures"])
_PNG = "image/png"
_PNG_RESPONSE = {200: {"content": {_PNG: {}}}}


@router.get("/cells.json")
def cells(experiment_id: ExperimentId, coordinator: CoordinatorDep) -> dict:
    """The archive as the figures colour it: measures, the fixed colour scale, each cell's value.

    A cell's ``no_solution`` names the algorithms that reported no solution on one of
    its instances (the paper marks these cells orange).
    """
    data = ExperimentFigures(coordinator).archive_data(experiment_id)
    return {
        "measures": [{"name": m.name, "low": m.low, "high": m.high, "bins": m.bins} for m in data.config.measures],
        "scale": data.scale.as_dict(),
        "cells": [cell.as_dict() for cell in data.cells],
    }


@router.get("/history.json")
def history(experiment_id: ExperimentId, coordinator: CoordinatorDep) -> dict:
    """QD score, coverage and iteration of the result archive after each evaluation."""
    return ExperimentFigures(coordinator).history(experiment_id)


@router.get("/archive.png", response_class=Response, responses=_PNG_RESPONSE)
def archive(experiment_id: ExperimentId, coordinator: CoordinatorDep) -> Response:
    """The archive heatmap on the paper's scale (runtime 0 to T, success rate 0 to 1, signed
    difference on a diverging scale), cells with a no-solution run in orange."""
    return Response(ExperimentFigures(coordinator).archive_png(experiment_id), media_type=_PNG)


@router.get("/maps.png", response_class=Response, responses=_PNG_RESPONSE)
def maps(experiment_id: ExperimentId, coordinator: CoordinatorDep,
         cells: CellsQuery = []) -> Response:  # noqa: B006 - FastAPI copies query defaults
    """The archive with four representative maps (or up to four given ``cells``) joined to their cells."""
    return Response(ExperimentFigures(coordinator).maps_png(experiment_id, cells or None), media_type=_PNG)


@router.get("/growth.png", response_class=Response, responses=_PNG_RESPONSE)
def growth(experiment_id: ExperimentId, coordinator: CoordinatorDep, cell: CellQuery = None) -> Response:
    """The NCA growth of one elite's map (steps 0, 10, 20, 30, 50; default: the best elite)."""
    return Response(ExperimentFigures(coordinator).growth_png(experiment_id, cell), media_type=_PNG)


@router.get("/history.png", response_class=Response, responses=_PNG_RESPONSE)
def history_png(experiment_id: ExperimentId, coordinator: CoordinatorDep) -> Response:
    """QD score and coverage over evaluations."""
    return Response(ExperimentFigures(coordinator).history_png(experiment_id), media_type=_PNG)
