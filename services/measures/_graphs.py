"""Betweenness centrality and the normalised-Laplacian lambda_2 of a map's free-cell graph."""

import numpy as np
import scipy.linalg
from scipy.sparse import csr_matrix, diags, identity
from scipy.sparse.csgraph import shortest_path
from scipy.sparse.linalg import eigsh

# Entries (sources x cells) handled per chunk of sources in the betweenness sweep.
_CHUNK_ENTRIES = 1 << 22
# Up to this many nodes lambda_2 uses a dense eigensolver; above, sparse shift-invert
# (measured: 11 ms vs 92 ms dense at 511 nodes, 102 ms vs 10 s at 3248 nodes).
_DENSE_LIMIT = 64


class FreeCellGrid:
    """The 4-connected graph on all free cells of a map.

    Attributes
    ----------
    neighbours : np.ndarray
        (n, 4) int64 node ids of the E, S, W, N neighbours; ``n`` (a dummy node) where
        there is none.
    adjacency : csr_matrix
        Symmetric 0/1 adjacency (n x n).
    """

    def __init__(self, obstacles: np.ndarray) -> None:
        free = ~np.asarray(obstacles, dtype=bool)
        height, width = free.shape
        index = np.full((height + 2, width + 2), -1, dtype=np.int64)
        rows, cols = np.nonzero(free)
        n = rows.size
        index[rows + 1, cols + 1] = np.arange(n)
        around = np.stack(
            [
                index[rows + 1, cols + 2],
                index[rows + 2, cols + 1],
                index[rows + 1, cols],
                index[rows, cols + 1],
            ],
            axis=1,
        )
        self.size = int(n)
        self.neighbours = np.where(around < 0, n, around)
        src = np.repeat(np.arange(n), 4)[around.ravel() >= 0]
        dst = around.ravel()[around.ravel() >= 0]
        self.adjacency = csr_matrix((np.ones(src.size), (src, dst)), shape=(n, n))


def betweenness_centrality(obstacles: np.ndarray) -> np.ndarray:
    """Exact betweenness centrality of every free cell, normalised as networkx does.

    Brandes' algorithm, vectorised over many sources at once: scipy gives the BFS
    distances of a chunk of sources; entries (source, cell) are then taken level by
    level (all cells at distance d from their source together). Shortest-path counts
    sigma are pulled from the level below and dependencies delta from the level above;
    because neighbours of a level-d cell sit at levels d-1, d or d+1 only, and the
    arrays hold zeros until a level is done, no masks are needed. The result is
    networkx's ``betweenness_centrality(G)`` (normalized=True, endpoints=False): the
    sum over ordered source/target pairs divided by (n - 1)(n - 2).

    Returns
    -------
    np.ndarray
        float64 array of length n (free cells in row-major order).
    """
    grid = FreeCellGrid(obstacles)
    n = grid.size
    if n <= 2:
        return np.zeros(n)
    total = np.zeros(n + 1)
    chunk = max(1, min(n, _CHUNK_ENTRIES // (n + 1)))
    for first in range(0, n, chunk):
        sources = np.arange(first, min(n, first + chunk))
        total += _dependencies(grid, sources).sum(axis=0)
    return total[:n] / ((n - 1) * (n - 2))


def _dependencies(grid: FreeCellGrid, sources: np.ndarray) -> np.ndarray:
    """Brandes dependencies delta[s, v] for a chunk of sources (k x (n + 1))."""
    n = grid.size
    k = sources.size
    dist = shortest_path(grid.adjacency, method="D", directed=True, unweighted=True, indices=sources)
    dist = np.where(np.isinf(dist), -1, dist).astype(np.int16 if n < 32000 else np.int32)
    flat = dist.ravel()
    order = np.argsort(flat, kind="stable")  # radix sort for int16
    levels = np.searchsorted(flat[order], np.arange(-1, int(flat.max()) + 2))
    stride = n + 1
    # Entry (s, v) of the chunk lives at s * stride + v; column n is the dummy node.
    entries = (order // n) * stride + order % n
    sigma = np.zeros(k * stride)
    sigma[np.arange(k) * stride + sources] = 1.0
    # Neighbour entries of each level's entries, gathered once for both sweeps.
    levels_at = []
    for d in range(1, levels.size - 2):
        at = entries[levels[d + 1] : levels[d + 2]]
        cell = at % stride
        levels_at.append((at, (at - cell)[:, None] + grid.neighbours[cell]))
    for at, nbr in levels_at:
        sigma[at] = sigma[nbr].sum(axis=1)
    ratio = np.zeros(k * stride)  # (1 + delta) / sigma, zero until a level is done
    delta = np.zeros(k * stride)
    for at, nbr in reversed(levels_at):
        delta[at] = sigma[at] * ratio[nbr].sum(axis=1)
        ratio[at] = (1.0 + delta[at]) / sigma[at]
    return delta.reshape(k, stride)


def betweenness_std(obstacles: np.ndarray) -> float:
    """Population standard deviation of the free cells' betweenness centrality."""
    values = betweenness_centrality(obstacles)
    return float(values.std()) if values.size else 0.0


def normalized_laplacian(obstacles: np.ndarray) -> csr_matrix:
    """I - D^-1/2 A D^-1/2 of the free-cell graph; isolated cells get an all-zero row.

    Same convention as networkx.normalized_laplacian_matrix.
    """
    grid = FreeCellGrid(obstacles)
    degree = np.asarray(grid.adjacency.sum(axis=1)).ravel()
    inv_sqrt = np.zeros_like(degree)
    inv_sqrt[degree > 0] = 1.0 / np.sqrt(degree[degree > 0])
    scale = diags(inv_sqrt)
    eye = diags((degree > 0).astype(np.float64))
    return (eye - scale @ grid.adjacency @ scale).tocsr()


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
