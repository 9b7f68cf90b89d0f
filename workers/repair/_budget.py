"""Work budgets of the repair stages (reproducible) and the wall-clock safety cap (not)."""
from __future__ import annotations

import time
from dataclasses import dataclass

#: DP element operations per nominal second (one core, numba kernels; measured
#: 1.2e9-2e9 on 12-16 region blobby maps, rounded down).
STEINER_OPS_PER_SECOND = 1e9
#: CP-SAT deterministic time units per nominal second (1 worker). Measured on the
#: repair models of 32x32 NCA and noise maps (1,000-1,800 candidate edges): 0.05 units
#: took 0.6-1.7 wall seconds and 0.2 units 2-4 s, building and presolve included, on
#: the shared 2-core machine at load 4 (the wall cap guards the rest).
CPSAT_UNITS_PER_SECOND = 0.1
#: CP-SAT model building and hinting (nominal seconds per candidate edge; measured
#: 100-135 us), and the least search worth starting CP-SAT for: with less it rarely
#: improves on the greedy or proves anything on graphs of thousands of edges.
CPSAT_BUILD_SECONDS_PER_EDGE = 1.2e-4
CPSAT_MIN_SEARCH = 0.2
#: The cut LP's cost model (HiGHS, 1 thread), fitted on 190 solves of 16 noise, NCA
#: (32x32 and 64x64) and blobby maps (idle machine, 2026-12-20; per-map totals within
#: 0.3-2.3x of the model, median 1.15): each re-solve after new cuts has a set-up
#: proportional to the LP's non-zeros, and each simplex iteration costs a part growing
#: with the row count and one with the cuts' non-zeros (cut rows in the basis make its
#: factors dense). The separation's max flows cost per residual arc scanned.
LP_SETUP_SECONDS_PER_NONZERO = 4.3e-7
LP_ITERATION_SECONDS_PER_ROW = 3.0e-8
LP_ITERATION_SECONDS_PER_CUT_NONZERO = 1.0e-7
LP_SECONDS_PER_SCAN = 4e-9
#: Dual ascent (``_dual``), per residual arc scanned, arc building included (measured
#: 15-25 ns on the non-trivial nca32-s0.5 maps, idle machine).
DUAL_SECONDS_PER_SCAN = 2.5e-8
#: One greedy growth (``_greedy``: both orders of moves, then pruning), per region and
#: map cell: its shortest-path searches scale with both (measured 0.02-0.06 us on the
#: bench_repair maps of 20-1,160 regions, median 0.03 us; near the largest, so that a
#: map of a thousand regions leaves the later stages little of its budget). The greedy
#: repair is one growth per root it tries.
GREEDY_SECONDS_PER_REGION_CELL = 6e-8
#: The local search (``_local``), per adjacency entry scanned (measured 5-7 ns on the 42
#: maps of a configs/quick.yaml run the 1 s repair did not prove, AMD EPYC; doubled, as
#: that machine runs the repair about twice as fast as the one the other figures were
#: fitted on).
LOCAL_SECONDS_PER_SCAN = 1.2e-8
#: Model building per candidate edge: 4-7 ms for 900-1,600 edges.
LP_BUILD_SECONDS_PER_EDGE = 5e-6
#: The least LP search worth building the model for (nominal seconds).
LP_MIN_SEARCH = 0.1
#: The wall-clock cap is this multiple of the budget plus ``WALL_CAP_MARGIN`` seconds:
#: generous, so that it fires only on a badly overloaded machine (measured: at load 7
#: on 2 cores a 1 s repair took up to 4.6 s; 5 x 1 + 1 = 6 s stays under a 10 s stall).
WALL_CAP_FACTOR = 5.0
WALL_CAP_MARGIN = 1.0


@dataclass(frozen=True)
class WorkBudget:
    """How much work each stage may do, from the repair's nominal seconds alone.

    Every stage decision reads this, never the clock, so a repair's result depends only
    on its input, parameters and seed.
    """

    seconds: float

    def steiner_ops(self, fraction: float, spent: float = 0.0) -> float:
        """DP element operations worth ``fraction`` of the budget, or what ``spent``
        nominal seconds leave of it when less."""
        return STEINER_OPS_PER_SECOND * self._share(fraction, spent)

    def left_after(self, steiner_ops: float, n_edges: int, spent: float = 0.0) -> float:
        """Nominal CP-SAT search seconds left after a DP of ``steiner_ops``, ``spent``
        nominal seconds of the other stages (greedy growths, dual ascent, cut LP) and the build of a
        model over ``n_edges`` candidate edges (negative: nothing left)."""
        return self.seconds - steiner_ops / STEINER_OPS_PER_SECOND - spent \
            - CPSAT_BUILD_SECONDS_PER_EDGE * n_edges

    def dual_scans(self, fraction: float, spent: float = 0.0) -> int:
        """Dual-ascent arc scans worth ``fraction`` of the budget, or what ``spent``
        nominal seconds leave of it when less."""
        return int(self._share(fraction, spent) / DUAL_SECONDS_PER_SCAN)

    def local_scans(self, fraction: float) -> int:
        """Local-search adjacency scans worth ``fraction`` of the budget."""
        return int(fraction * self.seconds / LOCAL_SECONDS_PER_SCAN)

    def _share(self, fraction: float, spent: float) -> float:
        return max(0.0, min(fraction * self.seconds, self.seconds - spent))

    @staticmethod
    def greedy_seconds(n_regions: int, n_cells: int) -> float:
        """Nominal seconds of one greedy growth on a map of ``n_cells`` cells and
        ``n_regions`` free regions."""
        return GREEDY_SECONDS_PER_REGION_CELL * n_regions * n_cells

    @staticmethod
    def cpsat_units(seconds: float) -> float:
        """CP-SAT deterministic time for ``seconds`` nominal seconds of search."""
        return CPSAT_UNITS_PER_SECOND * seconds

    @staticmethod
    def lp_iteration_seconds(rows: int, cut_nonzeros: int) -> float:
        """Nominal seconds of one simplex iteration of the cut LP of ``rows`` rows whose
        cuts hold ``cut_nonzeros`` non-zeros."""
        return LP_ITERATION_SECONDS_PER_ROW * rows \
            + LP_ITERATION_SECONDS_PER_CUT_NONZERO * cut_nonzeros

    @staticmethod
    def lp_solve_seconds(nonzeros: int) -> float:
        """Nominal seconds of setting up one LP re-solve over ``nonzeros`` non-zeros."""
        return LP_SETUP_SECONDS_PER_NONZERO * nonzeros


class WallCap:
    """The safety cap: a wall-clock deadline that only a very slow machine reaches.

    Stages stop at it (the DP between mask chunks, CP-SAT by its time limit); a repair
    whose stage stopped there says so (``RepairResult.wall_capped``), since its result
    then depends on the machine's speed.
    """

    def __init__(self, budget_seconds: float) -> None:
        self.start = time.perf_counter()
        self.seconds = WALL_CAP_FACTOR * budget_seconds + WALL_CAP_MARGIN
        self.deadline = self.start + self.seconds

    def elapsed(self) -> float:
        """Wall seconds since the repair started (for the report only)."""
        return time.perf_counter() - self.start

    def left(self) -> float:
        """Wall seconds to the cap (at least 10 ms, for a solver's time limit)."""
        return max(0.01, self.deadline - time.perf_counter())
