"""MAPF instances as the paper's authors' code drew them: far start/goal pairs, agents spread over bands of starts."""

import numba
import numpy as np

from workers.instances._graph import grid_distance_matrix
from workers.instances._instance import Instance, instance_graph_and_rng, instance_of

#: Bands of starts: the far pairs in row-major order (by start, then goal), cut into this
#: many runs of (nearly) equal length, the first ones one pair longer.
BANDS = 5
# A pair is far when its length is above the longest shortest path of the map over
# _FAR_DIVISOR; once an instance has refused _REFUSALS_BEFORE_FALLBACK draws (a start or
# a goal already taken), its remaining agents draw from the pairs above it over
# _FALLBACK_DIVISOR, unbanded; while its refusals + 1 is a multiple of _NEXT_BAND_EVERY,
# it draws from the next band (the last band's next is the first). The authors' numbers.
_FAR_DIVISOR = 4
_FALLBACK_DIVISOR = 8
_REFUSALS_BEFORE_FALLBACK = 15
_NEXT_BAND_EVERY = 3
# Refused draws in a row from the fallback pairs before its pairs still open are listed
# and one is chosen among them (the authors' code would loop on).
_TRIES_BEFORE_LISTING = 64


def band_of_agent(agent: int, num_agents: int) -> int:
    """The band agent number ``agent`` (0-based, in drawing order) draws from, before refusals move it.

    With m = num_agents // BANDS: agents 0 to m the first band (m + 1 of them), each next
    m agents the next band, the rest the last band (m - 1 when num_agents is a multiple
    of BANDS), as in the authors' code.
    """
    share = max(1, num_agents // BANDS)
    return min(BANDS - 1, max(0, (agent - 1) // share))


class _LongPairs:
    """The ordered pairs of cells whose distance is above a threshold, numbered row-major (by start, then goal).

    Not listed: a position is found from the per-start counts and one row of the
    distance table, so the memory is the table's and a vector, not one entry per pair
    (tens of millions of pairs on a 64 x 64 map).
    """

    def __init__(self, distances: np.ndarray, threshold: float) -> None:
        self._distances = distances
        self._threshold = threshold
        self._ends = np.cumsum(_count_above(distances, threshold))  # pairs of the starts up to each one
        self.size = int(self._ends[-1]) if self._ends.size else 0

    def at(self, position: int) -> tuple[int, int]:
        """The (start, goal) numbered ``position``."""
        start = int(np.searchsorted(self._ends, position, "right"))
        before = int(self._ends[start - 1]) if start else 0
        return start, int(np.flatnonzero(self._distances[start] > self._threshold)[position - before])

    def open_pair(self, used_start: np.ndarray, used_goal: np.ndarray, rng: np.random.Generator) -> tuple[int, int] | None:
        """A uniformly random pair whose start and goal are both unused, or None (counted row by row, not listed)."""
        starts = np.flatnonzero(~used_start)
        counts = np.array([np.count_nonzero(self._open_goals(s, used_goal)) for s in starts], dtype=np.int64)
        if counts.sum() == 0:
            return None
        pick = int(rng.integers(counts.sum()))
        row = int(np.searchsorted(np.cumsum(counts), pick, "right"))
        before = int(counts[:row].sum())
        return int(starts[row]), int(np.flatnonzero(self._open_goals(starts[row], used_goal))[pick - before])

    def _open_goals(self, start: int, used_goal: np.ndarray) -> np.ndarray:
        return (self._distances[start] > self._threshold) & ~used_goal


@numba.njit(cache=True, nogil=True)
def _count_above(distances, threshold):
    counts = np.zeros(distances.shape[0], dtype=np.int64)
    for s in range(distances.shape[0]):
        for g in range(distances.shape[1]):
            if distances[s, g] > threshold:
                counts[s] += 1
    return counts


class _FarBandSampler:
    """Draws one instance's pairs band by band, uniformly among a band's pairs, with distinct starts and goals."""

    def __init__(self, distances: np.ndarray, rng: np.random.Generator) -> None:
        longest = int(distances.max()) if distances.size else 0
        self._far = _LongPairs(distances, longest / _FAR_DIVISOR)
        self._fallback = _LongPairs(distances, longest / _FALLBACK_DIVISOR)
        # Each band a run of far-pair positions, cut as np.array_split cuts: the first ones one longer.
        share, longer = divmod(self._far.size, BANDS)
        sizes = [share + 1] * longer + [share] * (BANDS - longer)
        self._bands = [(int(end) - size, int(end)) for size, end in zip(sizes, np.cumsum(sizes))]
        self._cells = distances.shape[0]
        self._rng = rng

    def draw(self, num_agents: int) -> tuple[np.ndarray, np.ndarray]:
        """Start and goal cell indices of ``num_agents`` agents, in the order they were drawn."""
        if self._far.size < num_agents:
            raise ValueError(f"the map has {self._far.size} far start/goal pairs, fewer than {num_agents} agents")
        used_start = np.zeros(self._cells, dtype=bool)
        used_goal = np.zeros(self._cells, dtype=bool)
        pairs: list[tuple[int, int]] = []
        refusals = in_a_row = 0
        while len(pairs) < num_agents:
            pairs_from, low, high = self._pool(band_of_agent(len(pairs), num_agents), refusals)
            start, goal = pairs_from.at(int(self._rng.integers(low, high)))
            if used_start[start] or used_goal[goal]:
                refusals += 1
                in_a_row += 1
                if in_a_row < _TRIES_BEFORE_LISTING or pairs_from is not self._fallback:
                    continue
                found = self._fallback.open_pair(used_start, used_goal, self._rng)
                if found is None:
                    raise ValueError(f"only {len(pairs)} of {num_agents} agents could get distinct starts and goals")
                start, goal = found
            used_start[start] = used_goal[goal] = True
            pairs.append((start, goal))
            in_a_row = 0
        drawn = np.array(pairs, dtype=np.int64)
        return drawn[:, 0], drawn[:, 1]

    def _pool(self, band: int, refusals: int) -> tuple[_LongPairs, int, int]:
        """The pairs the next draw is made from: a pair set and a run of its positions."""
        if refusals >= _REFUSALS_BEFORE_FALLBACK:
            return self._fallback, 0, self._fallback.size
        if (refusals + 1) % _NEXT_BAND_EVERY == 0:
            band = (band + 1) % BANDS
        low, high = self._bands[band]
        if low == high:
            return self._fallback, 0, self._fallback.size
        return self._far, low, high


def generate_far_band_instances(
    obstacles: np.ndarray, num_agents: int, count: int, seed: int | np.random.Generator
) -> list[Instance]:
    """Generate MAPF instances with the start/goal rule of the code that made the paper's archives.

    A start/goal pair is far when its 4-connected shortest path is longer than a quarter
    of the map's longest one. The far pairs, in row-major order (by start, then goal),
    are cut into :data:`BANDS` runs of nearly equal length, so each band holds the starts
    of a horizontal strip of the map. Agents are drawn in order, band by band (see
    :func:`band_of_agent`: with 50 agents 11, 10, 10, 10 and 9), each a pair drawn
    uniformly from its band whose start no agent starts at and whose goal no agent ends
    at (a start may be another agent's goal); a draw that fails that is refused. While
    the refusals so far + 1 are a multiple of 3 the draws come from the next band, and
    after 15 refusals the rest of the instance's agents draw from all pairs longer than
    an eighth of the longest path: as the authors' code does, whose 240 stored instances
    of the released maps hold these band counts. Agents keep the order they were drawn in.

    Left out of the authors' code: it never draws a band's last pair; it loops forever
    when the pairs run out (here: a ValueError); its random numbers (numpy's global
    generator) cannot be replayed.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean array (height, width), True = obstacle. Only the largest 4-connected
        free component is used (a repaired map has one).
    num_agents : int
        Agents per instance.
    count : int
        Number of instances.
    seed : int or np.random.Generator
        Seed of a numpy Generator (or the generator itself).

    Returns
    -------
    list[Instance]
        ``buckets`` holds each pair's benchmark bucket, floor(octile distance / 4), for
        the .scen files.

    Raises
    ------
    ValueError
        When the map has fewer far pairs than agents, or the pairs run out before every
        agent has a distinct start and a distinct goal.
    """
    graph, rng = instance_graph_and_rng(obstacles, num_agents, count, seed)
    sampler = _FarBandSampler(grid_distance_matrix(graph), rng)
    return [instance_of(graph, *sampler.draw(num_agents)) for _ in range(count)]
