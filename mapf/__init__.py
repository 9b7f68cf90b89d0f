"""Shared MAPF domain code: grids, MovingAI files, path validation, solver results."""

from mapf._grid import bfs_distances, free_components, is_connected
from mapf._movingai import (
    MapFormatError,
    ScenarioEntry,
    format_map,
    format_scen,
    parse_map,
    parse_scen,
    read_map,
    read_scen,
    write_map,
    write_scen,
)
from mapf._result import SolverResult, SolverStatus
from mapf._validator import PathReport, sum_of_costs, validate_paths

__all__ = [
    "MapFormatError",
    "PathReport",
    "ScenarioEntry",
    "SolverResult",
    "SolverStatus",
    "bfs_distances",
    "format_map",
    "format_scen",
    "free_components",
    "is_connected",
    "parse_map",
    "parse_scen",
    "read_map",
    "read_scen",
    "sum_of_costs",
    "validate_paths",
    "write_map",
    "write_scen",
]
