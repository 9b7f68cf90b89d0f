"""Running one experiment: the CMA-MAE loop with Ray evaluations, storage and resume."""

import hashlib
import logging
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import ray

from mapf import format_map
from services._algorithms import AlgorithmRegistry
from services._cluster import ensure_ray
from services._config import ExperimentConfig
from services._search import MapSearch
from services._settings import Settings
from services._storage import ArchiveCellRow, EvaluationRow, ExperimentStatus, RunRow, Store, utcnow
from services.generator import NCAGenerator, seed_map
from workers import EvaluationOutcome, EvaluationSpec, MetricSpec, ObjectiveRule, evaluate_map_on_node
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
    # that |r_A - r_B| does not pick up a difference of constants.
    shared_makespan = max(command.makespan_limit for command in commands)
    metrics = tuple(
        MetricSpec(
            metric=config.objective.metric or registry.info(spec.name).metric,
            time_limit=command.time_limit,
            makespan_limit=shared_makespan,
            work_limit=spec.work_limit,
            anytime=command.anytime,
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


class ExperimentRunner:
    """Runs experiments stored in a :class:`Store`, one at a time, resumable.

    Parameters
    ----------
    store : Store
        The database.
    settings : Settings
        Data directory, Ray address.
    registry : AlgorithmRegistry
        The algorithms this coordinator can run.
    """

    def __init__(self, store: Store, settings: Settings, registry: AlgorithmRegistry) -> None:
        self.store = store
        self.settings = settings
        self.registry = registry

    def checkpoint_path(self, experiment_id: int) -> Path:
        """Where the scheduler of an experiment is saved after each iteration."""
        return self.settings.checkpoint_dir / f"experiment-{experiment_id}.pkl"

    def run(
        self,
        experiment_id: int,
        should_stop: Callable[[], bool] = lambda: False,
        finalize: Callable[[int], None] | None = None,
    ) -> ExperimentStatus:
        """Run (or resume) an experiment until done, cancelled, failed or asked to stop.

        On ``should_stop`` the experiment goes back to the queue, to be resumed later.
        ``finalize`` (e.g. exporting result files) runs before a done or cancelled
        experiment is marked so, so whoever sees the final status also sees its files.
        """
        try:
            status = self._run(experiment_id, should_stop)
            if finalize is not None and status in (ExperimentStatus.DONE, ExperimentStatus.CANCELLED):
                finalize(experiment_id)
        except Exception as error:  # noqa: BLE001 - any failure is recorded, the service lives on
            _LOG.exception("experiment %d failed", experiment_id)
            self.store.update_experiment(
                experiment_id, status=ExperimentStatus.FAILED, error=f"{type(error).__name__}: {error}", finished_at=utcnow()
            )
            return ExperimentStatus.FAILED
        values = {"status": status}
        if status is not ExperimentStatus.QUEUED:
            values["finished_at"] = utcnow()
        self.store.update_experiment(experiment_id, **values)
        return status

    def _run(self, experiment_id: int, should_stop: Callable[[], bool]) -> ExperimentStatus:
        row = self.store.experiment(experiment_id)
        config = ExperimentConfig.model_validate(row.config)
        generator = NCAGenerator(config.generator.iterations, config.generator.hidden_channels)
        seed = seed_map(config.map.height, config.map.width)
        checkpoint = self.checkpoint_path(experiment_id)
        checkpoint.parent.mkdir(parents=True, exist_ok=True)
        decoder = SolutionDecoder(config, generator.num_params)
        search = MapSearch.load(checkpoint) if checkpoint.exists() else MapSearch(config, decoder.solution_dim)
        if search.iteration:
            _LOG.info("experiment %d: resuming at iteration %d", experiment_id, search.iteration)
        ensure_ray(self.settings)
        spec_ref = ray.put(build_evaluation_spec(config, self.registry, self.settings))
        total_iterations = config.search.iterations
        while search.iteration < total_iterations:
            if self._cancel_requested(experiment_id):
                return ExperimentStatus.CANCELLED
            if should_stop():
                return ExperimentStatus.QUEUED
            solutions = search.ask()
            maps = generator.generate(decoder.nca(solutions), seed)
            agents = [decoder.agents(solution) for solution in solutions]
            result = self._evaluate_batch(experiment_id, config, search.iteration, solutions, maps, agents, spec_ref, should_stop)
            if result is not None:
                return result
            self._tell(experiment_id, search, solutions, checkpoint)
            self._log_progress(experiment_id, search, total_iterations)
        return ExperimentStatus.DONE

    def _evaluate_batch(self, experiment_id, config, iteration, solutions, maps, agents, spec_ref, should_stop):
        """Evaluate the maps of one iteration, storing each as it finishes.

        Maps of this iteration already stored (a resumed run) are not evaluated again.
        Returns a final status when cancelled or stopped, else None.
        """
        done = self.store.evaluations_of_iteration(experiment_id, iteration)
        pending = {}
        for index, raw in enumerate(maps):
            if index in done and done[index].params == solutions[index].astype(np.float32).tobytes():
                continue
            map_seed = evaluation_seed(config.seed, iteration, index)
            pending[_evaluate_remote.remote(raw, spec_ref, map_seed, agents[index])] = (index, map_seed)
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=_WAIT_SECONDS)
            for ref in ready:
                index, map_seed = pending.pop(ref)
                try:
                    outcome = ray.get(ref)
                except Exception as error:  # noqa: BLE001 - a lost or crashed task is a failed evaluation
                    outcome = EvaluationOutcome(maps[index], agents[index], failure_reason=f"worker error: {error}"[:2000])
                self._store_outcome(experiment_id, iteration, index, solutions[index], map_seed, outcome)
            stopping = self._cancel_requested(experiment_id) or should_stop()
            if stopping:
                for ref in pending:
                    # Not force: the task is interrupted and kills its solver's process group.
                    ray.cancel(ref)
                return ExperimentStatus.CANCELLED if self._cancel_requested(experiment_id) else ExperimentStatus.QUEUED
        return None

    def _store_outcome(self, experiment_id, iteration, index, solution, map_seed, outcome: EvaluationOutcome) -> int:
        evaluation = EvaluationRow(
            experiment_id=experiment_id,
            iteration=iteration,
            batch_index=index,
            params=np.asarray(solution, dtype=np.float32).tobytes(),
            success=outcome.success,
            failure_reason=outcome.failure_reason,
            raw_map=format_map(outcome.raw_map),
            repaired_map=None if outcome.repaired_map is None else format_map(outcome.repaired_map),
            repair=outcome.repair,
            instance_seed=map_seed,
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
            RunRow(
                algorithm=r.algorithm,
                instance=r.instance,
                status=r.status,
                reason=r.reason[:2000],
                cpu_seconds=r.cpu_seconds,
                wall_seconds=r.wall_seconds,
                num_agents=r.num_agents,
                agents_at_goal=r.agents_at_goal,
                soc=r.soc,
                makespan=r.makespan,
                first_solution_cpu_seconds=r.first_solution_cpu_seconds,
                lower_bound=r.lower_bound,
                counters=dict(r.counters),
            )
            for r in outcome.runs
        ]
        return self.store.add_evaluation(evaluation, runs)

    def _tell(self, experiment_id: int, search: MapSearch, solutions: np.ndarray, checkpoint: Path) -> None:
        """Tell the batch's stored results to CMA-MAE, checkpoint, and publish the archive."""
        rows = self.store.evaluations_of_iteration(experiment_id, search.iteration)
        ordered = [rows[index] for index in range(len(solutions))]
        succeeded = np.array([row.success for row in ordered])
        objectives = np.array([row.objective if row.success else np.nan for row in ordered], dtype=np.float64)
        dim = len(search.archive.dims)
        measures = np.array(
            [np.asarray(row.measures, dtype=np.float64) if row.success else np.full(dim, np.nan) for row in ordered]
        )
        search.tell(solutions, objectives, measures, succeeded, np.array([row.id for row in ordered]))
        search.save(checkpoint)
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
