"""Exact repair by Steiner-tree dynamic programming over subsets of free regions.

dp[S][v] is the least number of obstacle cells in a connected node set containing the
regions S and node v (v's own weight counted), on the candidate graph. It is built level by
level (|S| = 1, 2, ..., k) with the Dreyfus-Wagner / Erickson-Monma-Veinott recurrences
for node weights:

    merge: dp[S][v] = min over A (a proper subset of S holding S's lowest region)
                      of dp[A][v] + dp[S - A][v] - w(v)
    grow:  dp[S][v] = min(dp[S][v], min over neighbours u of dp[S][u] + w(v))

ST(S) = dp[S][r] for any region r in S, and the optimum of the repair is min_S J(S)
(see ``_problem``). Values are capped at upper + 1: every operation is monotone and
counts v's weight at most once, so values <= upper stay exact. Merges are only
evaluated at regions and at cells of candidate degree >= 3 (``_merge_first_order``). All
subsets of one level are processed together as numpy arrays (node-major for the grow
step), int8 when the cap allows.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._problem import Candidates, Choice, CountBounds

_CHUNK = 1 << 22  # elements per temporary array


@dataclass(frozen=True)
class SteinerOutcome:
    """Optimum J* of the (possibly relaxed) contracted problem and a choice attaining it."""

    choice: Choice
    cost: int


def steiner_work(cands: Candidates, terminals: int | None = None) -> float:
    """Rough element-operation count of the DP, to decide whether to run it."""
    k = cands.n_regions if terminals is None else terminals
    n = cands.nodes.size
    e = 2 * cands.edges.shape[0] + n
    return 0.5 * 3.0 ** k * n + 2.0 ** k * e * 20


def solve_steiner(cands: Candidates, bounds: CountBounds, total_free: int,
                  upper: int, terminals: int | None = None) -> SteinerOutcome:
    """Exact minimum of J over all region subsets (``upper``: cost of a known repair).

    With ``terminals`` = q < k only the q largest regions are terminals; the others stay
    zero-weight nodes and are counted as kept for free. That relaxes J (J falls with
    the kept size and rises with the tree, and the tree of a subset costs at most the
    tree of a superset), so ``cost`` is then a lower bound on the optimum and
    ``choice`` (a tree over the chosen terminals) a starting point, not an optimum.
    """
    k = cands.n_regions if terminals is None else int(terminals)
    free_bonus = int(cands.sizes[k:].sum())
    cap = upper + 1
    if cap >= 16000:
        raise ValueError("upper bound too large for int16 DP")
    # int8 halves memory traffic; a sum of two capped values must still fit.
    dtype = np.int8 if 2 * cap <= 127 else np.int16
    order, n_merge = _merge_first_order(cands)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    edges = rank[cands.edges]
    w = cands.weights[order].astype(dtype)
    hood = _Neighbourhood(edges, order.size)
    dp = np.full((1 << k, order.size), cap, dtype=dtype)
    by_level = _masks_by_popcount(k)
    first = np.full((k, order.size), cap, dtype=dtype)
    first[np.arange(k), np.arange(k)] = 0
    dp[1 << np.arange(k)] = _grow(first, hood, w, cap)
    for level in range(2, k + 1):
        masks = by_level[level]
        merged = np.full((masks.size, order.size), cap, dtype=dtype)
        merged[:, :n_merge] = _merge(dp, masks, level, w, cap, n_merge)
        dp[masks] = _grow(merged, hood, w, cap)
    best_mask, best_cost = _best_subset(dp, cands, bounds, total_free, cap, k, free_bonus)
    nodes = [int(order[v]) for v in _reconstruct(dp, best_mask, hood, w, k)]
    regions = cands.n_regions
    kept = frozenset(int(cands.nodes[v]) for v in nodes if v < regions)
    tunnel = frozenset(int(cands.nodes[v]) for v in nodes if v >= regions)
    return SteinerOutcome(choice=Choice(kept, tunnel), cost=best_cost)


def _merge_first_order(cands: Candidates) -> tuple[np.ndarray, int]:
    """Candidate order: regions, obstacle cells of degree >= 3, the rest; and the count
    of the first two groups.

    Merges are only needed where an optimal tree branches or at a region: walking from
    any node of a tree, the first region or node of tree degree >= 3 is where it splits,
    and a node of candidate degree 2 is never such a node. Values at the other nodes
    may then be overestimates, but only reach the answer through grow steps along a
    path from an exact node, which reproduce the exact value.
    """
    k = cands.n_regions
    n = cands.nodes.size
    degree = np.bincount(cands.edges.ravel(), minlength=n)
    obst = np.arange(k, n)
    branching = obst[degree[k:] >= 3]
    other = obst[degree[k:] < 3]
    return np.r_[np.arange(k), branching, other].astype(np.int64), k + branching.size


def _masks_by_popcount(k: int) -> list[np.ndarray]:
    masks = np.arange(1 << k, dtype=np.int64)
    pop = np.zeros(1 << k, dtype=np.int64)
    for bit in range(k):
        pop += (masks >> bit) & 1
    return [masks[pop == level] for level in range(k + 1)]


class _Neighbourhood:
    """Neighbour lists for vectorised relaxation: a padded table for degree <= 4 (every
    obstacle cell) plus explicit lists for the few high-degree region nodes."""

    def __init__(self, edges: np.ndarray, n: int) -> None:
        lists: list[list[int]] = [[v] for v in range(n)]  # self-loop pads harmlessly
        for u, v in edges:
            lists[int(u)].append(int(v))
            lists[int(v)].append(int(u))
        self.table = np.array([(nb + [v] * 5)[:5] for v, nb in enumerate(lists)],
                              dtype=np.int64)
        self.wide = [(v, np.array(nb, dtype=np.int64)) for v, nb in enumerate(lists)
                     if len(nb) > 5]
        self.lists = lists


def _grow(x: np.ndarray, hood: _Neighbourhood, w: np.ndarray, cap: int) -> np.ndarray:
    """Shortest-path closure of each row (a batch of subsets), in row chunks.

    Works node-major (nodes x subsets) so every gather moves contiguous rows.
    """
    n = x.shape[1]
    rows = max(1, _CHUNK // max(1, 5 * n))
    out = np.empty_like(x)
    weight = w[:, None]
    for lo in range(0, x.shape[0], rows):
        block = np.ascontiguousarray(x[lo:lo + rows].T)
        while True:
            relaxed = block[hood.table[:, 0]]
            for j in range(1, 5):
                np.minimum(relaxed, block[hood.table[:, j]], out=relaxed)
            for v, nb in hood.wide:
                relaxed[v] = block[nb].min(axis=0)
            relaxed += weight
            np.minimum(relaxed, cap, out=relaxed)
            np.minimum(relaxed, block, out=relaxed)
            if np.array_equal(relaxed, block):
                break
            block = relaxed
        out[lo:lo + rows] = block.T
    return out


def _submask_table(masks: np.ndarray, level: int) -> np.ndarray:
    """For each mask S, the proper submasks A holding S's lowest bit (one row per S)."""
    bits = np.zeros((masks.size, level), dtype=np.int64)
    rest = masks.copy()
    for j in range(level):
        low = rest & -rest
        bits[:, j] = low
        rest ^= low
    combos = (np.arange((1 << (level - 1)) - 1)[:, None] >> np.arange(level - 1)) & 1
    return bits[:, :1] + bits[:, 1:] @ combos.T


def _merge(dp: np.ndarray, masks: np.ndarray, level: int, w: np.ndarray,
           cap: int, n: int) -> np.ndarray:
    """Merged values at the first ``n`` nodes for every mask of one level."""
    subs = _submask_table(masks, level)
    rows = max(1, _CHUNK // max(1, subs.shape[1] * n))
    out = np.empty((masks.size, n), dtype=dp.dtype)
    head = dp[:, :n]
    for lo in range(0, masks.size, rows):
        a = subs[lo:lo + rows]
        b = masks[lo:lo + rows, None] ^ a
        total = head[a] + head[b]  # (rows, submasks, n)
        best = total.min(axis=1)
        best -= w[:n]
        np.minimum(best, cap, out=best)
        out[lo:lo + rows] = best
    return out


def _best_subset(dp: np.ndarray, cands: Candidates, bounds: CountBounds, total_free: int,
                 cap: int, k: int, free_bonus: int) -> tuple[int, int]:
    masks = np.arange(1, 1 << k, dtype=np.int64)
    low = np.zeros(masks.size, dtype=np.int64)
    size = np.zeros(masks.size, dtype=np.int64)
    for bit in range(k - 1, -1, -1):
        has = ((masks >> bit) & 1).astype(bool)
        low[has] = bit
        size[has] += int(cands.sizes[bit])
    tree = dp[masks, low].astype(np.int64)
    size += free_bonus
    free = size + tree
    cost = (total_free - size) + tree + np.maximum(0, free - bounds.free_hi) \
        + np.maximum(0, bounds.free_lo - free)
    cost[tree >= cap] = np.iinfo(np.int64).max  # no tree within the upper bound
    pick = int(np.argmin(cost))
    return int(masks[pick]), int(cost[pick])


def _reconstruct(dp: np.ndarray, mask: int, hood: _Neighbourhood, w: np.ndarray,
                 k: int) -> set[int]:
    """Nodes of a tree attaining dp[mask][lowest region of mask]."""
    low = (mask & -mask).bit_length() - 1
    nodes: set[int] = set()
    stack = [(mask, low)]
    while stack:
        s, v = stack.pop()
        nodes.add(v)
        value = int(dp[s, v])
        if s == 1 << v and v < k and value == 0:
            continue
        split = _find_split(dp, s, v, value, int(w[v]))
        if split is not None:
            stack.append((split, v))
            stack.append((s ^ split, v))
            continue
        for u in hood.lists[v]:
            if u != v and int(dp[s, u]) + int(w[v]) == value:
                stack.append((s, int(u)))
                break
        else:
            raise AssertionError("Steiner DP reconstruction failed")
    return nodes


def _find_split(dp: np.ndarray, s: int, v: int, value: int, weight: int) -> int | None:
    if s & (s - 1) == 0:
        return None
    low = s & -s
    rest = s ^ low
    sub = rest
    while True:
        a = low | sub
        if a != s and int(dp[a, v]) + int(dp[s ^ a, v]) - weight == value:
            return a
        if sub == 0:
            return None
        sub = (sub - 1) & rest
