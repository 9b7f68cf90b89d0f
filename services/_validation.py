"""Validation runs (the paper's Table 3): algorithms on K fresh even instances per chosen map."""

import csv
import io
import json
import logging
import threading
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import ray
from pydantic import BaseModel, ConfigDict, Field, model_validator

from mapf import format_map, format_scen, is_connected, parse_map
from services._algorithms import AlgorithmRegistry
from services._cluster import ensure_ray
from services._config import AlgorithmSpec
from services._settings import Settings
from services._storage import JobStatus
from workers import MapJob, RunResult, SolverCommand, run_map_job, runtime_value
from workers.instances import generate_even_instances, instance_to_scen_entries

_LOG = logging.getLogger("qdmapper.validation")
_run_remote = ray.remote(num_cpus=1, max_retries=1)(run_map_job)


class MapSource(BaseModel):
    """A map to validate: an archive cell of an experiment, or a map given as MovingAI text."""

    model_config = ConfigDict(extra="forbid")
    experiment_id: int | None = None
    cell: int | None = None
    name: str | None = Field(None, max_length=200)
    map: str | None = Field(None, description="MovingAI .map text")

    @model_validator(mode="after")
    def _one_source(self) -> "MapSource":
        from_archive = self.experiment_id is not None and self.cell is not None
        if from_archive == (self.map is not None):
            raise ValueError("give either experiment_id and cell, or map (MovingAI text)")
        if self.map is not None:
            obstacles = parse_map(self.map)
            if not is_connected(obstacles):
                raise ValueError("the map's free cells are not one 4-connected component")
        return self


class ValidationRequest(BaseModel):
    """Run algorithms on K fresh even instances of each map."""

    model_config = ConfigDict(extra="forbid")
    maps: list[MapSource] = Field(min_length=1, max_length=1000)
    algorithms: list[AlgorithmSpec] = Field(min_length=1)
    instances: int = Field(200, ge=1, le=10_000, description="K instances per map")
    agents: int = Field(ge=1, le=10_000)
    seed: int = Field(0, ge=0, le=2**31 - 1)


@dataclass(frozen=True)
class ValidationRow:
    """One map x algorithm line of a validation report."""

    map: str
    algorithm: str
    instances: int
    solved_fraction: float
    mean_success_rate: float
    mean_runtime: float
    failed_runs: int

    @staticmethod
    def from_runs(map_name: str, command: SolverCommand, runs: list[RunResult]) -> "ValidationRow":
        """Aggregate the runs of one algorithm on one map (runtime as in experiments: capped at T, unsolved = T)."""
        runtimes = [runtime_value(run, command.time_limit, command.anytime) for run in runs]
        return ValidationRow(
            map=map_name,
            algorithm=command.algorithm,
            instances=len(runs),
            solved_fraction=float(np.mean([r.solved for r in runs])),
            mean_success_rate=float(np.mean([r.success_rate for r in runs])),
            mean_runtime=float(np.mean(runtimes)),
            failed_runs=sum(r.status == "failed" for r in runs),
        )


COLUMNS = ("map", "algorithm", "instances", "solved_fraction", "mean_success_rate", "mean_runtime", "failed_runs")


def report_csv(rows: list[ValidationRow]) -> str:
    """A validation report as CSV."""
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(COLUMNS)
    for row in rows:
        writer.writerow([getattr(row, column) for column in COLUMNS])
    return buffer.getvalue()


def report_text(rows: list[ValidationRow]) -> str:
    """A validation report as an aligned text table."""
    header = f"{'map':<28} {'algorithm':<10} {'K':>5} {'solved':>7} {'agent SR':>8} {'runtime s':>9} {'failed':>6}"
    lines = [header, "-" * len(header)]
    for r in rows:
        lines.append(
            f"{r.map[:28]:<28} {r.algorithm:<10} {r.instances:>5} {100 * r.solved_fraction:>6.1f}% "
            f"{100 * r.mean_success_rate:>7.1f}% {r.mean_runtime:>9.3f} {r.failed_runs:>6}"
        )
    return "\n".join(lines)


class Validator:
    """Runs validation requests on Ray, one task per (map, instance), and aggregates them.

    Parameters
    ----------
    settings : Settings
        Ray address.
    registry : AlgorithmRegistry
        Where the algorithms' solvers are.
    """

    def __init__(self, settings: Settings, registry: AlgorithmRegistry) -> None:
        self.settings = settings
        self.registry = registry

    def run(self, maps: list[tuple[str, np.ndarray]], request: ValidationRequest, progress=lambda done, total: None) -> list[ValidationRow]:
        """Validate named maps; ``progress(done, total)`` is called as runs finish."""
        ensure_ray(self.settings)
        commands = tuple(self.registry.command(spec) for spec in request.algorithms)
        pending, results = {}, {}
        for map_index, (name, obstacles) in enumerate(maps):
            instances = generate_even_instances(obstacles, request.agents, request.instances, request.seed + map_index)
            map_text = format_map(obstacles)
            for number, instance in enumerate(instances):
                scen = format_scen(instance_to_scen_entries(instance, f"{name}.map", obstacles))
                job = MapJob(map_text, (scen,), request.agents, request.seed + number, commands)
                pending[_run_remote.remote(job)] = (map_index, number)
        total, done = len(pending) * len(commands), 0
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=min(len(pending), 16), timeout=1.0)
            for ref in ready:
                map_index, number = pending.pop(ref)
                results[(map_index, number)] = ray.get(ref)
                done += len(commands)
            progress(done, total)
        rows = []
        for map_index, (name, _) in enumerate(maps):
            runs = [run for number in range(request.instances) for run in results[(map_index, number)]]
            for command in commands:
                own = [run for run in runs if run.algorithm == command.algorithm]
                rows.append(ValidationRow.from_runs(name, command, own))
        return rows


def read_map_file(path: Path) -> tuple[str, np.ndarray]:
    """A map from a MovingAI `.map` file or a released QD-MAPPER `.json` (key `layout`)."""
    path = Path(path)
    if path.suffix == ".json":
        layout = json.loads(path.read_text())["layout"]
        return f"{path.parent.name}/{path.stem}", np.array([[tile == "@" for tile in row] for row in layout])
    return path.stem, parse_map(path.read_text())


class ValidationJobs:
    """Validation requests submitted over HTTP: stored, run in a thread each, resumed at start."""

    def __init__(self, store, validator: Validator, resolve_map) -> None:
        self.store = store
        self.validator = validator
        self._resolve_map = resolve_map

    def submit(self, request: ValidationRequest) -> int:
        """Store and start a validation; return its id."""
        total = len(request.maps) * request.instances * len(request.algorithms)
        job_id = self.store.add_validation(request.model_dump(mode="json"), total)
        self._start(job_id)
        return job_id

    def resume_unfinished(self) -> None:
        """Start again every validation that a previous coordinator did not finish."""
        for job_id in self.store.unfinished_validations():
            self._start(job_id)

    def _start(self, job_id: int) -> None:
        thread = threading.Thread(target=self._run, args=(job_id,), name=f"validation-{job_id}", daemon=True)
        thread.start()

    def _run(self, job_id: int) -> None:
        row = self.store.validation(job_id)
        request = ValidationRequest.model_validate(row.request)
        self.store.update_validation(job_id, status=JobStatus.RUNNING)
        try:
            maps = [self._resolve_map(source, index) for index, source in enumerate(request.maps)]
            rows = self.validator.run(maps, request, lambda done, total: self.store.update_validation(job_id, runs_done=done))
        except Exception as error:  # noqa: BLE001 - recorded on the job, the service lives on
            _LOG.exception("validation %d failed", job_id)
            self.store.update_validation(job_id, status=JobStatus.FAILED, error=f"{type(error).__name__}: {error}")
            return
        self.store.update_validation(job_id, status=JobStatus.DONE, report=[asdict(r) for r in rows])
