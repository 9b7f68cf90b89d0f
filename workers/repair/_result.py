"""Result and error types of the map repair."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class RepairError(Exception):
    """No valid map exists for the bounds, or none was found within the time limit."""


@dataclass(frozen=True)
class RepairResult:
    """A repaired map and what is known about its quality.

    Attributes
    ----------
    obstacles : np.ndarray
        Repaired map, bool (height, width), True = obstacle. Its free cells form one
        4-connected component of at least two cells and its obstacle count is in bounds.
    hamming : int
        Number of cells that differ from the input map.
    lower_bound : int
        Proven lower bound on the Hamming distance of any valid repair.
    optimal : bool
        ``hamming == lower_bound`` (the repair is proven to be a minimum).
    seconds : float
        Wall-clock time of the repair.
    method : str
        ``"unchanged"``, ``"steiner"``, ``"greedy"``, ``"local"`` (the greedy repair
        improved by the local search), ``"dual"`` (the dual ascent's
        zero-reduced-cost tree, grown greedily), ``"lp"`` (the cut LP's rounded
        solution or its integral completion, grown greedily), ``"branch"`` (branch and
        cut on the LP) or ``"cpsat"``: what produced the map.
    message : str
        Human-readable detail (solver status, region count, gap).
    wall_capped : bool
        A stage was stopped by the wall-clock safety cap rather than by its work budget
        (a badly overloaded machine): only then can the result depend on the machine.
    """

    obstacles: np.ndarray
    hamming: int
    lower_bound: int
    optimal: bool
    seconds: float
    method: str
    message: str
    wall_capped: bool = False

    @property
    def gap(self) -> int:
        """``hamming - lower_bound``: 0 when proved optimal, else how far it may be off."""
        return self.hamming - self.lower_bound
