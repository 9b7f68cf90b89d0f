"""Grid connectivity on boolean obstacle arrays (True = obstacle): components, BFS, the free-cell graph."""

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


class FreeCellGraph:
    """The 4-connected graph on a map's free cells, numbered row by row.

    The one graph every part of the project builds on (measures, instances, LTF's
    guide paths): cell ``u`` is ``cells[u]``, and ``index`` maps a (row, col) back to it.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean array of shape (height, width), True where a cell is blocked.

    Attributes
    ----------
    cells : np.ndarray
        (n, 2) int64 (row, col) of each free cell, in row-major order.
    index : np.ndarray
        (height, width) int64 cell number, -1 on obstacles.
    neighbours : np.ndarray
        (n, 4) int64 numbers of the east, south, west and north neighbours; ``n`` (a
        dummy node) where there is none.
    indptr, indices : np.ndarray
        CSR adjacency: the neighbours of ``u`` are ``indices[indptr[u]:indptr[u + 1]]``,
        in increasing order.
    """

    def __init__(self, obstacles: np.ndarray) -> None:
        free = ~np.asarray(obstacles, dtype=bool)
        height, width = free.shape
        padded = np.full((height + 2, width + 2), -1, dtype=np.int64)
        rows, cols = np.nonzero(free)
        n = rows.size
        padded[rows + 1, cols + 1] = np.arange(n)
        around = np.stack(
            [padded[rows + 1, cols + 2], padded[rows + 2, cols + 1], padded[rows + 1, cols], padded[rows, cols + 1]],
            axis=1,
        )
        self.cells = np.stack([rows, cols], axis=1).astype(np.int64)
        self.index = padded[1:-1, 1:-1].copy()
        self.neighbours = np.where(around < 0, n, around)
        ordered = np.sort(np.where(around < 0, np.iinfo(np.int64).max, around), axis=1)
        valid = ordered != np.iinfo(np.int64).max
        self.indices = ordered[valid]
        self.indptr = np.concatenate([[0], np.cumsum(valid.sum(axis=1))]).astype(np.int64)

    @property
    def size(self) -> int:
        """Number of free cells."""
        return int(self.cells.shape[0])

    @property
    def edge_source(self) -> np.ndarray:
        """(m,) the source cell ``u`` of each CSR entry (the row of ``indices[k]``)."""
        return np.repeat(np.arange(self.size, dtype=np.int64), np.diff(self.indptr))

    def adjacency(self, weights: np.ndarray | None = None):
        """The graph as a scipy CSR matrix (n x n); ``weights`` per CSR entry (default 1)."""
        from scipy.sparse import csr_matrix  # imported here, as in free_components

        data = np.ones(self.indices.size) if weights is None else weights
        return csr_matrix((data, self.indices, self.indptr), shape=(self.size, self.size))
