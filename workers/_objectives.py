"""Metrics (runtime, RSR, work) and realizations (single, difference, rank): each an object, registered once."""

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from workers._solver_runs import RunResult, RunStatus


def rsr_constant(num_agents: int, makespan_limit: int) -> float:
    """The constant C of the RSR: above any SoC, so every SR = 1 run ranks above SR < 1."""
    return float(num_agents * makespan_limit + 1)


def runtime_value(run: RunResult, time_limit: float, anytime: bool = False) -> float:
    """CPU runtime capped at T; a run that found no solution within T counts as T.

    A run that answered ``no_solution`` (PBS gave up, or a complete search proved the
    instance unsolvable) counts the CPU time it took to answer, as the paper's authors
    recorded PBS's "no solution" runs (with their short real time, not T).

    The figure is the CPU time the OS measured for the solver's process. For an anytime
    solver (LaCAM3, or a user's solver registered as anytime), which may go on improving
    after its first solution, the solver's own report of its CPU time to the first
    solution counts instead, but only when it is not above the OS figure: a report can
    never raise the figure, and no other solver can lower its figure by a claim.
    """
    if run.status == RunStatus.NO_SOLUTION:
        return float(min(run.cpu_seconds, time_limit))
    if not run.solved:
        return float(time_limit)
    seconds = run.cpu_seconds
    if anytime and run.first_solution_cpu_seconds is not None:
        seconds = min(seconds, run.first_solution_cpu_seconds)
    return float(min(seconds, time_limit))


def rsr_value(run: RunResult, makespan_limit: int, constant_agents: int | None = None) -> float:
    """RSR = SR if SR < 1, else SR * C - SoC (paper, eq. 1). Failed runs have SR = 0.

    C is set by ``constant_agents`` (default: the run's own agents) and the makespan limit.
    """
    success = run.success_rate
    if success < 1.0 or run.soc is None:
        return float(success)
    return success * rsr_constant(constant_agents or run.num_agents, makespan_limit) - run.soc


def work_value(run: RunResult, work_limit: int) -> float:
    """Search effort from the solver's own counters, capped; an unsolved run counts as the cap.

    Unlike CPU time this does not depend on the machine or its load, so archives built
    with it are reproducible (as long as runs end by solving, not by the time limit).
    """
    if not run.solved:
        return float(work_limit)
    work = sum(value for name, value in run.counters.items() if name.endswith("expanded") or name == "steps")
    return float(min(work, work_limit))


@dataclass(frozen=True)
class MetricSpec:
    """How one algorithm's runs become a number, and that number's range.

    Attributes
    ----------
    metric : Metric
        A name of :data:`METRICS`.
    time_limit : float
        T, the runtime cap.
    makespan_limit : int
        M, which sets the RSR's constant C.
    work_limit : int | None
        The work metric's cap.
    anytime : bool
        The solver is anytime: its first-solution CPU report counts (see :func:`runtime_value`).
    constant_agents : int | None
        The agent count that sets the RSR's constant C with M: the most agents any map
        of the experiment has, so that maps with other agent counts (an ``agents``
        measure) are scored on one scale; None: each map's own.
    """

    metric: "Metric"
    time_limit: float
    makespan_limit: int
    work_limit: int | None = None
    anytime: bool = False
    constant_agents: int | None = None

    @property
    def kind(self) -> "MetricKind":
        """The metric's behaviour."""
        return METRICS[self.metric]

    def value(self, run: RunResult) -> float:
        """The metric of one run."""
        return self.kind.value(run, self)

    def mean(self, runs: list[RunResult]) -> float:
        """The metric averaged over a map's instances."""
        return float(np.mean([self.value(run) for run in runs]))

    def runtime(self, runs: list[RunResult]) -> float:
        """The mean capped CPU runtime of runs, whatever the metric (for reports)."""
        return float(np.mean([runtime_value(run, self.time_limit, self.anytime) for run in runs]))

    def upper(self, num_agents: int) -> float:
        """Largest possible value: T for runtime, the cap for work, C for RSR."""
        return self.kind.upper(self, num_agents)

    def hardness(self, value: float, num_agents: int) -> float:
        """A value in [0, upper] that grows with hardness."""
        return value if self.kind.larger_is_harder else self.upper(num_agents) - value


@dataclass(frozen=True)
class MetricKind:
    """One metric: its per-run value and upper bound under a spec's limits, which way is hard, how it is shown."""

    name: str
    larger_is_harder: bool
    unit: str
    run_value: Callable[[RunResult, "MetricSpec"], float]
    bound: Callable[["MetricSpec", int], float]

    def value(self, run: RunResult, spec: MetricSpec) -> float:
        """The metric of one run under ``spec``'s limits."""
        return self.run_value(run, spec)

    def upper(self, spec: MetricSpec, num_agents: int) -> float:
        """The largest value the metric takes."""
        return self.bound(spec, num_agents)


METRICS: dict[str, MetricKind] = {
    kind.name: kind
    for kind in (
        MetricKind("runtime", True, "CPU seconds (capped)",
                   lambda run, spec: runtime_value(run, spec.time_limit, spec.anytime),
                   lambda spec, _agents: float(spec.time_limit)),
        MetricKind("rsr", False, "success rate",
                   lambda run, spec: rsr_value(run, spec.makespan_limit, spec.constant_agents),
                   lambda spec, agents: rsr_constant(spec.constant_agents or agents, spec.makespan_limit)),
        MetricKind("work", True, "work (capped)",
                   lambda run, spec: work_value(run, spec.work_limit),
                   lambda spec, _agents: float(spec.work_limit)),
    )
}  # fmt: skip
Metric = Literal[tuple(METRICS)]  # type: ignore[valid-type]
Direction = Literal["hard", "easy"]


@dataclass(frozen=True)
class Score:
    """The objective of one map and what it was made of."""

    objective: float
    details: dict


@dataclass(frozen=True)
class Shown:
    """What a heatmap shows for one map: the value, its label and the colour map (yellow = hard)."""

    value: float
    label: str
    cmap: str


class _RealizationKind:
    """What every realization shares: a name and which algorithm counts (and targets) it takes."""

    name = ""
    wanted = ""
    takes_target = False

    def accepts(self, count: int) -> bool:
        """True when the realization works on ``count`` algorithms."""
        raise NotImplementedError

    def check(self, count: int, target: str | None) -> str | None:
        """Why ``count`` algorithms (and ``target``) do not fit, or None."""
        if not self.accepts(count):
            return f"the '{self.name}' realization takes {self.wanted}, got {count}"
        if target is not None and not self.takes_target:
            return "objective.target needs the 'rank' realization"
        return None


class SingleRealization(_RealizationKind):
    """One algorithm: hard maps maximise its runtime (or work) or minimise its RSR."""

    name, wanted = "single", "exactly one algorithm"

    def accepts(self, count: int) -> bool:
        """Exactly one algorithm."""
        return count == 1

    def score(self, rule: "ObjectiveRule", values: Sequence[float], num_agents: int) -> Score:
        """Hardness of the one algorithm (or its complement, for easy maps)."""
        hardness = rule.metrics[0].hardness(values[0], num_agents)
        return rule.oriented(hardness, num_agents, {"hardness": hardness})

    def shown(self, rule: "ObjectiveRule", details: dict, per_algorithm: dict) -> Shown:
        """The algorithm's mean metric; its mean success rate for RSR."""
        name, metric = rule.algorithms[0], rule.metrics[0].metric
        if metric == "rsr":
            return Shown(per_algorithm[name]["success_rate"], f"{name} mean success rate", "viridis_r")
        return Shown(per_algorithm[name]["metric"], f"{name} mean {METRICS[metric].unit}", "viridis")


class DifferenceRealization(_RealizationKind):
    """Two algorithms: |v_A - v_B| of their metric; the signed difference is kept per map."""

    name, wanted = "difference", "exactly two algorithms"

    def accepts(self, count: int) -> bool:
        """Exactly two algorithms."""
        return count == 2

    def score(self, rule: "ObjectiveRule", values: Sequence[float], num_agents: int) -> Score:
        """The absolute gap between the two algorithms' metrics."""
        signed = values[0] - values[1]
        gap = abs(signed)
        return rule.oriented(gap, num_agents, {"signed_difference": signed, "gap": gap})

    def shown(self, rule: "ObjectiveRule", details: dict, per_algorithm: dict) -> Shown:
        """The signed difference A - B, on a diverging scale; of the mean success rates for RSR (as the paper plots it)."""
        first, second = rule.algorithms
        if rule.metrics[0].metric == "rsr":
            # The RSR's own difference sits on a scale of C whenever one algorithm solves every instance.
            difference = per_algorithm[first]["success_rate"] - per_algorithm[second]["success_rate"]
            return Shown(difference, f"success rate: {first} - {second}", "coolwarm")
        return Shown(details["signed_difference"], f"{rule.metrics[0].metric}: {first} - {second}", "coolwarm")


class RankRealization(_RealizationKind):
    """Two or more algorithms: the spread of their hardness, or how far ``target`` falls behind the others."""

    name, wanted, takes_target = "rank", "two or more algorithms", True

    def accepts(self, count: int) -> bool:
        """Two or more algorithms."""
        return count >= 2

    def score(self, rule: "ObjectiveRule", values: Sequence[float], num_agents: int) -> Score:
        """Spread (no target) or the target's margin over the easiest other algorithm."""
        hardness = [m.hardness(v, num_agents) for m, v in zip(rule.metrics, values)]
        ranking = [rule.algorithms[i] for i in np.argsort(hardness, kind="stable")[::-1]]
        if rule.target is None:
            spread = max(hardness) - min(hardness)
            return rule.oriented(spread, num_agents, {"spread": spread, "ranking": ranking})
        target = rule.algorithms.index(rule.target)
        margin = hardness[target] - min(h for i, h in enumerate(hardness) if i != target)
        # The margin may be negative: shifted by the upper bound so the objective stays >= 0.
        upper = rule.upper(num_agents)
        objective = upper + margin if rule.direction == "hard" else upper - margin
        return Score(objective, {"margin": margin, "ranking": ranking})

    def shown(self, rule: "ObjectiveRule", details: dict, per_algorithm: dict) -> Shown:
        """The target's margin, or the spread."""
        key = "margin" if rule.target else "spread"
        return Shown(details[key], f"{rule.metrics[0].metric} hardness {key}", "viridis")


REALIZATIONS = {kind.name: kind for kind in (SingleRealization(), DifferenceRealization(), RankRealization())}
Realization = Literal[tuple(REALIZATIONS)]  # type: ignore[valid-type]


@dataclass(frozen=True)
class ObjectiveRule:
    """Turns per-algorithm mean metrics into the archive's objective (>= 0, larger is better).

    Parameters
    ----------
    realization : Realization
        A name of :data:`REALIZATIONS`.
    direction : Direction
        hard (maximise) or easy (minimise the same quantity).
    target : str | None
        The rank realization's algorithm whose weak maps are sought.
    algorithms : tuple[str, ...]
        Algorithm names, in config order.
    metrics : tuple[MetricSpec, ...]
        One per algorithm.
    """

    realization: Realization
    direction: Direction
    target: str | None
    algorithms: tuple[str, ...]
    metrics: tuple[MetricSpec, ...]

    @property
    def kind(self):
        """The realization's behaviour."""
        return REALIZATIONS[self.realization]

    def upper(self, num_agents: int) -> float:
        """The largest value any of the metrics takes."""
        return max(m.upper(num_agents) for m in self.metrics)

    def oriented(self, quantity: float, num_agents: int, details: dict) -> Score:
        """``quantity`` as the objective for hard maps, its complement for easy ones."""
        objective = quantity if self.direction == "hard" else self.upper(num_agents) - quantity
        return Score(objective, details)

    def score(self, values: list[float], num_agents: int) -> Score:
        """The objective of a map from each algorithm's mean metric."""
        return self.kind.score(self, values, num_agents)

    def shown(self, details: dict, per_algorithm: dict) -> Shown:
        """What the heatmap shows for a map with these stored details and per-algorithm figures."""
        return self.kind.shown(self, details, per_algorithm)
