"""Experiments: submit, list, inspect, cancel, archive cells, map files and figures."""

import json

from fastapi import APIRouter, Request, Response, status

from api.schemas import CellOut, EliteOut, ExperimentOut, RunOut, SubmitResponse
from services import Coordinator, ExperimentConfig

router = APIRouter(prefix="/experiments", tags=["experiments"])
_PNG = "image/png"
_TEXT = "text/plain; charset=utf-8"


def _coordinator(request: Request) -> Coordinator:
    return request.app.state.coordinator


@router.post("", response_model=SubmitResponse, status_code=status.HTTP_201_CREATED)
def submit(config: ExperimentConfig, request: Request) -> SubmitResponse:
    """Queue an experiment. 422 names the field and the reason when the config is bad."""
    experiment_id = _coordinator(request).submit(config)
    return SubmitResponse(id=experiment_id, status="queued", url=f"/experiments/{experiment_id}")


@router.get("", response_model=list[ExperimentOut])
def list_experiments(request: Request) -> list[ExperimentOut]:
    """All experiments, newest first."""
    coordinator = _coordinator(request)
    return [ExperimentOut(**coordinator.progress(row)) for row in coordinator.store.experiments()]


@router.get("/{experiment_id}", response_model=ExperimentOut)
def get_experiment(experiment_id: int, request: Request) -> ExperimentOut:
    """Status, progress, QD score, coverage, best objective, rate and ETA."""
    coordinator = _coordinator(request)
    return ExperimentOut(**coordinator.progress(coordinator.experiment(experiment_id)))


@router.get("/{experiment_id}/config", response_model=ExperimentConfig)
def get_config(experiment_id: int, request: Request) -> ExperimentConfig:
    """The config the experiment runs with (defaults filled in)."""
    coordinator = _coordinator(request)
    return coordinator.config(coordinator.experiment(experiment_id))


@router.post("/{experiment_id}/cancel", response_model=ExperimentOut)
def cancel(experiment_id: int, request: Request) -> ExperimentOut:
    """Cancel a queued experiment, or stop a running one after its current maps."""
    coordinator = _coordinator(request)
    return ExperimentOut(**coordinator.progress(coordinator.cancel(experiment_id)))


def _cell_out(experiment_id: int, cell, evaluation) -> dict:
    return {
        "index": cell.cell_index,
        "grid_index": json.loads(cell.grid_index_json),
        "measures": json.loads(cell.measures_json),
        "objective": cell.objective,
        "per_algorithm": json.loads(evaluation.per_algorithm_json),
        "evaluation_id": evaluation.id,
        "map_url": f"/experiments/{experiment_id}/archive/{cell.cell_index}/map",
    }


@router.get("/{experiment_id}/archive", response_model=list[CellOut])
def archive(experiment_id: int, request: Request) -> list[CellOut]:
    """Every filled cell of the result archive."""
    pairs = _coordinator(request).archive(experiment_id)
    return [CellOut(**_cell_out(experiment_id, cell, evaluation)) for cell, evaluation in pairs]


@router.get("/{experiment_id}/archive/{cell_index}", response_model=EliteOut)
def elite(experiment_id: int, cell_index: int, request: Request) -> EliteOut:
    """One cell's elite: its map, repair record, instances and solver runs."""
    coordinator = _coordinator(request)
    cell, evaluation = coordinator.elite(experiment_id, cell_index)
    base = f"/experiments/{experiment_id}/archive/{cell_index}"
    count = len(json.loads(evaluation.scen_json))
    runs = [RunOut(**{k: getattr(r, k) for k in RunOut.model_fields}) for r in coordinator.store.runs(evaluation.id)]
    return EliteOut(
        **_cell_out(experiment_id, cell, evaluation),
        map=evaluation.repaired_map,
        raw_map=evaluation.raw_map,
        repair=json.loads(evaluation.repair_json),
        instances=count,
        scen_urls=[f"{base}/scen/{i}" for i in range(count)],
        png_url=f"{base}/png",
        runs=runs,
    )


@router.get("/{experiment_id}/archive/{cell_index}/map", response_class=Response, responses={200: {"content": {_TEXT: {}}}})
def elite_map(experiment_id: int, cell_index: int, request: Request) -> Response:
    """The elite's repaired map as a MovingAI `.map` file."""
    _, evaluation = _coordinator(request).elite(experiment_id, cell_index)
    name = f"experiment-{experiment_id}-cell-{cell_index}.map"
    return Response(evaluation.repaired_map, media_type=_TEXT, headers={"Content-Disposition": f'attachment; filename="{name}"'})


@router.get("/{experiment_id}/archive/{cell_index}/scen/{instance}", response_class=Response,
            responses={200: {"content": {_TEXT: {}}}})
def elite_scen(experiment_id: int, cell_index: int, instance: int, request: Request) -> Response:
    """One of the elite's instances as a MovingAI `.scen` file."""
    coordinator = _coordinator(request)
    _, evaluation = coordinator.elite(experiment_id, cell_index)
    text = coordinator.scen_text(evaluation, instance, f"experiment-{experiment_id}-cell-{cell_index}.map")
    name = f"experiment-{experiment_id}-cell-{cell_index}-{instance}.scen"
    return Response(text, media_type=_TEXT, headers={"Content-Disposition": f'attachment; filename="{name}"'})


@router.get("/{experiment_id}/archive/{cell_index}/png", response_class=Response, responses={200: {"content": {_PNG: {}}}})
def elite_png(experiment_id: int, cell_index: int, request: Request, instance: int | None = None) -> Response:
    """A PNG render of the elite's map (with one instance's starts and goals if asked)."""
    coordinator = _coordinator(request)
    _, evaluation = coordinator.elite(experiment_id, cell_index)
    return Response(coordinator.map_png(evaluation, instance), media_type=_PNG)


@router.get("/{experiment_id}/heatmap.png", response_class=Response, responses={200: {"content": {_PNG: {}}}})
def heatmap(experiment_id: int, request: Request) -> Response:
    """The archive heatmap (yellow = hard for the algorithm)."""
    return Response(_coordinator(request).heatmap_png(experiment_id), media_type=_PNG)
