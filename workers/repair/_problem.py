"""The repair problem contracted to free regions (zero-cost nodes) and obstacle cells.

Why the contraction is exact (the argument the solvers rely on)
----------------------------------------------------------------
Let the input map have free regions R_1..R_k (4-connected components of free cells) and
let B be any valid repair with free set F. Call S the regions that meet F, X = F minus the
input's free cells (opened obstacle cells) and p the number of cells of S-regions that B
closes. Then hamming(B) = fill(S^c) + p + |X|, where fill(S^c) is the total size of the
regions outside S. F is connected and meets every region of S, so X joins the regions of S
in the graph whose nodes are the regions (weight 0) and the obstacle cells (weight 1):
|X| >= ST(S), the node-weighted Steiner tree cost of S in that graph. The count bounds
give |F| = size(S) - p + |X| in [free_lo, free_hi]. Minimising over p and |X| (the cost
grows with both) gives, with t = ST(S),

    hamming(B) >= J(S) = fill(S^c) + t + max(0, size(S) + t - free_hi)
                                        + max(0, free_lo - size(S) - t).

Conversely, for every S a map of cost at most J(S) exists: open the regions of S and a
minimum Steiner tree, then either close the surplus by peeling leaves of a spanning tree
(each closing costs at most 1 and keeps the rest connected) or open the deficit at cells
adjacent to the component (each at most 1). So min_S J(S) is the optimum, and the
solvers (greedy, subset DP, CP-SAT) only choose S and the tree's obstacle cells.
"""
from __future__ import annotations

import heapq
from collections import deque
from dataclasses import dataclass

import numba
import numpy as np
from scipy import ndimage

from workers.repair._result import RepairError

UNREACHABLE = 1 << 30


@dataclass(frozen=True)
class CountBounds:
    """Effective bounds on the number of free cells (from the obstacle-count bounds)."""

    free_lo: int
    free_hi: int


def count_bounds(n_cells: int, bounds: tuple[int, int]) -> CountBounds:
    """Free-cell bounds for obstacle bounds ``(lb, ub)``; at least two free cells (MAPF).

    Raises
    ------
    RepairError
        When no obstacle count satisfies the bounds on this grid.
    """
    lb, ub = int(bounds[0]), int(bounds[1])
    lb = max(lb, 0)
    ub_eff = min(ub, n_cells - 2)
    if lb > ub_eff:
        raise RepairError(
            f"obstacle bounds [{bounds[0]}, {bounds[1]}] impossible on {n_cells} cells "
            "(a usable map needs at least 2 free cells)")
    return CountBounds(free_lo=n_cells - ub_eff, free_hi=n_cells - lb)


def invalid_reason(obstacles: np.ndarray, bounds: tuple[int, int]) -> str | None:
    """Why ``obstacles`` is not a valid map for ``bounds``, or None when it is valid."""
    n_obst = int(obstacles.sum())
    n_free = obstacles.size - n_obst
    if n_free < 2:
        return f"{n_free} free cells (need at least 2)"
    if not bounds[0] <= n_obst <= bounds[1]:
        return f"obstacle count {n_obst} outside [{bounds[0]}, {bounds[1]}]"
    _, count = ndimage.label(~obstacles)
    if count != 1:
        return f"{count} free components"
    return None


def neighbour_lists(edges: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Neighbour lists of an undirected edge list over n nodes as CSR (pointer, index)."""
    if edges.size == 0:
        return np.zeros(n + 1, np.int64), np.zeros(0, np.int64)
    u = np.r_[edges[:, 0], edges[:, 1]]
    v = np.r_[edges[:, 1], edges[:, 0]]
    ptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(u, minlength=n), out=ptr[1:])
    return ptr, v[np.argsort(u, kind="stable")].astype(np.int64)


class ContractedGraph:
    """Regions and obstacle cells of a map as one node-weighted graph.

    Nodes 0..k-1 are the free regions, largest first (ties by first cell); node k + j is
    the j-th obstacle cell in row-major order. Weights: 0 for regions, 1 for obstacle cells.
    ``adjacency`` holds every node's neighbours as CSR (pointer, index) arrays.
    """

    def __init__(self, obstacles: np.ndarray) -> None:
        self.obstacles = np.asarray(obstacles, dtype=bool)
        self.shape = self.obstacles.shape
        flat = self.obstacles.ravel()
        labels, k = ndimage.label(~self.obstacles)
        labels = labels.ravel() - 1  # -1 = obstacle
        sizes = np.bincount(labels[labels >= 0], minlength=k)
        first = np.full(k, flat.size)
        np.minimum.at(first, labels[labels >= 0], np.flatnonzero(labels >= 0))
        order = np.lexsort((first, -sizes))  # largest first, then first cell
        rank = np.empty(k, dtype=np.int64)
        rank[order] = np.arange(k)
        self.n_regions = int(k)
        self.region_sizes = sizes[order].astype(np.int64)
        self.obstacle_cells = np.flatnonzero(flat)
        node = np.empty(flat.size, dtype=np.int64)
        node[labels >= 0] = rank[labels[labels >= 0]]
        node[self.obstacle_cells] = k + np.arange(self.obstacle_cells.size)
        self.node_of_cell = node
        self.n_nodes = k + self.obstacle_cells.size
        self.weights = np.r_[np.zeros(k, np.int64), np.ones(self.obstacle_cells.size, np.int64)]
        self.edges = self._edges()
        self.total_free = int(self.region_sizes.sum())
        #: Free cells each node brings when chosen: a region's size, 0 for an obstacle cell.
        self.node_sizes = np.r_[self.region_sizes, np.zeros(self.obstacle_cells.size, np.int64)]
        self.adjacency = neighbour_lists(self.edges, self.n_nodes)

    def _edges(self) -> np.ndarray:
        """Undirected node pairs (u < v) adjacent in the grid, without duplicates."""
        h, w = self.shape
        ids = np.arange(h * w).reshape(h, w)
        pairs = [np.stack([ids[:, :-1].ravel(), ids[:, 1:].ravel()], 1),
                 np.stack([ids[:-1, :].ravel(), ids[1:, :].ravel()], 1)]
        cells = np.concatenate(pairs)
        nodes = self.node_of_cell[cells]
        nodes = nodes[nodes[:, 0] != nodes[:, 1]]
        nodes.sort(axis=1)
        return np.unique(nodes, axis=0) if nodes.size else np.zeros((0, 2), np.int64)


@dataclass(frozen=True)
class Choice:
    """A solution of the contracted problem: kept regions and opened obstacle nodes."""

    kept: frozenset[int]
    tunnel: frozenset[int]  # node ids >= n_regions


def chosen_mask(graph: ContractedGraph, choice: Choice) -> np.ndarray:
    """A choice as a mask over the graph's nodes (kept regions and opened cells True)."""
    chosen = np.zeros(graph.n_nodes, dtype=np.bool_)
    chosen[list(choice.kept)] = True
    if choice.tunnel:
        chosen[list(choice.tunnel)] = True
    return chosen


def choice_of(graph: ContractedGraph, chosen: np.ndarray) -> Choice:
    """The choice a node mask holds (``chosen_mask`` inverted)."""
    nodes = np.flatnonzero(chosen)
    k = graph.n_regions
    return Choice(frozenset(int(v) for v in nodes[nodes < k]), frozenset(int(v) for v in nodes[nodes >= k]))


def choice_cost(graph: ContractedGraph, bounds: CountBounds, kept_size: int, n_tunnel: int) -> int:
    """J = fill + tunnel + surplus + deficit (see the module docstring)."""
    free = kept_size + n_tunnel
    return (graph.total_free - kept_size) + n_tunnel + max(0, free - bounds.free_hi) \
        + max(0, bounds.free_lo - free)


def cost_of(graph: ContractedGraph, bounds: CountBounds, choice: Choice) -> int:
    """J of a choice."""
    size = int(sum(graph.region_sizes[r] for r in choice.kept))
    return choice_cost(graph, bounds, size, len(choice.tunnel))


def realize(graph: ContractedGraph, bounds: CountBounds, choice: Choice) -> np.ndarray:
    """The map of a choice: open kept regions and tunnel, then fix the free-cell count.

    The count is fixed without breaking connectivity: surplus cells are closed in reverse
    BFS order of a spanning tree (always a leaf), deficit cells are opened next to the
    component, originally free cells first. Each step costs at most 1, so
    hamming(result) <= J(choice).
    """
    h, w = graph.shape
    free = np.zeros(h * w, dtype=bool)
    nodes = np.fromiter(sorted(choice.kept), np.int64, len(choice.kept))
    if nodes.size:
        free |= np.isin(graph.node_of_cell, nodes)
    tunnel = np.fromiter(sorted(choice.tunnel), np.int64, len(choice.tunnel))
    if tunnel.size:
        free[graph.obstacle_cells[tunnel - graph.n_regions]] = True
    if not free.any():
        free[(h // 2) * w + w // 2] = True  # no free cell at all: grow from the centre
    n_free = int(free.sum())
    if n_free > bounds.free_hi:
        _close_leaves(free, graph.shape, n_free - bounds.free_hi, graph.obstacles.ravel())
    elif n_free < bounds.free_lo:
        _open_frontier(free, graph.shape, bounds.free_lo - n_free, graph.obstacles.ravel())
    return ~free.reshape(h, w)


def _neighbours(cell: int, shape: tuple[int, int]) -> list[int]:
    h, w = shape
    r, c = divmod(cell, w)
    out = []
    if r > 0:
        out.append(cell - w)
    if r + 1 < h:
        out.append(cell + w)
    if c > 0:
        out.append(cell - 1)
    if c + 1 < w:
        out.append(cell + 1)
    return out


def _close_leaves(free: np.ndarray, shape: tuple[int, int], count: int,
                  orig_obst: np.ndarray) -> None:
    """Close ``count`` free cells keeping the rest connected (reverse BFS order = leaves).

    The BFS is rooted at an originally free cell when there is one.
    """
    candidates = np.flatnonzero(free & ~orig_obst)
    root = int(candidates[0]) if candidates.size else int(np.flatnonzero(free)[0])
    order = [root]
    seen = {root}
    queue = deque([root])
    while queue:
        cell = queue.popleft()
        for nb in _neighbours(cell, shape):
            if free[nb] and nb not in seen:
                seen.add(nb)
                order.append(nb)
                queue.append(nb)
    for cell in order[::-1][:count]:
        free[cell] = False


def _open_frontier(free: np.ndarray, shape: tuple[int, int], count: int,
                   orig_obst: np.ndarray) -> None:
    """Open ``count`` cells adjacent to the component, originally free cells first."""
    heap: list[tuple[int, int]] = []
    queued = set()
    for cell in np.flatnonzero(free):
        for nb in _neighbours(int(cell), shape):
            if not free[nb] and nb not in queued:
                queued.add(nb)
                heapq.heappush(heap, (int(orig_obst[nb]), nb))
    while count > 0 and heap:
        _, cell = heapq.heappop(heap)
        free[cell] = True
        count -= 1
        for nb in _neighbours(cell, shape):
            if not free[nb] and nb not in queued:
                queued.add(nb)
                heapq.heappush(heap, (int(orig_obst[nb]), nb))


@dataclass(frozen=True)
class Candidates:
    """The part of the contracted graph an optimal tree can use, given an upper bound.

    ``nodes[i]`` is the contracted-graph node of candidate i; the first ``n_regions``
    candidates are the regions. ``edges`` are undirected candidate index pairs.
    ``fixed`` marks regions larger than the upper bound (filling one costs more than a
    known repair, so every optimum keeps it).
    """

    nodes: np.ndarray
    n_regions: int
    weights: np.ndarray
    edges: np.ndarray
    sizes: np.ndarray
    fixed: np.ndarray


def candidates(graph: ContractedGraph, upper: int) -> Candidates:
    """Drop obstacle cells that no tree of cost <= ``upper`` with region leaves can use.

    A minimal Steiner tree has only regions as leaves, so each of its obstacle cells v
    lies on a tree path between two distinct regions, which holds at least
    d1(v) + d2(v) - 1 obstacle cells (d1, d2: obstacle counts to the two nearest regions,
    v counted in each). A cell with d1 + d2 - 1 > upper is in no such tree; then, cells
    left with fewer than two candidate neighbours cannot be inner tree nodes either.
    """
    k = graph.n_regions
    obst = np.arange(k, graph.n_nodes)
    if k >= 2 and obst.size:
        ptr, idx = graph.adjacency
        two = _two_nearest_regions(ptr, idx, graph.weights, k)[k:]
        keep_obst = obst[(two[:, 0] + two[:, 1] - 1) <= upper]
    else:
        keep_obst = obst[:0]
    keep = np.zeros(graph.n_nodes, dtype=bool)
    keep[:k] = True
    keep[keep_obst] = True
    peel_dead_ends(keep, *graph.adjacency, k)
    edges = graph.edges
    nodes = np.flatnonzero(keep)
    index = np.full(graph.n_nodes, -1, dtype=np.int64)
    index[nodes] = np.arange(nodes.size)
    e = edges[keep[edges[:, 0]] & keep[edges[:, 1]]]
    return Candidates(nodes=nodes, n_regions=k, weights=graph.weights[nodes],
                      edges=index[e], sizes=graph.region_sizes,
                      fixed=graph.region_sizes > upper)


def restricted(cands: Candidates, excluded: np.ndarray) -> Candidates:
    """The candidate graph without the ``excluded`` nodes (a mask over candidates; region
    0 stays), then without the cells left with fewer than two neighbours. Regions keep
    their order (largest first), so the first remains the first."""
    keep = ~np.asarray(excluded, dtype=bool)
    keep[0] = True
    k = cands.n_regions
    ptr, idx = neighbour_lists(cands.edges.astype(np.int64), cands.nodes.size)
    peel_dead_ends(keep, ptr, idx, k)
    index = np.full(cands.nodes.size, -1, dtype=np.int64)
    index[keep] = np.arange(int(keep.sum()))
    edges = cands.edges[keep[cands.edges[:, 0]] & keep[cands.edges[:, 1]]]
    regions = keep[:k]
    return Candidates(nodes=cands.nodes[keep], n_regions=int(regions.sum()),
                      weights=cands.weights[keep], edges=index[edges],
                      sizes=cands.sizes[:k][regions], fixed=cands.fixed[:k][regions])


def rooted_at(cands: Candidates, first: int) -> Candidates:
    """The candidate graph without regions 0..first-1 (filled), region ``first`` the
    root (``fixed``): the branch of the solutions whose largest kept region is ``first``."""
    keep = cands.edges.min(axis=1) >= first
    fixed = np.zeros(cands.n_regions - first, dtype=bool)
    fixed[0] = True
    return Candidates(nodes=cands.nodes[first:], n_regions=cands.n_regions - first,
                      weights=cands.weights[first:], edges=cands.edges[keep] - first,
                      sizes=cands.sizes[first:], fixed=fixed)


@numba.njit(cache=True, nogil=True)
def _two_nearest_regions(ptr, idx, w, k):  # pragma: no cover - compiled
    """Obstacle cells on a cheapest path from the nearest and the second-nearest distinct
    region to every node (node counted), by a 0-1 BFS that settles each node at most
    twice, once per source region. Unreached: ``UNREACHABLE``."""
    n = ptr.size - 1
    best = np.full((n, 2), UNREACHABLE, np.int64)
    source = np.full((n, 2), -1, np.int64)
    settled = np.zeros(n, np.int64)
    cap = 2 * (idx.size + n) + 8
    q_node = np.empty(cap, np.int64)
    q_src = np.empty(cap, np.int64)
    q_dist = np.empty(cap, np.int64)
    head, tail = 0, 0
    for r in range(k):
        q_node[tail], q_src[tail], q_dist[tail] = r, r, 0
        tail += 1
    while head != tail:
        v, src, d = q_node[head], q_src[head], q_dist[head]
        head = (head + 1) % cap
        if settled[v] == 2 or (settled[v] == 1 and source[v, 0] == src):
            continue
        best[v, settled[v]] = d
        source[v, settled[v]] = src
        settled[v] += 1
        for j in range(ptr[v], ptr[v + 1]):
            u = idx[j]
            if settled[u] == 2 or (settled[u] == 1 and source[u, 0] == src):
                continue
            if w[u] == 0:
                head = (head - 1) % cap
                q_node[head], q_src[head], q_dist[head] = u, src, d
            else:
                q_node[tail], q_src[tail], q_dist[tail] = u, src, d + 1
                tail = (tail + 1) % cap
    return best


@numba.njit(cache=True, nogil=True)
def peel_dead_ends(keep, ptr, idx, k):  # pragma: no cover - compiled
    """Drop kept obstacle nodes (index >= k) with fewer than two kept neighbours, repeatedly."""
    n = keep.size
    degree = np.zeros(n, np.int64)
    stack = np.empty(n, np.int64)
    top = 0
    for v in range(n):
        if keep[v]:
            for j in range(ptr[v], ptr[v + 1]):
                if keep[idx[j]]:
                    degree[v] += 1
            if v >= k and degree[v] < 2:
                stack[top] = v
                top += 1
    while top > 0:
        top -= 1
        v = stack[top]
        if not keep[v]:
            continue
        keep[v] = False
        for j in range(ptr[v], ptr[v + 1]):
            u = idx[j]
            if keep[u]:
                degree[u] -= 1
                if u >= k and degree[u] == 1:
                    stack[top] = u
                    top += 1
