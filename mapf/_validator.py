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


# Entries of the (timestep, cell) occupancy table of the conflict check (4 MB of int32).
_OCCUPANCY_ENTRIES = 1 << 20


def _invalid(reason: str) -> PathReport:
    return PathReport(False, reason, 0, None, None)


def sum_of_costs(paths: list[list[tuple[int, int]]], goals: list[tuple[int, int]]) -> int:
    """Sum over agents of the time they last arrive at their goal (trailing waits excluded)."""
    total = 0
    for path, goal in zip(paths, goals):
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
    rows, cols = positions[:, :, 0], positions[:, :, 1]

    mismatched = np.flatnonzero((rows[0] != start_array[:, 0]) | (cols[0] != start_array[:, 1]))
    if mismatched.size:
        return _invalid(f"agent {mismatched[0]} does not start at its start")
    outside = (rows < 0) | (rows >= height) | (cols < 0) | (cols >= width)
    if outside.any():
        t, agent = np.argwhere(outside)[0]
        return _invalid(f"agent {agent} leaves the map at timestep {t}")
    blocked = obstacles[rows, cols]
    if blocked.any():
        t, agent = np.argwhere(blocked)[0]
        return _invalid(f"agent {agent} is on an obstacle at timestep {t}")
    step = np.abs(np.diff(rows, axis=0)) + np.abs(np.diff(cols, axis=0))
    if (step > 1).any():
        t, agent = np.argwhere(step > 1)[0]
        return _invalid(f"agent {agent} jumps between timesteps {t} and {t + 1}")

    cells = rows * width + cols
    conflict = _first_conflict(cells, height * width)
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


def _first_conflict(cells: np.ndarray, size: int) -> str:
    """The earliest vertex or swap conflict of a (horizon, agents) cell-id plan, or "".

    A table of which agent occupies each (timestep, cell) is filled for a block of
    timesteps at a time (so memory stays bounded on long plans): two agents on one cell
    show as an agent the table does not name, and a swap as an agent whose next cell was
    held, the timestep before, by an agent moving onto this agent's cell.
    """
    horizon, agents = cells.shape
    block = max(1, min(horizon, _OCCUPANCY_ENTRIES // size))
    occupant = np.full((block + 1) * size, -1, dtype=np.int32)
    agent_ids = np.arange(agents, dtype=np.int32)
    for begin in range(0, horizon, block):
        window = cells[begin : min(horizon, begin + block + 1)]
        keys = np.arange(len(window))[:, None] * size + window
        occupant[keys] = agent_ids
        owner = occupant[keys]
        clash = owner != agent_ids
        if clash.any():
            t, agent = np.argwhere(clash)[0]
            first, second = sorted((int(owner[t, agent]), int(agent)))
            return f"agents {first} and {second} collide at timestep {begin + t}"
        # Who was, at timestep t, on the cell each agent enters at t + 1.
        ahead = occupant[keys[:-1] + (window[1:] - window[:-1])]
        held = (ahead >= 0) & (ahead != agent_ids)
        comes_back = np.take_along_axis(window[1:], np.where(held, ahead, 0), axis=1) == window[:-1]
        swapped = held & comes_back
        occupant[keys] = -1
        if swapped.any():
            t, agent = np.argwhere(swapped)[0]
            return f"agent {agent} swaps with agent {ahead[t, agent]} at timestep {begin + t}"
    return ""
