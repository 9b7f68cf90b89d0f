"""Shared MAPF domain code: grids, MovingAI files, path validation, solver results."""

from mapf._grid import FreeCellGraph, bfs_distances, free_components, is_connected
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
from mapf._result import PathMoves, SolverResult, SolverStatus
from mapf._validator import PathReport, stack_paths, sum_of_costs, validate_paths, validate_positions

__all__ = [
    "FreeCellGraph",
    "MapFormatError",
    "PathMoves",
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
    "stack_paths",
    "sum_of_costs",
    "validate_paths",
    "validate_positions",
    "write_map",
    "write_scen",
]
