"""Map measures (archive dimensions): obstacle count, the paper's tile-pattern KL and
entropy, betweenness std (exact, and the authors' path-end count), lambda_2,
Weisfeiler-Lehman KL, and the references they compare against."""

from workers.measures._graphs import (
    betweenness_centrality,
    lambda2,
    normalized_laplacian,
    penultimate_count_std,
)
from workers.measures._mazes import generate_maze
from workers.measures._reference import MAZE_WIDTHS, MazeReference
from workers.measures._registry import MEASURE_NAMES, Measure, MeasureSet, make_measure
from workers.measures._tile_reference import (
    TILE_REFERENCE_NAMES,
    TileReference,
    TileReferenceName,
    maze_reference_distribution,
)
from workers.measures._tiles import (
    PAPER_FLOOR,
    SMOOTHING,
    entropy,
    interior_pattern_counts,
    kl_divergence,
    normalise,
    paper_kl_divergence,
    pattern_entropy,
    smooth,
    tile_pattern_counts,
)
from workers.measures._wl import WL_ITERATIONS, wl_label_counts

__all__ = [
    "MAZE_WIDTHS",
    "MEASURE_NAMES",
    "PAPER_FLOOR",
    "SMOOTHING",
    "TILE_REFERENCE_NAMES",
    "WL_ITERATIONS",
    "MazeReference",
    "Measure",
    "MeasureSet",
    "TileReference",
    "TileReferenceName",
    "betweenness_centrality",
    "entropy",
    "generate_maze",
    "interior_pattern_counts",
    "kl_divergence",
    "lambda2",
    "make_measure",
    "maze_reference_distribution",
    "normalise",
    "normalized_laplacian",
    "paper_kl_divergence",
    "pattern_entropy",
    "penultimate_count_std",
    "smooth",
    "tile_pattern_counts",
    "wl_label_counts",
]
