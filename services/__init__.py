"""Coordinator logic: configs, CMA-MAE search, map evaluation, storage, the job queue."""

from services._algorithms import BUILTIN_ALGORITHMS, AlgorithmInfo, AlgorithmRegistry
from services._cluster import ensure_ray
from services._config import ExperimentConfig, load_config
from services._queue import ExperimentQueue
from services._runner import ExperimentRunner, build_evaluation_spec
from services._search import MapSearch
from services._service import ConfigProblem, Coordinator, NotFoundError
from services._settings import Settings
from services._storage import ExperimentStatus, Store
from services._validation import (
    MapSource,
    ValidationRequest,
    ValidationRow,
    Validator,
    read_map_file,
    report_csv,
    report_text,
)

__all__ = [
    "BUILTIN_ALGORITHMS",
    "AlgorithmInfo",
    "AlgorithmRegistry",
    "ConfigProblem",
    "Coordinator",
    "ExperimentConfig",
    "ExperimentQueue",
    "ExperimentRunner",
    "ExperimentStatus",
    "MapSearch",
    "MapSource",
    "NotFoundError",
    "Settings",
    "Store",
    "ValidationRequest",
    "ValidationRow",
    "Validator",
    "build_evaluation_spec",
    "ensure_ray",
    "load_config",
    "read_map_file",
    "report_csv",
    "report_text",
]
