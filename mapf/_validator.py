"""Independent check of MAPF solutions: collision-free, start-to-goal, costs recomputed."""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PathReport:
    """Outcome of validating a set of paths.

    Attributes
    ----------
    valid : bool
        True when every path starts at its start, moves between adjacent free cells
        (or waits), and no two agents share a cell or swap along an edge.
    reason : str
        Why the paths are invalid; empty when valid.
    agents_at_goal : int
        Agents on their goal at the last timestep.
    soc : int | None
        Sum over agents of the last arrival time at the goal, when all are at goal.
    makespan : int | None
        The largest such arrival time, when all are at goal.
    """

    valid: bool
    reason: str
    agents_at_goal: int
    soc: int | None
    makespan: int | None


def _invalid(reason: str) -> PathReport:
    return PathReport(False, reason, 0, None, None)


def sum_of_costs(paths: list[list[tuple[int, int]]], goals: list[tuple[int, int]]) -> int:
    """Sum over agents of the time they last arrive at their goal (trailing waits excluded).

    Raises
    ------
    ValueError
        When a path does not end at its goal (its cost is not defined).
    """
    total = 0
    for agent, (path, goal) in enumerate(zip(paths, goals)):
        if not path or tuple(path[-1]) != tuple(goal):
            raise ValueError(f"agent {agent}'s path does not end at its goal")
        arrival = len(path) - 1
        while arrival > 0 and tuple(path[arrival - 1]) == tuple(goal):
            arrival -= 1
        total += arrival
    return total


def stack_paths(paths: list) -> np.ndarray:
    """Per-agent paths as one (horizon, agents, 2) array; agents stay at their last cell.

    Raises
    ------
    ValueError
        When an agent's path is empty or not a sequence of (row, col) pairs.
    """
    arrays = [np.asarray(path, dtype=np.int64).reshape(-1, 2) for path in paths]
    if any(len(cells) == 0 for cells in arrays):
        raise ValueError("an agent has an empty path")
    horizon = max((len(cells) for cells in arrays), default=1)
    positions = np.empty((horizon, len(arrays), 2), dtype=np.int64)
    for agent, cells in enumerate(arrays):
        positions[: len(cells), agent] = cells
        positions[len(cells) :, agent] = cells[-1]
    return positions


def validate_paths(
    obstacles: np.ndarray,
    starts: list[tuple[int, int]],
    goals: list[tuple[int, int]],
    paths: list,
) -> PathReport:
    """Check per-agent paths on a grid; agents stay at their last cell after their path ends.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean obstacle array of shape (height, width).
    starts, goals : list[tuple[int, int]]
        (row, col) per agent.
    paths : list
        One path per agent: a sequence of (row, col) per timestep from timestep 0, or an
        integer array of shape (length, 2).

    Returns
    -------
    PathReport
        As :func:`validate_positions`.
    """
    if len(paths) != len(starts):
        return _invalid(f"{len(paths)} paths for {len(starts)} agents")
    if not paths:
        return PathReport(True, "", 0, 0, 0) if not goals else _invalid(f"0 paths for {len(goals)} goals")
    try:
        positions = stack_paths(paths)
    except ValueError as error:
        return _invalid(str(error))
    return validate_positions(obstacles, starts, goals, positions)


def validate_positions(
    obstacles: np.ndarray,
    starts: list[tuple[int, int]] | np.ndarray,
    goals: list[tuple[int, int]] | np.ndarray,
    positions: np.ndarray,
) -> PathReport:
    """Check a plan given as every agent's (row, col) at every timestep, in whole-array steps.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean obstacle array of shape (height, width).
    starts, goals : list[tuple[int, int]] | np.ndarray
        (row, col) per agent.
    positions : np.ndarray
        Integer array of shape (horizon, agents, 2); row t holds the cells at timestep t.

    Returns
    -------
    PathReport
        Validity with a reason, agents at goal at the end, and SoC/makespan when all
        agents end at their goals.
    """
    obstacles = np.asarray(obstacles, dtype=bool)
    height, width = obstacles.shape
    start_array = np.asarray(starts, dtype=np.int64).reshape(-1, 2)
    goal_array = np.asarray(goals, dtype=np.int64).reshape(-1, 2)
    positions = np.asarray(positions, dtype=np.int64)
    if positions.ndim != 3 or positions.shape[2] != 2 or positions.shape[0] == 0:
        return _invalid(f"positions of shape {positions.shape}, not (horizon, agents, 2)")
    horizon, agents = positions.shape[:2]
    if agents != len(start_array) or len(goal_array) != len(start_array):
        return _invalid(f"{agents} paths for {len(start_array)} agents")
    if not agents:
        return PathReport(True, "", 0, 0, 0)
    mismatched = np.flatnonzero((positions[0] != start_array).any(axis=1))
    if mismatched.size:
        return _invalid(f"agent {mismatched[0]} does not start at its start")
    # On the int64 values: a cast first would wrap a far-off cell onto the map.
    outside = (positions < 0).any(axis=2) | (positions[:, :, 0] >= height) | (positions[:, :, 1] >= width)
    if outside.any():
        t, agent = np.argwhere(outside)[0]
        return _invalid(f"agent {agent} leaves the map at timestep {t}")
    rows = np.ascontiguousarray(positions[:, :, 0], dtype=np.int32)
    cols = np.ascontiguousarray(positions[:, :, 1], dtype=np.int32)
    cells = rows * np.int32(width) + cols
    blocked = obstacles.ravel()[cells]
    if blocked.any():
        t, agent = np.argwhere(blocked)[0]
        return _invalid(f"agent {agent} is on an obstacle at timestep {t}")
    step = np.abs(rows[1:] - rows[:-1]) + np.abs(cols[1:] - cols[:-1])
    if (step > 1).any():
        t, agent = np.argwhere(step > 1)[0]
        return _invalid(f"agent {agent} jumps between timesteps {t} and {t + 1}")

    conflict = _first_conflict(cells, rows, height * width)
    if conflict:
        return _invalid(conflict)

    at_goal = (rows[-1] == goal_array[:, 0]) & (cols[-1] == goal_array[:, 1])
    agents_at_goal = int(at_goal.sum())
    if agents_at_goal < agents:
        return PathReport(True, "", agents_at_goal, None, None)
    goal_cells = goal_array[:, 0] * width + goal_array[:, 1]
    away = cells != goal_cells[None, :]
    # Arrival = one past the last timestep spent away from the goal (0 if never away).
    last_away = np.where(away.any(axis=0), horizon - 1 - np.argmax(away[::-1], axis=0), -1)
    arrivals = last_away + 1
    return PathReport(True, "", agents_at_goal, int(arrivals.sum()), int(arrivals.max()))


def _first_conflict(cells: np.ndarray, rows: np.ndarray, size: int) -> str:
    """The first vertex or swap conflict of a (horizon, agents) plan of cell ids, or "".

    Each timestep's cells are sorted, so two agents on one cell sit side by side. For
    swaps, every step from t to t + 1 gets the key of the undirected edge it crosses
    (a waiting agent a key of its own): two agents crossing one edge in one step is,
    vertex conflicts aside, a swap, and shows as equal neighbours after the same sort.
    """
    ordered = np.sort(cells, axis=1)
    same = ordered[:, 1:] == ordered[:, :-1]
    if same.any():
        t, column = np.argwhere(same)[0]
        first, second = np.flatnonzero(cells[t] == ordered[t, column])[:2]
        return f"agents {first} and {second} collide at timestep {t}"
    before, after = cells[:-1], cells[1:]
    agents = cells.shape[1]
    vertical = rows[:-1] != rows[1:]
    edges = 2 * np.minimum(before, after) + vertical
    waits = 2 * size + np.arange(agents, dtype=cells.dtype)
    keys = np.where(before != after, edges, waits)
    ordered = np.sort(keys, axis=1)
    same = ordered[:, 1:] == ordered[:, :-1]
    if same.any():
        t, column = np.argwhere(same)[0]
        first, second = np.flatnonzero(keys[t] == ordered[t, column])[:2]
        return f"agent {first} swaps with agent {second} at timestep {t}"
    return ""
