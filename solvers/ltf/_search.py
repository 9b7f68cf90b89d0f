"""Compiled kernels of the guide planner: sightings, A* from each agent to its goal, cached paths.

Every agent's guide path is the shortest path from its cell to its goal under the cost
of entering a cell, static(c) + dynamic_a(c), searched by A* from the agent's cell. Its
heuristic, the static cost from v to the goal, is consistent and exact where the agent
has seen no one (dynamic costs are >= 0); each goal's row is computed once per map. The
search goes on until every cell with f <= the path's cost is settled; then the cells on
some cheapest path are marked from the goal back, and the path is read from the start
choosing the next hop as the reference planner (scipy's Dijkstra from the goal) does,
equal-cost alternatives included.

Costs are float32 values >= 1 plus integer counts, so every sum here is a multiple of
2^-23 below 2^29: float64 adds them exactly, in any order, and ties are exact ties.

A cached path stays valid from a cell on while no sighting has raised the cost of a
cell after it: costs only grow, so the old path is still the cheapest from there.
"""

import numba
import numpy as np

TIE_TOLERANCE = 1e-9


@numba.njit(cache=True, nogil=True)
def count_sightings(positions, observers, cell_index, radius, dynamic, path_position, usable_from):
    """Add one sighting per other agent within each observer's window; mark cached paths dearer.

    ``path_position[a, c]`` is the place of cell c on agent a's cached path (-1 if off
    it); the path can be followed from places >= ``usable_from[a]`` only. Agents are
    bucketed by row, so an observer only looks at the 2r+1 rows of its window.
    """
    count = positions.shape[0]
    height = cell_index.shape[0]
    first = np.zeros(height + 1, dtype=np.int64)
    for b in range(count):
        first[positions[b, 0] + 1] += 1
    for row in range(height):
        first[row + 1] += first[row]
    by_row = np.empty(count, dtype=np.int64)
    filled = first[:-1].copy()
    for b in range(count):
        by_row[filled[positions[b, 0]]] = b
        filled[positions[b, 0]] += 1
    for k in range(observers.size):
        a = observers[k]
        row, col = positions[a, 0], positions[a, 1]
        for i in range(first[max(row - radius, 0)], first[min(row + radius + 1, height)]):
            b = by_row[i]
            if b == a or abs(positions[b, 1] - col) > radius:
                continue
            cell = cell_index[positions[b, 0], positions[b, 1]]
            dynamic[a, cell] += 1
            usable_from[a] = max(usable_from[a], path_position[a, cell])


@numba.njit(cache=True, nogil=True)
def _heap_push(keys, nodes, size, key, node):
    i = size
    while i > 0:
        parent = (i - 1) >> 1
        if keys[parent] <= key:
            break
        keys[i] = keys[parent]
        nodes[i] = nodes[parent]
        i = parent
    keys[i] = key
    nodes[i] = node
    return size + 1


@numba.njit(cache=True, nogil=True)
def _heap_pop(keys, nodes, size):
    """Remove the root; returns the new size (the root must be read before)."""
    size -= 1
    key, node = keys[size], nodes[size]
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        if child + 1 < size and keys[child + 1] < keys[child]:
            child += 1
        if keys[child] >= key:
            break
        keys[i] = keys[child]
        nodes[i] = nodes[child]
        i = child
    keys[i] = key
    nodes[i] = node
    return size


@numba.njit(cache=True, nogil=True)
def static_from(indptr, indices, costs_static, sources, out):
    """Dijkstra from each source under static costs: out[i, v] = cost of going from sources[i] to v."""
    n = costs_static.size
    keys = np.empty(4 * n + 4)
    nodes = np.empty(4 * n + 4, dtype=np.int64)
    settled = np.zeros(n, dtype=np.bool_)
    for i in range(sources.size):
        dist = out[i]
        dist[:] = np.inf
        settled[:] = False
        dist[sources[i]] = 0.0
        size = _heap_push(keys, nodes, 0, 0.0, sources[i])
        while size > 0:
            key, u = keys[0], nodes[0]
            size = _heap_pop(keys, nodes, size)
            if settled[u]:
                continue
            settled[u] = True
            for e in range(indptr[u], indptr[u + 1]):
                v = indices[e]
                step = key + costs_static[v]
                if step < dist[v]:
                    dist[v] = step
                    size = _heap_push(keys, nodes, size, step, v)


@numba.njit(cache=True, nogil=True)
def _search(indptr, indices, costs_static, dynamic_row, goal_row, goal, start, buffers, stamp):
    """A* from ``start`` to ``goal``; cost from the start in dist where settled[v] == stamp.

    Goes on until every cell with f <= the path's cost is settled. Returns the path's
    cost, or -1.0 when the goal is unreachable.
    """
    dist, _, seen, settled, _, keys, nodes, counters = buffers
    dist[start] = 0.0
    seen[start] = stamp
    size = _heap_push(keys, nodes, 0, _to_goal(costs_static, goal_row, goal, start), start)
    best = -1.0
    while size > 0:
        key, u = keys[0], nodes[0]
        size = _heap_pop(keys, nodes, size)
        if settled[u] == stamp:
            continue
        if best >= 0.0 and key > best + TIE_TOLERANCE:
            break  # every cell that could be on a cheapest path is settled
        settled[u] = stamp
        counters[0] += 1
        if u == goal:
            best = dist[u]
        for e in range(indptr[u], indptr[u + 1]):
            v = indices[e]
            step = dist[u] + (costs_static[v] + dynamic_row[v])
            if settled[v] == stamp or (seen[v] == stamp and dist[v] <= step):
                continue
            dist[v] = step
            seen[v] = stamp
            size = _heap_push(keys, nodes, size, step + _to_goal(costs_static, goal_row, goal, v), v)
    return best


@numba.njit(cache=True, nogil=True)
def _to_goal(costs_static, goal_row, goal, v):
    """Static cost from v to the goal: the goal's row runs the other way (it enters v, not the goal)."""
    return goal_row[v] - costs_static[v] + costs_static[goal]


@numba.njit(cache=True, nogil=True)
def _tight(costs_static, dynamic_row, dist, u, v):
    """Whether the move u -> v lies on a cheapest path from the start to v."""
    return abs(dist[u] + (costs_static[v] + dynamic_row[v]) - dist[v]) <= TIE_TOLERANCE


@numba.njit(cache=True, nogil=True)
def _mark_cheapest(indptr, indices, costs_static, dynamic_row, goal, buffers, stamp):
    """Mark (optimal[v] = stamp) every cell on some cheapest path from the start to the goal."""
    dist, stack, _, settled, optimal, _, _, _ = buffers
    optimal[goal] = stamp
    stack[0] = goal
    top = 1
    while top > 0:
        top -= 1
        x = stack[top]
        for e in range(indptr[x], indptr[x + 1]):
            w = indices[e]
            if settled[w] == stamp and optimal[w] != stamp and _tight(costs_static, dynamic_row, dist, w, x):
                optimal[w] = stamp
                stack[top] = w
                top += 1


@numba.njit(cache=True, nogil=True)
def _next_hop(indptr, indices, costs_static, dynamic_row, v, buffers, stamp):
    """The next hop from cell v on a cheapest path, chosen as the reference Dijkstra chooses it.

    The reference (scipy's Dijkstra from the goal, a heap of (-distance, cell)) scans
    cells nearest the goal first, the highest cell number first among equally near
    ones, and keeps as v's next hop the first scanned cell that reaches v at its least
    cost: of the cheapest next hops, the one nearest the goal (the largest cost from
    the start here), then the highest numbered.
    """
    dist, _, _, settled, optimal, _, _, _ = buffers
    best = -1
    for e in range(indptr[v], indptr[v + 1]):
        u = indices[e]
        if optimal[u] != stamp or settled[u] != stamp or not _tight(costs_static, dynamic_row, dist, v, u):
            continue
        if best < 0 or dist[u] > dist[best] + TIE_TOLERANCE or (abs(dist[u] - dist[best]) <= TIE_TOLERANCE and u > best):
            best = u
    return best


@numba.njit(cache=True, nogil=True)
def plan_paths(indptr, indices, cells, costs_static, dynamic, static_rows, row_of, goal_ids, agents, starts,
               radius, cache, buffers, out_cells, out_slots, out_flags):
    """Guide paths of ``agents`` cut at their windows; reuses each agent's cached path when valid.

    ``buffers`` = search scratch arrays, then (settled cells,) counters, then (stamp,).
    ``cache`` = (path, length, path_position, usable_from, unreachable) per agent.
    ``static_rows[row_of[g]]`` is the static cost from cell g to every cell, for every
    goal g. The window paths (each from the agent's own cell on) go one after the other
    into ``out_cells``, with the agent's batch position in ``out_slots``; returns their
    total. ``out_flags[j]`` is 0 (path searched), 1 (no path: goal unreachable) or 2
    (path read from the cache).
    """
    path, length, path_position, usable_from, unreachable = cache
    stamps = buffers[-1]
    search_buffers = buffers[:-1]
    written = 0
    for j in range(agents.size):
        a, start = agents[j], starts[j]
        flag = 2
        if unreachable[a]:
            out_flags[j] = 1
            continue
        if path_position[a, start] < usable_from[a] or path_position[a, start] < 0:
            flag = 0
            stamps[0] += 1
            stamp = stamps[0]
            dynamic_row = dynamic[a]
            goal = goal_ids[a]
            if _search(indptr, indices, costs_static, dynamic_row, static_rows[row_of[goal]], goal, start,
                       search_buffers, stamp) < 0.0:
                unreachable[a] = True
                out_flags[j] = 1
                continue
            for i in range(length[a]):
                path_position[a, path[a, i]] = -1
            _mark_cheapest(indptr, indices, costs_static, dynamic_row, goal, search_buffers, stamp)
            v, i = start, 0
            while True:
                path[a, i] = v
                path_position[a, v] = i
                i += 1
                if v == goal:
                    break
                v = _next_hop(indptr, indices, costs_static, dynamic_row, v, search_buffers, stamp)
            length[a] = i
            usable_from[a] = 0
        first = path_position[a, start]
        row, col = cells[start, 0], cells[start, 1]
        for i in range(first, length[a]):
            v = path[a, i]
            if abs(cells[v, 0] - row) > radius or abs(cells[v, 1] - col) > radius:
                break
            out_cells[written, 0] = cells[v, 0]
            out_cells[written, 1] = cells[v, 1]
            out_slots[written] = j
            written += 1
        out_flags[j] = flag
    return written
