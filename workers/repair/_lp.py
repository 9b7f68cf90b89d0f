"""Lower bound of the contracted repair: the directed-cut LP, solved by cut separation.

The contracted problem (``_problem``) chooses a connected node set holding the kept
regions; its cost J = fill + opened cells + surplus + deficit. As a rooted arborescence:

    y_v in [0, 1]   node v chosen (regions: kept; obstacle cells: opened)
    x_a in [0, 1]   arc a = (u, v) of the tree, u the parent
    s, d >= 0       surplus >= free - free_hi, deficit >= free_lo - free,
                    free = sum_r size_r y_r + sum_cells y_c

    minimise  total_free - sum_r size_r y_r + sum_cells y_c + s + d
    x(delta_in(v)) = y_v                 every non-root node (one parent)
    x_uv + x_vu <= y_u, <= y_v           both ends of a tree edge are chosen
    x(delta_out(c)) >= y_c               an opened cell is no leaf (a minimal tree's
                                         leaves are regions, and J does not grow when
                                         a leaf cell is dropped)
    x(delta_in(W)) >= y_v                every node set W without the root, v in W

The root is region 0 when every optimum keeps it (``Candidates.fixed``); otherwise an
artificial root with one arc z_r to every region, sum z = 1, and z_r only to the
lowest-index chosen region: y_j + sum_{r > j} z_r <= 1 (if region j is chosen the root
is at or below it). The choice of nothing at all (J = total_free + free_lo) is outside
the LP and taken into the bound separately.

The cut family is exponential; it is separated for the regions (the cells' own rows
above stand in for their cuts: fewer, lighter cuts, measured to converge as fast): a
max flow from the root to every region with y_v > 0 on the support of x (capacities x);
where it is below y_v, a second flow with a little capacity added to every arc looks
for a violated cut crossing few arcs (sparse cuts: the LP rises several times faster
per round and stays lighter). A violated flow gives the "back cut" (the nodes that
still reach v in the residual graph), and nested cuts (the cut's arcs set to capacity
1, then the flow repeated) let one round add several cuts per
target. The LP is then solved again (HiGHS, dual simplex from the previous basis). Every
LP on a subset of the cuts is a relaxation, so each optimal LP value is a lower bound;
ceil(value) equal to a known repair's J proves it optimal. The work is bounded by
rounds and simplex iterations (reproducible), the wall-clock cap stopping it only on an
overloaded machine.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

# HiGHS keeps its basis when rows are added; GLOP and CLP through OR-Tools re-factorise
# on every solve, about 0.1 s each on these LPs (measured).
import highspy
import numba
import numpy as np

from workers.repair._budget import LP_SECONDS_PER_SCAN, WorkBudget
from workers.repair._problem import Candidates, Choice, CountBounds, neighbour_lists

#: A cut is added when violated by more than this (LP values are exact to ~1e-9).
_VIOLATION = 1e-4
#: Support arcs: x above this.
_SUPPORT = 1e-7
#: The LP value is rounded up after subtracting this (the LP solver's objective error).
_ROUND_SLACK = 1e-5
#: Capacity added to every arc when a violated cut is looked for again among those that
#: cross few arcs (measured on the nca32-s0.5 map #54: the LP reaches 50.0 in 25
#: rounds with 26 k non-zeros, against 38.7 after 26 rounds and 90 k non-zeros with the
#: support's back cuts alone).
_SPARSE_CAPACITY = 1e-2
#: Nested cuts per target and round.
_NESTED = 5
#: Residual capacity below this counts as saturated (no augmentations by crumbs).
_RESIDUAL = 1e-6
#: Augmenting paths per max flow at most (the flow is <= 1, so this is never reached
#: but for degenerate crumbs).
_MAX_PATHS = 1000
#: Cuts added per round (the first found, largest y first). Measured on 32x32 NCA maps:
#: 100 converges in the fewest simplex iterations (30: more rounds; 300: heavier LPs).
_CUTS_PER_ROUND = 100
#: Rounds between two reads of the clock for the wall-clock cap.
_CLOCK_ROUNDS = 8
#: Node values this close to 0 or 1 count as integral (``fractional_nodes``).
_INTEGRAL = 1e-6


@dataclass(frozen=True)
class LpOutcome:
    """The LP's proven bound (an integer: ceil of the last optimal LP value, or of the
    empty choice's J when lower), the node values y in that LP, and the work done.

    ``status``: "optimal" (no violated cut left), "stalled" (none found: only max
    flows cut short reported some), "proved" (the bound reached the target), "rounds" /
    "work" (a work limit stopped it), "capped" (the wall-clock cap
    did), "failed" (no LP solved within the work limit: bound 0) or "infeasible" (node
    values fixed by a branching admit no solution).
    """

    bound: int
    value: float
    y: np.ndarray
    rounds: int
    iterations: int
    cuts: int
    status: str
    seconds: float = 0.0  # nominal seconds of LP work done


class CutLp:
    """The directed-cut LP of a candidate graph, with its separation loop (see module).

    Columns: y (one per candidate node), x (one per arc), surplus, deficit, and without
    a fixed root the partial sums of the root arcs.
    """

    def __init__(self, cands: Candidates, bounds: CountBounds, total_free: int) -> None:
        self.cands = cands
        self.bounds = bounds
        self.total_free = int(total_free)
        n = cands.nodes.size
        k = cands.n_regions
        self.n = n
        self.rooted = bool(cands.fixed[0]) if k else False
        self.root = 0 if self.rooted else n  # n: the artificial root
        edges = cands.edges.astype(np.int64)
        tail = np.r_[edges[:, 0], edges[:, 1]]
        head = np.r_[edges[:, 1], edges[:, 0]]
        if not self.rooted:
            tail = np.r_[tail, np.full(k, n, np.int64)]
            head = np.r_[head, np.arange(k, dtype=np.int64)]
        keep = head != self.root
        self._keep = keep
        self.tail, self.head = tail[keep], head[keep]
        self.cuts = 0
        self.cut_nonzeros = 0
        self._solves = 0
        self._build()

    def _build(self) -> None:
        cands, n, k = self.cands, self.n, self.cands.n_regions
        m = self.tail.size
        inf = highspy.kHighsInf
        x0 = n  # column of arc 0
        surplus, deficit = n + m, n + m + 1
        after0 = n + m + 2  # unrooted: after_j = sum_{r > j} z_r
        n_col = after0 + (0 if self.rooted else k)
        sizes = np.asarray(cands.sizes, dtype=np.float64)
        weight = np.r_[sizes[:k], np.ones(n - k)]  # free cells a chosen node brings
        lower = np.zeros(n_col)
        upper = np.ones(n_col)
        lower[:k][cands.fixed] = 1.0
        upper[surplus] = upper[deficit] = inf
        self._node_bounds = (lower[:n].copy(), upper[:n].copy())
        cost = np.zeros(n_col)
        cost[:k] = -sizes[:k]
        cost[k:n] = 1.0
        cost[surplus] = cost[deficit] = 1.0
        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("presolve", "off")  # keeps the basis between rounds
        h.setOptionValue("threads", 1)
        h.addVars(n_col, lower, upper)
        h.changeColsCost(n_col, np.arange(n_col, dtype=np.int32), cost)
        h.changeObjectiveOffset(float(self.total_free))
        rows = _Rows()
        nodes = np.arange(n)
        rows.add_one(-inf, float(self.bounds.free_hi), np.r_[nodes, surplus],
                     np.r_[weight, -1.0])
        rows.add_one(float(self.bounds.free_lo), inf, np.r_[nodes, deficit],
                     np.r_[weight, 1.0])
        arcs = np.arange(m)
        # One parent: x(delta_in(v)) - y_v = 0 for every node but the root.
        others = nodes[nodes != self.root]
        row_of = np.full(n + 1, -1)
        row_of[others] = np.arange(others.size)
        rows.add_block(np.zeros(others.size), np.zeros(others.size),
                       np.r_[row_of[self.head], np.arange(others.size)],
                       np.r_[x0 + arcs, others], np.r_[np.ones(m), -np.ones(others.size)])
        # An opened cell has a child: x(delta_out(c)) - y_c >= 0.
        cells = nodes[k:]
        row_of = np.full(n + 1, -1)
        row_of[cells] = np.arange(cells.size)
        from_cell = arcs[(self.tail < n) & (self.tail >= k)]
        rows.add_block(np.zeros(cells.size), np.full(cells.size, inf),
                       np.r_[row_of[self.tail[from_cell]], np.arange(cells.size)],
                       np.r_[x0 + from_cell, cells],
                       np.r_[np.ones(from_cell.size), -np.ones(cells.size)])
        # x_uv + x_vu - y_end <= 0 for both ends of every edge (arcs into the root absent).
        e = cands.edges.shape[0]
        arc_id = np.cumsum(self._keep) - 1
        fwd = np.where(self._keep[:e], arc_id[:e], -1)
        rev = np.where(self._keep[e:2 * e], arc_id[e:2 * e], -1)
        for end in (cands.edges[:, 0], cands.edges[:, 1]):
            sel = np.flatnonzero(end != self.root)
            r = np.arange(sel.size)
            has_f, has_r = fwd[sel] >= 0, rev[sel] >= 0
            rows.add_block(np.full(sel.size, -inf), np.zeros(sel.size),
                           np.r_[r[has_f], r[has_r], r],
                           np.r_[x0 + fwd[sel][has_f], x0 + rev[sel][has_r], end[sel]],
                           np.r_[np.ones(has_f.sum() + has_r.sum()), -np.ones(sel.size)])
        if not self.rooted:
            root_arcs = x0 + np.flatnonzero(self.tail == n)  # z_r, r = 0..k-1 in order
            rows.add_one(1.0, 1.0, root_arcs, np.ones(k))
            # after_j - after_{j+1} - z_{j+1} = 0 (after_{k-1} = 0), then
            # y_j + after_j <= 1: region j chosen, the root is at or below it.
            j = np.arange(k)
            inner = j[:-1]
            rows.add_block(np.zeros(k), np.zeros(k),
                           np.r_[j, inner, inner],
                           np.r_[after0 + j, after0 + inner + 1, root_arcs[inner + 1]],
                           np.r_[np.ones(k), -np.ones(2 * inner.size)])
            rows.add_block(np.full(k, -inf), np.ones(k), np.r_[j, j], np.r_[j, after0 + j],
                           np.ones(2 * k))
        rows.flush(h)
        self.highs = h
        self.x0 = x0

    def fix_nodes(self, index: np.ndarray | None = None, values: np.ndarray | None = None) -> None:
        """Fix the node values at ``index`` to ``values`` (0 or 1), every other node
        back to the LP's own bounds; without arguments, release them all."""
        lower, upper = (bound.copy() for bound in self._node_bounds)
        if index is not None:
            lower[index] = upper[index] = values
        self.highs.changeColsBounds(self.n, np.arange(self.n, dtype=np.int32), lower, upper)

    @property
    def empty_cost(self) -> int:
        """J of choosing nothing: outside the LP, so every bound from it is capped by this."""
        return self.total_free + max(0, self.bounds.free_lo)

    def solve(self, max_rounds: int, seconds: float, target: float,
              deadline: float) -> LpOutcome:
        """Separate and re-solve until no cut is violated, ``ceil(value) >= target``, or
        a work limit or ``deadline`` (perf_counter, the wall-clock cap) stops it.

        The work limit is ``max_rounds`` rounds and ``seconds`` nominal seconds, counted
        from every solve's non-zeros and simplex iterations
        (``WorkBudget.lp_solve_seconds``, ``lp_iteration_seconds``), never the clock,
        so where it stops is reproducible.
        """
        h = self.highs
        n = self.n
        empty = self.empty_cost
        best_value = None
        y_best = np.zeros(n)
        iterations = 0
        rounds = 0
        spent = 0.0
        status = "rounds"
        # The clock is read every ``_CLOCK_ROUNDS`` rounds (the wall-clock cap only;
        # HiGHS keeps to the time left by its own clock between reads).
        wall_left = deadline - time.perf_counter()
        while rounds < max_rounds:
            per_iteration = WorkBudget.lp_iteration_seconds(h.getNumRow(), self.cut_nonzeros)
            # A re-solve sets up its warm start (the LP's first solve starts cold).
            setup = WorkBudget.lp_solve_seconds(h.getNumNz()) if self._solves else 0.0
            left = int((seconds - spent - setup) / per_iteration)
            if left <= 0:
                status = "work"
                break
            h.setOptionValue("simplex_iteration_limit", left)
            # HiGHS's time limit counts its run time over all runs of this object.
            h.setOptionValue("time_limit", h.getRunTime() + max(0.01, wall_left))
            h.run()
            info = h.getInfo()
            done = int(info.simplex_iteration_count)
            iterations += done
            spent += setup + done * per_iteration
            rounds += 1
            self._solves += 1
            model_status = h.getModelStatus()
            if model_status == highspy.HighsModelStatus.kInfeasible:
                # Only with node values fixed (branch and cut): no choice agrees.
                return LpOutcome(0, 0.0, y_best, rounds, iterations, self.cuts,
                                 "infeasible", spent)
            if model_status != highspy.HighsModelStatus.kOptimal:
                status = "capped" if model_status == highspy.HighsModelStatus.kTimeLimit \
                    else "work"
                break
            best_value = float(info.objective_function_value)
            col = np.asarray(h.getSolution().col_value)
            y_best = col[:n].copy()
            if np.ceil(best_value - _ROUND_SLACK) >= target:
                status = "proved"
                break
            xv = col[self.x0:self.x0 + self.tail.size]
            max_scans = int((seconds - spent) / LP_SECONDS_PER_SCAN)
            found, scans = self.separate_and_add(xv, y_best, max_scans)
            spent += scans * LP_SECONDS_PER_SCAN
            if found is None:
                status = "optimal" if scans < max_scans else "work"
                break
            if not found:
                status = "stalled"  # only cuts a truncated max flow took for violated
                break
            if rounds % _CLOCK_ROUNDS == 0:
                wall_left = deadline - time.perf_counter()
                if wall_left <= 0.0:
                    status = "capped"
                    break
        if best_value is None:
            return LpOutcome(0, 0.0, y_best, rounds, iterations, self.cuts,
                             "failed" if status != "capped" else status, spent)
        bound = min(int(np.ceil(best_value - _ROUND_SLACK)), empty)
        return LpOutcome(bound, best_value, y_best, rounds, iterations,
                         self.cuts, status, spent)

    def separate_and_add(self, x: np.ndarray, y: np.ndarray,
                          max_scans: int) -> tuple[int | None, int]:
        """Separate (``_separate``, at most about ``max_scans`` residual arcs scanned) and
        add the violated cuts. Returns (cuts added, None when no cut was found; arcs
        scanned)."""
        ptr, members, targets, scans = _separate(self.tail, self.head, x, np.r_[y, 0.0],
                                                 self.root, self.n + 1, self.cands.n_regions,
                                                 _CUTS_PER_ROUND, _SPARSE_CAPACITY, max_scans)
        if targets.size == 0:
            return None, int(scans)
        return self._add_cuts(ptr, members, targets, x, y), int(scans)

    def _add_cuts(self, ptr: np.ndarray, members: np.ndarray, targets: np.ndarray,
                  x: np.ndarray, y: np.ndarray) -> int:
        """Add up to ``_CUTS_PER_ROUND`` of the separated cuts that ``x`` violates (a max
        flow cut short by ``_MAX_PATHS`` can report one that is not); how many."""
        inside = np.zeros(self.n + 1, dtype=bool)
        rows = _Rows()
        added = 0
        for c in range(targets.size):
            if added == _CUTS_PER_ROUND:
                break
            nodes = members[ptr[c]:ptr[c + 1]]
            inside[nodes] = True
            arcs = np.flatnonzero(inside[self.head] & ~inside[self.tail])
            inside[nodes] = False
            if x[arcs].sum() >= y[targets[c]] - _VIOLATION:
                continue
            rows.add_one(0.0, highspy.kHighsInf, np.r_[self.x0 + arcs, targets[c]],
                         np.r_[np.ones(arcs.size), -1.0])
            added += 1
            self.cut_nonzeros += arcs.size + 1
        if added:
            rows.flush(self.highs)
            self.cuts += added
        return added


class _Rows:
    """Rows collected as blocks of (row, column, value) triplets, added to HiGHS at once."""

    def __init__(self) -> None:
        self.lower: list[np.ndarray] = []
        self.upper: list[np.ndarray] = []
        self.row: list[np.ndarray] = []
        self.col: list[np.ndarray] = []
        self.val: list[np.ndarray] = []
        self.count = 0

    def add_block(self, lower: np.ndarray, upper: np.ndarray, row: np.ndarray,
                  col: np.ndarray, val: np.ndarray) -> None:
        """Rows 0..len(lower)-1 of a block; ``row`` indexes them per entry."""
        self.lower.append(np.asarray(lower, np.float64))
        self.upper.append(np.asarray(upper, np.float64))
        self.row.append(np.asarray(row, np.int64) + self.count)
        self.col.append(np.asarray(col, np.int64))
        self.val.append(np.asarray(val, np.float64))
        self.count += len(lower)

    def add_one(self, lower: float, upper: float, col: np.ndarray, val: np.ndarray) -> None:
        """A single row."""
        self.add_block(np.array([lower]), np.array([upper]), np.zeros(len(col), np.int64),
                       col, val)

    def flush(self, h: object) -> None:
        """Add the collected rows to the HiGHS model ``h`` (row-wise)."""
        row = np.concatenate(self.row)
        order = np.argsort(row, kind="stable")
        starts = np.searchsorted(row[order], np.arange(self.count)).astype(np.int32)
        index = np.concatenate(self.col)[order].astype(np.int32)
        value = np.concatenate(self.val)[order]
        h.addRows(self.count, np.concatenate(self.lower), np.concatenate(self.upper),
                  index.size, starts, index, value)


def fractional_nodes(y: np.ndarray) -> np.ndarray:
    """Mask of the node values of ``y`` that are not integral."""
    return np.abs(y - np.round(y)) >= _INTEGRAL


def rounded_choice(cands: Candidates, y: np.ndarray, threshold: float = 0.5) -> Choice:
    """The connected part of {v : y_v >= threshold} around the root (region 0 when fixed,
    else the region of largest y), as a choice of graph nodes: a start for the greedy
    growth. An integral LP optimum comes back whole."""
    k = cands.n_regions
    picked = y >= threshold
    root = 0 if cands.fixed[0] else int(np.argmax(y[:k]))
    picked[root] = True
    ptr, idx = neighbour_lists(cands.edges.astype(np.int64), cands.nodes.size)
    seen = np.zeros(cands.nodes.size, dtype=bool)
    seen[root] = True
    stack = [root]
    while stack:
        v = stack.pop()
        for u in idx[ptr[v]:ptr[v + 1]].tolist():
            if picked[u] and not seen[u]:
                seen[u] = True
                stack.append(u)
    nodes = np.flatnonzero(seen)
    return Choice(frozenset(int(cands.nodes[v]) for v in nodes[nodes < k]),
                  frozenset(int(cands.nodes[v]) for v in nodes[nodes >= k]))


@numba.njit(cache=True, nogil=True)
def _augment(start, r_to, r_pair, cap, root, v, need, prev, queue, mark, stamp, work):  # pragma: no cover - compiled
    """Augment along shortest residual paths root -> v (capacities ``cap``, changed in
    place) until the flow reaches ``need`` or no path is left; ``work[0]`` counts the
    residual arcs scanned. Returns (flow, stamp)."""
    value = 0.0
    paths = 0
    while value < need and paths < _MAX_PATHS:
        paths += 1
        stamp += 1
        mark[root] = stamp
        prev[root] = -1
        qh, qt = 0, 1
        queue[0] = root
        reached = False
        while qh < qt and not reached:
            u = queue[qh]
            qh += 1
            work[0] += start[u + 1] - start[u]
            for e in range(start[u], start[u + 1]):
                w = r_to[e]
                if cap[e] > _RESIDUAL and mark[w] != stamp:
                    mark[w] = stamp
                    prev[w] = e
                    if w == v:
                        reached = True
                        break
                    queue[qt] = w
                    qt += 1
        if not reached:
            break
        bottleneck = need - value + 2 * _VIOLATION
        w = v
        while w != root:
            e = prev[w]
            if cap[e] < bottleneck:
                bottleneck = cap[e]
            w = r_to[r_pair[e]]
        w = v
        while w != root:
            e = prev[w]
            cap[e] -= bottleneck
            cap[r_pair[e]] += bottleneck
            w = r_to[r_pair[e]]
        value += bottleneck
    return value, stamp


@numba.njit(cache=True, nogil=True)
def _separate(tail, head, x, y, root, n, n_targets, max_cuts, extra, max_scans):  # pragma: no cover - compiled
    """Violated cuts x(delta_in(W)) >= y_v, for each node v < n_targets (the regions)
    with y_v > 0, largest first, until ``max_cuts`` cuts are found.

    A max flow from the root on capacities x tells whether v has a violated cut. If it
    has and ``extra`` > 0, a second flow on capacities x + extra over every arc looks
    for one that crosses few arcs (each crossed arc costs ``extra``); the cut is the back
    cut of the last flow that stayed below y_v (the nodes still reaching v in its
    residual graph). Nested: the cut's arcs then get capacity 1 and v is tried again.
    No target is started once ``max_scans`` residual arcs have been scanned.
    Returns (ptr, members, targets, scans): cut c is the node set
    members[ptr[c]:ptr[c+1]] with target targets[c]; scans, the arcs scanned."""
    # Arcs (all of them when extra > 0, else the support) with their reverse residual
    # arcs, as CSR over nodes.
    arcs = np.flatnonzero(x > _SUPPORT) if extra <= 0.0 else np.arange(x.size)
    ns = arcs.size
    deg = np.zeros(n + 1, np.int64)
    for i in range(ns):
        a = arcs[i]
        deg[tail[a] + 1] += 1
        deg[head[a] + 1] += 1
    start = np.cumsum(deg)
    fill = start[:-1].copy()
    r_to = np.empty(2 * ns, np.int64)
    r_pair = np.empty(2 * ns, np.int64)  # index of the reverse residual arc
    plain = np.zeros(2 * ns, np.float64)  # capacities x (reverse entries: 0)
    padded = np.zeros(2 * ns, np.float64)  # capacities x + extra
    r_arc = np.empty(2 * ns, np.int64)  # the LP arc (forward entries) or -1
    for i in range(ns):
        a = arcs[i]
        u, v = tail[a], head[a]
        fu, fv = fill[u], fill[v]
        fill[u] += 1
        fill[v] += 1
        r_to[fu], r_to[fv] = v, u
        r_pair[fu], r_pair[fv] = fv, fu
        plain[fu] = x[a] if x[a] > _SUPPORT else 0.0
        padded[fu] = x[a] + extra
        r_arc[fu], r_arc[fv] = a, -1
    cap = np.empty(2 * ns, np.float64)
    prev = np.empty(n, np.int64)
    queue = np.empty(n, np.int64)
    mark = np.zeros(n, np.int64)
    stamp = 0
    work = np.zeros(1, np.int64)
    work[0] = 2 * ns
    order = np.argsort(-y[:n])
    # Nested capacities stay raised for the later targets too (their cuts then differ
    # from the earlier ones).
    nested_plain = plain.copy()
    nested_padded = padded.copy()
    out_ptr = [0]
    out_members = []
    out_targets = []
    for oi in range(n):
        v = order[oi]
        if y[v] <= _VIOLATION or len(out_targets) >= max_cuts or work[0] >= max_scans:
            break
        if v == root or v >= n_targets:
            continue
        for _ in range(_NESTED):
            need = y[v] - _VIOLATION
            cap[:] = nested_plain
            value, stamp = _augment(start, r_to, r_pair, cap, root, v, need, prev, queue,
                                    mark, stamp, work)
            if value >= need:
                break
            if extra > 0.0:
                sparse = nested_padded.copy()
                value, stamp = _augment(start, r_to, r_pair, sparse, root, v, need, prev,
                                        queue, mark, stamp, work)
                if value < need:
                    cap[:] = sparse
            # Back cut: nodes that reach v in the residual graph (reverse BFS).
            stamp += 1
            mark[v] = stamp
            qh, qt = 0, 1
            queue[0] = v
            while qh < qt:
                u = queue[qh]
                qh += 1
                for e in range(start[u], start[u + 1]):
                    # entry e is u -> w; its pair is w -> u with capacity cap[pair]
                    w = r_to[e]
                    if cap[r_pair[e]] > _RESIDUAL and mark[w] != stamp:
                        mark[w] = stamp
                        queue[qt] = w
                        qt += 1
            for i in range(qt):
                out_members.append(queue[i])
            out_ptr.append(out_ptr[-1] + qt)
            out_targets.append(v)
            # Nested: the cut's arcs get capacity 1 for the next flow.
            for i in range(qt):
                u = queue[i]
                for e in range(start[u], start[u + 1]):
                    if r_arc[e] < 0 and mark[r_to[e]] != stamp:  # an arc w -> u entering
                        f = r_pair[e]
                        nested_plain[f] = 1.0
                        nested_padded[f] = 1.0
    members = np.empty(len(out_members), np.int64)
    for i in range(len(out_members)):
        members[i] = out_members[i]
    ptr = np.empty(len(out_ptr), np.int64)
    for i in range(len(out_ptr)):
        ptr[i] = out_ptr[i]
    targets = np.empty(len(out_targets), np.int64)
    for i in range(len(out_targets)):
        targets[i] = out_targets[i]
    return ptr, members, targets, work[0]
