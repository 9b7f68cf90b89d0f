"""Free-cell graphs of a grid map and their shortest-path distances (4- and 8-connected)."""

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy.sparse import csr_matrix

from mapf import FreeCellGraph, free_components

_SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class InstanceGraph:
    """The largest 4-connected free component of a map, with 4- and 8-connected edges.

    Attributes
    ----------
    grid : FreeCellGraph
        The component's cells (the rest of the map counts as blocked), numbered row by row.
    octile : csr_matrix
        8-connected adjacency, weight 1 orthogonally and sqrt(2) diagonally; a diagonal
        move is present only when both orthogonal cells beside it are free (no corner
        cutting), as in the MovingAI benchmark.
    """

    grid: FreeCellGraph
    octile: csr_matrix

    @property
    def cells(self) -> np.ndarray:
        """(n, 2) int (row, col) of the component's cells, in row-major order."""
        return self.grid.cells

    @property
    def four(self) -> csr_matrix:
        """Unit-weight 4-connected adjacency between the cells (n x n)."""
        return self.grid.adjacency()

    @property
    def size(self) -> int:
        """Number of cells in the component."""
        return self.grid.size


def largest_free_component(obstacles: np.ndarray) -> np.ndarray:
    """Boolean mask of the largest 4-connected component of free cells (ties: lowest label)."""
    labels, count = free_components(obstacles)
    if count == 0:
        return np.zeros(labels.shape, dtype=bool)
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    sizes[0] = 0
    return labels == int(np.argmax(sizes))


def build_instance_graph(obstacles: np.ndarray) -> InstanceGraph:
    """Build the 4- and 8-connected graphs on the largest free component of a map.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean array (height, width), True = obstacle.

    Returns
    -------
    InstanceGraph
        Cells outside the largest component are left out: instances must lie in one
        component, and agents cannot reach the others.
    """
    inside = largest_free_component(obstacles)
    grid = FreeCellGraph(~inside)
    height, width = inside.shape
    index, n = grid.index, grid.size

    def edges(dr: int, dc: int, extra: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        # Pairs (cell, cell + (dr, dc)) with both cells inside; `extra` masks corner cutting.
        r0, r1 = max(0, -dr), height - max(0, dr)
        c0, c1 = max(0, -dc), width - max(0, dc)
        ok = inside[r0:r1, c0:c1] & inside[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        if extra is not None:
            ok &= extra
        return index[r0:r1, c0:c1][ok], index[r0 + dr : r1 + dr, c0 + dc : c1 + dc][ok]

    parts = [(*edges(0, 1), 1.0), (*edges(1, 0), 1.0)]
    for dc in (1, -1):
        c0, c1 = max(0, -dc), width - max(0, dc)
        # Both orthogonal neighbours of the diagonal step must be free.
        side = inside[1:height, c0:c1] & inside[0 : height - 1, c0 + dc : c1 + dc]
        parts.append((*edges(1, dc, side), _SQRT2))
    src = np.concatenate([p[0] for p in parts] + [p[1] for p in parts])
    dst = np.concatenate([p[1] for p in parts] + [p[0] for p in parts])
    weight = np.concatenate([np.full(p[0].size, p[2]) for p in parts] * 2)
    return InstanceGraph(grid, csr_matrix((weight, (src, dst)), shape=(n, n)))


def octile_bucket_matrix(graph: InstanceGraph, bucket_size: float) -> np.ndarray:
    """floor(octile distance / bucket_size) of every ordered pair of cells, -1 on the diagonal.

    One Dijkstra per cell on the 8-connected graph; int16 (int32 on huge maps) keeps
    the n x n table a quarter of the float64 distance matrix it replaces.
    """
    octile = graph.octile
    # Octile distances are below sqrt(2) * n, so the largest bucket bounds the dtype.
    largest = math.sqrt(2.0) * graph.size / bucket_size
    dtype = np.int16 if largest < np.iinfo(np.int16).max else np.int32
    out = np.empty((graph.size, graph.size), dtype=dtype)
    _octile_bucket_rows(octile.indptr, octile.indices, octile.data, float(bucket_size), out)
    return out


@numba.njit(cache=True, nogil=True)
def octile_bucket(distance, bucket_size):
    """The benchmark's bucket floor(octile distance / bucket_size) of one distance."""
    # The tolerance keeps sums of 1 and sqrt 2 that equal a multiple of the bucket size
    # in that bucket.
    return int(np.floor(distance / bucket_size + 1e-9))


def grid_distance_matrix(graph: InstanceGraph) -> np.ndarray:
    """4-connected shortest-path length of every ordered pair of cells (one BFS per cell), 0 on the diagonal.

    int16 (int32 on huge maps): a path is shorter than the component's cell count.
    """
    dtype = np.int16 if graph.size < np.iinfo(np.int16).max else np.int32
    out = np.empty((graph.size, graph.size), dtype=dtype)
    four = graph.four
    _grid_distance_rows(four.indptr, four.indices, out)
    return out


def pair_distances(
    graph: InstanceGraph, starts: np.ndarray, goals: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Octile and 4-connected shortest-path lengths of the pairs (starts[i], goals[i]).

    Returns
    -------
    octile : np.ndarray
        float64 distances (sqrt 2 diagonals, no corner cutting).
    grid : np.ndarray
        int64 unit-step 4-connected distances.
    """
    starts = np.ascontiguousarray(starts, dtype=np.int64)
    goals = np.ascontiguousarray(goals, dtype=np.int64)
    octile = np.empty(starts.size)
    grid = np.empty(starts.size, dtype=np.int64)
    eight, four = graph.octile, graph.four
    _octile_pair_distances(eight.indptr, eight.indices, eight.data, starts, goals, octile)
    _grid_pair_distances(four.indptr, four.indices, starts, goals, grid)
    return octile, grid


# The kernels below are compiled with numba (installed with ribs): Dijkstra and BFS are
# sequences of tiny dependent steps that scipy only offers one whole matrix row at a
# time (0.3 ms per source on a 64x64 map, 1 s for all pairs).


@numba.njit(cache=True, nogil=True)
def _octile_search(indptr, indices, weights, source, target, dist, settled, cells, keys):
    """Dijkstra from ``source`` into ``dist``; stops once ``target`` (>= 0) is settled.

    Edges weigh 1 or sqrt 2, so two FIFO queues replace the heap: cells are settled in
    order of distance, so the keys pushed into each queue (distance + its weight) never
    decrease, and the next cell to settle is at the head of one of the two queues.
    ``cells`` and ``keys`` are (2, capacity) buffers: queue 0 orthogonal, 1 diagonal.
    """
    dist[:] = np.inf
    settled[:] = False
    dist[source] = 0.0
    cells[0, 0] = source
    keys[0, 0] = 0.0
    head0, tail0, head1, tail1 = 0, 1, 0, 0
    while True:
        if head0 < tail0 and (head1 == tail1 or keys[0, head0] <= keys[1, head1]):
            v = cells[0, head0]
            key = keys[0, head0]
            head0 += 1
        elif head1 < tail1:
            v = cells[1, head1]
            key = keys[1, head1]
            head1 += 1
        else:
            break  # the rest is unreachable
        if settled[v] or key > dist[v]:
            continue  # a stale entry: v was reached more cheaply later
        settled[v] = True
        if v == target:
            break
        for e in range(indptr[v], indptr[v + 1]):
            w = indices[e]
            candidate = key + weights[e]
            if candidate < dist[w]:
                dist[w] = candidate
                if weights[e] < 1.2:
                    cells[0, tail0] = w
                    keys[0, tail0] = candidate
                    tail0 += 1
                else:
                    cells[1, tail1] = w
                    keys[1, tail1] = candidate
                    tail1 += 1


@numba.njit(cache=True, nogil=True)
def _octile_bucket_rows(indptr, indices, weights, bucket_size, out):
    n = indptr.size - 1
    dist = np.empty(n)
    settled = np.empty(n, dtype=np.bool_)
    cells = np.empty((2, indices.size + 1), dtype=np.int64)
    keys = np.empty((2, indices.size + 1))
    for source in range(n):
        _octile_search(indptr, indices, weights, source, -1, dist, settled, cells, keys)
        for v in range(n):
            out[source, v] = octile_bucket(dist[v], bucket_size) if settled[v] else -1
        out[source, source] = -1  # start == goal is not a useful pair


@numba.njit(cache=True, nogil=True)
def _octile_pair_distances(indptr, indices, weights, starts, goals, out):
    n = indptr.size - 1
    dist = np.empty(n)
    settled = np.empty(n, dtype=np.bool_)
    cells = np.empty((2, indices.size + 1), dtype=np.int64)
    keys = np.empty((2, indices.size + 1))
    for i in range(starts.size):
        _octile_search(indptr, indices, weights, starts[i], goals[i], dist, settled, cells, keys)
        out[i] = dist[goals[i]]


@numba.njit(cache=True, nogil=True)
def _bfs(indptr, indices, source, target, dist, queue):
    """4-connected BFS from ``source`` into ``dist`` (-1: not reached); stops once ``target`` (>= 0) is reached."""
    dist[:] = -1
    dist[source] = 0
    queue[0] = source
    head, tail = 0, 1
    while head < tail and (target < 0 or dist[target] < 0):
        v = queue[head]
        head += 1
        for e in range(indptr[v], indptr[v + 1]):
            w = indices[e]
            if dist[w] < 0:
                dist[w] = dist[v] + 1
                queue[tail] = w
                tail += 1


@numba.njit(cache=True, nogil=True)
def _grid_distance_rows(indptr, indices, out):
    queue = np.empty(indptr.size - 1, dtype=np.int64)
    for source in range(indptr.size - 1):
        _bfs(indptr, indices, source, -1, out[source], queue)


@numba.njit(cache=True, nogil=True)
def _grid_pair_distances(indptr, indices, starts, goals, out):
    n = indptr.size - 1
    dist = np.empty(n, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    for i in range(starts.size):
        _bfs(indptr, indices, starts[i], goals[i], dist, queue)
        out[i] = dist[goals[i]]
