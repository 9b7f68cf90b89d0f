"""The named map measures and the measure set the coordinator evaluates per map."""

from types import MappingProxyType
from typing import Callable

import numpy as np

from workers.measures._graphs import betweenness_std, lambda2
from workers.measures._reference import MazeReference
from workers.measures._tiles import entropy, kl_divergence, normalise, tile_pattern_counts
from workers.measures._wl import wl_label_counts


class Measure:
    """A named function ``obstacles -> float``."""

    name: str = ""
    needs_reference: bool = False

    def __call__(self, obstacles: np.ndarray) -> float:
        raise NotImplementedError


class ObstacleCount(Measure):
    """Number of obstacle cells."""

    name = "obstacles"

    def __call__(self, obstacles: np.ndarray) -> float:
        return float(np.count_nonzero(obstacles))


class TileEntropy(Measure):
    """Shannon entropy (nats) of the map's 3x3 tile-pattern distribution."""

    name = "tile_entropy"

    def __call__(self, obstacles: np.ndarray) -> float:
        return entropy(normalise(tile_pattern_counts(obstacles)))


class TileKL(Measure):
    """KL(map || maze reference) of 3x3 tile-pattern distributions (smoothed, nats)."""

    name = "tile_kl"
    needs_reference = True

    def __init__(self, reference: MazeReference) -> None:
        self._reference = reference.tile_distribution

    def __call__(self, obstacles: np.ndarray) -> float:
        return kl_divergence(normalise(tile_pattern_counts(obstacles)), self._reference)


class WLKL(Measure):
    """KL(map || maze reference) of Weisfeiler-Lehman label histograms (smoothed, nats)."""

    name = "wl_kl"
    needs_reference = True

    def __init__(self, reference: MazeReference) -> None:
        self._reference = reference

    def __call__(self, obstacles: np.ndarray) -> float:
        p, q = self._reference.wl_distributions(*wl_label_counts(obstacles))
        return kl_divergence(p, q)


class BetweennessStd(Measure):
    """Std of exact betweenness centrality (networkx normalisation) over free cells."""

    name = "betweenness_std"

    def __call__(self, obstacles: np.ndarray) -> float:
        return betweenness_std(obstacles)


class Lambda2(Measure):
    """Second-smallest eigenvalue of the free-cell graph's normalised Laplacian."""

    name = "lambda2"

    def __call__(self, obstacles: np.ndarray) -> float:
        return lambda2(obstacles)


_MEASURES: MappingProxyType = MappingProxyType(
    {m.name: m for m in (ObstacleCount, TileKL, TileEntropy, BetweennessStd, Lambda2, WLKL)}
)
MEASURE_NAMES: tuple[str, ...] = tuple(_MEASURES)


def make_measure(name: str, reference: MazeReference | None = None) -> Measure:
    """Build the measure called ``name``; KL measures use ``reference`` (default: generated)."""
    try:
        kind: Callable[..., Measure] = _MEASURES[name]
    except KeyError:
        raise ValueError(f"unknown measure {name!r}; known: {', '.join(MEASURE_NAMES)}") from None
    if getattr(kind, "needs_reference", False):
        return kind(reference if reference is not None else MazeReference.generated())
    return kind()


class MeasureSet:
    """The measures of an archive, in order: ``compute(obstacles) -> np.ndarray``.

    Parameters
    ----------
    names : list[str]
        Measure names (see ``MEASURE_NAMES``).
    reference : MazeReference, optional
        Maze reference for ``tile_kl`` and ``wl_kl``; built (generated, seed 0) only
        when one of them is asked for and none is given. The set pickles with its
        reference, so workers need not rebuild it.
    """

    def __init__(self, names: list[str], reference: MazeReference | None = None) -> None:
        self.names = tuple(names)
        if any(_MEASURES.get(n) is not None and _MEASURES[n].needs_reference for n in self.names):
            reference = reference if reference is not None else MazeReference.generated()
        self._measures = tuple(make_measure(n, reference) for n in self.names)

    def compute(self, obstacles: np.ndarray) -> np.ndarray:
        """The measures of one map as a float64 array, in the order of ``names``."""
        obstacles = np.asarray(obstacles, dtype=bool)
        return np.array([m(obstacles) for m in self._measures], dtype=np.float64)

    def __len__(self) -> int:
        return len(self._measures)
