"""MAPF instances from given start/goal pairs (e.g. the ones a released map file stores)."""

import numpy as np

from workers.instances._graph import build_instance_graph
from workers.instances._instance import Instance, instance_of


def instance_from_pairs(
    obstacles: np.ndarray,
    starts: list[tuple[int, int]],
    goals: list[tuple[int, int]],
    bucket_size: float = 4,
) -> Instance:
    """The instance of given (row, col) start/goal pairs, with the benchmark's distance columns.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean array (height, width), True = obstacle.
    starts, goals : list[tuple[int, int]]
        (row, col) cells, one pair per agent, in agent order.
    bucket_size : float
        Bucket width in octile distance (4 in the benchmark).

    Returns
    -------
    Instance
        The pairs as given, with their octile and 4-connected distances and buckets.

    Raises
    ------
    ValueError
        When the lists differ in length, or a cell is not in the map's largest free
        component (off the map, blocked, or cut off).
    """
    if len(starts) != len(goals):
        raise ValueError(f"{len(starts)} starts but {len(goals)} goals")
    graph = build_instance_graph(obstacles)
    index = graph.grid.index
    height, width = index.shape

    def cell_index(kind: str, agent: int, cell: tuple[int, int]) -> int:
        row, col = cell
        if not (0 <= row < height and 0 <= col < width) or index[row, col] < 0:
            raise ValueError(f"{kind} of agent {agent} at (row {row}, col {col}) is not a free cell of the map")
        return int(index[row, col])

    start_ids = np.array([cell_index("start", i, cell) for i, cell in enumerate(starts)], dtype=np.int64)
    goal_ids = np.array([cell_index("goal", i, cell) for i, cell in enumerate(goals)], dtype=np.int64)
    return instance_of(graph, start_ids, goal_ids, bucket_size)
