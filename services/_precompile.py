"""Compile the coordinator's numba kernels (pyribs' evolution strategies) into numba's cache, once.

The worker's kernels have their own step (``workers._precompile``); these are the ones
the search loop calls (``services._es_kernels`` says why they need it).
"""

from typing import get_args

import numpy as np

from services._config import ExperimentConfig, SearchSpec
from services._search import MapSearch


def precompile_es_kernels(solution_dim: int = 8, seed: int = 0) -> int:
    """Run two rounds of a small search with each evolution strategy and search algorithm,
    compiling the kernels into the cache; the number of searches run.

    Parameters
    ----------
    solution_dim : int
        Length of the parameter vectors (small: only compilation is wanted).
    seed : int
        Seed of the searches and of their made-up results.
    """
    rng = np.random.default_rng(seed)
    runs = 0
    for es in get_args(SearchSpec.model_fields["es"].annotation):
        for algorithm in get_args(SearchSpec.model_fields["algorithm"].annotation):
            config = ExperimentConfig.model_validate({
                "name": f"kernels-{es}-{algorithm}",
                "seed": seed,
                "search": {"algorithm": algorithm, "es": es, "emitters": 1, "batch_size": 4, "evaluations": 8},
                "algorithms": [{"name": "pibt"}],
                "measures": [{"name": "obstacles", "low": 307.0, "high": 717.0, "bins": 4}],  # the default map's bounds
            })
            search = MapSearch(config, solution_dim)
            for _ in range(2):
                solutions = search.ask_emitter(0)
                count = len(solutions)
                search.tell_emitter(0, rng.random(count), rng.random((count, 1)), np.ones(count, dtype=bool),
                                    np.arange(count))
            runs += 1
    return runs


if __name__ == "__main__":
    print(f"compiled pyribs' evolution-strategy kernels in {precompile_es_kernels()} small searches")
