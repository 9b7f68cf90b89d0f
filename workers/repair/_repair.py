"""repair_map: greedy and local search, dual-ascent bound, exact subset DP or (cut LP, completion, branch and cut, CP-SAT), final check."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from workers.repair._branch import branch_and_cut
from workers.repair._budget import (
    CPSAT_BUILD_SECONDS_PER_EDGE,
    CPSAT_MIN_SEARCH,
    DUAL_SECONDS_PER_SCAN,
    LOCAL_SECONDS_PER_SCAN,
    LP_BUILD_SECONDS_PER_EDGE,
    LP_MIN_SEARCH,
    WallCap,
    WorkBudget,
)
from workers.repair._cpsat import solve_cpsat
from workers.repair._dual import dual_bound
from workers.repair._greedy import GREEDY_ROOTS, greedy_choice, grow_from
from workers.repair._local import improve_choice
from workers.repair._lp import CutLp, rounded_choice
from workers.repair._mip import complete_integral, completion_fits
from workers.repair._problem import (
    Candidates,
    Choice,
    ContractedGraph,
    CountBounds,
    candidates,
    cost_of,
    count_bounds,
    invalid_reason,
    realize,
    restricted,
)
from workers.repair._result import RepairError, RepairResult
from workers.repair._steiner import SteinerTimeout, solve_steiner, steiner_work

#: DP element-operation cap (about 1.5 s on one core); larger problems go to CP-SAT.
DEFAULT_STEINER_WORK = 1.5e9
#: Share of the budget the dual ascent may use first: milliseconds on most maps, where
#: it often proves the greedy repair optimal; unrooted many-region maps (split by the
#: largest kept region) can take seconds and stop at this share with a weaker bound.
_DUAL_SHARE = 0.2
#: The candidate graph is restricted to what the ascent's reduced costs leave only when
#: that drops at least this share of it: a graph little smaller is as hard, but sends
#: the cut LP down another path whose rounding is as often worse as better (measured on
#: the bench_repair families: with every restriction, the non-trivial nca32-s0.5 repairs
#: summed 1862 against 1823, map #92 159 against 131, nothing more proved; from a
#: quarter on, nca64-s0.5 map #48 is still proved by it).
_RESTRICT_SHARE = 0.25
#: Shares of the budget: the exact DP may use half of it; when it cannot, a DP over
#: the largest regions (a relaxation, for a bound and a start) gets 0.3 of that.
_EXACT_SHARE = 0.5
_RELAXED_SHARE = 0.3
#: The cut LP gets this share of what the DP leaves (branch and cut and CP-SAT the
#: rest, plus what the LP does not use), and at most this many separation rounds. Most
#: of it: its bound and its rounded solutions beat what CP-SAT reaches in the same time
#: on the non-trivial nca32-s0.5 and noise32 maps (measured), and what a converged LP
#: leaves goes to branch and cut on it.
_LP_SHARE = 0.9
_LP_ROUNDS = 200
#: The LP's node values are rounded at each of these (a fractional optimum rounds
#: better at one or another; each rounding and growth costs about a greedy run).
_ROUNDING_THRESHOLDS = (0.5, 0.25, 0.75)
#: Branch and cut on a converged LP gets this share of what is left (CP-SAT the rest,
#: plus what the search does not use): it closes most gaps of a converged LP in a few
#: dozen nodes, where CP-SAT rarely raises the LP's bound. Not all of it: a search that
#: uses its whole share runs 10-25 % past its nominal time (measured: with 0.9, p99 of
#: nca32-s0.5 1.05 s and of noise32 1.16 s on a 1 s budget).
_BRANCH_SHARE = 0.7
#: The local search after the greedy repair and after each later set of growths may use
#: at most this share of the budget (measured: 0.5-2.5 % each on 32x32 maps of hundreds
#: of one-cell regions, where it lowers J by up to 15 %).
_LOCAL_SHARE = 0.05


def repair_map(obstacles: np.ndarray, bounds: tuple[int, int], time_limit: float = 1.0,
               seed: int = 0, num_workers: int = 1,
               max_steiner_work: float = DEFAULT_STEINER_WORK,
               deterministic: bool = True) -> RepairResult:
    """Fewest cell flips making all free cells one 4-connected component with bounded count.

    Parameters
    ----------
    obstacles : np.ndarray
        Input map, bool (height, width), True = obstacle.
    bounds : tuple[int, int]
        Inclusive bounds ``(lb, ub)`` on the obstacle count. A valid map also keeps at
        least two free cells.
    time_limit : float
        The repair's budget in nominal seconds of one core: it sets the work limits of
        the stages (dual-ascent arc scans, DP element operations, the cut LP's simplex
        iterations and max-flow arc scans, CP-SAT deterministic time; ``_budget``), less
        an estimate of the greedy growths' work from the map's size and region count, so
        the result depends only on the input, the parameters and the seed. A wall-clock
        cap of ``5 * time_limit + 1`` seconds stops a stage on an overloaded machine
        (the result says so: ``wall_capped``). A repair not proved optimal within the
        budget is the best found; its ``gap`` says by how much it may exceed the optimum.
    seed : int
        CP-SAT random seed.
    num_workers : int
        CP-SAT search workers (1 by default: evaluations already run in parallel, and
        more than one is not reproducible).
    max_steiner_work : float
        Above this estimated work the exact subset DP is skipped for CP-SAT.
    deterministic : bool
        True: CP-SAT stops at its deterministic work limit. False: CP-SAT searches until
        the wall clock reaches ``time_limit`` (more search on an idle machine, results
        that depend on the machine).

    Returns
    -------
    RepairResult
        A valid map, its Hamming distance to the input, a proven lower bound, the method.

    Raises
    ------
    RepairError
        If the bounds admit no valid map, or (defensively) if a produced map fails the
        final validity check.
    """
    cap = WallCap(time_limit)
    budget = WorkBudget(float(time_limit))
    obst = np.asarray(obstacles).astype(bool)
    if obst.ndim != 2 or obst.size == 0:
        raise RepairError(f"expected a non-empty 2-D map, got shape {obst.shape}")
    bounds = (int(bounds[0]), int(bounds[1]))
    limits = count_bounds(obst.size, bounds)
    if invalid_reason(obst, bounds) is None:
        return RepairResult(obst.copy(), 0, 0, True, cap.elapsed(),
                            "unchanged", "input map already valid")
    graph = ContractedGraph(obst)
    lower = max(1, limits.free_lo - graph.total_free, graph.total_free - limits.free_hi)
    greedy = greedy_choice(graph, limits)
    per_growth = WorkBudget.greedy_seconds(graph.n_regions, obst.size)
    grown = GREEDY_ROOTS * per_growth  # nominal seconds of the greedy repair and later growths
    upper = cost_of(graph, limits, greedy)
    best = realize(graph, limits, greedy)
    best_ham = _hamming(best, obst)
    method = "greedy"
    detail = f"{graph.n_regions} regions; greedy {best_ham}"
    capped = False
    incumbent = greedy
    local_scans = budget.local_scans(_LOCAL_SHARE)
    if best_ham > lower:
        improved, improved_cost, scans = improve_choice(graph, limits, greedy, local_scans)
        grown += LOCAL_SECONDS_PER_SCAN * scans
        if improved_cost < upper:
            detail += f"; local search {improved_cost}"
            incumbent, upper, method = improved, improved_cost, "local"
        cands = candidates(graph, upper)
        detail += f"; {cands.nodes.size - cands.n_regions} candidate cells"
        dual = dual_bound(cands, limits, graph.total_free, upper,
                          budget.dual_scans(_DUAL_SHARE, grown))
        dual_spent = dual.scans * DUAL_SECONDS_PER_SCAN
        lower = max(lower, dual.bound)
        detail += f"; dual ascent {dual.bound}" + ("" if dual.complete else " (work limit)")
        if dual.excluded is not None and upper > lower \
                and dual.excluded.sum() >= _RESTRICT_SHARE * cands.nodes.size:
            before = cands.nodes.size
            cands = restricted(cands, dual.excluded)
            detail += f", {before - cands.nodes.size} candidates excluded by reduced costs"
        # Only trees of ascents run to their end: a truncated one reaches few regions,
        # and growing it costs a greedy run (seconds on maps of a thousand regions).
        if dual.starts and upper > lower:
            seeded, seeded_cost, seconds = _best_growth(graph, limits, dual.starts, per_growth, local_scans)
            grown += seconds
            detail += f", seeded greedy {seeded_cost}"
            if seeded_cost < upper:
                incumbent, upper, method = seeded, seeded_cost, "dual"
    if best_ham > lower and upper > lower:
        exact_budget = min(max_steiner_work,
                           budget.steiner_ops(_EXACT_SHARE, dual_spent + grown))
        terminals = _affordable_terminals(cands, exact_budget) if upper < 16000 else 0
        spent = 0.0
        if terminals < cands.n_regions:  # only a relaxation: spend less on it
            terminals = _affordable_terminals(cands, _RELAXED_SHARE * exact_budget)
        if terminals == cands.n_regions:
            try:
                outcome = solve_steiner(cands, limits, graph.total_free, upper,
                                        deadline=cap.deadline)
            except SteinerTimeout as stop:
                detail += f"; {stop} (wall-clock cap {cap.seconds:.1f} s)"
                capped = True
            else:
                lower = max(lower, outcome.cost)
                incumbent, upper, method = outcome.choice, cost_of(graph, limits,
                                                                  outcome.choice), "steiner"
                detail += f"; steiner optimum {outcome.cost}"
        else:
            if terminals >= 2:
                spent = steiner_work(cands, terminals)
                try:
                    relaxed = solve_steiner(cands, limits, graph.total_free, upper,
                                            terminals, cap.deadline)
                except SteinerTimeout as stop:
                    detail += f"; {stop} (wall-clock cap {cap.seconds:.1f} s)"
                    capped = True
                else:
                    lower = max(lower, relaxed.cost)
                    seeded, seeded_cost, seconds = _best_growth(graph, limits, [relaxed.choice], per_growth,
                                                                local_scans)
                    grown += seconds
                    detail += (f"; steiner bound over {terminals} largest regions "
                               f"{relaxed.cost}, seeded greedy {seeded_cost}")
                    if seeded_cost < upper:
                        incumbent, upper, method = seeded, seeded_cost, "steiner"
            lp_spent = 0.0
            lp_build = LP_BUILD_SECONDS_PER_EDGE * cands.edges.shape[0]
            lp_search = _LP_SHARE * budget.left_after(spent, 0, dual_spent + grown) - lp_build
            if upper > lower and not capped and lp_search >= LP_MIN_SEARCH:
                lp = CutLp(cands, limits, graph.total_free)
                out = lp.solve(_LP_ROUNDS, lp_search, upper, cap.deadline)
                lp_spent = lp_build + out.seconds
                lower = max(lower, out.bound)  # never above upper (the final check raises if it were)
                detail += (f"; cut LP {out.value:.2f} ({out.status}, {out.rounds} rounds, "
                           f"{out.iterations} iterations, {out.cuts} cuts)")
                if out.status == "capped":
                    detail += f" (wall-clock cap {cap.seconds:.1f} s)"
                    capped = True
                if out.rounds and out.status != "failed" and upper > lower:
                    starts = [rounded_choice(cands, out.y, t) for t in _ROUNDING_THRESHOLDS]
                    if completion_fits(lp, out.y):
                        completion = complete_integral(lp, out.y, cap.deadline)
                        detail += (f", integral completion over {completion.fractional} values "
                                   f"{completion.status} ({completion.rounds} MIP runs)")
                        capped = capped or completion.status == "capped"
                        if completion.start is not None:
                            starts.append(completion.start)
                    rounded, rounded_cost, seconds = _best_growth(graph, limits, starts, per_growth, local_scans)
                    grown += seconds
                    detail += f", rounded {rounded_cost}"
                    if rounded_cost < upper:
                        incumbent, upper, method = rounded, rounded_cost, "lp"
                room = _BRANCH_SHARE * budget.left_after(spent, 0, dual_spent + lp_spent + grown)
                if out.status in ("optimal", "stalled") and upper > lower and not capped \
                        and room > 0:
                    tree = branch_and_cut(lp, graph, limits, upper, room, per_growth,
                                          cap.deadline)
                    lp_spent += tree.seconds
                    lower = max(lower, tree.bound)
                    detail += (f"; branch and cut {tree.status} ({tree.nodes} nodes) "
                               f"bound {tree.bound}")
                    capped = capped or tree.status == "capped"
                    if tree.choice is not None:
                        incumbent, upper, method = tree.choice, cost_of(
                            graph, limits, tree.choice), "branch"
            left = budget.left_after(spent, cands.edges.shape[0], dual_spent + lp_spent + grown)
            build = CPSAT_BUILD_SECONDS_PER_EDGE * cands.edges.shape[0]
            if upper > lower and (capped or left < CPSAT_MIN_SEARCH + 3 * build):
                detail += f"; cpsat skipped ({left:.2f} s of budget left, model build ~{build:.2f} s)"
            elif upper > lower:
                units = budget.cpsat_units(left) if deterministic else None
                deadline = cap.deadline if deterministic else cap.start + time_limit
                cp = solve_cpsat(cands, limits, graph.total_free, incumbent, deadline, seed,
                                 num_workers, units)
                lower = max(lower, cp.bound)
                detail += f"; cpsat {cp.status} objective {cp.cost} bound {cp.bound}"
                if cp.capped and deterministic:
                    detail += f" (wall-clock cap {cap.seconds:.1f} s)"
                    capped = True
                if cp.choice is not None and cp.cost is not None and cp.cost < upper:
                    incumbent, upper, method = cp.choice, cp.cost, "cpsat"
    if incumbent is not greedy:
        candidate_map = realize(graph, limits, incumbent)
        candidate_ham = _hamming(candidate_map, obst)
        if candidate_ham <= best_ham:
            best, best_ham = candidate_map, candidate_ham
        else:
            method = "greedy"
    reason = invalid_reason(best, bounds)
    if reason is not None:
        raise RepairError(f"repair produced an invalid map ({reason}); {detail}")
    if lower > best_ham:
        raise RepairError(f"inconsistent lower bound {lower} > hamming {best_ham}; {detail}")
    return RepairResult(best, best_ham, int(lower), best_ham == lower, cap.elapsed(),
                        method, detail, capped)


def _best_growth(graph: ContractedGraph, limits: CountBounds, starts: Sequence[Choice], per_growth: float,
                 local_scans: int) -> tuple[Choice, int, float]:
    """The greedy growth of each start with the least J (the first of equal ones) after the local search, its J,
    and the nominal seconds spent (``per_growth`` per growth, the local search by its scans)."""
    grown = [grow_from(graph, limits, start) for start in starts]
    best = int(np.argmin([cost for _, cost in grown]))
    choice, cost, scans = improve_choice(graph, limits, grown[best][0], local_scans)
    return choice, cost, per_growth * len(starts) + LOCAL_SECONDS_PER_SCAN * scans


def _affordable_terminals(cands: Candidates, budget: float) -> int:
    """Most terminals (largest regions first) whose subset DP fits the work budget."""
    terminals = 0
    while terminals < cands.n_regions and steiner_work(cands, terminals + 1) <= budget:
        terminals += 1
    return terminals


def _hamming(a: np.ndarray, b: np.ndarray) -> int:
    return int(np.count_nonzero(a != b))



