"""repair_map: greedy incumbent, then exact subset DP or CP-SAT, then a validity check."""
from __future__ import annotations

import time

import numpy as np

from workers.repair._cpsat import solve_cpsat
from workers.repair._greedy import greedy_choice, grow_from
from workers.repair._problem import Candidates, ContractedGraph, candidates, cost_of, count_bounds, invalid_reason, realize
from workers.repair._result import RepairError, RepairResult
from workers.repair._steiner import SteinerTimeout, solve_steiner, steiner_work

#: DP element-operation budget (about 1.5 s on one core); larger problems go to CP-SAT.
DEFAULT_STEINER_WORK = 1.5e9
#: Deterministic CP-SAT budget per remaining wall second. Measured: one deterministic
#: unit took about 4 wall seconds on the shared 2-core machine under load 8.
_DETERMINISTIC_FRACTION = 0.2
#: CP-SAT model building and hinting cost (measured 100-135 us per candidate edge) and
#: the least search time worth starting it for. Measured: with 1 worker and 0.3 s of
#: search it finds no solution at all on candidate graphs of 1,500-8,000 edges, so it
#: only runs when the time left is at least this minimum plus four times the build.
_CPSAT_BUILD_SECONDS_PER_EDGE = 1.2e-4
_CPSAT_MIN_SEARCH = 0.2
#: DP throughput (element operations per second, one core) for the time check: measured
#: 1.2e9-2e9 on 12-16 region blobby maps (numba kernels), rounded down for load.
_STEINER_RATE = 1e9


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
        Wall-clock seconds for the whole repair (the CP-SAT stage gets what is left).
        A repair not proved optimal within it is the best found; its ``gap`` says by
        how much it may exceed the optimum.
    seed : int
        CP-SAT random seed.
    num_workers : int
        CP-SAT search workers (1 by default: evaluations already run in parallel).
    max_steiner_work : float
        Above this estimated work the exact subset DP is skipped for CP-SAT.
    deterministic : bool
        Also stop CP-SAT at a reproducible work limit (``_DETERMINISTIC_FRACTION`` of
        the remaining seconds, in CP-SAT's deterministic time units), so that results
        repeat for the same input and seed unless the machine is so loaded that the
        wall-clock limit comes first. False: wall-clock limit only (more search).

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
    start = time.perf_counter()
    obst = np.asarray(obstacles).astype(bool)
    if obst.ndim != 2 or obst.size == 0:
        raise RepairError(f"expected a non-empty 2-D map, got shape {obst.shape}")
    bounds = (int(bounds[0]), int(bounds[1]))
    limits = count_bounds(obst.size, bounds)
    if invalid_reason(obst, bounds) is None:
        return RepairResult(obst.copy(), 0, 0, True, time.perf_counter() - start,
                            "unchanged", "input map already valid")
    graph = ContractedGraph(obst)
    lower = max(1, limits.free_lo - graph.total_free, graph.total_free - limits.free_hi)
    greedy = greedy_choice(graph, limits)
    upper = cost_of(graph, limits, greedy)
    best = realize(graph, limits, greedy)
    best_ham = _hamming(best, obst)
    method = "greedy"
    detail = f"{graph.n_regions} regions; greedy {best_ham}"
    if best_ham > lower:
        cands = candidates(graph, upper)
        detail += f"; {cands.nodes.size - cands.n_regions} candidate cells"
        remaining = time_limit - (time.perf_counter() - start)
        exact_budget = min(max_steiner_work, _STEINER_RATE * 0.5 * remaining)
        terminals = _affordable_terminals(cands, exact_budget) if upper < 16000 else 0
        if terminals < graph.n_regions:  # only a relaxation: spend less on it
            terminals = _affordable_terminals(cands, 0.3 * exact_budget)
        incumbent = greedy
        deadline = start + time_limit
        if terminals == graph.n_regions:
            try:
                outcome = solve_steiner(cands, limits, graph.total_free, upper,
                                        deadline=deadline)
            except SteinerTimeout as stop:
                detail += f"; {stop}"
            else:
                lower = max(lower, outcome.cost)
                incumbent, upper, method = outcome.choice, cost_of(graph, limits,
                                                                  outcome.choice), "steiner"
                detail += f"; steiner optimum {outcome.cost}"
        else:
            if terminals >= 2:
                try:
                    relaxed = solve_steiner(cands, limits, graph.total_free, upper,
                                            terminals, deadline)
                except SteinerTimeout as stop:
                    detail += f"; {stop}"
                else:
                    lower = max(lower, relaxed.cost)
                    seeded = grow_from(graph, limits, relaxed.choice)
                    seeded_cost = cost_of(graph, limits, seeded)
                    detail += (f"; steiner bound over {terminals} largest regions "
                               f"{relaxed.cost}, seeded greedy {seeded_cost}")
                    if seeded_cost < upper:
                        incumbent, upper, method = seeded, seeded_cost, "steiner"
            remaining = time_limit - (time.perf_counter() - start)
            build = _CPSAT_BUILD_SECONDS_PER_EDGE * cands.edges.shape[0]
            if upper > lower and remaining < _CPSAT_MIN_SEARCH + 4 * build:
                detail += f"; cpsat skipped ({remaining:.2f} s left, model build ~{build:.2f} s)"
            elif upper > lower:
                cp = solve_cpsat(cands, limits, graph.total_free, incumbent,
                                 start + time_limit, seed, num_workers,
                                 _DETERMINISTIC_FRACTION * remaining if deterministic else None)
                lower = max(lower, cp.bound)
                detail += f"; cpsat {cp.status} objective {cp.cost} bound {cp.bound}"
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
    return RepairResult(best, best_ham, int(lower), best_ham == lower,
                        time.perf_counter() - start, method, detail)


def _affordable_terminals(cands: Candidates, budget: float) -> int:
    """Most terminals (largest regions first) whose subset DP fits the work budget."""
    terminals = 0
    while terminals < cands.n_regions and steiner_work(cands, terminals + 1) <= budget:
        terminals += 1
    return terminals


def _hamming(a: np.ndarray, b: np.ndarray) -> int:
    return int(np.count_nonzero(a != b))



