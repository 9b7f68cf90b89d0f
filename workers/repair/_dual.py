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

Two by-products serve the other stages. The fewest-cell tree that the root reaches over
arcs of zero reduced cost seeds a greedy repair. When every repair of cost <= a known
J keeps region 0 (it is larger), the reduced costs also bound every repair holding a
node v: the ascent's bound plus the reduced costs of a path root -> v and one from v to
a terminal (arc-disjoint in an arborescence where v is no leaf); nodes whose bound
exceeds the known J are excluded from the candidate graph (every optimum stays).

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

from workers.repair._greedy import cheapest_paths
from workers.repair._problem import UNREACHABLE, Candidates, Choice, CountBounds, rooted_at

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
    its end (False: a work limit stopped one; the bound is still valid), and starts for
    the greedy growth, one per weight mu whose ascents all ran to their end: the tree
    the weakest branch's root reaches over arcs of zero reduced cost (where an optimum
    is likeliest; the weights' trees differ, and measured, the best weight's tree is not
    always the best start). ``excluded``
    marks the candidate nodes in no repair of J <= upper (reduced-cost tests, only with
    a region every such repair keeps; None without)."""

    bound: int
    scans: int
    complete: bool
    starts: tuple[Choice, ...]
    excluded: np.ndarray | None


@dataclass(frozen=True)
class _Branch:
    """One split's result for one mu: its bound, work, completeness, the weakest
    branch's zero-reduced-cost tree and the nodes its tests excluded."""

    value: float
    scans: int
    complete: bool
    start: Choice | None
    excluded: np.ndarray | None = None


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
    starts: list[Choice] = []
    excluded = None
    scans = 0
    complete = True
    for number, mu in enumerate(mus):
        share = (max_scans - scans) // (len(mus) - number)
        split = _split_bound(cands, mu, surplus if mu > 0 else deficit,
                             min(float(upper), float(empty)), share, upper)
        scans += split.scans
        complete = complete and split.complete
        if split.excluded is not None:  # each weight's tests hold on their own
            excluded = split.excluded if excluded is None else excluded | split.excluded
        if split.complete and split.start is not None:
            starts.append(split.start)
        if best is None or split.value > best.value:
            best = split
    value = best.value if best is not None else 0.0
    bound = min(int(np.ceil(value - _ROUND_SLACK)), empty)
    return DualOutcome(max(0, bound), scans, complete, tuple(starts), excluded)


def _split_bound(cands: Candidates, mu: float, excess: int, cap: float,
                 max_scans: int, upper: int) -> _Branch:
    """min over the largest kept region i of the bound of branch i, for one mu; values
    at or above ``cap`` (a known repair's J) are only kept as ``cap``. A branch's ascent
    stops once its bound reaches the least found so far (it cannot lower the minimum):
    most branches are stronger than the first, so this saves most of the split's work.
    When every repair of J <= ``upper`` keeps region 0 (``fixed``), the first ascent's
    reduced costs also exclude the nodes no such repair can hold."""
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
        tested = first == 0 and bool(cands.fixed[0])
        ascent = ascend(branch, alpha, max_scans - scans, target, tested)
        scans += ascent.scans
        value = (1.0 + mu) * (alpha * filled + ascent.value) + const
        if value < best:
            best, start = value, ascent.tree(branch)
            scans += ascent.tail.size
        if tested:
            # J of any repair holding node v is at least (1 + mu) * through_v + const.
            excluded = (1.0 + mu) * ascent.through + const > upper + _ROUND_SLACK
            excluded[0] = False
            return _Branch(best, scans, ascent.done, start, excluded)
        filled += int(cands.sizes[first])
        if not ascent.done:  # later branches: only their fill is known
            return _Branch(min(best, (1.0 + mu) * alpha * filled + const), scans, False,
                           start)
    return _Branch(best, scans, True, start)


@dataclass(frozen=True)
class Ascent:
    """One dual ascent: its bound, arcs scanned (building counted), whether it ran to
    its end or reached its target, when asked, per candidate node v a lower bound on
    alpha * fill + t of every repair holding v (None otherwise), and its arcs with their
    reduced costs (for ``tree``)."""

    value: float
    scans: int
    done: bool
    through: np.ndarray | None
    tail: np.ndarray
    head: np.ndarray
    rc: np.ndarray

    def tree(self, cands: Candidates) -> Choice:
        """The fewest-cell tree the root reaches over arcs of zero reduced cost, as a
        connected choice of graph nodes (``cands``: the graph ascended)."""
        k = cands.n_regions
        reached = _zero_tree(self.tail, self.head, self.rc, cands)
        return Choice(frozenset(int(cands.nodes[v]) for v in reached[reached < k]),
                      frozenset(int(cands.nodes[v]) for v in reached[reached >= k]))


def ascend(cands: Candidates, alpha: float, max_scans: int,
           target: float = np.inf, through: bool = False) -> Ascent:
    """Dual ascent rooted at region 0 with prizes ``alpha * size``; with ``through``,
    the reduced-cost test bounds (an arborescence holding v costs at least the bound
    plus the reduced costs of its path root -> v and of a path from v to a terminal:
    arc-disjoint, as v is no leaf; two shortest-path passes)."""
    tail, head, cost, terminals = prize_arcs(cands, alpha)
    n = cands.nodes.size
    k = cands.n_regions
    in_ptr, in_arc = _by_node(head, n + k)
    rc = cost.copy()
    lower, scans, done = _ascend(in_ptr, in_arc, tail, rc, 0, terminals,
                                 max(0, int(max_scans)), float(target) - _ROUND_SLACK)
    scans = int(scans) + tail.size
    bounds = None
    if through:
        out_ptr, out_arc = _by_node(tail, n + k)
        from_root = _shortest(out_ptr, out_arc, head, rc, np.zeros(1, np.int64))
        to_terminal = _shortest(in_ptr, in_arc, tail, rc, terminals)
        bounds = (float(lower) + from_root + to_terminal)[:n]
        scans += 2 * tail.size
    return Ascent(float(lower), scans, bool(done), bounds, tail, head, rc)


def _zero_tree(tail: np.ndarray, head: np.ndarray, rc: np.ndarray,
               cands: Candidates) -> np.ndarray:
    """Candidate nodes on the fewest-cell paths (most region cells among those) from node
    0 to every region it reaches over arcs of zero reduced cost: a tree, as the paths
    share their predecessors."""
    n = cands.nodes.size
    k = cands.n_regions
    zero = (rc <= _ZERO) & (head < n)
    ptr, order = _by_node(tail[zero], n)
    idx = head[zero][order]
    chosen = np.zeros(n, dtype=np.bool_)
    chosen[0] = True
    dist = np.empty(n, np.int64)
    gain = np.empty(n, np.int64)
    pred = np.empty(n, np.int64)
    sizes = np.r_[cands.sizes[:k], np.zeros(n - k, np.int64)].astype(np.int64)
    cheapest_paths(chosen, ptr, idx, cands.weights.astype(np.int64), sizes, dist, gain,
                   pred, np.empty(4 * idx.size + n + 8, np.int64))
    tree = chosen.copy()
    for region in range(1, k):
        v = region
        while v >= 0 and dist[region] < UNREACHABLE and not tree[v]:
            tree[v] = True
            v = pred[v]
    return np.flatnonzero(tree)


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


@numba.njit(cache=True, nogil=True)
def _shortest(ptr, arc, other, rc, sources):  # pragma: no cover - compiled
    """Dijkstra over reduced costs from ``sources``: node v's arcs are ``arc[ptr[v]:
    ptr[v + 1]]`` leading to ``other[a]`` (out-arcs: distances from the sources; in-arcs:
    distances to them)."""
    n = ptr.size - 1
    dist = np.full(n, np.inf)
    heap = [(0.0, np.int64(0)) for _ in range(0)]
    for s in sources:
        dist[s] = 0.0
        heap.append((0.0, np.int64(s)))
    heapq.heapify(heap)
    while len(heap) > 0:
        d, v = heapq.heappop(heap)
        if d > dist[v]:
            continue
        for j in range(ptr[v], ptr[v + 1]):
            a = arc[j]
            u = other[a]
            nd = d + rc[a]
            if nd < dist[u]:
                dist[u] = nd
                heapq.heappush(heap, (nd, u))
    return dist
