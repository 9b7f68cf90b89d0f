"""Experiments: submit, list, inspect, cancel, delete, archive cells, map files and figures."""

from fastapi import APIRouter, Request, Response, status
from pydantic import TypeAdapter

from api._dependencies import ArchiveResponsesDep, CoordinatorDep
from api.schemas import (
    CellIndex,
    CellOut,
    DeletedExperimentOut,
    EliteOut,
    EnvironmentOut,
    ExperimentId,
    ExperimentOut,
    InstanceIndex,
    InstanceQuery,
    RunOut,
    SubmitResponse,
)
from services import ExperimentConfig

router = APIRouter(prefix="/experiments", tags=["experiments"])
_PNG = "image/png"
_TEXT = "text/plain; charset=utf-8"
_CELLS = TypeAdapter(list[CellOut])


@router.post("", response_model=SubmitResponse, status_code=status.HTTP_201_CREATED)
def submit(config: ExperimentConfig, coordinator: CoordinatorDep) -> SubmitResponse:
    """Queue an experiment. 422 names the field and the reason when the config is bad."""
    experiment_id = coordinator.submit(config)
    return SubmitResponse(id=experiment_id, status="queued", url=f"/experiments/{experiment_id}")


@router.get("", response_model=list[ExperimentOut])
def list_experiments(coordinator: CoordinatorDep) -> list[ExperimentOut]:
    """All experiments, newest first."""
    return [ExperimentOut(**coordinator.progress(row)) for row in coordinator.experiments()]


@router.get("/{experiment_id}", response_model=ExperimentOut)
def get_experiment(experiment_id: ExperimentId, coordinator: CoordinatorDep) -> ExperimentOut:
    """Status, progress, QD score, coverage, best objective, rate and ETA."""
    return ExperimentOut(**coordinator.progress(coordinator.experiment(experiment_id)))


@router.get("/{experiment_id}/config", response_model=ExperimentConfig,
            responses={409: {"description": "the stored config does not validate under this version; "
                                            "the body gives the problems and the config as stored"}})
def get_config(experiment_id: ExperimentId, coordinator: CoordinatorDep) -> ExperimentConfig:
    """The config the experiment runs with (defaults filled in)."""
    return coordinator.config(coordinator.experiment(experiment_id))


@router.get("/{experiment_id}/environments", response_model=list[EnvironmentOut])
def get_environments(experiment_id: ExperimentId, coordinator: CoordinatorDep) -> list[EnvironmentOut]:
    """What made the results: source, library versions, solver builds and machines of the coordinator and the workers."""
    return [EnvironmentOut(**entry) for entry in coordinator.environments(experiment_id)]


@router.post("/{experiment_id}/cancel", response_model=ExperimentOut)
def cancel(experiment_id: ExperimentId, coordinator: CoordinatorDep) -> ExperimentOut:
    """Cancel a queued experiment, or stop a running one after its current maps."""
    return ExperimentOut(**coordinator.progress(coordinator.cancel(experiment_id)))


@router.delete("/{experiment_id}", response_model=DeletedExperimentOut,
               responses={409: {"description": "the experiment is queued or running, or an unfinished validation uses its maps"}})
def delete(experiment_id: ExperimentId, coordinator: CoordinatorDep) -> DeletedExperimentOut:
    """Delete a done, failed or cancelled experiment: its maps, runs, archive and result files. Its id is not reused."""
    return DeletedExperimentOut(**coordinator.delete(experiment_id))


def _cell_out(experiment_id: int, cell, evaluation, no_solution: dict[int, dict[str, int]]) -> dict:
    return {
        "index": cell.cell_index,
        "grid_index": cell.grid_index,
        "measures": cell.measures,
        "objective": cell.objective,
        "per_algorithm": evaluation.per_algorithm,
        "evaluation_id": evaluation.id,
        "node": evaluation.node,
        "no_solution_runs": no_solution.get(evaluation.id, {}),
        "map_url": f"/experiments/{experiment_id}/archive/{cell.cell_index}/map",
    }


@router.get("/{experiment_id}/archive", response_model=list[CellOut])
async def archive(experiment_id: ExperimentId, request: Request, coordinator: CoordinatorDep,
                  responses: ArchiveResponsesDep) -> Response:  # fmt: skip
    """Every filled cell of the result archive (ETag: the archive's version)."""
    version = coordinator.archive_version(experiment_id)  # one indexed read: a WAL reader never waits on the writer

    def build() -> bytes:
        pairs = coordinator.archive(experiment_id, maps=False)
        no_solution = coordinator.no_solution_runs(experiment_id)
        return _CELLS.dump_json([CellOut(**_cell_out(experiment_id, cell, evaluation, no_solution)) for cell, evaluation in pairs])

    return await responses.respond(request, ("archive", experiment_id), version, build)


@router.get("/{experiment_id}/archive/{cell_index}", response_model=EliteOut)
async def elite(experiment_id: ExperimentId, cell_index: CellIndex, request: Request, coordinator: CoordinatorDep,
                responses: ArchiveResponsesDep) -> Response:  # fmt: skip
    """One cell's elite: its map, repair record, instances and solver runs (ETag: the elite's evaluation)."""
    version = coordinator.elite_evaluation_id(experiment_id, cell_index)  # a rewrite that keeps this elite keeps this body

    def build() -> bytes:
        cell, evaluation = coordinator.elite(experiment_id, cell_index)
        base = f"/experiments/{experiment_id}/archive/{cell_index}"
        count = len(evaluation.scens)
        runs = [RunOut(**{k: getattr(r, k) for k in RunOut.model_fields if k != "seed"}, seed=evaluation.instance_seed + r.instance)
                for r in coordinator.runs(evaluation)]  # fmt: skip
        return EliteOut(
            **_cell_out(experiment_id, cell, evaluation, coordinator.no_solution_runs(experiment_id, evaluation.id)),
            map=evaluation.repaired_map,
            raw_map=evaluation.raw_map,
            repair=evaluation.repair,
            instances=count,
            scen_urls=[f"{base}/scen/{i}" for i in range(count)],
            png_url=f"{base}/png",
            runs=runs,
        ).model_dump_json().encode()

    return await responses.respond(request, ("cell", experiment_id, cell_index), version, build)


@router.get("/{experiment_id}/archive/{cell_index}/map", response_class=Response, responses={200: {"content": {_TEXT: {}}}})
def elite_map(experiment_id: ExperimentId, cell_index: CellIndex, coordinator: CoordinatorDep) -> Response:
    """The elite's repaired map as a MovingAI `.map` file."""
    _, evaluation = coordinator.elite(experiment_id, cell_index)
    name = f"experiment-{experiment_id}-cell-{cell_index}.map"
    return Response(evaluation.repaired_map, media_type=_TEXT, headers={"Content-Disposition": f'attachment; filename="{name}"'})


@router.get("/{experiment_id}/archive/{cell_index}/scen/{instance}", response_class=Response,
            responses={200: {"content": {_TEXT: {}}}})
def elite_scen(experiment_id: ExperimentId, cell_index: CellIndex, instance: InstanceIndex, coordinator: CoordinatorDep) -> Response:
    """One of the elite's instances as a MovingAI `.scen` file."""
    _, evaluation = coordinator.elite(experiment_id, cell_index)
    text = coordinator.scen_text(evaluation, instance, f"experiment-{experiment_id}-cell-{cell_index}.map")
    name = f"experiment-{experiment_id}-cell-{cell_index}-{instance}.scen"
    return Response(text, media_type=_TEXT, headers={"Content-Disposition": f'attachment; filename="{name}"'})


@router.get("/{experiment_id}/archive/{cell_index}/png", response_class=Response, responses={200: {"content": {_PNG: {}}}})
def elite_png(experiment_id: ExperimentId, cell_index: CellIndex, coordinator: CoordinatorDep, instance: InstanceQuery = None) -> Response:
    """A PNG render of the elite's map (with one instance's starts and goals if asked)."""
    _, evaluation = coordinator.elite(experiment_id, cell_index)
    return Response(coordinator.map_png(evaluation, instance), media_type=_PNG)


@router.get("/{experiment_id}/heatmap.png", response_class=Response, responses={200: {"content": {_PNG: {}}}})
def heatmap(experiment_id: ExperimentId, coordinator: CoordinatorDep) -> Response:
    """The archive heatmap (yellow = hard for the algorithm)."""
    return Response(coordinator.heatmap_png(experiment_id), media_type=_PNG)
