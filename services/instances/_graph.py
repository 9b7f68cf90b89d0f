"""Free-cell graphs of a grid map and their shortest-path distances (4- and 8-connected)."""

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

_FOUR = ndimage.generate_binary_structure(2, 1)
_SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class FreeCellGraph:
    """The cells of the largest 4-connected free component, with 4- and 8-connected edges.

    Attributes
    ----------
    cells : np.ndarray
        (n, 2) int array of (row, col) of the component's cells, in row-major order.
    four : csr_matrix
        Unit-weight 4-connected adjacency between the cells (n x n).
    octile : csr_matrix
        8-connected adjacency, weight 1 orthogonally and sqrt(2) diagonally; a diagonal
        move is present only when both orthogonal cells beside it are free (no corner
        cutting), as in the MovingAI benchmark.
    """

    cells: np.ndarray
    four: csr_matrix
    octile: csr_matrix

    @property
    def size(self) -> int:
        """Number of cells in the component."""
        return int(self.cells.shape[0])


def largest_free_component(obstacles: np.ndarray) -> np.ndarray:
    """Boolean mask of the largest 4-connected component of free cells (ties: lowest label)."""
    free = ~np.asarray(obstacles, dtype=bool)
    labels, count = ndimage.label(free, structure=_FOUR)
    if count == 0:
        return np.zeros_like(free)
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    sizes[0] = 0
    return labels == int(np.argmax(sizes))


def build_free_cell_graph(obstacles: np.ndarray) -> FreeCellGraph:
    """Build the 4- and 8-connected graphs on the largest free component of a map.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean array (height, width), True = obstacle.

    Returns
    -------
    FreeCellGraph
        Cells outside the largest component are left out: instances must lie in one
        component, and agents cannot reach the others.
    """
    inside = largest_free_component(obstacles)
    height, width = inside.shape
    index = np.full((height, width), -1, dtype=np.int64)
    rows, cols = np.nonzero(inside)
    index[rows, cols] = np.arange(rows.size)
    n = rows.size

    def edges(dr: int, dc: int, extra: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        # Pairs (cell, cell + (dr, dc)) with both cells inside; `extra` masks corner cutting.
        r0, r1 = max(0, -dr), height - max(0, dr)
        c0, c1 = max(0, -dc), width - max(0, dc)
        ok = inside[r0:r1, c0:c1] & inside[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        if extra is not None:
            ok &= extra
        src = index[r0:r1, c0:c1][ok]
        dst = index[r0 + dr : r1 + dr, c0 + dc : c1 + dc][ok]
        return src, dst

    orth = [edges(0, 1), edges(1, 0)]
    diag = []
    for dc in (1, -1):
        r0, r1 = 0, height - 1
        c0, c1 = max(0, -dc), width - max(0, dc)
        # Both orthogonal neighbours of the diagonal step must be free.
        side = inside[r0 + 1 : r1 + 1, c0:c1] & inside[r0:r1, c0 + dc : c1 + dc]
        diag.append(edges(1, dc, side))

    def matrix(parts: list[tuple[np.ndarray, np.ndarray, float]]) -> csr_matrix:
        src = np.concatenate([p[0] for p in parts] + [p[1] for p in parts])
        dst = np.concatenate([p[1] for p in parts] + [p[0] for p in parts])
        weight = np.concatenate([np.full(p[0].size, p[2]) for p in parts] * 2)
        return csr_matrix((weight, (src, dst)), shape=(n, n))

    four = matrix([(s, d, 1.0) for s, d in orth])
    octile = matrix([(s, d, 1.0) for s, d in orth] + [(s, d, _SQRT2) for s, d in diag])
    return FreeCellGraph(np.stack([rows, cols], axis=1), four, octile)


def octile_distance_matrix(graph: FreeCellGraph, sources: np.ndarray | None = None) -> np.ndarray:
    """Octile shortest-path distances (Dijkstra) from ``sources`` (default: all cells)."""
    # The matrices are symmetric already; directed=True skips scipy's symmetrisation.
    return shortest_path(graph.octile, method="D", directed=True, indices=sources)


def four_connected_distance_matrix(graph: FreeCellGraph, sources: np.ndarray) -> np.ndarray:
    """4-connected (unit-step) shortest-path distances from ``sources`` to every cell."""
    return shortest_path(graph.four, method="D", directed=True, unweighted=True, indices=sources)
