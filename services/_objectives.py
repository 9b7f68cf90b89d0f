"""Objectives of the paper: capped CPU runtime and the regularized success rate (RSR)."""

from dataclasses import dataclass

import numpy as np

from services._config import Metric
from workers import RunResult


def rsr_constant(num_agents: int, makespan_limit: int) -> float:
    """The constant C of the RSR: above any SoC, so every SR = 1 run ranks above SR < 1."""
    return float(num_agents * makespan_limit + 1)


def runtime_value(run: RunResult, time_limit: float) -> float:
    """CPU runtime capped at T; a run that did not solve counts as T.

    Anytime solvers (LaCAM3) report the CPU time to their first solution, which is the
    hardness figure; otherwise the OS-measured CPU time of the whole process is used.
    """
    if not run.solved:
        return float(time_limit)
    seconds = run.first_solution_cpu_seconds if run.first_solution_cpu_seconds is not None else run.cpu_seconds
    return float(min(seconds, time_limit))


def rsr_value(run: RunResult, makespan_limit: int) -> float:
    """RSR = SR if SR < 1, else SR * C - SoC (paper, eq. 1). Failed runs have SR = 0."""
    success = run.success_rate
    if success < 1.0 or run.soc is None:
        return float(success)
    return success * rsr_constant(run.num_agents, makespan_limit) - run.soc


@dataclass(frozen=True)
class MetricSpec:
    """How one algorithm's runs become a number, and that number's range."""

    metric: Metric
    time_limit: float
    makespan_limit: int
    num_agents: int

    def value(self, run: RunResult) -> float:
        """The metric of one run."""
        if self.metric == "runtime":
            return runtime_value(run, self.time_limit)
        return rsr_value(run, self.makespan_limit)

    def mean(self, runs: list[RunResult]) -> float:
        """The metric averaged over a map's instances."""
        return float(np.mean([self.value(run) for run in runs]))

    @property
    def upper(self) -> float:
        """Largest possible value: T for runtime, C for RSR."""
        return self.time_limit if self.metric == "runtime" else rsr_constant(self.num_agents, self.makespan_limit)

    def hardness_objective(self, value: float) -> float:
        """Map a mean metric to a non-negative objective that grows with hardness.

        Runtime: larger is harder, so the objective is the runtime itself. RSR: smaller
        is harder (the paper minimises it), so the objective is C - RSR.
        """
        return value if self.metric == "runtime" else self.upper - value
