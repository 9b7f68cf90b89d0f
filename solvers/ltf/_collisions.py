"""The "soft" collision rule of POGEMA 1.x, under which Learn-to-Follow was trained and evaluated.

Behaviour reproduced (read from pogema 1.3.0, MIT; no code taken):
1. Every acting agent claims the cell its action leads to, in index order.
2. Head-on swaps: of two agents that would exchange cells, the one with the lower index
   gives up its move first and claims its own cell instead.
3. In reverse index order, an agent whose target is an obstacle (or off the map) or is
   claimed by more than one agent stays; an agent that stays puts its claim on its own
   cell, and if that cell was claimed by movers, the earliest such mover is stopped too,
   and so on along the chain. A contested cell thus goes to the lowest-index claimant
   whose competitors were stopped before it was looked at.
Agents may follow each other into cells being vacated, and move in rotations of three
or more.
"""

import numba
import numpy as np

# (d_row, d_col) of the actions 0 wait, 1 up, 2 down, 3 left, 4 right.
MOVES = np.array([(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)], dtype=np.int64)


class SoftCollisionRule:
    """Resolves one joint action on a fixed map under the soft collision rule.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean (height, width), True = obstacle. Cells off the map count as obstacles.
    """

    def __init__(self, obstacles: np.ndarray) -> None:
        obstacles = np.asarray(obstacles, dtype=bool)
        self._width = obstacles.shape[1] + 2
        # One blocked ring around the map, so that every target cell has an id.
        self._blocked = np.pad(obstacles, 1, constant_values=True).ravel()
        cells = self._blocked.size
        # Per cell: its claimants in claiming order, their count, and the agent living there.
        self._claims = np.zeros((cells, _MAX_CLAIMANTS), dtype=np.int64)
        self._counts = np.zeros(cells, dtype=np.int64)
        self._owner = np.full(cells, -1, dtype=np.int64)

    def _cell_ids(self, cells: np.ndarray) -> np.ndarray:
        return (cells[:, 0] + 1) * self._width + (cells[:, 1] + 1)

    def resolve(self, positions: np.ndarray, actions: np.ndarray, acting: np.ndarray | None = None) -> np.ndarray:
        """The actions that are carried out: blocked ones become 0 (wait).

        Parameters
        ----------
        positions : np.ndarray
            (N, 2) int (row, col) of every agent; pairwise distinct.
        actions : np.ndarray
            (N,) int in 0..4, the actions the agents want.
        acting : np.ndarray, optional
            (N,) bool; agents that are not acting are absent from the grid (as POGEMA's
            finished agents) and are returned with action 0. Default: all act.

        Returns
        -------
        np.ndarray
            (N,) int64 actions after collision resolution.
        """
        actions = np.asarray(actions, dtype=np.int64).copy()
        positions = np.asarray(positions, dtype=np.int64)
        order = np.arange(len(actions)) if acting is None else np.flatnonzero(acting)
        if acting is not None:
            actions[~np.asarray(acting, dtype=bool)] = 0
        home = self._cell_ids(positions)
        target = self._cell_ids(positions + MOVES[actions])
        _resolve(home, target, actions, order, self._blocked, self._claims, self._counts, self._owner)
        return actions

    def step(self, positions: np.ndarray, actions: np.ndarray, acting: np.ndarray | None = None) -> np.ndarray:
        """The positions after resolving and carrying out ``actions`` (see ``resolve``)."""
        return np.asarray(positions, dtype=np.int64) + MOVES[self.resolve(positions, actions, acting)]


# A cell is claimed by at most its four neighbours and its own agent.
_MAX_CLAIMANTS = 8


@numba.njit(cache=True, nogil=True)
def _claim(claims, counts, cell, agent):
    claims[cell, counts[cell]] = agent
    counts[cell] += 1


@numba.njit(cache=True, nogil=True)
def _unclaim(claims, counts, cell, agent):
    """Remove ``agent`` from the cell's claimants, keeping the others' order."""
    count = counts[cell]
    found = False
    for i in range(count):
        if found:
            claims[cell, i - 1] = claims[cell, i]
        elif claims[cell, i] == agent:
            found = True
    if found:
        counts[cell] = count - 1


@numba.njit(cache=True, nogil=True)
def _stop_chain(agent, claims, counts, target, home, actions):
    """Stop ``agent``; while its home cell is claimed by movers, stop the earliest one."""
    while True:
        _unclaim(claims, counts, target[agent], agent)
        actions[agent] = 0
        target[agent] = home[agent]
        cell = home[agent]
        had_claimants = counts[cell] > 0
        _claim(claims, counts, cell, agent)
        if not had_claimants:
            return
        agent = claims[cell, 0]


@numba.njit(cache=True, nogil=True)
def _resolve(home, target, actions, order, blocked, claims, counts, owner):
    for agent in order:
        _claim(claims, counts, target[agent], agent)
        owner[home[agent]] = agent
    for agent in order:
        partner = owner[target[agent]]
        if actions[agent] != 0 and partner > agent and target[partner] == home[agent]:
            # A head-on swap: the lower index gives up its move and claims its own cell.
            _unclaim(claims, counts, target[agent], agent)
            _claim(claims, counts, home[agent], agent)
            actions[agent] = 0
            target[agent] = home[agent]
    for k in range(order.size - 1, -1, -1):
        agent = order[k]
        cell = target[agent]
        if counts[cell] > 1 or blocked[cell]:
            _stop_chain(agent, claims, counts, target, home, actions)
    for agent in order:  # leave the scratch arrays clean for the next step
        counts[home[agent]] = 0
        counts[target[agent]] = 0
        owner[home[agent]] = -1
