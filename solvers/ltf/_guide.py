"""Follower's guide paths: shortest paths under static + per-agent dynamic cell costs.

The cost of entering a free cell c is static(c) + dynamic_a(c):
- static(c) = max_c' avg(c') / avg(c), where avg(c) is the mean BFS distance from c to
  the other cells it reaches, computed in float32 like the official planner;
- dynamic_a(c) counts how often agent a has seen another agent on c within its
  observation window (the window is updated before every replanning).
Every agent replans from its cell to its goal at every step, in compiled code
(`_search.py`): A* per agent, only for agents whose costs changed on their path since
their last plan (the others walk on along their cached path).

Ties: the reference of this package's behaviour is the planner it replaced, one scipy
Dijkstra run from all the goals over a block-diagonal graph holding one copy of the map
per agent. Among equally cheap next hops that Dijkstra keeps the first it scans, and it
scans cells by (distance to the goal, then the highest cell number), which the compiled
search reproduces exactly (`_search.py`; a test compares it with scipy step by step).

Difference from the official planner (documented, by design): the official code runs A*
with float32 costs, a heuristic from a Dijkstra over static costs, and the tie-breaking
of a C++ binary heap; here the path is an exact shortest path in float64, ties broken by
scipy's Dijkstra. Paths agree in cost up to float rounding and the A*'s heuristic slack;
among equally cheap paths the chosen one may differ.
"""

from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import shortest_path

from ltf._search import count_sightings, plan_paths, static_from
from mapf import FreeCellGraph

_BFS_CHUNK = 128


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


@dataclass(frozen=True)
class GuidePaths:
    """The window paths of a batch of agents, flat.

    Attributes
    ----------
    cells : np.ndarray
        (m, 2) int (row, col) of all path cells, agent after agent, each path from the
        agent's own cell on, up to (not including) the first cell outside its window.
    slots : np.ndarray
        (m,) int, the batch position of the agent each cell belongs to.
    reachable : np.ndarray
        (k,) bool, False where an agent's goal cannot be reached (it has no path).
    """

    cells: np.ndarray
    slots: np.ndarray
    reachable: np.ndarray

    @classmethod
    def from_list(cls, paths: list[np.ndarray | None]) -> "GuidePaths":
        """Paths given one array (or None) per agent."""
        drawn = [np.asarray(p, dtype=np.int64).reshape(-1, 2) for p in paths if p is not None]
        slots = [np.full(len(p), slot, dtype=np.int64) for slot, p in enumerate(paths) if p is not None]
        return cls(
            np.concatenate(drawn) if drawn else np.zeros((0, 2), dtype=np.int64),
            np.concatenate(slots) if slots else np.zeros(0, dtype=np.int64),
            np.array([p is not None for p in paths], dtype=bool),
        )

    def __len__(self) -> int:
        return len(self.reachable)

    def path(self, slot: int) -> np.ndarray | None:
        """The (k, 2) path of the agent at batch position ``slot``, None if it has none."""
        return self.cells[self.slots == slot] if self.reachable[slot] else None


class StaticField:
    """What the guide paths of every episode on one map share: free cells, static costs, heuristic rows.

    The rows (static cost from a start cell to every cell, the A* heuristic) are computed
    the first time an agent plans from that cell, once per map.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean (height, width) map.
    use_static_cost : bool
        False gives every cell the cost 1.
    """

    def __init__(self, obstacles: np.ndarray, use_static_cost: bool = True) -> None:
        self.obstacles = np.asarray(obstacles, dtype=bool).copy()
        self.use_static_cost = use_static_cost
        self.graph = FreeCellGraph(self.obstacles)
        n = self.graph.size
        self.static = static_costs(self.graph) if use_static_cost else np.ones(n, dtype=np.float32)
        self.static64 = self.static.astype(np.float64)
        self.row_of = np.full(n, -1, dtype=np.int64)
        self._rows = np.empty((0, n))
        self._used = 0

    def fits(self, obstacles: np.ndarray, use_static_cost: bool) -> bool:
        """Whether this field is the one of ``obstacles``."""
        return use_static_cost == self.use_static_cost and np.array_equal(obstacles, self.obstacles)

    def heuristic_rows(self, starts: np.ndarray) -> np.ndarray:
        """All rows so far, those of ``starts`` included (index them with ``row_of``)."""
        missing = np.unique(starts[self.row_of[starts] < 0])
        if len(missing):
            size, used = self.graph.size, self._used
            if used + len(missing) > len(self._rows):
                grown = np.empty((min(max(2 * len(self._rows), used + len(missing), 64), size), size))
                grown[:used] = self._rows[:used]
                self._rows = grown
            static_from(self.graph.indptr, self.graph.indices, self.static64, missing, self._rows[used:used + len(missing)])
            self.row_of[missing] = np.arange(used, used + len(missing))
            self._used = used + len(missing)
        return self._rows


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
    field : StaticField, optional
        The map's shared part, when another episode on the same map made it already.

    Attributes
    ----------
    searches, cached : int
        Paths searched and paths read from the cache.
    settled : int
        Cells settled by all searches (property).
    """

    def __init__(
        self,
        obstacles: np.ndarray,
        goals: np.ndarray,
        obs_radius: int = 5,
        use_static_cost: bool = True,
        use_dynamic_cost: bool = True,
        field: StaticField | None = None,
    ) -> None:
        if field is None or not field.fits(obstacles, use_static_cost):
            field = StaticField(obstacles, use_static_cost)
        self.field = field
        self.graph = field.graph
        self.obs_radius = obs_radius
        self.use_dynamic_cost = use_dynamic_cost
        goals = np.asarray(goals, dtype=np.int64).reshape(-1, 2)
        self._goal_ids = self.graph.index[goals[:, 0], goals[:, 1]]
        if (self._goal_ids < 0).any():
            raise ValueError("a goal lies on an obstacle")
        n, count = self.graph.size, len(goals)
        self.static = field.static
        # Goals never change in classical MAPF, so the official reset of the dynamic costs
        # on a goal change never fires: counts start at zero and only grow.
        # Sighting counts; int32 keeps the per-step updates within cache (sums stay exact).
        self.dynamic = np.zeros((count, n), dtype=np.int32)
        self._goal_rows = field.heuristic_rows(self._goal_ids)
        # Per agent: its last full path (cells to the goal), each cell's place on it, the
        # first place from which it is still the cheapest (a fresh agent has none: n),
        # and "goal unreachable".
        self._cache = (
            np.zeros((count, max(n, 1)), dtype=np.int64),
            np.zeros(count, dtype=np.int64),
            np.full((count, n), -1, dtype=np.int32),
            np.full(count, n, dtype=np.int64),
            np.zeros(count, dtype=np.bool_),
        )
        self._buffers = (
            np.zeros(n), np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64),
            np.zeros(n, dtype=np.int64),
            np.zeros(4 * n + 4), np.zeros(4 * n + 4, dtype=np.int64), np.zeros(1, dtype=np.int64),
            np.zeros(1, dtype=np.int64),
        )
        self._window_cells = (2 * obs_radius + 1) ** 2
        self.searches = self.cached = 0

    @property
    def settled(self) -> int:
        """Cells settled by all searches so far."""
        return int(self._buffers[-2][0])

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
        count_sightings(np.ascontiguousarray(positions, dtype=np.int64), np.asarray(observers, dtype=np.int64),
                        self.graph.index, self.obs_radius, self.dynamic, self._cache[2], self._cache[3])

    def plan(self, positions: np.ndarray, agents: np.ndarray) -> GuidePaths:
        """Guide paths of ``agents``, each cropped to the agent's observation window.

        Returns
        -------
        GuidePaths
            Per agent in ``agents``: the cells of its shortest path from its own cell
            towards its goal, up to (not including) the first cell outside its window;
            no path when the goal is unreachable.
        """
        agents = np.asarray(agents, dtype=np.int64)
        positions = np.asarray(positions, dtype=np.int64)
        count = len(agents)
        starts = self.graph.index[positions[agents, 0], positions[agents, 1]] if count else agents
        out_cells = np.empty((count * self._window_cells, 2), dtype=np.int64)
        out_slots = np.empty(count * self._window_cells, dtype=np.int64)
        flags = np.empty(count, dtype=np.int64)
        written = 0
        if count:
            written = plan_paths(self.graph.indptr, self.graph.indices, self.graph.cells, self.field.static64,
                                 self.dynamic, self._goal_rows, self.field.row_of, self._goal_ids, agents, starts,
                                 self.obs_radius, self._cache, self._buffers, out_cells, out_slots, flags)
        cached = int(np.count_nonzero(flags == 2))
        self.cached += cached
        self.searches += count - cached - int(np.count_nonzero(flags == 1))
        return GuidePaths(out_cells[:written], out_slots[:written], flags != 1)
