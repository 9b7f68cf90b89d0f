"""Follower's guide paths: shortest paths under static + per-agent dynamic cell costs.

The cost of entering a free cell c is static(c) + dynamic_a(c):
- static(c) = max_c' avg(c') / avg(c), where avg(c) is the mean BFS distance from c to
  the other cells it reaches, computed in float32 like the official planner;
- dynamic_a(c) counts how often agent a has seen another agent on c within its
  observation window (the window is updated before every replanning).
Every agent replans from its cell to its goal at every step. All agents are planned in
one call: one Dijkstra run from the goals over a block-diagonal graph holding one copy of
the map per agent (scipy, compiled), then each path is read from its start.

Difference from the official planner (documented, by design): the official code runs A*
with float32 costs, a heuristic from a Dijkstra over static costs, and the tie-breaking
of a C++ binary heap; here the path is an exact shortest path in float64, ties broken by
scipy's Dijkstra. Paths agree in cost up to float rounding and the A*'s heuristic slack;
among equally cheap paths the chosen one may differ.
"""

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra, shortest_path

_NEIGHBOUR_STEPS = ((0, 1), (1, 0), (-1, 0), (0, -1))
_BFS_CHUNK = 128


class FreeCellGraph:
    """The 4-connected graph of a map's free cells, numbered in row-major order.

    Attributes
    ----------
    cells : np.ndarray
        (n, 2) int (row, col) of each free cell.
    index : np.ndarray
        (height, width) int, the free-cell number of each cell, -1 on obstacles.
    indptr, indices : np.ndarray
        CSR adjacency: the neighbours of cell u are indices[indptr[u]:indptr[u + 1]].
    edge_source : np.ndarray
        (m,) the row u of each CSR entry.
    """

    def __init__(self, obstacles: np.ndarray) -> None:
        obstacles = np.asarray(obstacles, dtype=bool)
        height, width = obstacles.shape
        self.cells = np.argwhere(~obstacles)
        self.index = np.full(obstacles.shape, -1, dtype=np.int64)
        self.index[self.cells[:, 0], self.cells[:, 1]] = np.arange(len(self.cells))
        sources, targets = [], []
        for d_row, d_col in _NEIGHBOUR_STEPS:
            rows, cols = self.cells[:, 0] + d_row, self.cells[:, 1] + d_col
            inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
            neighbour = np.full(len(self.cells), -1, dtype=np.int64)
            neighbour[inside] = self.index[rows[inside], cols[inside]]
            keep = neighbour >= 0
            sources.append(np.flatnonzero(keep))
            targets.append(neighbour[keep])
        source, target = np.concatenate(sources), np.concatenate(targets)
        order = np.lexsort((target, source))
        self.edge_source = source[order]
        self.indices = target[order]
        self.indptr = np.searchsorted(self.edge_source, np.arange(len(self.cells) + 1))

    @property
    def size(self) -> int:
        """Number of free cells."""
        return len(self.cells)

    def adjacency(self, weights: np.ndarray | None = None) -> csr_matrix:
        """The graph as a sparse matrix; ``weights`` per CSR entry (default 1)."""
        data = np.ones(len(self.indices)) if weights is None else weights
        return csr_matrix((data, self.indices, self.indptr), shape=(self.size, self.size))


def static_costs(graph: FreeCellGraph) -> np.ndarray:
    """Follower's static cell costs, max(avg) / avg(c), float32 as in the official planner.

    avg(c) sums, in float32 and row-major order, the BFS distances from c to every other
    cell it reaches and divides by their count. A cell that reaches nothing has no cost
    (it cannot be entered); it gets 1.

    Returns
    -------
    np.ndarray
        (n,) float32 cost of entering each free cell.
    """
    averages = np.zeros(graph.size, dtype=np.float32)
    if graph.size == 0:
        return averages
    adjacency = graph.adjacency()
    for first in range(0, graph.size, _BFS_CHUNK):
        sources = np.arange(first, min(first + _BFS_CHUNK, graph.size))
        distances = shortest_path(adjacency, directed=False, unweighted=True, indices=sources)
        reached = np.isfinite(distances) & (distances > 0)
        values = np.where(reached, distances, 0).astype(np.float32)
        # Sequential float32 accumulation, as the reference sums its distances.
        totals = np.cumsum(values, axis=1, dtype=np.float32)[:, -1]
        counts = reached.sum(axis=1).astype(np.float32)
        with np.errstate(invalid="ignore", divide="ignore"):
            averages[sources] = totals / counts
    valid = np.isfinite(averages) & (averages > 0)
    costs = np.ones(graph.size, dtype=np.float32)
    if valid.any():
        costs[valid] = np.float32(averages[valid].max()) / averages[valid]
    return costs


class GuidePlanner:
    """Per-agent guide paths for a fixed map and fixed goals, replanned on demand.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean (height, width) map.
    goals : np.ndarray
        (N, 2) int (row, col) goal per agent.
    obs_radius : int
        Half-width of the square window in which an agent sees others (5).
    use_static_cost, use_dynamic_cost : bool
        Which cost terms to use (both, for the released models).
    """

    def __init__(
        self,
        obstacles: np.ndarray,
        goals: np.ndarray,
        obs_radius: int = 5,
        use_static_cost: bool = True,
        use_dynamic_cost: bool = True,
    ) -> None:
        self.graph = FreeCellGraph(obstacles)
        self.obs_radius = obs_radius
        self.use_dynamic_cost = use_dynamic_cost
        goals = np.asarray(goals, dtype=np.int64).reshape(-1, 2)
        self._goal_ids = self.graph.index[goals[:, 0], goals[:, 1]]
        if (self._goal_ids < 0).any():
            raise ValueError("a goal lies on an obstacle")
        n = self.graph.size
        self.static = static_costs(self.graph) if use_static_cost else np.ones(n, dtype=np.float32)
        # Goals never change in classical MAPF, so the official reset of the dynamic costs
        # on a goal change never fires: counts start at zero and only grow.
        self.dynamic = np.zeros((len(goals), n), dtype=np.float64)

    def observe(self, positions: np.ndarray, observers: np.ndarray) -> None:
        """Add one sighting per other agent within each observer's window (Chebyshev <= r).

        Parameters
        ----------
        positions : np.ndarray
            (N, 2) positions of all agents on the map (all are visible).
        observers : np.ndarray
            Indices of the agents that update their dynamic costs (those still planning).
        """
        if not self.use_dynamic_cost or len(observers) == 0:
            return
        positions = np.asarray(positions, dtype=np.int64)
        offsets = np.abs(positions[observers, None, :] - positions[None, :, :]).max(axis=2)
        seen = offsets <= self.obs_radius
        seen[np.arange(len(observers)), observers] = False
        observer_rows, seen_agents = np.nonzero(seen)
        seen_cells = self.graph.index[positions[seen_agents, 0], positions[seen_agents, 1]]
        np.add.at(self.dynamic, (np.asarray(observers)[observer_rows], seen_cells), 1.0)

    def plan(self, positions: np.ndarray, agents: np.ndarray) -> list[np.ndarray | None]:
        """Guide paths of ``agents``, each cropped to the agent's observation window.

        Returns
        -------
        list
            Per agent in ``agents``: (k, 2) int cells of its shortest path from its own
            cell towards its goal, up to (not including) the first cell outside its
            window; None when the goal is unreachable.
        """
        agents = np.asarray(agents, dtype=np.int64)
        if len(agents) == 0:
            return []
        graph, n, count = self.graph, self.graph.size, len(agents)
        cell_costs = self.static[None, :].astype(np.float64)
        if self.use_dynamic_cost:
            cell_costs = cell_costs + self.dynamic[agents]
        # Reversed edges: searching from the goal, the edge u -> v stands for the forward
        # move v -> u, which costs entering u, the row of the entry.
        weights = cell_costs[:, graph.edge_source].ravel()
        m = len(graph.indices)
        blocks = np.arange(count, dtype=np.int64)
        indices = (graph.indices[None, :] + (blocks * n)[:, None]).ravel()
        indptr = np.concatenate([(graph.indptr[:-1][None, :] + (blocks * m)[:, None]).ravel(), [count * m]])
        matrix = csr_matrix((weights, indices, indptr), shape=(count * n, count * n))
        goals = self._goal_ids[agents] + blocks * n
        distances, successor, _ = dijkstra(
            matrix, directed=True, indices=goals, min_only=True, return_predecessors=True
        )
        positions = np.asarray(positions, dtype=np.int64)
        starts = graph.index[positions[agents, 0], positions[agents, 1]]
        return [
            self._window_path(successor, distances, int(block) * n, int(start), positions[agent])
            for block, (agent, start) in enumerate(zip(agents.tolist(), starts.tolist()))
        ]

    def _window_path(
        self, successor: np.ndarray, distances: np.ndarray, offset: int, start: int, centre: np.ndarray
    ) -> np.ndarray | None:
        if not np.isfinite(distances[offset + start]):
            return None
        cells = self.graph.cells
        path = [start]
        node = start
        while True:
            following = successor[offset + node]
            if following < 0:
                break
            node = int(following) - offset
            if np.abs(cells[node] - centre).max() > self.obs_radius:
                break
            path.append(node)
        return cells[path]
