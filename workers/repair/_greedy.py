"""Greedy repair: grow one component from a root region by cheapest tunnels, fill the rest.

The growth and the pruning run in numba over the contracted graph's adjacency (a map of
a thousand one-cell regions, e.g. an NCA checkerboard, is common).
"""
from __future__ import annotations

import numba
import numpy as np

from workers.repair._problem import (
    Choice,
    ContractedGraph,
    CountBounds,
    choice_of,
    chosen_mask,
    cost_of,
    peel_dead_ends,
)

#: Roots the greedy repair tries (the largest regions): one growth each.
GREEDY_ROOTS = 3


def greedy_choice(graph: ContractedGraph, bounds: CountBounds,
                  n_roots: int = GREEDY_ROOTS) -> Choice:
    """Best greedy choice over the ``n_roots`` largest regions as roots.

    From the root, repeatedly connect the region whose cheapest tunnel (fewest obstacle
    cells from the current component, passing through other regions for free) lowers J
    the most, or open the cell that does with the regions it touches (``_grow``); stop
    when nothing lowers J. Then drop kept regions that do not pay for their tunnels
    (``_prune``). Regions left out are filled.
    """
    if graph.n_regions == 0:
        return Choice(frozenset(), frozenset())
    best: Choice | None = None
    best_cost = 0
    for root in range(min(n_roots, graph.n_regions)):
        start = np.zeros(graph.n_nodes, dtype=np.bool_)
        start[root] = True
        choice, cost = _run(graph, bounds, start, root)
        if best is None or cost < best_cost:
            best, best_cost = choice, cost
    assert best is not None
    return best


def grow_from(graph: ContractedGraph, bounds: CountBounds, start: Choice) -> tuple[Choice, int]:
    """Greedy growth and pruning from a connected start choice (e.g. a partial optimum):
    the grown choice and its J."""
    return _run(graph, bounds, chosen_mask(graph, start), min(start.kept))


def _run(graph: ContractedGraph, bounds: CountBounds, start: np.ndarray,
         root: int) -> tuple[Choice, int]:
    """Grow and prune ``start`` both ways (``_grow``'s ``cells_first``); the choice of
    lower J and that J, the cells-last growth on a tie. Neither is better on every map
    (measured on the bench_repair families: cells first wins on checkerboards and
    noise, cells last on some maps of large regions)."""
    ptr, idx = graph.adjacency
    k = graph.n_regions
    sizes = graph.node_sizes
    best: Choice | None = None
    best_cost = 0
    for cells_first in (False, True):
        chosen = start.copy()
        _grow(chosen, ptr, idx, graph.weights, sizes, k, graph.total_free,
              bounds.free_lo, bounds.free_hi, cells_first)
        _prune(chosen, root, ptr, idx, sizes, k, graph.total_free,
               bounds.free_lo, bounds.free_hi)
        choice = choice_of(graph, chosen)
        cost = cost_of(graph, bounds, choice)
        if best is None or cost < best_cost:
            best, best_cost = choice, cost
    assert best is not None
    return best, best_cost


@numba.njit(cache=True, nogil=True)
def counts_cost(total_free, kept_size, n_tunnel, free_lo, free_hi):  # pragma: no cover - compiled
    """J of a choice from its kept region cells and opened cells (``choice_cost`` compiled)."""
    free = kept_size + n_tunnel
    return (total_free - kept_size) + n_tunnel + max(0, free - free_hi) \
        + max(0, free_lo - free)


@numba.njit(cache=True, nogil=True)
def cheapest_paths(chosen, ptr, idx, w, sizes, dist, gain, pred, queue):  # pragma: no cover
    """From the chosen nodes: fewest obstacle cells to every node and, among such paths,
    the most region cells collected on the way (node counted); predecessors.

    A 0-1 BFS (a deque as a ring) that also requeues a node when a path with as few
    obstacle cells collects more: a cycle always enters an obstacle cell, so the
    lexicographic order has no improving cycle and the requeueing ends.
    """
    cap = queue.size
    head, tail = 0, 0
    for v in range(chosen.size):
        pred[v] = -1
        if chosen[v]:
            dist[v] = 0
            gain[v] = 0
            queue[tail] = v
            tail += 1
        else:
            dist[v] = 1 << 40
            gain[v] = 0
    while head != tail:
        v = queue[head]
        head = (head + 1) % cap
        for j in range(ptr[v], ptr[v + 1]):
            u = idx[j]
            if chosen[u]:
                continue
            nd = dist[v] + w[u]
            ng = gain[v] + sizes[u]
            if nd < dist[u] or (nd == dist[u] and ng > gain[u]):
                dist[u] = nd
                gain[u] = ng
                pred[u] = v
                if w[u] == 0:
                    head = (head - 1) % cap
                    queue[head] = u
                else:
                    queue[tail] = u
                    tail = (tail + 1) % cap


@numba.njit(cache=True, nogil=True)
def _grow(chosen, ptr, idx, w, sizes, k, total_free, free_lo, free_hi,
          cells_first):  # pragma: no cover - compiled
    """Attach, one at a time, what lowers J the most: a region by its cheapest tunnel
    (the regions the tunnel passes through are kept too and counted), or an obstacle
    cell by its cheapest tunnel together with every region the cell touches; with
    ``cells_first`` False, cells only where no region's tunnel lowers J, and then the
    first cell (in node order) that does, not the best.

    The cell move is what one opened cell does on a checkerboard: it joins up to four
    one-cell regions, where a tunnel to any one of them costs as much as it saves.
    """
    n = chosen.size
    dist = np.empty(n, np.int64)
    gain = np.empty(n, np.int64)
    pred = np.empty(n, np.int64)
    queue = np.empty(4 * idx.size + n + 8, np.int64)
    added = np.empty(n, np.int64)
    refused = np.zeros(n, np.bool_)  # cells whose move raised J once paths were known
    size, n_tunnel = chosen_counts(chosen, sizes, k)
    while True:
        cheapest_paths(chosen, ptr, idx, w, sizes, dist, gain, pred, queue)
        current = counts_cost(total_free, size, n_tunnel, free_lo, free_hi)
        pick = -1
        pick_cost = current
        for r in range(k):
            if chosen[r] or dist[r] >= 1 << 40:
                continue
            c = counts_cost(total_free, size + gain[r], n_tunnel + dist[r], free_lo, free_hi)
            if c < pick_cost:
                pick, pick_cost = r, c
        for u in range(k, n):
            if pick >= 0 and not cells_first:
                break  # cells last: the first cell (row-major) that lowers J is taken
            if chosen[u] or refused[u] or dist[u] >= 1 << 40:
                continue
            touched = _touched_size(u, chosen, ptr, idx, sizes, k, pred[u])
            if touched == 0:
                continue
            c = counts_cost(total_free, size + gain[u] + touched, n_tunnel + dist[u],
                            free_lo, free_hi)
            if c < pick_cost:
                pick, pick_cost = u, c
        if pick < 0:
            return
        count = 0
        node = pick
        while node >= 0 and not chosen[node]:
            chosen[node] = True
            added[count] = node
            count += 1
            if node < k:
                size += sizes[node]
            else:
                n_tunnel += 1
            node = pred[node]
        if pick >= k:
            # A region on the tunnel may touch the cell too: counted once, now exactly.
            for j in range(ptr[pick], ptr[pick + 1]):
                r = idx[j]
                if r < k and not chosen[r]:
                    chosen[r] = True
                    added[count] = r
                    count += 1
                    size += sizes[r]
            if counts_cost(total_free, size, n_tunnel, free_lo, free_hi) >= current:
                for i in range(count):
                    v = added[i]
                    chosen[v] = False
                    if v < k:
                        size -= sizes[v]
                    else:
                        n_tunnel -= 1
                refused[pick] = True


@numba.njit(cache=True, nogil=True)
def _touched_size(cell, chosen, ptr, idx, sizes, k, skip):  # pragma: no cover - compiled
    """Cells of the unchosen regions next to ``cell``, but ``skip`` (its tunnel's last node)."""
    total = 0
    for j in range(ptr[cell], ptr[cell + 1]):
        r = idx[j]
        if r < k and r != skip and not chosen[r]:
            total += sizes[r]
    return total


@numba.njit(cache=True, nogil=True)
def _prune(chosen, root, ptr, idx, sizes, k, total_free, free_lo, free_hi):  # pragma: no cover
    """Drop kept regions (with the tunnel cells only they needed) while that lowers J.

    Growth decides one region at a time; a region connected early can turn out not to
    pay for its tunnel once later tunnels are in place (or the reverse), so try every
    removal, smallest regions first, until none helps.
    """
    n = chosen.size
    stack = np.empty(n, np.int64)
    seen = np.zeros(n, np.bool_)
    size, n_tunnel = chosen_counts(chosen, sizes, k)
    current = counts_cost(total_free, size, n_tunnel, free_lo, free_hi)
    order = np.argsort(sizes[:k], kind="mergesort")  # smallest first, then index
    improved = True
    while improved:
        improved = False
        for region in order:
            if region == root or not chosen[region]:
                continue
            trial = chosen.copy()
            trial[region] = False
            peel_dead_ends(trial, ptr, idx, k)
            t_size, t_tunnel = chosen_counts(trial, sizes, k)
            if _reached(trial, root, ptr, idx, stack, seen) != trial.sum():
                continue
            cost = counts_cost(total_free, t_size, t_tunnel, free_lo, free_hi)
            if cost < current:
                chosen[:] = trial
                current = cost
                improved = True


@numba.njit(cache=True, nogil=True)
def chosen_counts(chosen, sizes, k):  # pragma: no cover - compiled
    """Kept region cells and opened obstacle cells of a chosen node set."""
    size = 0
    n_tunnel = 0
    for v in range(chosen.size):
        if chosen[v]:
            if v < k:
                size += sizes[v]
            else:
                n_tunnel += 1
    return size, n_tunnel


@numba.njit(cache=True, nogil=True)
def _reached(chosen, root, ptr, idx, stack, seen):  # pragma: no cover - compiled
    """Number of chosen nodes connected to ``root`` through chosen nodes."""
    seen[:] = False
    seen[root] = True
    stack[0] = root
    top = 1
    reached = 1
    while top > 0:
        top -= 1
        v = stack[top]
        for j in range(ptr[v], ptr[v + 1]):
            u = idx[j]
            if chosen[u] and not seen[u]:
                seen[u] = True
                reached += 1
                stack[top] = u
                top += 1
    return reached
