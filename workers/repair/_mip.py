"""A repair from the cut LP's optimum: its integral node values fixed, HiGHS branches over the rest.

At the cut LP's optimum most node values are integral; rounding the few fractional
ones by a threshold loses what an exact choice among them gains (measured on the
non-trivial nca32-s0.5 maps whose LP converged: the roundings grown greedily reached
32, 39, 50, 37 where this finds 30, 37, 41, 33, three of them proved optimal by the LP's
bound). With the integral values fixed, HiGHS's presolve leaves a MIP of a few dozen
binaries, solved in milliseconds:

- the node values, the surplus and the deficit are integers, the arcs stay continuous
  (the LP's cut rows tie them to the node values);
- the LP holds only some of the exponentially many cuts, so the MIP's optimum can
  leave regions apart from the root: the separation then adds the cuts it violates and
  the MIP runs again;
- the work limit is HiGHS's node count, a run is repeated only after a cheap one, and
  the completion is tried only on MIPs small enough for a cheap root (few fractional
  values, few live arcs: ``completion_fits``); all three are reproducible, and its
  time limit is only the wall-clock cap. It is not charged to the repair's work
  budget: at most 54 ms, median 15-25 ms, on the bench_repair families (1 s budget),
  at most 0.42 s on the maps of a configs/quick.yaml run. The completion is a
  heuristic (the fixing can exclude every optimum), never a bound.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import highspy
import numpy as np

from workers.repair._lp import CutLp, fractional_nodes, rounded_choice
from workers.repair._problem import Choice

#: Most fractional node values for which the completion is tried: above this the MIP
#: is no longer small (measured: 250-500 left free after an LP cut short by its work
#: limit run past 10 s).
MAX_FRACTIONAL = 60
#: Most live arcs (arcs neither of whose ends the fixing sets to 0: the MIP's free arc
#: columns) for which it is tried: HiGHS's first run is its root LP, solved afresh on
#: these columns, and it has no iteration limit. Measured on the 19 completions of the
#: bench_repair families and the 300 maps of configs/quick.yaml (2026-12-23): up to 467
#: live arcs a completion took at most 0.42 s (median 15 ms), the one with 588 took
#: 1.1-1.6 s in that root alone and found nothing; with up to 200 fractional values
#: allowed, most runs above 600 live arcs took 0.3-5.8 s.
MAX_LIVE_ARCS = 500
#: Branch-and-bound nodes per MIP run at most, and MIP runs (each after adding the
#: cuts a disconnected optimum violates).
_MAX_NODES = 200
_MAX_ROUNDS = 5
#: A MIP run is repeated (with the cuts its optimum violates) only when it took at most
#: this many simplex iterations: HiGHS's MIP has no iteration limit, and its root can
#: cost thousands (measured: 0-265 on five bench_repair completions, 11-36 ms; on one
#: search map 6,947 in 1.0 s, then four more runs of 1,353-3,738, 3.1 s in all).
_RERUN_ITERATIONS = 1000


@dataclass(frozen=True)
class Completion:
    """The completion's outcome.

    ``start``: the root's connected part of the last MIP solution (the whole of it when
    ``status`` is "connected"), a start for the greedy growth; None without a solution.
    ``status``: "connected", "disconnected" (still after ``_MAX_ROUNDS`` runs, or after
    a run too costly to repeat: ``_RERUN_ITERATIONS``), "infeasible" (the fixed values
    admit no solution), "nodes" (the node limit), "capped" (the wall-clock cap). ``rounds``: MIP runs; ``fractional``: the node
    values branched over.
    """

    start: Choice | None
    status: str
    rounds: int
    fractional: int


def fractional_count(y: np.ndarray) -> int:
    """How many node values of ``y`` are not integral (what the completion branches over)."""
    return int(np.count_nonzero(fractional_nodes(y)))


def completion_fits(lp: CutLp, y: np.ndarray) -> bool:
    """Whether the completion of ``y`` (``lp``'s optimum) is small enough to run: some
    but at most ``MAX_FRACTIONAL`` fractional node values, at most ``MAX_LIVE_ARCS``
    live arcs."""
    fractional = fractional_nodes(y)
    if not 0 < np.count_nonzero(fractional) <= MAX_FRACTIONAL:
        return False
    dropped = np.r_[~fractional & (np.round(y) == 0), False]  # the artificial root stays
    live = np.count_nonzero(~dropped[lp.tail] & ~dropped[lp.head])
    return live <= MAX_LIVE_ARCS


def complete_integral(lp: CutLp, y: np.ndarray, deadline: float) -> Completion:
    """Fix the node values of ``y`` (``lp``'s optimum) that are integral, branch over
    the rest. ``lp`` is an LP again afterwards (bounds, integrality and basis restored;
    the cuts added here stay, valid everywhere).

    ``deadline``: the wall-clock cap (perf_counter).
    """
    h = lp.highs
    surplus = lp.x0 + lp.tail.size
    integral = np.r_[np.arange(lp.n), surplus, surplus + 1].astype(np.int32)
    basis = h.getBasis()
    fixed = np.flatnonzero(~fractional_nodes(y))
    lp.fix_nodes(fixed, np.round(y[fixed]))
    h.changeColsIntegrality(integral.size, integral,
                            np.full(integral.size, highspy.HighsVarType.kInteger))
    h.setOptionValue("presolve", "on")
    try:
        return _search(lp, fractional_count(y), deadline)
    finally:
        lp.fix_nodes()
        h.changeColsIntegrality(integral.size, integral,
                                np.full(integral.size, highspy.HighsVarType.kContinuous))
        h.setOptionValue("presolve", "off")
        h.setBasis(basis)


def _search(lp: CutLp, fractional: int, deadline: float) -> Completion:
    """The MIP runs, with the connectivity cuts added between them."""
    h = lp.highs
    n = lp.n
    surplus = lp.x0 + lp.tail.size
    h.setOptionValue("mip_max_nodes", _MAX_NODES)
    h.setOptionValue("mip_abs_gap", 1.0 - 1e-3)  # the objective is integral
    start = None
    status = "disconnected"
    for rounds in range(1, _MAX_ROUNDS + 1):
        h.setOptionValue("time_limit",
                         h.getRunTime() + max(0.01, deadline - time.perf_counter()))
        h.run()
        model_status = h.getModelStatus()
        if h.getInfo().primal_solution_status:
            col = np.asarray(h.getSolution().col_value)
            chosen = np.round(col[:n])
            start = rounded_choice(lp.cands, chosen)
        if model_status != highspy.HighsModelStatus.kOptimal:
            status = {highspy.HighsModelStatus.kInfeasible: "infeasible",
                      highspy.HighsModelStatus.kTimeLimit: "capped"}.get(model_status,
                                                                          "nodes")
            break
        # Opened cells cut off from the root only fill the deficit (J is the same
        # without them: the growth opens cells next to the root's part instead).
        if len(start.kept) == int(chosen[:lp.cands.n_regions].sum()):
            return Completion(start, "connected", rounds, fractional)
        if h.getInfo().simplex_iteration_count > _RERUN_ITERATIONS:
            break
        added, _ = lp.separate_and_add(col[lp.x0:surplus], chosen, 1 << 60)
        if not added:  # a disconnected choice always violates a cut; do not loop
            break
    return Completion(start, status, rounds, fractional)
