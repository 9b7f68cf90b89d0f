"""Solver execution on workers: subprocess runs with hard limits, validated results."""

from workers._process import ProcessOutcome, process_cpu_seconds, run_process
from workers._runner import MapJob, RunResult, SolverCommand, run_instance, run_map_job

__all__ = [
    "MapJob",
    "ProcessOutcome",
    "RunResult",
    "SolverCommand",
    "run_instance",
    "run_map_job",
    "process_cpu_seconds",
    "run_process",
]
