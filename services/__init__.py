"""Coordinator logic: configs, CMA-MAE search, map evaluation, storage, the job queue."""

from services._algorithms import BUILTIN_ALGORITHMS, AlgorithmInfo, AlgorithmRegistry, SolversFileError
from services._cluster import ClusterError, ensure_ray
from services._config import SQLITE_INTEGER_MAX, ExperimentConfig, StoredRecordError, load_config
from services._environments import environment_lines
from services._experiment_runner import ExperimentRunner, build_evaluation_spec
from services._export import BenchmarkExporter
from services._figures import ExperimentFigures
from services._map_measures import MapMeasurement, MapMeasurer, measure_maps
from services._queue import ClusterLoad, ExperimentQueue
from services._search import ArchiveStats, ClippingSummary, MapSearch, archive_cells, clipping_summary
from services._service import ConfigProblem, Coordinator, NotFoundError, QueueFull
from services._settings import Settings
from services._storage import JobInUse, JobStatus, Store
from services._validation import (
    MapSource,
    ValidationReport,
    ValidationRequest,
    ValidationRow,
    ValidationRunner,
    read_map_file,
    read_stored_scens,
    report_csv,
    report_text,
)
from workers import RunStatus  # the status of a stored run, as the API serves it

__all__ = [
    "BUILTIN_ALGORITHMS",
    "AlgorithmInfo",
    "AlgorithmRegistry",
    "BenchmarkExporter",
    "ArchiveStats",
    "ClippingSummary",
    "ClusterError",
    "ConfigProblem",
    "Coordinator",
    "ExperimentConfig",
    "ExperimentFigures",
    "ClusterLoad",
    "ExperimentQueue",
    "ExperimentRunner",
    "JobInUse",
    "JobStatus",
    "MapMeasurement",
    "MapMeasurer",
    "MapSearch",
    "MapSource",
    "NotFoundError",
    "QueueFull",
    "RunStatus",
    "SQLITE_INTEGER_MAX",
    "Settings",
    "Store",
    "SolversFileError",
    "StoredRecordError",
    "ValidationReport",
    "ValidationRequest",
    "ValidationRow",
    "ValidationRunner",
    "archive_cells",
    "build_evaluation_spec",
    "clipping_summary",
    "ensure_ray",
    "environment_lines",
    "load_config",
    "measure_maps",
    "read_map_file",
    "read_stored_scens",
    "report_csv",
    "report_text",
]
