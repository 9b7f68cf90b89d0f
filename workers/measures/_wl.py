"""Weisfeiler-Lehman subtree label histograms of a map's 4-connected free-cell graph."""

import numpy as np

WL_ITERATIONS = 3
_MASK = np.uint64(0xFFFFFFFFFFFFFFFF)


def _mix(x: np.ndarray) -> np.ndarray:
    """splitmix64 finaliser: a fixed, well-spread 64-bit hash (no per-process salt)."""
    with np.errstate(over="ignore"):
        x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return (x ^ (x >> np.uint64(31))) & _MASK


def wl_label_counts(obstacles: np.ndarray, iterations: int = WL_ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
    """Histogram of Weisfeiler-Lehman labels over iterations 1..``iterations``.

    Nodes are the free cells, edges join 4-neighbours. Every node starts with the same
    label; an iteration relabels a node by hashing its label with the sorted labels of
    its neighbours (missing neighbours = a fixed sentinel), so iteration t describes the
    node's radius-t neighbourhood tree (iteration 1 = degree). Labels are 64-bit hashes,
    identical across maps and processes, so histograms of different maps can be compared.
    Iteration 0 is left out: it is one label for all nodes on every map.

    Returns
    -------
    labels, counts : np.ndarray
        Sorted unique uint64 labels (iteration folded into the hash) and their counts.
    """
    free = ~np.asarray(obstacles, dtype=bool)
    height, width = free.shape
    index = np.full((height + 2, width + 2), -1, dtype=np.int64)
    rows, cols = np.nonzero(free)
    n = rows.size
    if n == 0:
        return np.zeros(0, dtype=np.uint64), np.zeros(0, dtype=np.int64)
    index[rows + 1, cols + 1] = np.arange(n)
    neighbours = np.stack(
        [index[rows, cols + 1], index[rows + 2, cols + 1], index[rows + 1, cols], index[rows + 1, cols + 2]],
        axis=1,
    )
    missing = neighbours < 0
    labels = np.full(n, 1, dtype=np.uint64)
    sentinel = np.uint64(0)
    found = []
    for t in range(1, iterations + 1):
        extended = np.append(labels, sentinel)
        around = np.sort(extended[np.where(missing, n, neighbours)], axis=1)
        with np.errstate(over="ignore"):
            h = _mix(labels ^ _mix(np.full(n, t, dtype=np.uint64)))
            for j in range(4):
                h = _mix(h + around[:, j] * np.uint64(0x9E3779B97F4A7C15))
        labels = h
        found.append(labels)
    unique, counts = np.unique(np.concatenate(found), return_counts=True)
    return unique, counts
