"""MAPF instances as the paper's authors' code drew them: far start/goal pairs, agents spread over bands of starts."""

import numpy as np

from workers.instances._even import Instance, instance_of
from workers.instances._graph import build_instance_graph, grid_distance_matrix

#: Bands of starts: the far pairs in row-major order (by start, then goal), cut into this
#: many runs of (nearly) equal length; each band gets (nearly) the same share of agents.
BANDS = 5
# A pair is far when its length is above the longest shortest path of the map over
# _FAR_DIVISOR; after _REFUSALS_BEFORE_FALLBACK refused draws (a start or a goal already
# taken) in one instance, its remaining agents draw from the pairs above it over
# _FALLBACK_DIVISOR, unbanded. The authors' code's numbers.
_FAR_DIVISOR = 4
_FALLBACK_DIVISOR = 8
_REFUSALS_BEFORE_FALLBACK = 15
# Draws from one pool before its pairs still open are listed and one is chosen among them.
_TRIES_BEFORE_LISTING = 64


class _FarBandSampler:
    """Draws one instance's pairs: each band's quota, uniformly among the band's pairs, distinct starts and goals."""

    def __init__(self, distances: np.ndarray, rng: np.random.Generator) -> None:
        longest = int(distances.max()) if distances.size else 0
        # Linear indices start * n + goal: row-major, so a band is a run of starts.
        self._far = np.flatnonzero(distances > longest / _FAR_DIVISOR)
        self._fallback = np.flatnonzero(distances > longest / _FALLBACK_DIVISOR)
        self._bands = np.array_split(self._far, BANDS)
        self._n = distances.shape[0]
        self._rng = rng

    def draw(self, num_agents: int) -> tuple[np.ndarray, np.ndarray]:
        """Start and goal cell indices of ``num_agents`` agents, band by band (the authors' order)."""
        if self._far.size < num_agents:
            raise ValueError(f"the map has {self._far.size} far start/goal pairs, fewer than {num_agents} agents")
        used_start = np.zeros(self._n, dtype=bool)
        used_goal = np.zeros(self._n, dtype=bool)
        quotas = [part.size for part in np.array_split(np.arange(num_agents), BANDS)]
        pairs: list[int] = []
        refusals = 0
        for band, quota in zip(self._bands, quotas):
            for _ in range(quota):
                pool = band if refusals < _REFUSALS_BEFORE_FALLBACK and band.size else self._fallback
                pair, refused = self._pick(pool, used_start, used_goal)
                refusals += refused
                if pair is None and pool is not self._fallback:
                    pair, refused = self._pick(self._fallback, used_start, used_goal)
                    refusals += refused
                if pair is None:
                    raise ValueError(f"only {len(pairs)} of {num_agents} agents could get distinct starts and goals")
                used_start[pair // self._n] = used_goal[pair % self._n] = True
                pairs.append(pair)
        linear = np.array(pairs, dtype=np.int64)
        return linear // self._n, linear % self._n

    def _pick(self, pool: np.ndarray, used_start: np.ndarray, used_goal: np.ndarray) -> tuple[int | None, int]:
        """A uniformly random pair of ``pool`` whose start and goal are free (None if none is), and the draws refused."""
        if pool.size == 0:
            return None, 0
        for refused in range(_TRIES_BEFORE_LISTING):
            pair = int(pool[self._rng.integers(pool.size)])
            if not used_start[pair // self._n] and not used_goal[pair % self._n]:
                return pair, refused
        open_pairs = pool[~used_start[pool // self._n] & ~used_goal[pool % self._n]]
        if open_pairs.size == 0:
            return None, _TRIES_BEFORE_LISTING
        return int(open_pairs[self._rng.integers(open_pairs.size)]), _TRIES_BEFORE_LISTING


def generate_far_band_instances(
    obstacles: np.ndarray, num_agents: int, count: int, seed: int | np.random.Generator
) -> list[Instance]:
    """Generate MAPF instances with the start/goal rule of the code that made the paper's archives.

    A start/goal pair is far when its 4-connected shortest path is longer than a quarter
    of the map's longest one. The far pairs, in row-major order (by start, then goal),
    are cut into :data:`BANDS` runs of nearly equal length, so each band holds the starts
    of a horizontal strip of the map; each band gets a nearly equal share of the agents
    (the first ``num_agents % BANDS`` bands one more), each agent a pair drawn uniformly
    from its band whose start no agent starts at and whose goal no agent ends at (a start
    may be another agent's goal). After 15 refused draws in an instance, the rest of its
    agents draw from all pairs longer than an eighth of the longest path, as the authors'
    code does. Agents keep the order they were drawn in, band by band.

    Left out of the authors' code, on purpose: its first band gets one agent more and its
    last one fewer than an even share; after every third refused draw it draws from the
    next band; it never draws a band's last pair; it loops forever when the pairs run out
    (here: a ValueError).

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
    if num_agents < 1 or count < 0:
        raise ValueError(f"need num_agents >= 1 and count >= 0, got {num_agents}, {count}")
    graph = build_instance_graph(obstacles)
    if graph.size < num_agents:
        raise ValueError(f"the map's largest free component has {graph.size} cells, fewer than {num_agents} agents")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    sampler = _FarBandSampler(grid_distance_matrix(graph), rng)
    return [instance_of(graph, *sampler.draw(num_agents)) for _ in range(count)]
