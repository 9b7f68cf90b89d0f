"""Objectives of the paper and beyond: capped runtime, RSR, work, and how algorithms combine."""

from dataclasses import dataclass
from typing import Literal

import numpy as np

from workers._runner import RunResult

Metric = Literal["runtime", "rsr", "work"]
Realization = Literal["single", "difference", "rank"]
Direction = Literal["hard", "easy"]


def rsr_constant(num_agents: int, makespan_limit: int) -> float:
    """The constant C of the RSR: above any SoC, so every SR = 1 run ranks above SR < 1."""
    return float(num_agents * makespan_limit + 1)


def runtime_value(run: RunResult, time_limit: float) -> float:
    """CPU runtime capped at T; a run that did not solve counts as T.

    The OS-measured CPU time of the whole process is the figure, except that a solver's
    own report of its CPU time to the first solution is used when it is smaller: that is
    the hardness figure of anytime solvers (LaCAM3), which may go on improving. A report
    can never raise the figure above what the OS measured.
    """
    if not run.solved:
        return float(time_limit)
    seconds = run.cpu_seconds
    if run.first_solution_cpu_seconds is not None:
        seconds = min(seconds, run.first_solution_cpu_seconds)
    return float(min(seconds, time_limit))


def rsr_value(run: RunResult, makespan_limit: int) -> float:
    """RSR = SR if SR < 1, else SR * C - SoC (paper, eq. 1). Failed runs have SR = 0."""
    success = run.success_rate
    if success < 1.0 or run.soc is None:
        return float(success)
    return success * rsr_constant(run.num_agents, makespan_limit) - run.soc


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
    """How one algorithm's runs become a number, and that number's range."""

    metric: Metric
    time_limit: float
    makespan_limit: int
    work_limit: int | None = None

    def value(self, run: RunResult) -> float:
        """The metric of one run."""
        if self.metric == "runtime":
            return runtime_value(run, self.time_limit)
        if self.metric == "work":
            return work_value(run, self.work_limit)
        return rsr_value(run, self.makespan_limit)

    def mean(self, runs: list[RunResult]) -> float:
        """The metric averaged over a map's instances."""
        return float(np.mean([self.value(run) for run in runs]))

    def upper(self, num_agents: int) -> float:
        """Largest possible value: T for runtime, the cap for work, C for RSR."""
        if self.metric == "runtime":
            return float(self.time_limit)
        if self.metric == "work":
            return float(self.work_limit)
        return rsr_constant(num_agents, self.makespan_limit)

    def hardness(self, value: float, num_agents: int) -> float:
        """A value in [0, upper] that grows with hardness (runtime and work as they are; C - RSR)."""
        return value if self.metric in ("runtime", "work") else self.upper(num_agents) - value


@dataclass(frozen=True)
class Score:
    """The objective of one map and what it was made of."""

    objective: float
    details: dict


@dataclass(frozen=True)
class ObjectiveRule:
    """Turns per-algorithm mean metrics into the archive's objective (>= 0, larger is better).

    Parameters
    ----------
    realization : Realization
        single, difference or rank.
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

    def score(self, values: list[float], num_agents: int) -> Score:
        """The objective of a map from each algorithm's mean metric."""
        realization, hard = self.realization, self.direction == "hard"
        upper = max(m.upper(num_agents) for m in self.metrics)
        if realization == "difference":
            signed = values[0] - values[1]
            gap = abs(signed)
            return Score(gap if hard else upper - gap, {"signed_difference": signed, "gap": gap})
        hardness = [m.hardness(v, num_agents) for m, v in zip(self.metrics, values)]
        ranking = [self.algorithms[i] for i in np.argsort(hardness, kind="stable")[::-1]]
        if realization == "single":
            return Score(hardness[0] if hard else upper - hardness[0], {"hardness": hardness[0]})
        if self.target is None:
            spread = max(hardness) - min(hardness)
            return Score(spread if hard else upper - spread, {"spread": spread, "ranking": ranking})
        target = self.algorithms.index(self.target)
        margin = hardness[target] - min(h for i, h in enumerate(hardness) if i != target)
        objective = upper + margin if hard else upper - margin
        return Score(objective, {"margin": margin, "ranking": ranking})
