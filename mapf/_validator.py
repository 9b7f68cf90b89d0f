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
    """Sum over agents of the time they last arrive at their goal (trailing waits excluded)."""
    total = 0
    for path, goal in zip(paths, goals):
        arrival = len(path) - 1
        while arrival > 0 and tuple(path[arrival - 1]) == tuple(goal):
            arrival -= 1
        total += arrival
    return total


def validate_paths(
    obstacles: np.ndarray,
    starts: list[tuple[int, int]],
    goals: list[tuple[int, int]],
    paths: list,
) -> PathReport:
    """Check paths on a grid; agents stay at their last cell after their path ends.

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
        Validity with a reason, agents at goal at the end, and SoC/makespan when all
        agents end at their goals.
    """
    obstacles = np.asarray(obstacles, dtype=bool)
    height, width = obstacles.shape
    if len(paths) != len(starts) or len(goals) != len(starts):
        return _invalid(f"{len(paths)} paths for {len(starts)} agents")
    if not paths:
        return PathReport(True, "", 0, 0, 0)
    arrays = [np.asarray(path, dtype=np.int64).reshape(-1, 2) for path in paths]
    if any(len(cells) == 0 for cells in arrays):
        return _invalid("an agent has an empty path")
    horizon = max(len(cells) for cells in arrays)
    agents = len(arrays)
    rows = np.empty((horizon, agents), dtype=np.int64)
    cols = np.empty_like(rows)
    for agent, cells in enumerate(arrays):
        rows[: len(cells), agent], cols[: len(cells), agent] = cells[:, 0], cells[:, 1]
        rows[len(cells) :, agent], cols[len(cells) :, agent] = cells[-1, 0], cells[-1, 1]
    start_array = np.asarray(starts, dtype=np.int64).reshape(-1, 2)
    goal_array = np.asarray(goals, dtype=np.int64).reshape(-1, 2)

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
    size = height * width
    # Vertex conflicts: two (timestep, cell) keys alike, over all timesteps at once.
    keys = (np.arange(horizon)[:, None] * size + cells).ravel()
    order = np.argsort(keys, kind="stable")
    same = np.flatnonzero(keys[order][1:] == keys[order][:-1])
    if same.size:
        first, second = order[same[0]], order[same[0] + 1]
        t = first // agents
        return _invalid(f"agents {first % agents} and {second % agents} collide at timestep {t}")
    # Swap conflicts: a move a -> b at t while another agent moves b -> a.
    t_index, movers = np.nonzero(cells[:-1] != cells[1:])
    before, after = cells[t_index, movers], cells[t_index + 1, movers]
    forward = (t_index * size + before) * size + after
    backward = (t_index * size + after) * size + before
    swapped = np.isin(forward, backward)
    if swapped.any():
        index = np.flatnonzero(swapped)[0]
        return _invalid(f"agent {movers[index]} swaps with another agent at timestep {t_index[index]}")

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
