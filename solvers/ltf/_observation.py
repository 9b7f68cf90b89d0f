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

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view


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
        self._obstacles = np.pad(ring, obs_radius - 1, constant_values=False).astype(np.float32)

    def build(
        self, positions: np.ndarray, observers: np.ndarray, paths: list[np.ndarray | None]
    ) -> np.ndarray:
        """Observations of ``observers``.

        Parameters
        ----------
        positions : np.ndarray
            (N, 2) int (row, col) of every agent on the map.
        observers : np.ndarray
            (k,) indices of the agents to observe for.
        paths : list
            Per observer, its guide path cells inside its window (first cell = its own),
            or None when it has no path.

        Returns
        -------
        np.ndarray
            (k, 2, 2r+1, 2r+1) float32.
        """
        big, small = self.obs_radius, self.input_radius
        positions = np.asarray(positions, dtype=np.int64)
        observers = np.asarray(observers, dtype=np.int64)
        side = 2 * big + 1
        agents = np.zeros(self._padded_shape, dtype=np.float32)
        agents[positions[:, 0] + big, positions[:, 1] + big] = 1.0
        # Window top-left in padded coordinates equals the agent's map coordinates.
        rows, cols = positions[observers, 0], positions[observers, 1]
        obstacle_windows = 0.0 - sliding_window_view(self._obstacles, (side, side))[rows, cols]
        agent_windows = sliding_window_view(agents, (side, side))[rows, cols]
        for slot, path in enumerate(paths):
            if path is not None and len(path):
                obstacle_windows[slot, path[:, 0] - rows[slot] + big, path[:, 1] - cols[slot] + big] = 1.0
        crop = slice(big - small, big + small + 1)
        observations = np.stack([obstacle_windows[:, crop, crop], agent_windows[:, crop, crop]], axis=1)
        return np.ascontiguousarray(observations, dtype=np.float32)
