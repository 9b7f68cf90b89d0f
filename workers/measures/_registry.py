"""The named map measures and the measure set the coordinator evaluates per map."""

from types import MappingProxyType
from typing import Callable

import numpy as np

from workers.measures._graphs import betweenness_std, lambda2, penultimate_count_std
from workers.measures._reference import MazeReference
from workers.measures._tile_reference import TileReference
from workers.measures._tiles import (
    interior_pattern_counts,
    kl_divergence,
    normalise,
    paper_kl_divergence,
    pattern_entropy,
    tile_pattern_counts,
)
from workers.measures._wl import wl_label_counts


class Measure:
    """A named function ``obstacles -> float``."""

    name: str = ""
    needs_reference: bool = False  # a MazeReference (padded tile KL, WL KL)
    needs_tile_reference: bool = False  # a TileReference (the paper's tile KL)

    def __call__(self, obstacles: np.ndarray) -> float:
        raise NotImplementedError


class ObstacleCount(Measure):
    """Number of obstacle cells."""

    name = "obstacles"

    def __call__(self, obstacles: np.ndarray) -> float:
        return float(np.count_nonzero(obstacles))


class TileEntropy(Measure):
    """The paper's entropy: Shannon entropy of the map's interior 3x3 pattern counts, base 512."""

    name = "tile_entropy"

    def __call__(self, obstacles: np.ndarray) -> float:
        return pattern_entropy(interior_pattern_counts(obstacles))


class TileKL(Measure):
    """The paper's tile KL: KL(map || reference) of interior 3x3 patterns, base 512.

    The reference (``maze`` or ``all-mapf``) is chosen per experiment.
    """

    name = "tile_kl"
    needs_tile_reference = True

    def __init__(self, reference: TileReference) -> None:
        self.reference_name = reference.name
        self._reference = reference.distribution

    def __call__(self, obstacles: np.ndarray) -> float:
        return paper_kl_divergence(interior_pattern_counts(obstacles), self._reference)


class PaddedTileKL(Measure):
    """KL(map || maze reference) of padded 3x3 patterns, both sides smoothed 1e-4, nats.

    Not the paper's measure (that is ``tile_kl``); kept for archives made with it.
    """

    name = "tile_kl_padded"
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


class PenultimateCountStd(Measure):
    """The authors' "std of betweenness": std of path-end predecessor counts (see the function)."""

    name = "penultimate_count_std"

    def __call__(self, obstacles: np.ndarray) -> float:
        return penultimate_count_std(obstacles)


class Lambda2(Measure):
    """Second-smallest eigenvalue of the free-cell graph's normalised Laplacian."""

    name = "lambda2"

    def __call__(self, obstacles: np.ndarray) -> float:
        return lambda2(obstacles)


_MEASURES: MappingProxyType = MappingProxyType(
    {
        m.name: m
        for m in (ObstacleCount, TileKL, TileEntropy, PaddedTileKL, BetweennessStd, PenultimateCountStd, Lambda2, WLKL)
    }
)
MEASURE_NAMES: tuple[str, ...] = tuple(_MEASURES)


def make_measure(
    name: str, reference: MazeReference | None = None, tile_reference: TileReference | None = None
) -> Measure:
    """Build the measure called ``name``.

    ``tile_kl`` compares against ``tile_reference`` (default: the shipped ``maze``);
    ``tile_kl_padded`` and ``wl_kl`` against ``reference`` (default: generated mazes).
    """
    try:
        kind: Callable[..., Measure] = _MEASURES[name]
    except KeyError:
        raise ValueError(f"unknown measure {name!r}; known: {', '.join(MEASURE_NAMES)}") from None
    if kind.needs_tile_reference:
        return kind(tile_reference if tile_reference is not None else TileReference.load("maze"))
    if kind.needs_reference:
        return kind(reference if reference is not None else MazeReference.generated())
    return kind()


class MeasureSet:
    """The measures of an archive, in order: ``compute(obstacles) -> np.ndarray``.

    Parameters
    ----------
    names : list[str]
        Measure names (see ``MEASURE_NAMES``).
    reference : MazeReference, optional
        Maze reference for ``tile_kl_padded`` and ``wl_kl``; built (generated, seed 0)
        only when one of them is asked for and none is given. The set pickles with its
        references, so workers need not rebuild them.
    tile_reference : TileReference, optional
        The paper's reference for ``tile_kl`` (default: the shipped ``maze``).
    """

    def __init__(
        self, names: list[str], reference: MazeReference | None = None, tile_reference: TileReference | None = None
    ) -> None:
        self.names = tuple(names)
        if any(_MEASURES.get(n) is not None and _MEASURES[n].needs_reference for n in self.names):
            reference = reference if reference is not None else MazeReference.generated()
        self._measures = tuple(make_measure(n, reference, tile_reference) for n in self.names)

    def compute(self, obstacles: np.ndarray) -> np.ndarray:
        """The measures of one map as a float64 array, in the order of ``names``."""
        obstacles = np.asarray(obstacles, dtype=bool)
        return np.array([m(obstacles) for m in self._measures], dtype=np.float64)

    def __len__(self) -> int:
        return len(self._measures)
