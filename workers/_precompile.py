"""Compile the worker's numba kernels ahead of the first experiment, into numba's on-disk cache.

numba compiles a kernel at its first call and, with ``cache=True``, keeps the machine
code beside the source for later processes. Without this step, every worker of a
fresh install compiles them during its first maps: tens of CPU seconds that count in
those maps' stage times (a first repair took 18 s where its budget is 1 s). `make
install` runs it once; a worker whose cache is warm only loads the code.
"""

import numpy as np
from scipy import ndimage

from workers.instances import INSTANCE_METHODS, generate_instances
from workers.measures import MEASURE_NAMES, make_measure
from workers.repair import repair_map


def _maps(side: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Maps that take the repair through each of its paths, and instances and measures through theirs."""
    noise = rng.random((side, side)) < 0.45  # many one-cell regions
    blobby = ndimage.gaussian_filter(rng.random((side, side)), 2.0)
    blobs = blobby > np.quantile(blobby, 0.5)  # a few large regions
    return [noise, blobs, np.zeros((side, side), dtype=bool), np.ones((side, side), dtype=bool)]


def precompile_kernels(side: int = 16, seed: int = 0) -> int:
    """Run repair, instance generation and every measure once on small maps; the number of maps run.

    Parameters
    ----------
    side : int
        Side of the square maps used (small: only compilation is wanted).
    seed : int
        Seed of the random maps.
    """
    rng = np.random.default_rng(seed)
    bounds = (int(0.3 * side * side), int(0.7 * side * side))
    measures = [make_measure(name) for name in MEASURE_NAMES]
    maps = _maps(side, rng)
    for obstacles in maps:
        repaired = repair_map(obstacles, bounds, time_limit=1.0, seed=seed).obstacles
        for method in INSTANCE_METHODS:
            generate_instances(method, repaired, 8, 1, seed)
        for measure in measures:
            measure(repaired)
    # Dozens of regions on a larger map: more than the exact DP affords, so the cut LP's
    # separation kernel runs too (the small maps above are solved before it).
    many_regions = rng.random((2 * side, 2 * side)) < 0.45
    cells = many_regions.size
    repair_map(many_regions, (int(0.3 * cells), int(0.7 * cells)), time_limit=1.0, seed=seed)
    return len(maps) + 1


if __name__ == "__main__":
    print(f"compiled the worker's kernels on {precompile_kernels()} maps")
