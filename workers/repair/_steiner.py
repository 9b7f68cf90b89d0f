"""Exact repair by Steiner-tree dynamic programming over subsets of free regions (numba).

dp[S][v] is the least number of obstacle cells in a connected node set containing the
terminal regions S and node v (v's own weight counted), on the candidate graph. Masks are
processed in increasing order (every proper submask of S is smaller than S) with the
Dreyfus-Wagner / Erickson-Monma-Veinott recurrences for node weights:

    merge: dp[S][v] = min over A (a proper subset of S holding S's lowest terminal)
                      of dp[A][v] + dp[S - A][v] - w(v)
    grow:  dp[S][v] = min(dp[S][v], min over neighbours u of dp[S][u] + w(v))

The grow step is a bucket-queue shortest-path pass (weights are 0 or 1). Values are capped
at upper + 1: every operation is monotone and counts v's weight at most once, so values
<= upper stay exact. Merges are only evaluated at regions and at cells of candidate
degree >= 3 (``_merge_first_order``).

When the largest region is larger than the upper bound, every optimum keeps it
(``Candidates.fixed``); it is then the root, not a terminal: the tree of S plus the root
is dp[S][root], and the DP runs over one terminal fewer (a third of the work). Without
such a region the exact problem is split by its largest kept region (``solve_steiner``).
The optimum of the repair is min_S J(S) (see ``_problem``).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numba
import numpy as np

from workers.repair._problem import Candidates, Choice, CountBounds, neighbour_lists, rooted_at

#: Largest DP table kept in memory (bytes); a problem above it is not run exactly.
MAX_TABLE_BYTES = 256 << 20
#: Element operations between two deadline checks (about 10-20 ms).
_CHUNK_WORK = 2e7


class SteinerTimeout(Exception):
    """The DP did not finish before its deadline."""


@dataclass(frozen=True)
class SteinerOutcome:
    """Optimum J* of the (possibly relaxed) contracted problem and a choice attaining it."""

    choice: Choice
    cost: int


def steiner_work(cands: Candidates, terminals: int | None = None) -> float:
    """Rough element-operation count of the DP (merges plus grow passes), to budget it.

    Infinite when the table would not fit in ``MAX_TABLE_BYTES``.
    """
    k = cands.n_regions if terminals is None else int(terminals)
    split = k == cands.n_regions and k >= 2 and not cands.fixed[0]
    bits = k - 1 if split else _terminal_bits(cands, k)
    n = cands.nodes.size
    if (1 << bits) * n * 2 > MAX_TABLE_BYTES:
        return float("inf")
    n_merge = _merge_first_order(cands)[1]
    e = 2 * cands.edges.shape[0] + n
    # A split problem runs rooted DPs over k-1, k-2, ... terminals: at most 1.5 times the first.
    return (1.5 if split else 1.0) * (0.5 * 3.0 ** bits * n_merge + 2.0 ** bits * e * 4)


def solve_steiner(cands: Candidates, bounds: CountBounds, total_free: int,
                  upper: int, terminals: int | None = None,
                  deadline: float = float("inf")) -> SteinerOutcome:
    """Exact minimum of J over all region subsets (``upper``: cost of a known repair).

    With ``terminals`` = q < k only the q largest regions are decided exactly; the
    others stay zero-weight nodes and are counted as kept for free. That relaxes J (J
    falls with the kept size and rises with the tree, and the tree of a subset costs at
    most the tree of a superset), so ``cost`` is then a lower bound on the optimum and
    ``choice`` (a tree over the chosen terminals) a starting point, not an optimum.

    The exact problem without a region every optimum keeps is split by the largest kept
    region: region i is the root and regions 0..i-1 are filled, for i = 0, 1, ... while
    their fill alone is below the best J found. Each branch is a rooted DP over fewer
    terminals (together at most half the work of one unrooted DP).

    Raises
    ------
    SteinerTimeout
        When ``deadline`` (time.perf_counter) passes before the table is complete.
    """
    k = cands.n_regions
    if terminals is not None and int(terminals) < k or cands.fixed[0] or k < 2:
        outcome = _solve(cands, bounds, total_free, upper, terminals, deadline)
        if outcome is None:
            raise ValueError(f"no repair of cost <= {upper} on the candidate graph")
        return outcome
    best: SteinerOutcome | None = None
    best_cost = upper
    for first in range(k):
        filled = int(cands.sizes[:first].sum())
        if filled > best_cost or (best is not None and filled >= best_cost):
            break
        outcome = _solve(rooted_at(cands, first), bounds, total_free, best_cost,
                         deadline=deadline)
        if outcome is not None and (best is None or outcome.cost < best_cost):
            best, best_cost = outcome, outcome.cost
    if best is None:
        raise ValueError(f"no repair of cost <= {upper} on the candidate graph")
    return best


def _solve(cands: Candidates, bounds: CountBounds, total_free: int, upper: int,
           terminals: int | None = None,
           deadline: float = float("inf")) -> SteinerOutcome | None:
    """One DP (rooted when ``cands.fixed[0]``); None when no subset reaches ``upper``."""
    k = cands.n_regions if terminals is None else int(terminals)
    if k < 1:
        raise ValueError("the DP needs at least one region")
    cap = upper + 1
    if cap >= 16000:
        raise ValueError("upper bound too large for the int16 DP")
    rooted = bool(cands.fixed[0])
    bits = _terminal_bits(cands, k)
    order, n_merge = _merge_first_order(cands)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    ptr, idx = neighbour_lists(rank[cands.edges], order.size)
    w = cands.weights[order].astype(np.int16)
    # Regions come first in ``order``, so region r is node r of the DP.
    term_nodes = np.arange(1 if rooted else 0, k, dtype=np.int64)
    dp = np.empty((1 << bits, order.size), dtype=np.int16)
    for lo, hi in _mask_chunks(bits, n_merge, order.size + idx.size):
        _fill_table(dp, term_nodes, ptr, idx, w, n_merge, cap, lo, hi)
        if time.perf_counter() > deadline:
            raise SteinerTimeout(f"Steiner DP over {bits} terminals stopped at mask {hi}")
    sizes = np.asarray(cands.sizes, dtype=np.int64)
    root_size = int(sizes[0]) if rooted else 0
    free_bonus = int(sizes[k:].sum())
    mask, cost = _best_subset(dp, term_nodes, sizes[term_nodes], bounds, total_free, cap,
                              rooted, root_size + free_bonus)
    if cost > upper:
        return None
    if mask == 0:
        nodes = [0]  # the root alone
    else:
        start = 0 if rooted else int(term_nodes[_lowest_bit(mask)])
        nodes = [int(order[v]) for v in _reconstruct(dp, mask, start, term_nodes, ptr, idx,
                                                      w, n_merge)]
    regions = cands.n_regions
    kept = frozenset(int(cands.nodes[v]) for v in nodes if v < regions)
    tunnel = frozenset(int(cands.nodes[v]) for v in nodes if v >= regions)
    return SteinerOutcome(choice=Choice(kept, tunnel), cost=int(cost))


def _mask_chunks(bits: int, n_merge: int, grow_cost: int) -> list[tuple[int, int]]:
    """Mask ranges of about ``_CHUNK_WORK`` element operations each (a mask of p
    terminals merges 2^(p-1) - 1 pairs), so the DP can stop between them."""
    masks = np.arange(1 << bits, dtype=np.int64)
    pop = np.zeros(masks.size, dtype=np.int64)
    for bit in range(bits):
        pop += (masks >> bit) & 1
    work = np.cumsum((np.exp2(np.maximum(pop - 1, 0)) * n_merge + grow_cost) / _CHUNK_WORK)
    cuts = np.flatnonzero(np.diff(np.floor(work).astype(np.int64))) + 1
    edges = np.r_[0, cuts, masks.size]
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def _terminal_bits(cands: Candidates, terminals: int) -> int:
    """Terminals of the DP table: the decided regions, less the root when there is one."""
    return max(0, terminals - 1) if cands.fixed[0] else terminals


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


def _lowest_bit(mask: int) -> int:
    return (mask & -mask).bit_length() - 1


@numba.njit(cache=True, nogil=True)
def _fill_table(dp, term_nodes, ptr, idx, w, n_merge, cap, lo, hi):  # pragma: no cover
    """Rows lo..hi-1 of the table in increasing mask order: merge (or a terminal), grow."""
    n = dp.shape[1]
    head = np.empty(cap + 1, np.int64)
    entries = n + idx.size + 1
    nxt = np.empty(entries, np.int64)
    node = np.empty(entries, np.int64)
    for s in range(max(lo, 1), hi):
        row = dp[s]
        row[:] = cap
        low = s & -s
        if s == low:
            bit = 0
            while (1 << bit) != s:
                bit += 1
            row[term_nodes[bit]] = 0
        else:
            rest = s ^ low
            sub = (rest - 1) & rest
            while True:
                a = dp[low | sub]
                b = dp[s ^ (low | sub)]
                for v in range(n_merge):
                    t = a[v] + b[v] - w[v]
                    if t < row[v]:
                        row[v] = t
                if sub == 0:
                    break
                sub = (sub - 1) & rest
        _grow_row(row, ptr, idx, w, cap, head, nxt, node)


@numba.njit(cache=True, nogil=True)
def _grow_row(row, ptr, idx, w, cap, head, nxt, node):  # pragma: no cover - compiled
    """Shortest-path closure of one row: a bucket queue over values 0..cap-1."""
    head[:] = -1
    count = 0
    for v in range(row.size):
        d = row[v]
        if d < cap:
            node[count] = v
            nxt[count] = head[d]
            head[d] = count
            count += 1
    for d in range(cap):
        while head[d] != -1:
            e = head[d]
            head[d] = nxt[e]
            v = node[e]
            if row[v] != d:
                continue  # stale entry: v was lowered after it was queued
            for j in range(ptr[v], ptr[v + 1]):
                u = idx[j]
                nd = d + w[u]
                if nd < row[u]:
                    row[u] = nd
                    if nd < cap:
                        node[count] = u
                        nxt[count] = head[nd]
                        head[nd] = count
                        count += 1


def _best_subset(dp: np.ndarray, term_nodes: np.ndarray, term_sizes: np.ndarray,
                 bounds: CountBounds, total_free: int, cap: int, rooted: bool,
                 base_size: int) -> tuple[int, int]:
    """The mask of least J and that J (mask 0 = the root alone, rooted only)."""
    bits = term_nodes.size
    masks = np.arange(0 if rooted else 1, 1 << bits, dtype=np.int64)
    low = np.zeros(masks.size, dtype=np.int64)
    size = np.full(masks.size, base_size, dtype=np.int64)
    for bit in range(bits - 1, -1, -1):
        has = ((masks >> bit) & 1).astype(bool)
        low[has] = term_nodes[bit]
        size[has] += int(term_sizes[bit])
    tree = np.zeros(masks.size, dtype=np.int64) if bits == 0 else (
        dp[masks, 0] if rooted else dp[masks, low]).astype(np.int64)
    if rooted:
        tree[masks == 0] = 0
    free = size + tree
    cost = (total_free - size) + tree + np.maximum(0, free - bounds.free_hi) \
        + np.maximum(0, bounds.free_lo - free)
    cost[tree >= cap] = np.iinfo(np.int64).max  # no tree within the upper bound
    pick = int(np.argmin(cost))
    return int(masks[pick]), int(cost[pick])


def _reconstruct(dp: np.ndarray, mask: int, start: int, term_nodes: np.ndarray,
                 ptr: np.ndarray, idx: np.ndarray, w: np.ndarray, n_merge: int) -> set[int]:
    """Nodes of a tree attaining dp[mask][start]."""
    bit_of = {int(t): b for b, t in enumerate(term_nodes)}
    nodes: set[int] = set()
    stack = [(mask, start)]
    while stack:
        s, v = stack.pop()
        nodes.add(v)
        value = int(dp[s, v])
        if v in bit_of and s == 1 << bit_of[v] and value == 0:
            continue
        split = _find_split(dp, s, v, value, int(w[v])) if v < n_merge else -1
        if split >= 0:
            stack.append((split, v))
            stack.append((s ^ split, v))
            continue
        for j in range(ptr[v], ptr[v + 1]):
            u = int(idx[j])
            if int(dp[s, u]) + int(w[v]) == value:
                stack.append((s, u))
                break
        else:
            raise AssertionError("Steiner DP reconstruction failed")
    return nodes


@numba.njit(cache=True, nogil=True)
def _find_split(dp, s, v, value, weight):  # pragma: no cover - compiled
    """A proper submask A of s (holding its lowest bit) with the merge value, or -1."""
    if s & (s - 1) == 0:
        return -1
    low = s & -s
    rest = s ^ low
    sub = (rest - 1) & rest
    while True:
        a = low | sub
        if dp[a, v] + dp[s ^ a, v] - weight == value:
            return a
        if sub == 0:
            return -1
        sub = (sub - 1) & rest
