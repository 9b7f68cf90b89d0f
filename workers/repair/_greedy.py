"""Greedy repair: grow one component from a root region by cheapest tunnels, fill the rest."""
from __future__ import annotations

import numpy as np

from ._problem import (UNREACHABLE, Choice, ContractedGraph, CountBounds, choice_cost,
                       cost_of)


def greedy_choice(graph: ContractedGraph, bounds: CountBounds, n_roots: int = 3) -> Choice:
    """Best greedy choice over the ``n_roots`` largest regions as roots.

    From the root, repeatedly connect the region whose cheapest tunnel (fewest obstacle
    cells from the current component, passing through other regions for free) lowers J
    the most; stop when no region lowers J. Regions left out are filled.
    """
    if graph.n_regions == 0:
        return Choice(frozenset(), frozenset())
    best: Choice | None = None
    best_cost = 0
    for root in range(min(n_roots, graph.n_regions)):
        choice = _prune(graph, bounds, _grow(graph, bounds, root), root)
        cost = cost_of(graph, bounds, choice)
        if best is None or cost < best_cost:
            best, best_cost = choice, cost
    assert best is not None
    return best


def grow_from(graph: ContractedGraph, bounds: CountBounds, start: Choice) -> Choice:
    """Greedy growth and pruning from a connected start choice (e.g. a partial optimum)."""
    root = min(start.kept)
    return _prune(graph, bounds, _grow(graph, bounds, root, start), root)


def _grow(graph: ContractedGraph, bounds: CountBounds, root: int,
          start: Choice | None = None) -> Choice:
    kept = {root} if start is None else set(start.kept)
    tunnel: set[int] = set() if start is None else set(start.tunnel)
    size = int(graph.region_sizes[list(kept)].sum())
    sizes = graph.region_sizes
    while len(kept) < graph.n_regions:
        current = choice_cost(graph, bounds, size, len(tunnel))
        dist, pred = graph.cheapest_paths(np.fromiter(kept | tunnel, np.int64))
        cand = np.array([r for r in range(graph.n_regions)
                         if r not in kept and dist[r] < UNREACHABLE], dtype=np.int64)
        if cand.size == 0:
            break
        free = size + sizes[cand] + len(tunnel) + dist[cand]
        cost = (graph.total_free - size - sizes[cand]) + len(tunnel) + dist[cand] \
            + np.maximum(0, free - bounds.free_hi) + np.maximum(0, bounds.free_lo - free)
        pick = int(np.argmin(cost))
        if cost[pick] >= current:
            break
        node = int(cand[pick])
        while node >= 0 and node not in kept and node not in tunnel:
            if node < graph.n_regions:
                kept.add(node)
                size += int(sizes[node])
            else:
                tunnel.add(node)
            node = int(pred[node])
    return Choice(frozenset(kept), frozenset(tunnel))


def _prune(graph: ContractedGraph, bounds: CountBounds, choice: Choice, root: int) -> Choice:
    """Drop kept regions (with the tunnel cells only they needed) while that lowers J.

    Growth decides one region at a time; a region connected early can turn out not to
    pay for its tunnel once later tunnels are in place (or the reverse), so try every
    removal, smallest regions first, until none helps.
    """
    kept, tunnel = set(choice.kept), set(choice.tunnel)
    current = cost_of(graph, bounds, choice)
    improved = True
    while improved:
        improved = False
        for region in sorted(kept - {root}, key=lambda r: (graph.region_sizes[r], r)):
            trial_kept = kept - {region}
            trial_tunnel = _strip_dead_ends(graph, trial_kept, set(tunnel))
            if not _connected(graph, trial_kept | trial_tunnel, root):
                continue
            trial = Choice(frozenset(trial_kept), frozenset(trial_tunnel))
            cost = cost_of(graph, bounds, trial)
            if cost < current:
                kept, tunnel, current, improved = trial_kept, trial_tunnel, cost, True
    return Choice(frozenset(kept), frozenset(tunnel))


def _strip_dead_ends(graph: ContractedGraph, kept: set[int], tunnel: set[int]) -> set[int]:
    """Remove opened cells with at most one chosen neighbour, repeatedly."""
    chosen = kept | tunnel
    stack = list(tunnel)
    while stack:
        v = stack.pop()
        if v not in tunnel:
            continue
        around = [int(u) for u in graph.neighbours(v) if int(u) in chosen]
        if len(around) <= 1:
            tunnel.discard(v)
            chosen.discard(v)
            stack.extend(u for u in around if u in tunnel)
    return tunnel


def _connected(graph: ContractedGraph, nodes: set[int], root: int) -> bool:
    seen = {root}
    stack = [root]
    while stack:
        v = stack.pop()
        for u in graph.neighbours(v):
            u = int(u)
            if u in nodes and u not in seen:
                seen.add(u)
                stack.append(u)
    return len(seen) == len(nodes)
