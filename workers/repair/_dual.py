"""Lower bound of the contracted repair by dual ascent on its prize-collecting form (numba).

For a kept region set S with tree t (opened cells) the repair costs (``_problem``)

    J(S) = fill + t + max(0, free - free_hi) + max(0, free_lo - free),
    fill = total_free - size(S),  free = size(S) + t.

Bounding each max(0, z) below by mu * z (mu in [0, 1]) for one side gives, for any mu in
(-1, 1) (mu > 0 the surplus side, mu < 0 the deficit side),

    J(S) >= (1 + mu) * (alpha * fill + t) + c(mu),    alpha = (1 - mu) / (1 + mu),
    c(mu) = mu * (total_free - free_hi) if mu >= 0 else -mu * (free_lo - total_free),

so a lower bound on min_S (alpha * fill + t), a prize-collecting Steiner tree with prizes
alpha * size_r and unit cell costs, bounds the repair. With a root region r0 that is kept
it is a Steiner arborescence problem: arcs u -> v cost v's weight, and every other region
r gets a terminal r' with arcs r -> r' (cost 0: r kept) and r0 -> r' (cost alpha *
size_r: r filled). Wong's dual ascent bounds it: for a terminal not yet reached from the
root over arcs of zero reduced cost, the nodes W that reach it so are a cut; every arc
into W has its reduced cost lowered by their least, which is added to the bound. At every
step the raised cuts form a feasible dual of the directed-cut LP, so the bound is valid
however early the ascent stops (a work limit). The problem is split by the largest
kept region (as the exact DP does): branch i roots the ascent at region i with regions
0..i-1 filled, and branches whose fill alone reaches the best bound so far are bounded
by that fill (at once after branch 0 when region 0 is larger than a known repair).

Measured on the bench_repair families: on many-region maps the bound is close to or
above what the cut LP reaches in a one-second budget, in milliseconds (nca32-s0.5 map
#54: 50, the optimum, where the LP stood at 37 after 1 s); on maps of few regions the LP
is stronger.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass

import numba
import numpy as np

from workers.repair._problem import Candidates, Choice, CountBounds, rooted_at

#: Reduced costs at or below this count as zero (raises are sums of cell costs and
#: prize multiples, exact to ~1e-12).
_ZERO = 1e-9
#: The bound is rounded up after subtracting this (float sums of fractional prizes).
_ROUND_SLACK = 1e-6
#: The weights mu tried on the side of the count bounds the input violates (0 is
#: always tried; measured on deficit NCA maps: the best was 0 or near -0.5 / -0.8).
_MU = (0.5, 0.8)


@dataclass(frozen=True)
class DualOutcome:
    """A proven lower bound on J, the residual arcs scanned, whether every ascent ran to
    its end (False: a work limit stopped one; the bound is still valid), and a start for
    the greedy growth: the nodes the weakest branch's root reaches over arcs of zero
    reduced cost (where an optimum is likeliest; None when no ascent ran)."""

    bound: int
    scans: int
    complete: bool
    start: Choice | None


@dataclass(frozen=True)
class _Branch:
    """One split's result for one mu: its bound, work, completeness and the weakest
    branch's zero-reduced-cost tree."""

    value: float
    scans: int
    complete: bool
    start: Choice | None


def dual_bound(cands: Candidates, bounds: CountBounds, total_free: int, upper: int,
               max_scans: int) -> DualOutcome:
    """The best dual-ascent bound over the weights mu, split by the largest kept region.

    Parameters
    ----------
    cands : Candidates
        The candidate graph (regions largest first).
    bounds : CountBounds
        Free-cell bounds.
    total_free : int
        Free cells of the input map.
    upper : int
        J of a known repair: branches whose fill bound reaches it are not ascended.
    max_scans : int
        Work limit in residual arcs scanned, shared by all weights and branches.
    """
    empty = total_free + max(0, bounds.free_lo)  # J of keeping nothing
    deficit = bounds.free_lo - total_free
    surplus = total_free - bounds.free_hi
    mus = [0.0]
    if deficit > 0:
        mus += [-m for m in _MU]
    elif surplus > 0:
        mus += list(_MU)
    best: _Branch | None = None
    scans = 0
    complete = True
    for number, mu in enumerate(mus):
        share = (max_scans - scans) // (len(mus) - number)
        split = _split_bound(cands, mu, surplus if mu > 0 else deficit,
                             min(float(upper), float(empty)), share)
        scans += split.scans
        complete = complete and split.complete
        if best is None or split.value > best.value:
            best = split
    value = best.value if best is not None else 0.0
    bound = min(int(np.ceil(value - _ROUND_SLACK)), empty)
    return DualOutcome(max(0, bound), scans, complete,
                       best.start if best is not None else None)


def _split_bound(cands: Candidates, mu: float, excess: int, cap: float,
                 max_scans: int) -> _Branch:
    """min over the largest kept region i of the bound of branch i, for one mu; values
    at or above ``cap`` (a known repair's J) are only kept as ``cap``. A branch's ascent
    stops once its bound reaches the least found so far (it cannot lower the minimum):
    most branches are stronger than the first, so this saves most of the split's work."""
    alpha = (1.0 - mu) / (1.0 + mu)
    const = abs(mu) * excess if mu != 0.0 else 0.0
    best = cap
    start = None
    filled = 0
    scans = 0
    for first in range(cands.n_regions):
        fill_bound = (1.0 + mu) * alpha * filled + const
        if fill_bound >= best:
            return _Branch(best, scans, True, start)
        branch = cands if first == 0 else rooted_at(cands, first)
        target = (best - const) / (1.0 + mu) - alpha * filled
        ascent = ascend(branch, alpha, max_scans - scans, target)
        scans += ascent.scans
        value = (1.0 + mu) * (alpha * filled + ascent.value) + const
        if value < best:
            best, start = value, ascent.start
        filled += int(cands.sizes[first])
        if not ascent.done:  # later branches: only their fill is known
            return _Branch(min(best, (1.0 + mu) * alpha * filled + const), scans, False,
                           start)
    return _Branch(best, scans, True, start)


@dataclass(frozen=True)
class Ascent:
    """One dual ascent: its bound, arcs scanned (building counted), whether it ran to
    its end or reached its target, and the nodes its root reaches over arcs of zero
    reduced cost (a connected choice)."""

    value: float
    scans: int
    done: bool
    start: Choice


def ascend(cands: Candidates, alpha: float, max_scans: int,
           target: float = np.inf) -> Ascent:
    """Dual ascent rooted at region 0 with prizes ``alpha * size``."""
    tail, head, cost, terminals = prize_arcs(cands, alpha)
    n = cands.nodes.size
    in_ptr, in_arc = _by_node(head, n + cands.n_regions)
    rc = cost.copy()
    lower, scans, done = _ascend(in_ptr, in_arc, tail, rc, 0, terminals,
                                 max(0, int(max_scans)), float(target) - _ROUND_SLACK)
    reached = _zero_reach(tail, head, rc, n)
    k = cands.n_regions
    start = Choice(frozenset(int(cands.nodes[v]) for v in reached[reached < k]),
                   frozenset(int(cands.nodes[v]) for v in reached[reached >= k]))
    return Ascent(float(lower), int(scans) + tail.size, bool(done), start)


def _zero_reach(tail: np.ndarray, head: np.ndarray, rc: np.ndarray, n: int) -> np.ndarray:
    """Candidate nodes (< n) that node 0 reaches over arcs of zero reduced cost."""
    zero = (rc <= _ZERO) & (head < n)
    ptr, order = _by_node(tail[zero], n)
    idx = head[zero][order]
    seen = np.zeros(n, dtype=bool)
    seen[0] = True
    stack = [0]
    while stack:
        v = stack.pop()
        for u in idx[ptr[v]:ptr[v + 1]].tolist():
            if not seen[u]:
                seen[u] = True
                stack.append(u)
    return np.flatnonzero(seen)


def prize_arcs(cands: Candidates, alpha: float) -> tuple[np.ndarray, np.ndarray,
                                                          np.ndarray, np.ndarray]:
    """Arcs (tail, head, cost) of the arborescence form rooted at region 0, and its
    terminals: node ``n + r`` is region r's terminal r' (n candidate nodes)."""
    n = cands.nodes.size
    k = cands.n_regions
    edges = cands.edges.astype(np.int64)
    tail = np.r_[edges[:, 0], edges[:, 1]]
    head = np.r_[edges[:, 1], edges[:, 0]]
    into_root = head == 0
    tail, head = tail[~into_root], head[~into_root]
    cost = cands.weights.astype(np.float64)[head]
    regions = np.arange(1, k, dtype=np.int64)
    terminals = n + regions
    tail = np.r_[tail, regions, np.zeros(k - 1, np.int64)]
    head = np.r_[head, terminals, terminals]
    cost = np.r_[cost, np.zeros(k - 1), alpha * cands.sizes[1:k].astype(np.float64)]
    return tail, head, cost, terminals


def _by_node(keys: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Items grouped by their node ``keys`` as CSR: (pointer, item indices)."""
    ptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(keys, minlength=n), out=ptr[1:])
    return ptr, np.argsort(keys, kind="stable").astype(np.int64)


@numba.njit(cache=True, nogil=True)
def _ascend(in_ptr, in_arc, tail, rc, root, terminals, max_scans, target):  # pragma: no cover - compiled
    """Wong's dual ascent on reduced costs ``rc`` (lowered in place), the terminal whose
    cut holds the fewest nodes first (lazily re-keyed), until no terminal is left or the
    bound reaches ``target``. Returns (bound, scans, done)."""
    n = in_ptr.size - 1
    mark = np.zeros(n, np.int64)
    members = np.empty(n, np.int64)
    stamp = 0
    lower = 0.0
    scans = 0
    heap = [(0.0, i) for i in range(terminals.size)]
    heapq.heapify(heap)
    while len(heap) > 0 and lower < target:
        if scans > max_scans:
            return lower, scans, False
        key, i = heapq.heappop(heap)
        stamp += 1
        mark[terminals[i]] = stamp
        members[0] = terminals[i]
        count = 1
        head = 0
        reached = False
        while head < count and not reached:
            v = members[head]
            head += 1
            scans += in_ptr[v + 1] - in_ptr[v]
            for j in range(in_ptr[v], in_ptr[v + 1]):
                a = in_arc[j]
                u = tail[a]
                if rc[a] <= _ZERO and mark[u] != stamp:
                    if u == root:
                        reached = True
                        break
                    mark[u] = stamp
                    members[count] = u
                    count += 1
        if reached:
            continue  # this terminal is connected: its cuts are all satisfied
        if len(heap) > 0 and count > heap[0][0]:
            heapq.heappush(heap, (float(count), i))  # not the smallest cut any more
            continue
        delta = np.inf
        for q in range(count):
            v = members[q]
            scans += 2 * (in_ptr[v + 1] - in_ptr[v])  # this pass and the lowering
            for j in range(in_ptr[v], in_ptr[v + 1]):
                a = in_arc[j]
                if mark[tail[a]] != stamp and rc[a] < delta:
                    delta = rc[a]
        if delta == np.inf:
            continue  # nothing enters the cut (cannot happen: r0 -> r' always does)
        for q in range(count):
            v = members[q]
            for j in range(in_ptr[v], in_ptr[v + 1]):
                a = in_arc[j]
                if mark[tail[a]] != stamp:
                    rc[a] -= delta
                    if rc[a] < _ZERO:
                        rc[a] = 0.0
        lower += delta
        heapq.heappush(heap, (float(count), i))
    return lower, scans, True
