"""MAPF instance generation with the MAPF benchmark's "even" bucket method."""

import numba
import numpy as np

from workers.instances._graph import octile_bucket_matrix
from workers.instances._instance import Instance, instance_graph_and_rng, instance_of

# Rejection-sampling tries before a bucket's remaining pairs are scanned in full.
_REJECTION_TRIES = 16


class _BucketPairs:
    """Bucket of every ordered (start, goal) pair of a map, with per-bucket goal counts."""

    def __init__(self, buckets: np.ndarray) -> None:
        # buckets[s, g]: bucket of the pair, -1 on the diagonal (start == goal).
        self.buckets = buckets
        self.size = buckets.shape[0]
        self.max_bucket = int(buckets.max()) if self.size else -1
        # goals_per_bucket[b, s]: number of goals in bucket b seen from start s (one
        # contiguous row per bucket: the sampler reads a bucket at a time).
        self.goals_per_bucket = _goals_per_bucket(buckets, self.max_bucket + 1).astype(np.float64)


@numba.njit(cache=True, nogil=True)
def _goals_per_bucket(buckets, count):
    out = np.zeros((count, buckets.shape[0]), dtype=np.int64)
    for s in range(buckets.shape[0]):
        for g in range(buckets.shape[1]):
            if buckets[s, g] >= 0:
                out[buckets[s, g], s] += 1
    return out


class _EvenSampler:
    """Draws one instance: round-robin over buckets, dropping a bucket once exhausted."""

    def __init__(self, pairs: _BucketPairs, rng: np.random.Generator) -> None:
        self._pairs = pairs
        self._rng = rng

    def draw(self, num_agents: int) -> list[tuple[int, int, int]]:
        """Return ``num_agents`` (start index, goal index, bucket) triples, rows shuffled."""
        n = self._pairs.size
        used_start = np.zeros(n, dtype=bool)
        used_goal = np.zeros(n, dtype=bool)
        totals = self._pairs.goals_per_bucket.sum(axis=1)
        # Highest buckets first in every round: they have the fewest pairs.
        active = [b for b in range(self._pairs.max_bucket, -1, -1) if totals[b] > 0]
        chosen: list[tuple[int, int, int]] = []
        while len(chosen) < num_agents:
            if not active:
                raise ValueError(
                    f"only {len(chosen)} of {num_agents} agents could get distinct starts and goals"
                )
            still_active = []
            for bucket in active:
                if len(chosen) == num_agents:
                    still_active.append(bucket)
                    continue
                pair = self._pick(bucket, used_start, used_goal)
                if pair is None:
                    continue  # exhausted: no pair left with an unused start and goal
                start, goal = pair
                used_start[start] = True
                used_goal[goal] = True
                chosen.append((start, goal, bucket))
                still_active.append(bucket)
            active = still_active
        order = self._rng.permutation(len(chosen))
        return [chosen[i] for i in order]

    def _pick(
        self, bucket: int, used_start: np.ndarray, used_goal: np.ndarray
    ) -> tuple[int, int] | None:
        """A uniformly random pair of the bucket among those with unused start and goal."""
        goals_per_start = self._pairs.goals_per_bucket[bucket]
        cumulative = _unused_start_cumsum(goals_per_start, used_start)
        if cumulative[-1] <= 0:
            return None  # no unused start has a goal in the bucket
        # Start with probability proportional to its goals in the bucket, then a goal
        # uniformly among them; rejecting used goals keeps the pair uniform. The
        # kernels only look up: every random draw is the generator's, in this order.
        for _ in range(_REJECTION_TRIES):
            start = _start_at(cumulative, self._rng.random() * cumulative[-1])
            goal = _nth_goal(self._pairs.buckets[start], bucket, int(self._rng.integers(int(goals_per_start[start]))))
            if not used_goal[goal]:
                return start, goal
        # Rejection kept failing: choose uniformly among all the bucket's pairs with
        # unused start and goal, numbered row-major (start, then goal).
        hits = _count_free_pairs(self._pairs.buckets, used_start, used_goal, bucket)
        if hits == 0:
            return None
        start, goal = _nth_free_pair(
            self._pairs.buckets, used_start, used_goal, bucket, int(self._rng.integers(hits))
        )
        return int(start), int(goal)


@numba.njit(cache=True, nogil=True)
def _unused_start_cumsum(goals_per_start, used_start):
    """Running sum of the goal counts of the unused starts (0 for a used one), in start order."""
    out = np.empty(goals_per_start.size)
    total = 0.0
    for s in range(goals_per_start.size):
        if not used_start[s]:
            total += goals_per_start[s]
        out[s] = total
    return out


def _start_at(cumulative: np.ndarray, point: float) -> int:
    """The start whose share of the running sum holds ``point`` (the first one past it)."""
    return min(int(np.searchsorted(cumulative, point, "right")), cumulative.size - 1)


@numba.njit(cache=True, nogil=True)
def _nth_goal(bucket_row, bucket, index):
    """The ``index``-th goal (in cell order) of a start's row that lies in ``bucket``."""
    for g in range(bucket_row.size):
        if bucket_row[g] == bucket:
            if index == 0:
                return g
            index -= 1
    return -1


@numba.njit(cache=True, nogil=True)
def _count_free_pairs(buckets, used_start, used_goal, bucket):
    hits = 0
    for s in range(buckets.shape[0]):
        if not used_start[s]:
            for g in range(buckets.shape[1]):
                if buckets[s, g] == bucket and not used_goal[g]:
                    hits += 1
    return hits


@numba.njit(cache=True, nogil=True)
def _nth_free_pair(buckets, used_start, used_goal, bucket, index):
    for s in range(buckets.shape[0]):
        if not used_start[s]:
            for g in range(buckets.shape[1]):
                if buckets[s, g] == bucket and not used_goal[g]:
                    if index == 0:
                        return s, g
                    index -= 1
    return -1, -1


def generate_even_instances(
    obstacles: np.ndarray,
    num_agents: int,
    count: int,
    seed: int | np.random.Generator,
    bucket_size: float = 4,
) -> list[Instance]:
    """Generate MAPF instances whose start/goal distances fill distance buckets evenly.

    The MAPF benchmark's "even" scenarios hold the same number of pairs for every
    bucket floor(octile distance / 4) from 0 to the highest bucket it can fill. Here the
    ``num_agents`` pairs of an instance are dealt round-robin over the buckets the map
    has (highest first within a round); a bucket whose pairs all clash with starts or
    goals already taken drops out, so the buckets still in play differ by at most one
    pair. Cells outside the largest 4-connected free component are never used.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean array (height, width), True = obstacle.
    num_agents : int
        Agents per instance.
    count : int
        Number of instances.
    seed : int or np.random.Generator
        Seed of a numpy Generator (or the generator itself).
    bucket_size : float
        Bucket width in octile distance (4 in the benchmark).

    Returns
    -------
    list[Instance]

    Raises
    ------
    ValueError
        When the largest free component has fewer cells than agents, or the pairs run
        out before every agent has a distinct start and a distinct goal.
    """
    graph, rng = instance_graph_and_rng(obstacles, num_agents, count, seed)
    sampler = _EvenSampler(_BucketPairs(octile_bucket_matrix(graph, bucket_size)), rng)
    drawn = [sampler.draw(num_agents) for _ in range(count)]
    return [instance_of(graph, np.array([r[0] for r in rows]), np.array([r[1] for r in rows]), bucket_size) for rows in drawn]
