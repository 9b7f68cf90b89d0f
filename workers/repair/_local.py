"""Local search on a repair choice: open one more cell with the regions it touches, then close the cells made redundant.

On maps of many one-cell regions (NCA checkerboards and diagonal stripes) the greedy
growth settles where no single tunnel lowers J, yet one more opened cell often makes two
or three opened cells redundant (they only closed paths the new cell now closes too) or
joins regions the growth left filled. The move: open a cell next to the choice, keep
every region it touches, then close, one at a time, opened cells whose removal leaves the
choice connected (no articulation point of the chosen subgraph) while that lowers J;
keep the result when its J is lower. Sweeps over the cells in node order repeat until a
sweep improves nothing or the work limit (adjacency entries scanned: reproducible) is
reached.

Measured on the 42 maps of a configs/quick.yaml run that the 1 s repair did not prove:
the greedy repairs' J summed 4,258, after the local search 3,973 (34 of them lower, by up
to 15 %), in 2-12 ms each; never higher, as only a lower J is kept.
"""
from __future__ import annotations

import numba
import numpy as np

from workers.repair._greedy import chosen_counts, counts_cost
from workers.repair._problem import Choice, ContractedGraph, CountBounds, choice_of, chosen_mask, cost_of


def improve_choice(graph: ContractedGraph, bounds: CountBounds, choice: Choice,
                   max_scans: int) -> tuple[Choice, int, int]:
    """The local search from ``choice`` (connected, holding a region).

    Returns
    -------
    tuple
        The improved choice (``choice`` itself when nothing lowered J), its J, and the
        adjacency entries scanned (at most about ``max_scans``: the work done).
    """
    if not choice.kept:
        return choice, cost_of(graph, bounds, choice), 0
    ptr, idx = graph.adjacency
    chosen = chosen_mask(graph, choice)
    scans = _search(chosen, ptr, idx, graph.node_sizes, graph.n_regions, graph.total_free, bounds.free_lo,
                    bounds.free_hi, min(choice.kept), max_scans)
    improved = choice_of(graph, chosen)
    before, after = cost_of(graph, bounds, choice), cost_of(graph, bounds, improved)
    return (improved, after, int(scans)) if after < before else (choice, before, int(scans))


@numba.njit(cache=True, nogil=True)
def _search(chosen, ptr, idx, sizes, k, total_free, free_lo, free_hi, root, max_scans):  # pragma: no cover - compiled
    """The sweeps of the module docstring on ``chosen`` (changed in place); the adjacency entries scanned."""
    n = chosen.size
    scratch = np.empty((6, n), np.int64)  # the articulation search's arrays (_close_redundant)
    scans = _close_redundant(chosen, ptr, idx, sizes, k, total_free, free_lo, free_hi, root, scratch)
    size, n_tunnel = chosen_counts(chosen, sizes, k)
    current = counts_cost(total_free, size, n_tunnel, free_lo, free_hi)
    trial = chosen.copy()
    improved = True
    while improved and scans < max_scans:
        improved = False
        for c in range(k, n):
            if chosen[c]:
                continue
            scans += ptr[c + 1] - ptr[c]
            # Opened next to one chosen node and no region left out, the cell is a leaf: closed again.
            touching = 0
            brings = False
            for j in range(ptr[c], ptr[c + 1]):
                u = idx[j]
                if chosen[u]:
                    touching += 1
                elif u < k:
                    brings = True
            if touching == 0 or (touching == 1 and not brings):
                continue
            trial[:] = chosen
            trial[c] = True
            for j in range(ptr[c], ptr[c + 1]):
                if idx[j] < k:
                    trial[idx[j]] = True
            scans += _close_redundant(trial, ptr, idx, sizes, k, total_free, free_lo, free_hi, root, scratch)
            t_size, t_tunnel = chosen_counts(trial, sizes, k)
            cost = counts_cost(total_free, t_size, t_tunnel, free_lo, free_hi)
            if cost < current:
                chosen[:] = trial
                current = cost
                improved = True
            if scans >= max_scans:
                break
    return scans


@numba.njit(cache=True, nogil=True)
def _close_redundant(chosen, ptr, idx, sizes, k, total_free, free_lo, free_hi, root, scratch):  # pragma: no cover
    """Close opened cells that are no articulation point of the chosen subgraph (its fewest chosen neighbours
    first, then node order), one at a time, while that lowers J; the adjacency entries scanned."""
    scans = 0
    size, n_tunnel = chosen_counts(chosen, sizes, k)
    current = counts_cost(total_free, size, n_tunnel, free_lo, free_hi)
    while n_tunnel > 0 and counts_cost(total_free, size, n_tunnel - 1, free_lo, free_hi) < current:
        articulation = scratch[5]
        scans += _articulation_points(chosen, ptr, idx, root, scratch)
        pick = -1
        pick_degree = 0
        for v in range(k, chosen.size):
            if chosen[v] and articulation[v] == 0:
                degree = 0
                for j in range(ptr[v], ptr[v + 1]):
                    if chosen[idx[j]]:
                        degree += 1
                if pick < 0 or degree < pick_degree:
                    pick, pick_degree = v, degree
        if pick < 0:
            break
        chosen[pick] = False
        n_tunnel -= 1
        current = counts_cost(total_free, size, n_tunnel, free_lo, free_hi)
    return scans


@numba.njit(cache=True, nogil=True)
def _articulation_points(chosen, ptr, idx, root, scratch):  # pragma: no cover - compiled
    """Mark in ``scratch[5]`` the articulation points of the chosen subgraph (connected, holding ``root``) by an
    iterative depth-first search (Tarjan's low links); the adjacency entries scanned."""
    disc, low, parent, cursor, stack, articulation = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4], scratch[5]
    disc[:] = -1
    articulation[:] = 0
    disc[root] = low[root] = 0
    parent[root] = -1
    cursor[root] = ptr[root]
    stack[0] = root
    top = 1
    timer = 1
    root_children = 0
    scans = 0
    while top > 0:
        v = stack[top - 1]
        if cursor[v] < ptr[v + 1]:
            u = idx[cursor[v]]
            cursor[v] += 1
            scans += 1
            if not chosen[u]:
                continue
            if disc[u] < 0:
                parent[u] = v
                disc[u] = low[u] = timer
                timer += 1
                cursor[u] = ptr[u]
                stack[top] = u
                top += 1
                if v == root:
                    root_children += 1
            elif u != parent[v] and disc[u] < low[v]:
                low[v] = disc[u]
        else:
            top -= 1
            p = parent[v]
            if p >= 0:
                if low[v] < low[p]:
                    low[p] = low[v]
                if p != root and low[v] >= disc[p]:
                    articulation[p] = 1
    articulation[root] = 1 if root_children > 1 else 0
    return scans
