"""The worker's pipeline: repair, instances, solver runs with hard limits, measures, scoring."""

from workers._environment import RESULT_PACKAGES, Environment, current_environment, record_differences
from workers._evaluation import EvaluationOutcome, EvaluationSpec, evaluate_map, evaluate_map_on_node
from workers._objectives import (
    METRICS,
    REALIZATIONS,
    Direction,
    Metric,
    MetricSpec,
    ObjectiveRule,
    Realization,
    Score,
    Shown,
    rsr_value,
    runtime_value,
    work_value,
)
from workers._process import WORKER_NICENESS, ProcessOutcome, lower_priority, process_cpu_seconds, run_process
from workers._solver_runs import MapJob, RunResult, RunStatus, SolverCommand, run_instance, run_map_job, run_map_job_on_node

__all__ = [
    "METRICS",
    "REALIZATIONS",
    "RESULT_PACKAGES",
    "Direction",
    "Environment",
    "EvaluationOutcome",
    "EvaluationSpec",
    "MapJob",
    "WORKER_NICENESS",
    "Metric",
    "MetricSpec",
    "ObjectiveRule",
    "ProcessOutcome",
    "Realization",
    "RunResult",
    "RunStatus",
    "Score",
    "Shown",
    "SolverCommand",
    "current_environment",
    "evaluate_map",
    "evaluate_map_on_node",
    "lower_priority",
    "process_cpu_seconds",
    "record_differences",
    "rsr_value",
    "run_instance",
    "run_map_job",
    "run_map_job_on_node",
    "run_process",
    "runtime_value",
    "work_value",
]
