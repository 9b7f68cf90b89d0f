"""Map measures (archive dimensions): obstacle count, tile-pattern KL and entropy,
betweenness std, lambda_2, Weisfeiler-Lehman KL, and the maze reference they use."""

from workers.measures._graphs import betweenness_centrality, lambda2, normalized_laplacian
from workers.measures._mazes import generate_maze
from workers.measures._reference import MAZE_WIDTHS, MazeReference
from workers.measures._registry import MEASURE_NAMES, Measure, MeasureSet, make_measure
from workers.measures._tiles import (
    SMOOTHING,
    entropy,
    kl_divergence,
    normalise,
    smooth,
    tile_pattern_counts,
)
from workers.measures._wl import WL_ITERATIONS, wl_label_counts

__all__ = [
    "MAZE_WIDTHS",
    "MEASURE_NAMES",
    "SMOOTHING",
    "WL_ITERATIONS",
    "MazeReference",
    "Measure",
    "MeasureSet",
    "betweenness_centrality",
    "entropy",
    "generate_maze",
    "kl_divergence",
    "lambda2",
    "make_measure",
    "normalise",
    "normalized_laplacian",
    "smooth",
    "tile_pattern_counts",
    "wl_label_counts",
]
