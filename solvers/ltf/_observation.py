"""The network input of Follower, built as the training environment built it.

Per agent, a square window of radius R (the environment's, 5) centred on the agent:
- channel 0: obstacles as -1, then the agent's guide path, from its own cell on, as +1
  until the path first leaves the window;
- channel 1: 1 on every cell holding an agent, the agent itself included.
Outside the map the window shows free cells, except a one-cell ring of obstacles right
around the map (POGEMA's artificial border). The window is then cropped to the
network's input radius r <= R (the path is drawn before cropping, so a path that leaves
the small window and comes back inside the large one shows its return).
"""

import numba
import numpy as np

from ltf._guide import GuidePaths


class ObservationBuilder:
    """Builds (k, 2, 2r+1, 2r+1) float32 observations for a batch of agents.

    Parameters
    ----------
    obstacles : np.ndarray
        Boolean (height, width) map.
    obs_radius : int
        R, the environment's window radius (paths are cut where they leave it).
    input_radius : int
        r, the network's window radius.
    """

    def __init__(self, obstacles: np.ndarray, obs_radius: int, input_radius: int) -> None:
        if not 0 < input_radius <= obs_radius:
            raise ValueError(f"input radius {input_radius} must be in 1..{obs_radius}")
        obstacles = np.asarray(obstacles, dtype=bool)
        self.obs_radius = obs_radius
        self.input_radius = input_radius
        height, width = obstacles.shape
        ring = np.pad(obstacles, 1, constant_values=True)
        self._padded_shape = (height + 2 * obs_radius, width + 2 * obs_radius)
        # Channel 0's background: -1 on obstacles and the ring, 0.0 (not -0.0) elsewhere.
        self._obstacles = 0.0 - np.pad(ring, obs_radius - 1, constant_values=False).astype(np.float32)
        self._agents = np.zeros(self._padded_shape, dtype=np.float32)  # 1 where an agent stands, during build

    def build(self, positions: np.ndarray, observers: np.ndarray, paths: GuidePaths) -> np.ndarray:
        """Observations of ``observers``.

        Parameters
        ----------
        positions : np.ndarray
            (N, 2) int (row, col) of every agent on the map.
        observers : np.ndarray
            (k,) indices of the agents to observe for.
        paths : GuidePaths
            Per observer, its guide path cells inside its window (first cell = its own),
            if it has one.

        Returns
        -------
        np.ndarray
            (k, 2, 2r+1, 2r+1) float32.
        """
        big, small = self.obs_radius, self.input_radius
        positions = np.asarray(positions, dtype=np.int64)
        observers = np.asarray(observers, dtype=np.int64)
        side = 2 * small + 1
        observations = np.empty((len(observers), 2, side, side), dtype=np.float32)
        self._agents[positions[:, 0] + big, positions[:, 1] + big] = 1.0
        _fill(self._obstacles, self._agents, positions, observers, paths.cells, paths.slots, big, small, observations)
        self._agents[positions[:, 0] + big, positions[:, 1] + big] = 0.0
        return observations


@numba.njit(cache=True, nogil=True)
def _fill(obstacles, agents, positions, observers, path_cells, path_slots, big, small, out):
    """Crop each observer's window from the padded layers, then draw its path cells inside it.

    The window of radius r around an agent starts, in padded coordinates, at its map
    coordinates plus (R - r). Path cells outside the crop are simply not drawn, which
    equals drawing the whole window path and cropping afterwards.
    """
    side = 2 * small + 1
    shift = big - small
    for k in range(observers.size):
        row, col = positions[observers[k], 0] + shift, positions[observers[k], 1] + shift
        for i in range(side):
            for j in range(side):
                out[k, 0, i, j] = obstacles[row + i, col + j]
                out[k, 1, i, j] = agents[row + i, col + j]
    for m in range(path_slots.size):
        k = path_slots[m]
        i = path_cells[m, 0] - positions[observers[k], 0] + small
        j = path_cells[m, 1] - positions[observers[k], 1] + small
        if 0 <= i < side and 0 <= j < side:
            out[k, 0, i, j] = 1.0
