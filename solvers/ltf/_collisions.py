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

    def _cell_ids(self, cells: np.ndarray) -> list[int]:
        return ((cells[:, 0] + 1) * self._width + (cells[:, 1] + 1)).tolist()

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
        agents = order.tolist()

        claims: dict[int, list[int]] = {}
        for agent in agents:
            claims.setdefault(target[agent], []).append(agent)

        owner = {home[agent]: agent for agent in agents}
        for agent in agents:
            partner = owner.get(target[agent])
            if actions[agent] != 0 and partner is not None and partner > agent and target[partner] == home[agent]:
                self._stay(agent, claims, target, home, actions)

        for agent in reversed(agents):
            cell = target[agent]
            if len(claims[cell]) > 1 or self._blocked[cell]:
                self._stop_chain(agent, claims, target, home, actions)
        return actions

    @staticmethod
    def _stay(agent: int, claims: dict[int, list[int]], target: list[int], home: list[int], actions: np.ndarray) -> None:
        claims[target[agent]].remove(agent)
        claims.setdefault(home[agent], []).append(agent)
        actions[agent] = 0
        target[agent] = home[agent]

    @staticmethod
    def _stop_chain(
        agent: int, claims: dict[int, list[int]], target: list[int], home: list[int], actions: np.ndarray
    ) -> None:
        """Stop ``agent``; while its home cell is claimed by movers, stop the earliest one."""
        while True:
            claims[target[agent]].remove(agent)
            actions[agent] = 0
            target[agent] = home[agent]
            waiting_list = claims.setdefault(home[agent], [])
            had_claimants = bool(waiting_list)
            waiting_list.append(agent)
            if not had_claimants:
                return
            agent = waiting_list[0]

    def step(self, positions: np.ndarray, actions: np.ndarray, acting: np.ndarray | None = None) -> np.ndarray:
        """The positions after resolving and carrying out ``actions`` (see ``resolve``)."""
        return np.asarray(positions, dtype=np.int64) + MOVES[self.resolve(positions, actions, acting)]
