"""The paper's tile-pattern reference distributions, shipped as package data."""

import functools
import json
from dataclasses import dataclass
from importlib import resources
from typing import Literal, get_args

import numpy as np

from workers.measures._tiles import PAPER_FLOOR, PATTERN_COUNT, interior_pattern_counts, normalise

TileReferenceName = Literal["maze", "all-mapf"]
TILE_REFERENCE_NAMES: tuple[str, ...] = get_args(TileReferenceName)


@dataclass(frozen=True)
class TileReference:
    """A 512-vector of 3x3 pattern probabilities that the paper's tile KL compares against.

    Attributes
    ----------
    name : str
        ``maze`` (derived here from the 60 MovingAI maze maps by
        ``benchmarks/derive_tile_reference.py``) or ``all-mapf`` (the authors' vector).
    distribution : np.ndarray
        float64 probabilities indexed as :func:`interior_pattern_counts` (no zero entry).
    provenance : str
        Where the numbers come from.
    """

    name: str
    distribution: np.ndarray
    provenance: str

    @staticmethod
    def load(name: str) -> "TileReference":
        """The shipped reference called ``name`` (read once per process)."""
        if name not in TILE_REFERENCE_NAMES:
            raise ValueError(f"unknown tile reference {name!r}; known: {', '.join(TILE_REFERENCE_NAMES)}")
        return _load(name)

    def to_json(self) -> str:
        """The form the package data is stored in (``distribution`` as 512 floats)."""
        payload = {"name": self.name, "size": PATTERN_COUNT, "provenance": self.provenance,
                   "distribution": [float(v) for v in self.distribution]}
        return json.dumps(payload, indent=1) + "\n"


@functools.lru_cache(maxsize=len(TILE_REFERENCE_NAMES))
def _load(name: str) -> TileReference:
    text = resources.files("workers.measures").joinpath("data", f"tile-reference-{name}.json").read_text()
    payload = json.loads(text)
    distribution = np.asarray(payload["distribution"], dtype=np.float64)
    if distribution.shape != (PATTERN_COUNT,) or not np.all(distribution > 0):
        raise ValueError(f"tile reference {name!r}: expected {PATTERN_COUNT} positive numbers")
    return TileReference(name, distribution, payload["provenance"])


def maze_reference_distribution(maps: list[np.ndarray]) -> np.ndarray:
    """The authors' recipe for a reference from a set of maps.

    Per map its interior pattern frequencies (counts / sum); summed over the maps,
    renormalised, + 1e-12 (not renormalised again). On the 60 MovingAI maze maps this
    gives the authors' vector to 1e-15 relative error in every entry. Adding the floor
    to each map's frequencies as well (as the notes describe it) is also 4e-10 in total
    variation from theirs, but doubles the 397 entries of unseen patterns (2e-12), which
    moves the KL of maps having such patterns by up to 0.007 and some released maps
    into the next cell.
    """
    if not maps:
        raise ValueError("a tile reference needs at least one map")
    total = np.zeros(PATTERN_COUNT)
    for obstacles in maps:
        total += normalise(interior_pattern_counts(obstacles))
    return total / total.sum() + PAPER_FLOOR
