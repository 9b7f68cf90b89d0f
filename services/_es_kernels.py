"""numba's disk cache for pyribs' evolution-strategy kernels, which pyribs compiles without it.

pyribs 0.12 decorates the numeric helpers of its CMA-ES, sep-CMA-ES and LM-MA-ES with
``numba.jit`` but not ``cache=True``, so every new coordinator process compiled them at
its first ask and tell, on the thread that sends maps out and stores results (measured:
the first two asks and tells of sep-CMA-ES at 1,730 dimensions 4.4-4.7 s, 0.24 s from
the cache; the first ask's share held back every experiment's first maps by about 2 s).
With the cache on, a later process loads the machine code in milliseconds; `make
install` compiles it once (``services._precompile``), as it does the worker's kernels.
"""

from numba.core.dispatcher import Dispatcher
from ribs.emitters.opt import CMAEvolutionStrategy, LMMAEvolutionStrategy, SeparableCMAEvolutionStrategy

_STRATEGIES = (CMAEvolutionStrategy, SeparableCMAEvolutionStrategy, LMMAEvolutionStrategy)


def es_kernels() -> list[Dispatcher]:
    """The numba-compiled helpers of the evolution strategies a config can name."""
    kernels = []
    for strategy in _STRATEGIES:
        for member in vars(strategy).values():
            function = member.__func__ if isinstance(member, staticmethod) else member
            if isinstance(function, Dispatcher):
                kernels.append(function)
    return kernels


def cache_es_kernels() -> None:
    """Turn numba's disk cache on for every kernel without it (before its first call: the
    cache covers what is compiled from then on)."""
    for kernel in es_kernels():
        if kernel.stats.cache_path is None:
            kernel.enable_caching()
