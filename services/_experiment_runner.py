"""Running one experiment: the CMA-MAE loop with Ray evaluations, storage and resume."""

import hashlib
import logging
import os
import pickle
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import ray
from sqlalchemy import func, select

from mapf import format_map
from services._algorithms import AlgorithmRegistry
from services._cluster import ensure_ray
from services._config import ExperimentConfig, read_stored
from services._search import MapSearch
from services._settings import Settings
from services._storage import ArchiveCellRow, EvaluationRow, JobStatus, RunRow, Store, utcnow
from services._task_window import TaskWindow, new_stop_signal
from services.generator import NCAGenerator, seed_map
from workers import (
    Environment,
    EvaluationOutcome,
    EvaluationSpec,
    MetricSpec,
    ObjectiveRule,
    current_environment,
    evaluate_map_on_node,
    record_differences,
)
from workers.measures import MazeReference, MeasureSet, TileReference

_LOG = logging.getLogger("qdmapper.runner")
_WAIT_SECONDS = 1.0
_evaluate_remote = ray.remote(num_cpus=1, max_retries=1)(evaluate_map_on_node)


def evaluation_seed(experiment_seed: int, iteration: int, batch_index: int) -> int:
    """A stable per-map seed for instances and solvers (independent of scheduling order)."""
    digest = hashlib.blake2b(f"{experiment_seed}:{iteration}:{batch_index}".encode(), digest_size=4).digest()
    return int.from_bytes(digest, "little") & 0x7FFFFFFF


def build_measure_set(config: ExperimentConfig, settings: Settings) -> MeasureSet:
    """The map measures of an experiment (all but ``agents``), with their references.

    The paper's ``tile_kl`` compares against the shipped reference its measure names
    (``maze`` by default). The padded tile KL and the WL KL compare against the maps of
    ``settings.reference_maps`` when set, else the generated perfect mazes (cached in
    ``settings.cache_dir``).
    """
    map_names = [m.name for m in config.measures if m.name != "agents"]
    reference = None
    if {"tile_kl_padded", "wl_kl"} & set(map_names):
        if settings.reference_maps is not None:
            reference = MazeReference.from_folder(settings.reference_maps)
        else:
            reference = MazeReference.generated(cache_dir=settings.cache_dir)
    # Only tile_kl may name a reference (MeasureSpec checks it).
    tile_reference = TileReference.load(next((m.reference for m in config.measures if m.reference), "maze"))
    return MeasureSet(map_names, reference, tile_reference)


def build_objective_rule(config: ExperimentConfig, registry: AlgorithmRegistry) -> ObjectiveRule:
    """How an experiment's maps are scored and shown, from its config and the registered algorithms."""
    commands = [registry.command(spec) for spec in config.algorithms]
    # Compared algorithms share one RSR constant C (from the largest makespan limit), so
    # that |r_A - r_B| does not pick up a difference of constants; and so do maps with
    # other agent counts (from the most agents), or an unsolved map with more agents
    # would outrank every map with fewer in its archive cell, whatever their SR.
    shared_makespan = max(command.makespan_limit for command in commands)
    metrics = tuple(
        MetricSpec(
            metric=config.objective.metric or registry.info(spec.name).metric,
            time_limit=command.time_limit,
            makespan_limit=shared_makespan,
            work_limit=spec.work_limit,
            anytime=command.anytime,
            constant_agents=config.instances.max_agents,
        )
        for spec, command in zip(config.algorithms, commands)
    )
    objective = config.objective
    names = tuple(a.name for a in config.algorithms)
    return ObjectiveRule(objective.realization, objective.direction, objective.target, names, metrics)


def build_evaluation_spec(config: ExperimentConfig, registry: AlgorithmRegistry, settings: Settings) -> EvaluationSpec:
    """The per-map evaluation recipe of an experiment (measures: :func:`build_measure_set`)."""
    names = tuple(m.name for m in config.measures)
    return EvaluationSpec(
        obstacle_bounds=config.map.obstacle_bounds,
        repair_time_limit=config.repair.time_limit,
        instance_count=config.instances.count,
        instance_method=config.instances.method,
        commands=tuple(registry.command(spec) for spec in config.algorithms),
        rule=build_objective_rule(config, registry),
        measure_names=names,
        map_measures=build_measure_set(config, settings),
    )


class SolutionDecoder:
    """Splits a CMA-MAE solution into NCA parameters and, if searched, the agent count.

    The agent count is the solution's last entry, clipped to [-1, 1] and mapped
    linearly onto ``instances.agents_range`` (x0 = 0 starts at its middle).
    """

    def __init__(self, config: ExperimentConfig, nca_params: int) -> None:
        self.nca_params = nca_params
        self.agents_range = config.instances.agents_range
        self.fixed_agents = config.instances.agents

    @property
    def solution_dim(self) -> int:
        """Length of a CMA-MAE solution."""
        return self.nca_params + (1 if self.agents_range else 0)

    def nca(self, solutions: np.ndarray) -> np.ndarray:
        """The NCA parameter block of each solution."""
        return solutions[:, : self.nca_params]

    def agents(self, solution: np.ndarray) -> int:
        """The number of agents a solution's instances get."""
        if self.agents_range is None:
            return self.fixed_agents
        low, high = self.agents_range
        share = (float(np.clip(solution[-1], -1.0, 1.0)) + 1.0) / 2.0
        return int(round(low + share * (high - low)))


@dataclass(frozen=True)
class StoredResult:
    """What the search is told about one stored evaluation."""

    evaluation_id: int
    success: bool
    objective: float | None
    measures: list[float]


@dataclass
class EmitterBatch:
    """One emitter's asked batch of one round: its maps, and their results as they are stored.

    Map ``j`` of emitter ``e`` is stored as (iteration ``round``, batch index
    ``e * batch_size + j``), the position it has in the round's concatenated ask.
    """

    emitter: int
    round: int
    first_index: int
    solutions: np.ndarray
    maps: np.ndarray
    agents: list[int]
    results: dict[int, StoredResult] = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        """True when every map of the batch is stored."""
        return len(self.results) == len(self.solutions)

    def params(self, j: int) -> bytes:
        """Map ``j``'s parameter vector as stored."""
        return np.asarray(self.solutions[j], dtype=np.float32).tobytes()


class ResumeConflict(RuntimeError):
    """The database holds an evaluation the search, replayed from the database, does not ask."""


class SystemFailures(RuntimeError):
    """Too many maps of one round failed for the system's reasons: the experiment is not a result."""


def _set_aside(checkpoint: Path) -> Path:
    """Where a checkpoint the database contradicts is kept (for a person to look at), out of the resume's way."""
    return checkpoint.with_suffix(".stale")


class ExperimentRunner:
    """Runs experiments stored in a :class:`Store`, resumable, one call per experiment.

    Each emitter's batch is shipped as soon as it is asked and told as soon as its maps
    and every batch before it in the search's fixed tell order are in
    (:meth:`MapSearch.next_to_tell`), so one slow map stalls the others by at most one
    round and the archive does not depend on timing or the number of workers. A map
    whose evaluation failed for the system's reasons (solver missing or refusing its
    command line, lost task) is evaluated again up to ``system_retries`` times; stored
    as such a failure it is never a result, and more than ``system_failure_share`` of a
    round's maps failing so ends the experiment ``failed``.

    Parameters
    ----------
    store : Store
        The database.
    settings : Settings
        Data directory, Ray address.
    registry : AlgorithmRegistry
        The algorithms this coordinator can run.
    system_retries : int
        Further attempts at a map after a system failure.
    system_failure_share : float
        Share of a round's maps that may fail for the system's reasons.
    """

    def __init__(self, store: Store, settings: Settings, registry: AlgorithmRegistry,
                 system_retries: int = 2, system_failure_share: float = 0.2) -> None:
        self.store = store
        self.settings = settings
        self.registry = registry
        self.system_retries = system_retries
        self.system_failure_share = system_failure_share

    def checkpoint_path(self, experiment_id: int) -> Path:
        """Where the search of an experiment is saved after each round."""
        return self.settings.checkpoint_dir / f"experiment-{experiment_id}.pkl"

    def checkpoint_files(self, experiment_id: int) -> tuple[Path, Path]:
        """The files kept for an experiment's search: its checkpoint, and the one a resume set aside as stale."""
        checkpoint = self.checkpoint_path(experiment_id)
        return checkpoint, _set_aside(checkpoint)

    def run(
        self,
        experiment_id: int,
        should_stop: Callable[[], bool] = lambda: False,
        finalize: Callable[[int, JobStatus], None] | None = None,
        report_load: Callable[[int], None] = lambda in_flight: None,
    ) -> JobStatus:
        """Run (or resume) an experiment until done, cancelled, failed or asked to stop.

        On ``should_stop`` the experiment goes back to the queue, to be resumed later.
        ``finalize(experiment_id, status)`` (e.g. exporting result files) runs before a
        done or cancelled experiment is marked so, so whoever sees the final status also
        sees its files.
        ``report_load`` is told how many maps are under way whenever that changes.
        """
        try:
            status = self._run(experiment_id, should_stop, report_load)
            if finalize is not None and status in (JobStatus.DONE, JobStatus.CANCELLED):
                finalize(experiment_id, status)
        except Exception as error:  # noqa: BLE001 - any failure is recorded, the service lives on
            _LOG.exception("experiment %d failed", experiment_id)
            self.store.update_experiment(
                experiment_id, status=JobStatus.FAILED, error=f"{type(error).__name__}: {error}", finished_at=utcnow()
            )
            return JobStatus.FAILED
        finally:
            report_load(0)
        values = {"status": status}
        if status is not JobStatus.QUEUED:
            values["finished_at"] = utcnow()
        self.store.update_experiment(experiment_id, **values)
        return status

    def _run(self, experiment_id: int, should_stop: Callable[[], bool], report_load: Callable[[int], None]) -> JobStatus:
        row = self.store.experiment(experiment_id)
        config = read_stored(ExperimentConfig, row.config, f"config of experiment {experiment_id}")
        generator = NCAGenerator(config.generator.iterations, config.generator.hidden_channels)
        seed = seed_map(config.map.height, config.map.width)
        checkpoint = self.checkpoint_path(experiment_id)
        checkpoint.parent.mkdir(parents=True, exist_ok=True)
        decoder = SolutionDecoder(config, generator.num_params)
        search = self._load_search(experiment_id, config, decoder.solution_dim, checkpoint)
        ensure_ray(self.settings)
        self.store.add_coordinator_environment(experiment_id, current_environment())
        stop = new_stop_signal()
        spec_ref = ray.put(replace(build_evaluation_spec(config, self.registry, self.settings), stop=stop))
        rounds = config.search.iterations
        failures = SystemFailureCount(self.store, experiment_id, config.search.maps_per_iteration, self.system_failure_share)
        environments = EnvironmentWatch(experiment_id, self.store.environments_of(experiment_id))
        batches: dict[int, EmitterBatch] = {}
        # (batch, map index in it, attempt) per map under way or waiting for a CPU.
        window: TaskWindow[tuple[EmitterBatch, int, int]] = TaskWindow(
            lambda item: self._submit(item[0], item[1], spec_ref, config.seed), stop=stop, job=f"experiment {experiment_id}")

        def open_batch(emitter: int) -> None:
            solutions = search.pending(emitter)
            if solutions is None:
                solutions = search.ask_emitter(emitter)
            batch = EmitterBatch(
                emitter=emitter,
                round=search.batches_told(emitter),
                first_index=emitter * config.search.batch_size,
                solutions=solutions,
                maps=generator.generate(decoder.nca(solutions), seed),
                agents=[decoder.agents(solution) for solution in solutions],
            )
            batches[emitter] = batch
            stored = self.store.evaluations_of_iteration(experiment_id, batch.round)
            for j in range(len(solutions)):
                row = stored.get(batch.first_index + j)
                if row is None:
                    window.add((batch, j, 0))
                elif row.params != batch.params(j):
                    raise ResumeConflict(
                        f"the database's evaluation {row.id} (iteration {batch.round}, map {batch.first_index + j}) was "
                        "made from other parameters than the search, replayed from the database, asks for: it comes "
                        "from another config or code version; start the experiment anew"
                    )
                else:
                    batch.results[j] = StoredResult(row.id, row.success, row.objective, row.measures)

        for emitter in range(len(search.emitters)):
            if search.batches_told(emitter) < rounds:
                open_batch(emitter)
        while True:
            while (batch := batches.get(search.next_to_tell())) is not None and batch.complete:
                self._tell(experiment_id, search, batch)
                del batches[batch.emitter]
                if search.batches_told(batch.emitter) < rounds:
                    open_batch(batch.emitter)
                if batch.emitter == len(search.emitters) - 1:
                    # A round boundary: no batch of the next round is told yet, so the
                    # saved search (its asked batches with it) is the same however the
                    # evaluations interleaved.
                    search.save(checkpoint)
                    self._log_progress(experiment_id, search, rounds)
            report_load(len(window.pending))
            if not batches:
                return JobStatus.DONE
            if self._cancel_requested(experiment_id) or should_stop():
                window.abandon()
                return JobStatus.CANCELLED if self._cancel_requested(experiment_id) else JobStatus.QUEUED
            for ref, outcome in _finished(list(window.pending)):
                batch, j, attempt = window.pop(ref)
                if isinstance(outcome, str):
                    outcome = EvaluationOutcome(batch.maps[j], batch.agents[j], failure_reason=outcome, system_failure=True)
                if outcome.system_failure and attempt < self.system_retries:
                    _LOG.warning("experiment %d: map %d of iteration %d: %s; evaluating it again",
                                 experiment_id, batch.first_index + j, batch.round, outcome.failure_reason)  # fmt: skip
                    window.add((batch, j, attempt + 1))
                    continue
                evaluation_id = self._store_outcome(experiment_id, batch, j, config.seed, outcome)
                environments.see(outcome.environment)
                batch.results[j] = StoredResult(evaluation_id, outcome.success, outcome.objective, outcome.measures or [])
                if outcome.system_failure:
                    problem = failures.add(batch.round, outcome.failure_reason)
                    if problem:
                        window.abandon()
                        raise SystemFailures(problem)

    def _load_search(self, experiment_id: int, config: ExperimentConfig, solution_dim: int, checkpoint: Path) -> MapSearch:
        """The saved search, or a fresh one replayed from the database when the two disagree."""
        if not checkpoint.exists():
            return MapSearch(config, solution_dim)
        try:
            search = MapSearch.load(checkpoint)
            problem = CheckpointAudit(self.store, experiment_id, config.search.batch_size).problem(search)
        except (OSError, EOFError, pickle.UnpicklingError, AttributeError, RuntimeError) as error:
            problem = f"the checkpoint cannot be read ({type(error).__name__}: {error})"
        if problem is None:
            if search.iteration:
                _LOG.info("experiment %d: resuming at iteration %d", experiment_id, search.iteration)
            return search
        stale = _set_aside(checkpoint)
        os.replace(checkpoint, stale)
        message = (f"resume: the checkpoint and the database disagree: {problem}; going on from the database "
                   f"(the search is replayed from its stored evaluations; the checkpoint is kept as {stale.name})")  # fmt: skip
        _LOG.warning("experiment %d: %s", experiment_id, message)
        self.store.update_experiment(experiment_id, error=message)
        return MapSearch(config, solution_dim)

    def _submit(self, batch: EmitterBatch, j: int, spec_ref, experiment_seed: int) -> ray.ObjectRef:
        map_seed = evaluation_seed(experiment_seed, batch.round, batch.first_index + j)
        return _evaluate_remote.remote(batch.maps[j], spec_ref, map_seed, batch.agents[j])

    def _store_outcome(self, experiment_id: int, batch: EmitterBatch, j: int, experiment_seed: int,
                       outcome: EvaluationOutcome) -> int:
        index = batch.first_index + j
        evaluation = EvaluationRow(
            experiment_id=experiment_id,
            iteration=batch.round,
            batch_index=index,
            params=batch.params(j),
            success=outcome.success,
            failure_reason=outcome.failure_reason[:2000],
            system_failure=outcome.system_failure,
            raw_map=format_map(outcome.raw_map),
            repaired_map=None if outcome.repaired_map is None else format_map(outcome.repaired_map),
            repair=outcome.repair,
            instance_seed=evaluation_seed(experiment_seed, batch.round, index),
            scens=list(outcome.scen_texts),
            objective=outcome.objective,
            metric=next(iter(outcome.per_algorithm.values()), {}).get("metric"),
            measures=outcome.measures or [],
            per_algorithm=outcome.per_algorithm,
            details=outcome.details,
            agents=outcome.agents,
            timings=outcome.timings,
            node=outcome.node,
        )
        runs = [
            RunRow.from_result(r) for r in outcome.runs
        ]
        return self.store.add_evaluation(evaluation, runs, outcome.environment)

    def _tell(self, experiment_id: int, search: MapSearch, batch: EmitterBatch) -> None:
        """Tell one emitter's stored results to the search and publish the archive."""
        ordered = [batch.results[j] for j in range(len(batch.solutions))]
        succeeded = np.array([result.success for result in ordered])
        objectives = np.array([result.objective if result.success else np.nan for result in ordered], dtype=np.float64)
        dim = len(search.archive.dims)
        measures = np.array(
            [np.asarray(r.measures, dtype=np.float64) if r.success else np.full(dim, np.nan) for r in ordered]
        ).reshape(len(ordered), dim)
        search.tell_emitter(batch.emitter, objectives, measures, succeeded, np.array([r.evaluation_id for r in ordered]))
        elites = search.elites()
        cells = [
            ArchiveCellRow(
                experiment_id=experiment_id,
                cell_index=int(index),
                grid_index=[int(v) for v in search.result_archive.int_to_grid_index([index])[0]],
                measures=[float(v) for v in measures_row],
                objective=float(objective),
                evaluation_id=int(evaluation_id),
            )
            for index, objective, measures_row, evaluation_id in zip(
                elites["index"], elites["objective"], elites["measures"], elites["evaluation_id"]
            )
        ]
        stats = search.stats()
        self.store.replace_archive(
            experiment_id,
            cells,
            iterations_done=search.iteration,
            qd_score=stats.qd_score,
            coverage=stats.coverage,
            best_objective=stats.best_objective,
            clipping={"elites": asdict(stats.clipped), "evaluated": asdict(stats.evaluated_clipped)},
        )

    def _cancel_requested(self, experiment_id: int) -> bool:
        return bool(self.store.experiment(experiment_id).cancel_requested)

    def _log_progress(self, experiment_id: int, search: MapSearch, total_iterations: int) -> None:
        row = self.store.experiment(experiment_id)
        stats = search.stats()
        rate = evaluation_rate(row)
        remaining = row.evaluations_total - row.evaluations_done
        eta = f"{remaining / rate:.0f} s" if rate else "?"
        _LOG.info(
            "experiment %d: iteration %d/%d, %d/%d maps, %.2f maps/s, ETA %s, coverage %.1f%%, QD score %.4g, best %s",
            experiment_id, search.iteration, total_iterations, row.evaluations_done, row.evaluations_total,
            rate or 0.0, eta, 100 * stats.coverage, stats.qd_score, stats.best_objective,
        )  # fmt: skip


def _finished(refs: list) -> list[tuple[object, EvaluationOutcome | str]]:
    """The tasks among ``refs`` that end within a second, with their outcomes.

    A task that raised (a lost or crashed worker) gives the reason
    instead: its map was not evaluated, a system failure.
    """
    ready, rest = ray.wait(refs, num_returns=1, timeout=_WAIT_SECONDS)
    if ready and rest:
        ready += ray.wait(rest, num_returns=len(rest), timeout=0)[0]
    finished = []
    for ref in ready:
        try:
            finished.append((ref, ray.get(ref)))
        except Exception as error:  # noqa: BLE001 - whatever Ray raised, the map is not evaluated
            finished.append((ref, f"lost task: {type(error).__name__}: {error}"[:2000]))
    return finished


class EnvironmentWatch:
    """Warns once per new worker environment of an experiment that differs from its first one.

    Maps evaluated under another solver build, other library versions or another CPU
    are not comparable with the rest (the runtime objective least of all); the log
    says what differs, ``/experiments/{id}/environments`` has the records.

    Parameters
    ----------
    experiment_id : int
        The experiment watched.
    stored : list of dict
        Its environments stored so far (:meth:`Store.environments_of`), for a resumed run.
    """

    def __init__(self, experiment_id: int, stored: list[dict]) -> None:
        self.experiment_id = experiment_id
        self.records = {entry["fingerprint"]: entry["record"] for entry in stored if entry["role"] == "worker"}

    def see(self, environment: Environment | None) -> None:
        """Note the environment of a stored evaluation; log a warning if it is a new one unlike the first."""
        if environment is None or environment.fingerprint in self.records:
            return
        if self.records:
            first = next(iter(self.records.values()))
            _LOG.warning("experiment %d: maps now also come from a worker environment that differs in %s from the "
                         "first; such maps are not evaluated alike (see /experiments/%d/environments)",
                         self.experiment_id, "; ".join(record_differences(first, environment.record)),
                         self.experiment_id)  # fmt: skip
        self.records[environment.fingerprint] = environment.record


class SystemFailureCount:
    """Maps of each round stored as system failures, against the share a round may have.

    Parameters
    ----------
    store : Store
        Where the rounds' earlier failures are read (a resumed run counts them too).
    experiment_id : int
        The experiment.
    maps_per_round : int
        Maps in one round (emitters x batch size).
    share : float
        The share of a round's maps that may fail so.
    """

    def __init__(self, store: Store, experiment_id: int, maps_per_round: int, share: float) -> None:
        self.limit = share * maps_per_round
        self.maps_per_round = maps_per_round
        self.share = share
        query = (
            select(EvaluationRow.iteration, func.count())
            .where(EvaluationRow.experiment_id == experiment_id, EvaluationRow.system_failure.is_(True))
            .group_by(EvaluationRow.iteration)
        )
        with store.session() as session:
            self.counts = {int(round_): int(count) for round_, count in session.execute(query)}

    def add(self, round_: int, reason: str) -> str | None:
        """Count one more failure in ``round_``; why the experiment must stop, or None."""
        self.counts[round_] = self.counts.get(round_, 0) + 1
        if self.counts[round_] <= self.limit:
            return None
        return (f"{self.counts[round_]} of the {self.maps_per_round} maps of iteration {round_} failed for the "
                f"system's reasons (more than {self.share:.0%}), the last: {reason}")  # fmt: skip


class CheckpointAudit:
    """Checks a loaded search against the evaluations the database holds.

    They agree when every batch the search was told is stored whole, every elite of
    its result archive is a stored evaluation of the same parameters, and every stored
    map of a batch it has asked holds that batch's parameters.
    """

    def __init__(self, store: Store, experiment_id: int, batch_size: int) -> None:
        query = select(EvaluationRow.id, EvaluationRow.iteration, EvaluationRow.batch_index, EvaluationRow.params).where(
            EvaluationRow.experiment_id == experiment_id
        )
        with store.session() as session:
            rows = list(session.execute(query))
        self.by_slot = {(int(r.iteration), int(r.batch_index)): r.params for r in rows}
        self.by_id = {int(r.id): r.params for r in rows}
        self.batch_size = batch_size

    def problem(self, search: MapSearch) -> str | None:
        """What disagrees, or None."""
        for emitter in range(len(search.emitters)):
            first = emitter * self.batch_size
            for round_ in range(search.batches_told(emitter)):
                missing = [first + j for j in range(self.batch_size) if (round_, first + j) not in self.by_slot]
                if missing:
                    return f"the checkpoint was told maps {missing} of iteration {round_}, which the database does not hold"
            asked = search.pending(emitter)
            if asked is None:
                continue
            round_ = search.batches_told(emitter)
            for j, solution in enumerate(asked):
                stored = self.by_slot.get((round_, first + j))
                if stored is not None and stored != np.asarray(solution, dtype=np.float32).tobytes():
                    return f"map {first + j} of iteration {round_} is stored with other parameters than the checkpoint asked"
        elites = search.result_archive.data(["solution", "evaluation_id"])
        for solution, evaluation_id in zip(elites["solution"], elites["evaluation_id"]):
            if self.by_id.get(int(evaluation_id)) != np.asarray(solution, dtype=np.float32).tobytes():
                return f"the archive's elite evaluation {int(evaluation_id)} is not in the database as the checkpoint holds it"
        return None


def evaluation_rate(row) -> float | None:
    """Maps evaluated per second since this coordinator (re)started the experiment."""
    if row.session_started_at is None:
        return None
    started = row.session_started_at
    if started.tzinfo is None:
        started = started.replace(tzinfo=utcnow().tzinfo)
    elapsed = (utcnow() - started).total_seconds()
    count = row.evaluations_done - row.session_start_evaluations
    return count / elapsed if elapsed > 0 and count > 0 else None
