"""One MAPF instance on a map, and what every way of drawing instances shares: the graph, the generator, the distances."""

from dataclasses import dataclass

import numpy as np

from workers.instances._graph import InstanceGraph, build_instance_graph, octile_bucket, pair_distances


@dataclass(frozen=True)
class Instance:
    """One MAPF instance: agent i goes from ``starts[i]`` to ``goals[i]``.

    Attributes
    ----------
    starts, goals : tuple[tuple[int, int], ...]
        (row, col) cells; starts are pairwise distinct, goals are pairwise distinct.
    distances : tuple[float, ...]
        Octile distance (8-connected, sqrt 2 diagonals, no corner cutting) of each
        start/goal pair: the benchmark's "optimal length" column and the bucket's input.
    grid_distances : tuple[int, ...]
        4-connected shortest-path length of each pair: what the MAPF solvers move on.
    buckets : tuple[int, ...]
        floor(distance / bucket_size) of each pair.
    """

    starts: tuple[tuple[int, int], ...]
    goals: tuple[tuple[int, int], ...]
    distances: tuple[float, ...]
    grid_distances: tuple[int, ...]
    buckets: tuple[int, ...]

    @property
    def num_agents(self) -> int:
        """Number of agents."""
        return len(self.starts)


def instance_graph_and_rng(obstacles: np.ndarray, num_agents: int, count: int,
                           seed: int | np.random.Generator) -> tuple[InstanceGraph, np.random.Generator]:  # fmt: skip
    """The graph instances are drawn on and the generator they are drawn with; ValueError for
    a non-positive agent count, a negative instance count, or fewer cells than agents."""
    if num_agents < 1 or count < 0:
        raise ValueError(f"need num_agents >= 1 and count >= 0, got {num_agents}, {count}")
    graph = build_instance_graph(obstacles)
    if graph.size < num_agents:
        raise ValueError(f"the map's largest free component has {graph.size} cells, fewer than {num_agents} agents")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    return graph, rng


def instance_of(graph: InstanceGraph, starts: np.ndarray, goals: np.ndarray, bucket_size: float = 4) -> Instance:
    """The instance of these start and goal cells (indices into ``graph.cells``), with their distances and buckets."""
    octile, grid = pair_distances(graph, starts, goals)
    cell = graph.cells
    return Instance(
        starts=tuple((int(cell[s, 0]), int(cell[s, 1])) for s in starts),
        goals=tuple((int(cell[g, 0]), int(cell[g, 1])) for g in goals),
        distances=tuple(float(d) for d in octile),
        grid_distances=tuple(int(d) for d in grid),
        buckets=tuple(octile_bucket(d, float(bucket_size)) for d in octile),
    )
