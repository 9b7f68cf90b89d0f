"""Compiled kernels of the guide planner: sightings, A* towards each agent, cached paths.

Every agent's guide path is the shortest path from its cell to its goal under the cost
of entering a cell, static(c) + dynamic_a(c), searched backwards from the goal (as the
scipy Dijkstra of the reference planner did) by A* towards the agent's cell. Its heuristic,
the static cost of going from the agent's cell to v, is consistent and exact where the
agent has seen no one (dynamic costs are >= 0); each start cell's row is computed once
per map. The search goes on until every
cell with f <= the path's cost is settled, so that each path cell's next hop is known to
be the only cheapest one, or is flagged as a tie.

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
    it); the path can be followed from places >= ``usable_from[a]`` only.
    """
    count = positions.shape[0]
    for k in range(observers.size):
        a = observers[k]
        row, col = positions[a, 0], positions[a, 1]
        for b in range(count):
            if b == a or abs(positions[b, 0] - row) > radius or abs(positions[b, 1] - col) > radius:
                continue
            cell = cell_index[positions[b, 0], positions[b, 1]]
            dynamic[a, cell] += 1.0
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
def _search(indptr, indices, costs_static, dynamic_row, heuristic, goal, start, buffers, stamp):
    """A* from ``goal`` towards ``start``; cost-to-goal in dist where seen[v] == stamp.

    Returns the cost of the path from start, or -1.0 when the goal is unreachable.
    """
    dist, successor, seen, settled, keys, nodes, counters = buffers
    dist[goal] = 0.0
    successor[goal] = -1
    seen[goal] = stamp
    size = _heap_push(keys, nodes, 0, heuristic[goal], goal)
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
        if u == start:
            best = dist[u]
        step = dist[u] + (costs_static[u] + dynamic_row[u])
        for e in range(indptr[u], indptr[u + 1]):
            v = indices[e]
            if settled[v] == stamp or (seen[v] == stamp and dist[v] <= step):
                continue
            dist[v] = step
            successor[v] = u
            seen[v] = stamp
            size = _heap_push(keys, nodes, size, step + heuristic[v], v)
    return best


@numba.njit(cache=True, nogil=True)
def _is_tie(indptr, indices, costs_static, dynamic_row, v, buffers, stamp):
    """Whether cell v has two or more next hops of equal least cost (all of them settled)."""
    dist, _, _, settled, _, _, _ = buffers
    cheapest = 0
    for e in range(indptr[v], indptr[v + 1]):
        u = indices[e]
        if settled[u] == stamp and abs(dist[u] + (costs_static[u] + dynamic_row[u]) - dist[v]) <= TIE_TOLERANCE:
            cheapest += 1
    return cheapest > 1


@numba.njit(cache=True, nogil=True)
def plan_paths(indptr, indices, cells, costs_static, dynamic, static_rows, row_of, goal_ids, agents, starts,
               radius, cache, buffers, out_cells, out_counts, out_flags):
    """Guide paths of ``agents`` cut at their windows; reuses each agent's cached path when valid.

    ``buffers`` = search scratch arrays, then (settled cells,) counters, then (stamp,).
    ``cache`` = (path, length, path_position, tie, usable_from, unreachable) per agent;
    ``out_cells[j]`` receives agent j's window path (``out_counts[j]`` cells, from its
    own); ``static_rows[row_of[c]]`` is the static cost from cell c to every cell, for
    every start c; ``out_flags[j]`` is 0 (path), 1 (no path: goal unreachable), 2 (a tie on the
    window path: the caller resolves it), 3 (like 0, read from the cache).
    """
    path, length, path_position, tie, usable_from, unreachable = cache
    stamps = buffers[-1]
    search_buffers = buffers[:-1]
    for j in range(agents.size):
        a, start = agents[j], starts[j]
        flag = 3
        if unreachable[a]:
            out_counts[j] = 0
            out_flags[j] = 1
            continue
        if path_position[a, start] < usable_from[a] or path_position[a, start] < 0:
            flag = 0
            stamps[0] += 1
            stamp = stamps[0]
            dynamic_row = dynamic[a]
            if _search(indptr, indices, costs_static, dynamic_row, static_rows[row_of[start]], goal_ids[a], start,
                       search_buffers, stamp) < 0.0:
                unreachable[a] = True
                out_counts[j] = 0
                out_flags[j] = 1
                continue
            for i in range(length[a]):
                path_position[a, path[a, i]] = -1
            successor = search_buffers[1]
            v, i = start, 0
            while v >= 0:
                path[a, i] = v
                path_position[a, v] = i
                tie[a, i] = _is_tie(indptr, indices, costs_static, dynamic_row, v, search_buffers, stamp) if v != goal_ids[a] else False
                v = successor[v]
                i += 1
            length[a] = i
            usable_from[a] = 0
        first = path_position[a, start]
        row, col = cells[start, 0], cells[start, 1]
        count = 0
        for i in range(first, length[a]):
            v = path[a, i]
            if abs(cells[v, 0] - row) > radius or abs(cells[v, 1] - col) > radius:
                break
            out_cells[j, count, 0] = cells[v, 0]
            out_cells[j, count, 1] = cells[v, 1]
            count += 1
            if tie[a, i]:
                flag = 2
        out_counts[j] = count
        out_flags[j] = flag
