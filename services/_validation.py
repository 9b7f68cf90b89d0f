"""Validation runs (the paper's Table 3): algorithms on K fresh instances (even or far-band), or given ones, per chosen map."""

import csv
import io
import json
import logging
import threading
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Annotated, Callable

import numpy as np
import ray
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, StringConstraints, ValidationError, ValidationInfo, model_validator

from mapf import format_map, format_scen, is_connected, parse_map, parse_scen
from services._algorithms import AlgorithmRegistry
from services._cluster import ensure_ray
from services._config import (
    MAX_AGENTS,
    MAX_ALGORITHMS,
    MAX_MAP_SIDE,
    MAX_NAME_LENGTH,
    SQLITE_INTEGER_MAX,
    AlgorithmSpec,
    StoredRecordError,
    field_error,
    read_stored,
    submitted,
)
from services._environments import environment_lines
from services._settings import Settings
from services._storage import JobStatus
from services._task_window import TaskWindow, new_stop_signal
from workers import Environment, MapJob, NodeRuns, RunResult, RunStatus, SolverCommand, run_map_job_on_node, runtime_value
from workers.instances import InstanceMethod, generate_instances, instance_from_pairs, instance_to_scen_entries

_LOG = logging.getLogger("qdmapper.validation")
_run_remote = ray.remote(num_cpus=1, max_retries=1)(run_map_job_on_node)
MAX_MAP_TEXT = 40_000  # characters of a map given as text: a 128x128 map with its header and CRLFs is ~17,000
MAX_VALIDATION_RUNS = 40_000  # maps x instances x algorithms (the paper's Table 3: 12 x 200 x 1)
MAX_VALIDATION_PAIRS = 4_000_000  # maps x instances x agents: the instances held in Ray's object store at once
MAX_VALIDATION_INSTANCES = 1000  # K per map, fresh or given as scens
MAX_SCEN_TEXT = 64 * MAX_AGENTS  # characters of one given .scen: a line per agent, ~50 characters each on 128x128 maps
# The tiles of the released .json layouts (all 48 files use only these two), read as in MovingAI maps.
_RELEASED_TILES = {".": False, "@": True}
_ScenText = Annotated[str, StringConstraints(max_length=MAX_SCEN_TEXT)]


class MapSource(BaseModel):
    """A map to validate: an archive cell of an experiment, or a map given as MovingAI text."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    experiment_id: int | None = Field(None, ge=1, le=SQLITE_INTEGER_MAX, strict=True)
    cell: int | None = Field(None, ge=0, le=SQLITE_INTEGER_MAX, strict=True)
    name: str | None = Field(None, max_length=MAX_NAME_LENGTH)
    map: str | None = Field(None, max_length=MAX_MAP_TEXT, description="MovingAI .map text")
    scens: list[_ScenText] | None = Field(
        None, min_length=1, max_length=MAX_VALIDATION_INSTANCES,
        description="MovingAI .scen texts of the instances to run on `map` (instead of fresh ones)",
    )  # fmt: skip
    _free_cells: int | None = PrivateAttr(None)
    _scen_agents: tuple[int, ...] = PrivateAttr(())

    @model_validator(mode="after")
    def _one_source(self) -> "MapSource":
        from_archive = self.experiment_id is not None and self.cell is not None
        if from_archive == (self.map is not None):
            location = "map" if self.map is not None else ("cell" if self.experiment_id is not None else "experiment_id")
            raise field_error((location,), "give either experiment_id and cell, or map (MovingAI text)", None)
        if self.scens is not None and self.map is None:
            raise field_error(("scens",), "scens need the map they run on, given as text in `map`", None)
        if self.map is not None:
            obstacles = _checked_map(self.map)
            self._free_cells = int((~obstacles).sum())
            self._scen_agents = tuple(_checked_scen(text, obstacles, index) for index, text in enumerate(self.scens or ()))
        return self

    @property
    def free_cells(self) -> int | None:
        """Free cells of a map given as text (None for an archive cell)."""
        return self._free_cells

    @property
    def scen_agents(self) -> tuple[int, ...]:
        """Agents (entries) of each given scen, in order; empty without scens."""
        return self._scen_agents

    def instance_count(self, fresh: int) -> int:
        """Instances this map runs: its given scens, else ``fresh`` newly drawn ones."""
        return len(self.scens) if self.scens is not None else fresh


def _checked_map(text: str) -> np.ndarray:
    """The obstacles of a map given as text; a ``map`` field error when it cannot be validated on."""
    try:
        obstacles = parse_map(text)
    except ValueError as error:
        raise field_error(("map",), str(error), None) from error
    if max(obstacles.shape) > MAX_MAP_SIDE:
        raise field_error(("map",), f"the map is {obstacles.shape[0]}x{obstacles.shape[1]}; at most {MAX_MAP_SIDE} a side", None)
    if (~obstacles).sum() < 2:
        raise field_error(("map",), "the map has fewer than 2 free cells", None)
    if not is_connected(obstacles):
        raise field_error(("map",), "the map's free cells are not one 4-connected component", None)
    return obstacles


def _checked_scen(text: str, obstacles: np.ndarray, index: int) -> int:
    """The agents of a given .scen on its map; a ``scens.index`` field error when it cannot be run there."""

    def problem(message: str) -> ValidationError:
        return field_error(("scens", index), message, None)

    try:
        entries = parse_scen(text)
    except ValueError as error:
        raise problem(str(error)) from error
    if not entries:
        raise problem("the scen has no agents")
    if len(entries) > MAX_AGENTS:
        raise problem(f"the scen has {len(entries)} agents; at most {MAX_AGENTS}")
    height, width = obstacles.shape
    for number, entry in enumerate(entries, start=1):
        if (entry.height, entry.width) != (height, width):
            raise problem(f"agent {number} is for a {entry.width}x{entry.height} map (width x height); the map is {width}x{height}")
        for kind, (row, col) in (("start", entry.start), ("goal", entry.goal)):
            if not (0 <= row < height and 0 <= col < width) or obstacles[row, col]:
                raise problem(f"the {kind} of agent {number} (x {col}, y {row}) is not a free cell of the map")
    for kind in ("start", "goal"):
        cells = [getattr(entry, kind) for entry in entries]
        if len(set(cells)) != len(cells):
            raise problem(f"two agents share a {kind} cell")
    return len(entries)


class ValidationRequest(BaseModel):
    """Run algorithms on K fresh instances of each map (``method`` as an experiment's), or on the instances given with it.

    ``method`` left out, an archive cell's instances are drawn as its experiment drew its
    own (a far-band experiment's cells are validated on far-band instances).
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    maps: list[MapSource] = Field(min_length=1, max_length=1000)
    algorithms: list[AlgorithmSpec] = Field(min_length=1, max_length=MAX_ALGORITHMS)
    instances: int = Field(200, ge=1, le=MAX_VALIDATION_INSTANCES, strict=True,
                           description="K fresh instances per map without scens")
    method: InstanceMethod | None = Field(
        None, description="how fresh instances are drawn: even (the benchmark's buckets) or far-bands (the paper's "
                          "authors' rule), as instances.method; default: an archive cell's experiment's instances.method, "
                          "even for a map given as text",
    )  # fmt: skip
    agents: int | None = Field(None, ge=1, le=MAX_AGENTS, strict=True,
                               description="agents per instance: the first ones of a given scen; default: all a scen has")
    seed: int = Field(0, ge=0, le=2**31 - 1, strict=True)

    @model_validator(mode="after")
    def _fits(self, info: ValidationInfo) -> "ValidationRequest":
        names = [a.name for a in self.algorithms]
        if len(set(names)) != len(names):
            raise field_error(("algorithms",), f"algorithms repeat a name: {names}", names)
        for index, algorithm in enumerate(self.algorithms):
            if algorithm.work_limit is not None and submitted(info):
                message = "work_limit only applies with metric work; a validation reports success and runtime, not work"
                raise field_error(("algorithms", index, "work_limit"), message, algorithm.work_limit)
        if "method" in self.model_fields_set and all(source.scens is not None for source in self.maps) and submitted(info):
            raise field_error(("method",), "every map is given with its scens: no fresh instance is drawn", self.method)
        for index, source in enumerate(self.maps):
            if self.agents is None and source.scens is None:
                raise field_error(("agents",), f"agents is needed for maps[{index}], which has no scens", None)
            if self.agents is not None and source.free_cells is not None and self.agents > source.free_cells:
                message = f"{self.agents} agents do not fit in the {source.free_cells} free cells of maps[{index}]"
                raise field_error(("agents",), message, self.agents)
            if self.agents is not None and source.scens is not None and self.agents > min(source.scen_agents):
                message = f"{self.agents} agents, but a scen of maps[{index}] has only {min(source.scen_agents)}"
                raise field_error(("agents",), message, self.agents)
        runs = self.runs_total
        if runs > MAX_VALIDATION_RUNS:
            message = f"maps x instances x algorithms = {runs} runs; at most {MAX_VALIDATION_RUNS}"
            raise field_error(("instances",), message, self.instances)
        pairs = sum(sum(self.agents_per_instance(source)) for source in self.maps)
        if pairs > MAX_VALIDATION_PAIRS:
            message = f"maps x instances x agents = {pairs} start/goal pairs; at most {MAX_VALIDATION_PAIRS}"
            raise field_error(("instances",), message, self.instances)
        return self

    @property
    def runs_total(self) -> int:
        """Runs the request makes: the maps' instances times the algorithms."""
        return sum(source.instance_count(self.instances) for source in self.maps) * len(self.algorithms)

    def agents_per_instance(self, source: MapSource) -> list[int]:
        """Agents of each instance of a map: ``agents``, or all that each given scen has."""
        if source.scens is None:
            return [self.agents] * self.instances
        return [self.agents or count for count in source.scen_agents]


@dataclass(frozen=True)
class ValidationMap:
    """A map of a validation, resolved: its name, its obstacles, how its fresh instances are drawn.

    Attributes
    ----------
    name : str
        The name its report lines carry.
    obstacles : np.ndarray
        Boolean (height, width) grid, True = obstacle.
    instance_method : InstanceMethod | None
        The method of its fresh instances; None when it runs the scens given with it.
    """

    name: str
    obstacles: np.ndarray
    instance_method: InstanceMethod | None

    @staticmethod
    def resolved(source: MapSource, name: str, obstacles: np.ndarray, request: "ValidationRequest",
                 experiment_method: InstanceMethod | None = None) -> "ValidationMap":  # fmt: skip
        """The map of ``source``: the request's method, else its experiment's (an archive cell), else even."""
        if source.scens is not None:
            return ValidationMap(name, obstacles, None)
        return ValidationMap(name, obstacles, request.method or experiment_method or "even")


@dataclass(frozen=True)
class ValidationRow:
    """One map x algorithm line of a validation report.

    The runs of each status are counted (solved, timeout, no_solution, makespan_limit,
    failed add up to ``instances``); reports stored before the status counts were kept
    have None there. ``instance_method`` is how the map's instances came: even,
    far-bands, or given (the scens given with the map); None in reports stored before
    it was kept.
    """

    map: str
    algorithm: str
    instances: int
    solved_fraction: float
    mean_success_rate: float
    mean_runtime: float
    failed_runs: int
    solved_runs: int | None = None
    timeout_runs: int | None = None
    no_solution_runs: int | None = None
    makespan_limit_runs: int | None = None
    instance_method: str | None = None

    @staticmethod
    def from_runs(validated: ValidationMap, command: SolverCommand, runs: list[RunResult]) -> "ValidationRow":
        """Aggregate the runs of one algorithm on one map.

        The runtime is as in experiments (``runtime_value``): capped at T, unsolved = T,
        a no_solution answer its own CPU.
        """
        runtimes = [runtime_value(run, command.time_limit, command.anytime) for run in runs]

        def count(status: RunStatus) -> int:
            return sum(r.status is status for r in runs)

        return ValidationRow(
            map=validated.name,
            algorithm=command.algorithm,
            instances=len(runs),
            solved_fraction=float(np.mean([r.solved for r in runs])),
            mean_success_rate=float(np.mean([r.success_rate for r in runs])),
            mean_runtime=float(np.mean(runtimes)),
            failed_runs=count(RunStatus.FAILED),
            solved_runs=count(RunStatus.SOLVED),
            timeout_runs=count(RunStatus.TIMEOUT),
            no_solution_runs=count(RunStatus.NO_SOLUTION),
            makespan_limit_runs=count(RunStatus.MAKESPAN_LIMIT),
            instance_method=validated.instance_method or "given",
        )


COLUMNS = (
    "map", "algorithm", "instances", "solved_fraction", "mean_success_rate", "mean_runtime",
    "solved_runs", "timeout_runs", "no_solution_runs", "makespan_limit_runs", "failed_runs", "instance_method",
)  # fmt: skip


def report_csv(rows: list[ValidationRow]) -> str:
    """A validation report as CSV."""
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(COLUMNS)
    for row in rows:
        writer.writerow([getattr(row, column) for column in COLUMNS])
    return buffer.getvalue()


@dataclass
class ValidationReport:
    """A validation's report lines and the worker environments its runs were made in.

    ``environments`` has one entry per distinct environment: ``fingerprint``,
    ``instances`` (map instances run under it, every algorithm on each), ``nodes`` and
    ``record``; instances whose task Ray lost are in none.
    """

    rows: list[ValidationRow]
    environments: list[dict]


class EnvironmentTally:
    """The distinct worker environments of a validation's tasks, with the instances and nodes of each."""

    def __init__(self) -> None:
        self._seen: dict[str, tuple[Environment, int, set[str]]] = {}

    def add(self, outcome: NodeRuns) -> None:
        """Count one finished task."""
        environment, count, nodes = self._seen.get(outcome.environment.fingerprint, (outcome.environment, 0, set()))
        self._seen[environment.fingerprint] = (environment, count + 1, nodes | {outcome.node})

    def entries(self) -> list[dict]:
        """One entry per environment, in fingerprint order (see :class:`ValidationReport`)."""
        return [
            {"fingerprint": fp, "role": "worker", "instances": count, "nodes": sorted(nodes), "record": env.record}
            for fp, (env, count, nodes) in sorted(self._seen.items())
        ]  # fmt: skip


def report_text(rows: list[ValidationRow], environments: Sequence[dict] = ()) -> str:
    """A validation report as an aligned text table, then the worker environments that made it (if given)."""
    counts = (("solved", "solved_runs"), ("timeout", "timeout_runs"), ("no_sol", "no_solution_runs"),
              ("M", "makespan_limit_runs"))  # fmt: skip
    header = (
        f"{'map':<28} {'algorithm':<10} {'K':>5} {'instances':<9} {'solved':>7} {'agent SR':>8} {'runtime s':>9} "
        + " ".join(f"{label:>7}" for label, _ in counts) + f" {'failed':>6}"
    )
    lines = [header, "-" * len(header)]
    for r in rows:
        shown = " ".join(f"{'-' if getattr(r, field) is None else getattr(r, field):>7}" for _, field in counts)
        lines.append(
            f"{r.map[:28]:<28} {r.algorithm:<10} {r.instances:>5} {r.instance_method or '-':<9} {100 * r.solved_fraction:>6.1f}% "
            f"{100 * r.mean_success_rate:>7.1f}% {r.mean_runtime:>9.3f} {shown} {r.failed_runs:>6}"
        )
    if environments:
        lines += ["", *environment_lines(environments, "instances")]
    return "\n".join(lines)


class ValidationRunner:
    """Runs validation requests on Ray, one task per (map, instance), and aggregates them.

    A task Ray loses (its worker died beyond Ray's retry) gives failed runs with the
    reason, as a crashed solver does; the validation goes on.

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

    def run(self, maps: list[ValidationMap], request: ValidationRequest,
            progress: Callable[[int, int], None] | None = None,
            should_stop: Callable[[], bool] = lambda: False) -> ValidationReport | None:  # fmt: skip
        """Validate the resolved maps of ``request.maps``, in order; ``progress(done, total)`` is called as runs finish.

        Returns None once ``should_stop()`` is true (the runs under way are told to stop).
        """
        progress = progress or (lambda done, total: None)
        ensure_ray(self.settings)
        commands = tuple(self.registry.command(spec) for spec in request.algorithms)
        # (map index, instance number, agents, job) per task under way or waiting for a CPU.
        stop = new_stop_signal()
        window: TaskWindow[tuple[int, int, int, MapJob]] = TaskWindow(lambda item: _run_remote.remote(item[3]), stop=stop, job="validation")
        results, total, done = {}, 0, 0
        tally = EnvironmentTally()

        def collect(timeout: float) -> None:
            nonlocal done
            if not window.pending:
                return
            ready, _ = ray.wait(list(window.pending), num_returns=min(len(window.pending), 16), timeout=timeout)
            for ref in ready:
                map_index, number, agents, _ = window.pop(ref)
                results[(map_index, number)] = _task_runs(ref, commands, agents, tally)
                done += len(commands)

        for map_index, (validated, source) in enumerate(zip(maps, request.maps)):
            if should_stop():  # generating a thousand maps' instances takes minutes of this process's CPU
                window.abandon()
                return None
            map_text = format_map(validated.obstacles)
            agents = request.agents_per_instance(source)
            for number, scen in enumerate(self._scens(source, validated, request, map_index)):
                job = MapJob(map_text, (scen,), agents[number], request.seed + number, commands, stop)
                window.add((map_index, number, agents[number], job))
                total += len(commands)
            collect(timeout=0)  # the workers go on while the next maps' instances are generated
        while len(window):
            if should_stop():
                window.abandon()
                return None
            collect(timeout=1.0)
            progress(done, total)
        rows = []
        for map_index, (validated, source) in enumerate(zip(maps, request.maps)):
            count = source.instance_count(request.instances)
            runs = [run for number in range(count) for run in results[(map_index, number)]]
            for command in commands:
                own = [run for run in runs if run.algorithm == command.algorithm]
                rows.append(ValidationRow.from_runs(validated, command, own))
        return ValidationReport(rows, tally.entries())

    @staticmethod
    def _scens(source: MapSource, validated: ValidationMap, request: ValidationRequest, map_index: int) -> list[str]:
        """The .scen texts a map runs: the ones given with it, else fresh instances by its method."""
        if validated.instance_method is None:
            return list(source.scens)
        obstacles = validated.obstacles
        instances = generate_instances(validated.instance_method, obstacles, request.agents, request.instances,
                                       request.seed + map_index)  # fmt: skip
        return [format_scen(instance_to_scen_entries(instance, f"{validated.name}.map", obstacles)) for instance in instances]


def _task_runs(ref, commands: tuple[SolverCommand, ...], agents: int, tally: EnvironmentTally) -> list[RunResult]:
    """The runs of one finished validation task (its environment counted); failed runs with the reason if Ray lost it."""
    try:
        outcome = ray.get(ref)
    except Exception as error:  # noqa: BLE001 - whatever Ray raised, the instance was not run
        reason = f"lost task: {type(error).__name__}: {error}"[:2000]
        return [
            RunResult.failed(command.algorithm, 0, agents, reason, system=True)
            for command in commands
        ]  # fmt: skip
    tally.add(outcome)
    return outcome.runs


def read_map_file(path: Path) -> tuple[str, np.ndarray]:
    """A map from a MovingAI `.map` file or a released QD-MAPPER `.json` (key `layout`)."""
    path = Path(path)
    if path.suffix == ".json":
        return f"{path.parent.name}/{path.stem}", _released_obstacles(json.loads(path.read_text()))
    return path.stem, parse_map(path.read_text())


def read_stored_scens(path: Path) -> tuple[str, ...]:
    """The instances a released QD-MAPPER `.json` stores, as MovingAI .scen texts, in the file's order.

    The file's `start` and `goal` hold one list per instance of flattened cell ids
    ``row * n_col + col``, agent by agent; the scens keep that agent order, with the
    benchmark's octile distance and bucket columns.

    Raises
    ------
    ValueError
        For a `.map` file (it stores no instances), or a file whose instances are not
        lists of distinct-free-cell ids of its map; the message names the key.
    """
    path = Path(path)
    if path.suffix != ".json":
        raise ValueError(f"{path.name} stores no instances (only the released .json maps do)")
    record = json.loads(path.read_text())
    obstacles = _released_obstacles(record)
    height, width = obstacles.shape
    if (record.get("n_row"), record.get("n_col")) != (height, width):
        raise ValueError(f"n_row x n_col = {record.get('n_row')} x {record.get('n_col')}, but the layout is {height} x {width}")
    starts, goals = record.get("start"), record.get("goal")
    if not isinstance(starts, list) or not isinstance(goals, list) or len(starts) != len(goals) or not starts:
        raise ValueError("`start` and `goal` must be lists of as many instances, at least one")
    scens = []
    for number, (start_ids, goal_ids) in enumerate(zip(starts, goals)):
        cells = [_cells(ids, f"{key}[{number}]", height, width) for key, ids in (("start", start_ids), ("goal", goal_ids))]
        try:
            instance = instance_from_pairs(obstacles, *cells)
        except ValueError as error:
            raise ValueError(f"instance {number}: {error}") from error
        scens.append(format_scen(instance_to_scen_entries(instance, f"{path.stem}.map", obstacles)))
    return tuple(scens)


def _released_obstacles(record: dict) -> np.ndarray:
    """The obstacles of a released map record (`layout`: rows of `.` free and `@` blocked).

    Raises
    ------
    ValueError
        Without a `layout` of equal-length rows, or for a tile other than `.` and `@`
        (naming its row and column): an unknown tile is not guessed free or blocked.
    """
    layout = record.get("layout") if isinstance(record, dict) else None
    if not isinstance(layout, list) or not layout or not all(isinstance(row, str) for row in layout):
        raise ValueError("no `layout` (a list of rows of '.' and '@')")
    if len({len(row) for row in layout}) != 1:
        raise ValueError("the `layout` rows differ in length")
    for row_index, row in enumerate(layout):
        col = next((col for col, tile in enumerate(row) if tile not in _RELEASED_TILES), None)
        if col is not None:
            raise ValueError(f"`layout` row {row_index}, col {col}: unknown tile {row[col]!r} (free '.', blocked '@')")
    return np.array([[_RELEASED_TILES[tile] for tile in row] for row in layout], dtype=bool)


def _cells(ids, key: str, height: int, width: int) -> list[tuple[int, int]]:
    """(row, col) cells of flattened ids ``row * width + col``; ValueError naming ``key`` if they are not on the map."""
    if not isinstance(ids, list) or not all(isinstance(cell, int) and not isinstance(cell, bool) for cell in ids):
        raise ValueError(f"`{key}` must be a list of integer cell ids")
    outside = [cell for cell in ids if not 0 <= cell < height * width]
    if outside:
        raise ValueError(f"`{key}` has cell id {outside[0]}, outside the {height} x {width} map (0..{height * width - 1})")
    return [divmod(cell, width) for cell in ids]


#: Validations that run at once; the others wait, queued (each generates its maps'
#: instances in the coordinator's process before its runs go to the workers).
MAX_RUNNING_VALIDATIONS = 2


class ValidationJobs:
    """Validation requests submitted over HTTP: stored, run in a thread each once started, cancellable.

    Until :meth:`start` (a coordinator that serves without running jobs never calls it)
    a submitted validation stays queued; ``start`` runs every one not finished, at most
    :data:`MAX_RUNNING_VALIDATIONS` at once. ``resolve_map(source, index, request)``
    gives a job's maps when it starts (an archive cell's map is read then).
    """

    def __init__(self, store, validator: ValidationRunner,
                 resolve_map: Callable[[MapSource, int, ValidationRequest], ValidationMap]) -> None:  # fmt: skip
        self.store = store
        self.validator = validator
        self._resolve_map = resolve_map
        self._started = False
        self._running = threading.BoundedSemaphore(MAX_RUNNING_VALIDATIONS)
        # Status changes of a job and its cancellation are made under one lock, so a
        # cancelled job is never marked running or done afterwards.
        self._lock = threading.Lock()
        self._cancelled: set[int] = set()

    def submit(self, request: ValidationRequest) -> int:
        """Store a validation and run it if started (else it stays queued); return its id."""
        # Under the lock with start(): a job is started by one of the two, never both.
        with self._lock:
            job_id = self.store.add_validation(request.model_dump(mode="json"), request.runs_total)
            started = self._started
        if started:
            self._start(job_id)
        return job_id

    def start(self) -> None:
        """Run every validation not finished (queued here, or left by a previous coordinator), and those submitted from now on."""
        with self._lock:
            self._started = True
            unfinished = self.store.unfinished_validations()
        for job_id in unfinished:
            self._start(job_id)

    def cancel(self, job_id: int) -> None:
        """Cancel a queued or running validation (its runs under way are cancelled); a finished one stays."""
        with self._lock:
            if self.store.validation(job_id).status in (JobStatus.QUEUED, JobStatus.RUNNING):
                self._cancelled.add(job_id)
                self.store.update_validation(job_id, status=JobStatus.CANCELLED)

    def _start(self, job_id: int) -> None:
        thread = threading.Thread(target=self._run, args=(job_id,), name=f"validation-{job_id}", daemon=True)
        thread.start()

    def _set_status(self, job_id: int, status: JobStatus, **values) -> bool:
        """Move a job on unless it was cancelled; whether it moved."""
        with self._lock:
            if job_id in self._cancelled or self.store.validation(job_id).status is JobStatus.CANCELLED:
                return False
            self.store.update_validation(job_id, status=status, **values)
            return True

    def _run(self, job_id: int) -> None:
        with self._running:
            self._run_now(job_id)

    def _run_now(self, job_id: int) -> None:
        row = self.store.validation(job_id)
        if row is None:  # cancelled and deleted before it started
            return
        try:
            request = read_stored(ValidationRequest, row.request, f"request of validation {job_id}")
        except StoredRecordError as error:
            self._set_status(job_id, JobStatus.FAILED, error=str(error))
            return
        if not self._set_status(job_id, JobStatus.RUNNING):
            return
        try:
            maps = [self._resolve_map(source, index, request) for index, source in enumerate(request.maps)]
            report = self.validator.run(maps, request, lambda done, total: self.store.update_validation(job_id, runs_done=done),
                                        should_stop=lambda: job_id in self._cancelled)  # fmt: skip
        except Exception as error:  # noqa: BLE001 - recorded on the job, the service lives on
            _LOG.exception("validation %d failed", job_id)
            self._set_status(job_id, JobStatus.FAILED, error=f"{type(error).__name__}: {error}")
            return
        if report is not None:
            used = [{key: entry[key] for key in ("fingerprint", "instances", "nodes")} for entry in report.environments]
            # The records and the row naming them in one transaction: a delete in between would drop unnamed records.
            self._set_status(job_id, JobStatus.DONE, report=[asdict(r) for r in report.rows], environments=used,
                             records=[Environment.of(entry["record"]) for entry in report.environments])
