"""3x3 tile-pattern distributions of a map, their smoothing, KL divergence and entropy.

Two definitions live side by side. The paper's (its authors' code): every 3x3 window
fully inside the map, the top-left cell the most significant bit, KL(map || reference)
and entropy in base 512, a 1e-12 floor on the map's side. The padded variant: one
window centred on every cell with out-of-map cells as obstacles, the top-left cell the
least significant bit, both sides smoothed by 1e-4, in nats.
"""

import numpy as np

PATTERN_SIZE = 3
PATTERN_COUNT = 2 ** (PATTERN_SIZE * PATTERN_SIZE)  # 512 obstacle/free arrangements
# Probability mass added to every pattern before a KL divergence (then renormalised):
# a pattern absent from one side costs at most about log(p / 1e-4) instead of infinity.
SMOOTHING = 1e-4


# Probability floor the paper's KL adds to the map's pattern frequencies (then
# renormalised), so that a pattern the map lacks contributes 0 instead of 0 log 0.
PAPER_FLOOR = 1e-12


def interior_pattern_counts(obstacles: np.ndarray) -> np.ndarray:
    """Count the 3x3 patterns of every window fully inside the map (the paper's tiles).

    A map of H x W cells has (H - 2) x (W - 2) windows (900 on 32 x 32). Pattern id: the
    nine cells read row by row, the top-left cell the most significant bit, so id 0 is
    all free and 511 all obstacle: id = sum of 2**(8 - 3*dr - dc) over obstacle cells.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean array (height, width), True = obstacle; both sides at least 3.

    Returns
    -------
    np.ndarray
        int64 array of length 512.
    """
    obstacles = np.asarray(obstacles, dtype=bool)
    height, width = obstacles.shape
    if height < PATTERN_SIZE or width < PATTERN_SIZE:
        raise ValueError(f"a {height}x{width} map has no 3x3 window")
    cells = obstacles.astype(np.int64)
    rows, cols = height - PATTERN_SIZE + 1, width - PATTERN_SIZE + 1
    ids = np.zeros((rows, cols), dtype=np.int64)
    last = PATTERN_SIZE * PATTERN_SIZE - 1
    for dr in range(PATTERN_SIZE):
        for dc in range(PATTERN_SIZE):
            ids |= cells[dr : dr + rows, dc : dc + cols] << (last - PATTERN_SIZE * dr - dc)
    return np.bincount(ids.ravel(), minlength=PATTERN_COUNT)


def paper_kl_divergence(counts: np.ndarray, reference: np.ndarray) -> float:
    """KL(map || reference) in base 512, as the paper's authors computed it.

    p = counts / sum + 1e-12, renormalised; q = the reference, renormalised (it carries
    its own floor, so it has no zero). Base 512 = log of the number of patterns, so a
    map whose patterns all sit where q is tiny scores far above 1.
    """
    p = normalise(counts) + PAPER_FLOOR
    p /= p.sum()
    q = np.asarray(reference, dtype=np.float64)
    q = q / q.sum()
    return float(np.sum(p * np.log(p / q)) / np.log(PATTERN_COUNT))


def pattern_entropy(counts: np.ndarray) -> float:
    """Shannon entropy in base 512 of raw pattern counts (no floor; 0 log 0 = 0).

    1 when all 512 patterns are equally frequent, 0 when the map has one pattern.
    """
    return entropy(normalise(counts)) / float(np.log(PATTERN_COUNT))


def tile_pattern_counts(obstacles: np.ndarray) -> np.ndarray:
    """Count the 3x3 tile pattern centred on every cell of a map (the padded variant).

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
