"""3x3 tile-pattern distributions of a map, their smoothing, KL divergence and entropy."""

import numpy as np

PATTERN_SIZE = 3
PATTERN_COUNT = 2 ** (PATTERN_SIZE * PATTERN_SIZE)  # 512 obstacle/free arrangements
# Probability mass added to every pattern before a KL divergence (then renormalised):
# a pattern absent from one side costs at most about log(p / 1e-4) instead of infinity.
SMOOTHING = 1e-4


def tile_pattern_counts(obstacles: np.ndarray) -> np.ndarray:
    """Count the 3x3 tile pattern centred on every cell of a map.

    Cells outside the map count as obstacles (a MAPF map's edge is impassable), so a
    map of H x W cells has exactly H * W patterns. Pattern id = sum of 2**(3*dr + dc)
    over the obstacle cells (dr, dc) of the 3x3 window, read row-major from top-left.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean array (height, width), True = obstacle.

    Returns
    -------
    np.ndarray
        int64 array of length 512.
    """
    obstacles = np.asarray(obstacles, dtype=bool)
    height, width = obstacles.shape
    padded = np.pad(obstacles, 1, constant_values=True).astype(np.int64)
    ids = np.zeros((height, width), dtype=np.int64)
    for dr in range(PATTERN_SIZE):
        for dc in range(PATTERN_SIZE):
            ids |= padded[dr : dr + height, dc : dc + width] << (PATTERN_SIZE * dr + dc)
    return np.bincount(ids.ravel(), minlength=PATTERN_COUNT)


def normalise(counts: np.ndarray) -> np.ndarray:
    """Counts to a probability vector (all zeros stay all zeros)."""
    counts = np.asarray(counts, dtype=np.float64)
    total = counts.sum()
    return counts / total if total > 0 else counts


def smooth(probabilities: np.ndarray, epsilon: float = SMOOTHING) -> np.ndarray:
    """Add ``epsilon`` to every entry of a probability vector and renormalise."""
    return (probabilities + epsilon) / (probabilities.sum() + epsilon * probabilities.size)


def kl_divergence(p: np.ndarray, q: np.ndarray, epsilon: float = SMOOTHING) -> float:
    """KL(p || q) in nats, both sides smoothed with ``epsilon`` so the result is finite.

    Smoothing both sides (not only q) keeps KL(p || p) = 0.
    """
    ps, qs = smooth(p, epsilon), smooth(q, epsilon)
    return float(np.sum(ps * np.log(ps / qs)))


def entropy(probabilities: np.ndarray) -> float:
    """Shannon entropy in nats of an unsmoothed distribution (0 log 0 = 0)."""
    p = probabilities[probabilities > 0]
    return float(-np.sum(p * np.log(p)) + 0.0)
