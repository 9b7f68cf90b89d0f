"""Betweenness centrality, the authors' path-end count std and the normalised-Laplacian
lambda_2 of a map's free-cell graph."""

import numba
import numpy as np
import scipy.linalg
from scipy.sparse import csr_matrix, diags, identity
from scipy.sparse.csgraph import floyd_warshall
from scipy.sparse.linalg import eigsh

from mapf import FreeCellGraph

# Up to this many nodes lambda_2 uses a dense eigensolver; above, sparse shift-invert
# (measured: 11 ms vs 92 ms dense at 511 nodes, 102 ms vs 10 s at 3248 nodes).
_DENSE_LIMIT = 64


def betweenness_centrality(obstacles: np.ndarray) -> np.ndarray:
    """Exact betweenness centrality of every free cell, normalised as networkx does.

    Brandes' algorithm: one BFS per source counts shortest paths (sigma), then the
    cells are walked back in reverse BFS order accumulating dependencies (delta). The
    result is networkx's ``betweenness_centrality(G)`` (normalized=True,
    endpoints=False): the sum over ordered source/target pairs divided by
    (n - 1)(n - 2).

    The kernel is compiled with numba (installed with ribs): Brandes is a sequence of
    tiny dependent steps, and numpy versions of it (sources batched level by level or
    BFS position by position, counts in float64) are bound by random gathers and stayed
    3-4x slower (measured 0.8-1.0 s vs 0.25 s of CPU on the random 64x64 map of
    benchmarks/bench_measures.py).

    Returns
    -------
    np.ndarray
        float64 array of length n (free cells in row-major order).
    """
    grid = FreeCellGraph(obstacles)
    n = grid.size
    if n <= 2:
        return np.zeros(n)
    return _dependency_sums(grid.neighbours.astype(np.int32)) / ((n - 1) * (n - 2))


@numba.njit(cache=True, nogil=True)
def _dependency_sums(neighbours: np.ndarray) -> np.ndarray:
    """Sum over all sources s of Brandes' delta_s(v), for every node v != s.

    ``neighbours`` is (n, 4) with ``n`` marking a missing neighbour: that dummy node
    has distance -2 forever, so it is never discovered and never a predecessor.
    """
    n = neighbours.shape[0]
    total = np.zeros(n + 1)
    dist = np.full(n + 1, -1, dtype=np.int32)
    sigma = np.zeros(n + 1)
    delta = np.zeros(n + 1)
    queue = np.empty(n, dtype=np.int32)
    dist[n] = -2
    for source in range(n):
        dist[source] = 0
        sigma[source] = 1.0
        queue[0] = source
        head, tail = 0, 1
        while head < tail:
            v = queue[head]
            head += 1
            next_level = dist[v] + 1
            for j in range(4):
                w = neighbours[v, j]
                if dist[w] == -1:
                    dist[w] = next_level
                    queue[tail] = w
                    tail += 1
                if dist[w] == next_level:
                    sigma[w] += sigma[v]
        for i in range(tail - 1, 0, -1):
            w = queue[i]
            share = (1.0 + delta[w]) / sigma[w]
            previous_level = dist[w] - 1
            for j in range(4):
                v = neighbours[w, j]
                if dist[v] == previous_level:
                    delta[v] += sigma[v] * share
            total[w] += delta[w]
        for i in range(tail):  # reset only what this source touched
            v = queue[i]
            dist[v] = -1
            sigma[v] = 0.0
            delta[v] = 0.0
    return total[:n]


def betweenness_std(obstacles: np.ndarray) -> float:
    """Population standard deviation of the free cells' betweenness centrality."""
    values = betweenness_centrality(obstacles)
    return float(values.std()) if values.size else 0.0


def normalized_laplacian(obstacles: np.ndarray) -> csr_matrix:
    """I - D^-1/2 A D^-1/2 of the free-cell graph; isolated cells get an all-zero row.

    Same convention as networkx.normalized_laplacian_matrix.
    """
    grid = FreeCellGraph(obstacles)
    degree = np.asarray(grid.adjacency().sum(axis=1)).ravel()
    inv_sqrt = np.zeros_like(degree)
    inv_sqrt[degree > 0] = 1.0 / np.sqrt(degree[degree > 0])
    scale = diags(inv_sqrt)
    eye = diags((degree > 0).astype(np.float64))
    return (eye - scale @ grid.adjacency() @ scale).tocsr()


def lambda2(obstacles: np.ndarray) -> float:
    """Second-smallest eigenvalue of the free-cell graph's normalised Laplacian.

    0 when the free cells are disconnected (or fewer than 2). Dense ``eigvalsh`` up to
    64 nodes; above, sparse shift-invert ``eigsh`` of L + 1e-3 I around 0 (L is positive
    semi-definite, so the shifted matrix is positive definite and its two eigenvalues
    nearest 0 are L's two smallest, plus 1e-3).
    """
    laplacian = normalized_laplacian(obstacles)
    n = laplacian.shape[0]
    if n < 2:
        return 0.0
    if n <= _DENSE_LIMIT:
        values = scipy.linalg.eigvalsh(laplacian.toarray(), subset_by_index=[0, 1])
    else:
        shifted = (laplacian + 1e-3 * identity(n)).tocsc()
        # A fixed start vector makes ARPACK, and so the measure, deterministic.
        start = np.random.default_rng(0).random(n)
        values = eigsh(shifted, k=2, sigma=0.0, which="LM", v0=start, return_eigenvectors=False) - 1e-3
    return float(max(np.sort(values)[1], 0.0))


def penultimate_count_std(obstacles: np.ndarray) -> float:
    """The paper's "std of betweenness" as its authors computed it (not betweenness).

    For every ordered pair (s, t) of distinct, connected free cells, take one shortest
    path from s to t and add 1 to the cell just before t on it (s itself when t is a
    neighbour of s). The counts are divided by their sum, and the measure is their
    population standard deviation over the cells with a non-zero count.

    The one path is the one Floyd-Warshall's predecessor matrix gives with the free
    cells numbered row by row (scipy's ``shortest_path(method="FW")``): it reproduces
    the ``std_bc`` stored in all the released maps, which BFS with any fixed neighbour
    order does not. Floyd-Warshall is O(n^3) in the free cells: about 0.1 s at 600,
    tens of seconds at 3,000 (64 x 64); meant for the 32 x 32 appendix experiment.
    """
    grid = FreeCellGraph(obstacles)
    if grid.size < 2:
        return 0.0
    _, predecessors = floyd_warshall(grid.adjacency(), unweighted=True, return_predecessors=True)
    counts = np.bincount(predecessors[predecessors >= 0], minlength=grid.size).astype(np.float64)
    counts = counts[counts > 0]
    return float((counts / counts.sum()).std()) if counts.size else 0.0
