"""Evaluating one generated map: repair, instances, solver runs, objective and measures."""

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from mapf import format_map, format_scen
from workers._environment import Environment, current_environment
from workers._objectives import MetricSpec, ObjectiveRule
from workers._process import JobStopped, lower_priority
from workers._solver_runs import MapJob, RunResult, RunStatus, SolverCommand, run_map_job
from workers.instances import InstanceMethod, generate_instances, instance_to_scen_entries
from workers.measures import MeasureSet
from workers.repair import RepairError, repair_map


@dataclass(frozen=True)
class EvaluationSpec:
    """What every map of an experiment is evaluated with (shipped once to the workers).

    ``measure_names`` is the archive's measure order; ``agents`` among them is the
    number of agents of the map's instances, the rest come from ``map_measures``.
    ``stop`` is the experiment's stop signal (see :class:`MapJob`).
    """

    obstacle_bounds: tuple[int, int]
    repair_time_limit: float
    instance_count: int
    instance_method: InstanceMethod
    commands: tuple[SolverCommand, ...]
    rule: ObjectiveRule
    measure_names: tuple[str, ...]
    map_measures: MeasureSet
    stop: Callable[[], bool] | None = None


@dataclass
class EvaluationOutcome:
    """Everything learnt about one map; ``success`` False carries ``failure_reason``.

    ``system_failure`` marks a failure that says nothing about the map (a solver that
    could not start or refused its command line, a lost worker): it is not a result,
    and the coordinator may evaluate the map again.
    """

    raw_map: np.ndarray
    agents: int = 0
    success: bool = False
    failure_reason: str = ""
    repaired_map: np.ndarray | None = None
    repair: dict = field(default_factory=dict)
    scen_texts: tuple[str, ...] = ()
    runs: list[RunResult] = field(default_factory=list)
    per_algorithm: dict[str, dict[str, float]] = field(default_factory=dict)
    objective: float | None = None
    details: dict = field(default_factory=dict)
    measures: list[float] | None = None
    timings: dict[str, float] = field(default_factory=dict)
    node: str = ""
    environment: Environment | None = None
    system_failure: bool = False


def _summary(runs: list[RunResult], metric: MetricSpec) -> dict[str, float]:
    """Per-algorithm figures of one map, for storage, plots and reports."""
    return {
        "metric": metric.mean(runs),
        "success_rate": float(np.mean([run.success_rate for run in runs])),
        "solved_fraction": float(np.mean([run.solved for run in runs])),
        "runtime": metric.runtime(runs),
        "failed_runs": float(sum(run.status is RunStatus.FAILED for run in runs)),
    }


def evaluate_map(raw_map: np.ndarray, spec: EvaluationSpec, seed: int, agents: int) -> EvaluationOutcome:
    """Repair a generated map, make ``agents``-agent instances on it, run the solvers, score it.

    Never raises for a bad map or a misbehaving solver: an unrepairable map is a failed
    evaluation and solver failures are failed runs (scored as unsolved). A run that
    failed for the system's reasons makes the whole evaluation a system failure, never
    a score.
    """
    outcome = EvaluationOutcome(raw_map=raw_map, agents=agents)
    clock = time.perf_counter()
    try:
        repair = repair_map(raw_map, spec.obstacle_bounds, time_limit=spec.repair_time_limit, seed=seed)
    except RepairError as error:
        outcome.failure_reason = f"repair failed: {error}"
        outcome.timings["repair"] = time.perf_counter() - clock
        return outcome
    outcome.repaired_map = repair.obstacles
    outcome.repair = {
        "method": repair.method,
        "hamming": int(repair.hamming),
        "lower_bound": int(repair.lower_bound),
        "optimal": bool(repair.optimal),
        "gap": int(repair.gap),
        "seconds": float(repair.seconds),
        "wall_capped": bool(repair.wall_capped),  # the safety cap, not the work budget, ended it: may differ on a rerun
    }
    outcome.timings["repair"] = time.perf_counter() - clock

    clock = time.perf_counter()
    try:
        instances = generate_instances(spec.instance_method, repair.obstacles, agents, spec.instance_count, seed)
    except ValueError as error:
        outcome.failure_reason = f"instance generation failed: {error}"
        return outcome
    outcome.scen_texts = tuple(
        format_scen(instance_to_scen_entries(instance, "map.map", repair.obstacles)) for instance in instances
    )
    outcome.timings["instances"] = time.perf_counter() - clock

    clock = time.perf_counter()
    outcome.runs = run_map_job(MapJob(format_map(repair.obstacles), outcome.scen_texts, agents, seed, spec.commands, spec.stop))
    outcome.timings["solve"] = time.perf_counter() - clock
    broken = next((run for run in outcome.runs if run.system_failure), None)
    if broken is not None:
        outcome.system_failure = True
        outcome.failure_reason = f"system failure ({broken.algorithm}): {broken.reason}"
        return outcome

    clock = time.perf_counter()
    map_values = iter(spec.map_measures.compute(repair.obstacles))
    outcome.measures = [float(agents) if name == "agents" else float(next(map_values)) for name in spec.measure_names]
    outcome.timings["measures"] = time.perf_counter() - clock

    values = []
    for command, metric in zip(spec.commands, spec.rule.metrics):
        runs = [run for run in outcome.runs if run.algorithm == command.algorithm]
        outcome.per_algorithm[command.algorithm] = _summary(runs, metric)
        values.append(outcome.per_algorithm[command.algorithm]["metric"])
    score = spec.rule.score(values, agents)
    outcome.objective, outcome.details = score.objective, score.details
    outcome.success = True
    return outcome


def evaluate_map_on_node(raw_map: np.ndarray, spec: EvaluationSpec, seed: int, agents: int) -> EvaluationOutcome:
    """:func:`evaluate_map` as a Ray task runs it: the outcome names the Ray node that did the work and its environment."""
    import ray  # only a Ray worker calls this; evaluate_map itself runs anywhere

    lower_priority()
    try:
        outcome = evaluate_map(raw_map, spec, seed, agents)
    except JobStopped:
        # Its experiment was stopped: nobody reads this outcome (raised, it would be a task
        # error Ray logs as unhandled).
        return EvaluationOutcome(raw_map=raw_map, agents=agents, failure_reason="stopped with its experiment")
    outcome.node = ray.get_runtime_context().get_node_id()
    outcome.environment = current_environment(command.argv for command in spec.commands)
    return outcome
