"""Grid connectivity helpers on boolean obstacle arrays (True = obstacle)."""

from collections import deque

import numpy as np

_FOUR_NEIGHBOURS = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=bool)


def free_components(obstacles: np.ndarray) -> tuple[np.ndarray, int]:
    """Label the 4-connected components of free cells.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean array of shape (height, width), True where a cell is blocked.

    Returns
    -------
    labels : np.ndarray
        Integer array of the same shape; 0 on obstacles, 1..count on free cells.
    count : int
        Number of free components.
    """
    from scipy import ndimage  # imported here: solver wrappers import mapf and must start fast

    labels, count = ndimage.label(~np.asarray(obstacles, dtype=bool), structure=_FOUR_NEIGHBOURS)
    return labels, int(count)


def is_connected(obstacles: np.ndarray) -> bool:
    """Return True when the free cells form exactly one 4-connected component."""
    return free_components(obstacles)[1] == 1


def bfs_distances(obstacles: np.ndarray, source: tuple[int, int]) -> np.ndarray:
    """4-connected shortest-path distances from ``source`` to every cell.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean obstacle array of shape (height, width).
    source : tuple[int, int]
        (row, col) of a free cell.

    Returns
    -------
    np.ndarray
        int64 array of distances; -1 where a cell is blocked or unreachable.
    """
    obstacles = np.asarray(obstacles, dtype=bool)
    height, width = obstacles.shape
    dist = np.full((height, width), -1, dtype=np.int64)
    row, col = source
    if obstacles[row, col]:
        raise ValueError(f"source {source} is an obstacle")
    dist[row, col] = 0
    queue = deque([(row, col)])
    while queue:
        r, c = queue.popleft()
        next_dist = dist[r, c] + 1
        for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if 0 <= nr < height and 0 <= nc < width and not obstacles[nr, nc] and dist[nr, nc] < 0:
                dist[nr, nc] = next_dist
                queue.append((nr, nc))
    return dist
