"""Branch and cut on the cut LP: depth first over the node values, cuts separated at every node.

Where the cut LP has converged below the best repair, what is missing is branching
(measured: nca32-s0.5 map #7, LP 29.0, best repair 30, 60 s of CP-SAT reach 31 and bound
24; this proves 29 in 13 nodes, 0.2 s; map #77, LP 25.0, proves 26 in 3 nodes). Each
node fixes node values (kept or dropped regions and cells) by column bounds and re-solves
the LP from the previous basis (dual simplex, a few dozen iterations), separating cuts
until none is violated (the cuts are valid everywhere and stay). A node is pruned once
ceil(LP value) reaches the best repair (J is an integer); otherwise its LP optimum is
rounded and grown greedily (a repair, perhaps a better one) and the most fractional
region is branched on (a cell when no region is fractional), the "kept" child first.

The work limit is the LP's own (simplex iterations, arc scans; ``CutLp.solve``) plus the
greedy growths' estimate, so where it stops is reproducible; the wall-clock cap stops it
otherwise. Stopped early, the bound is the least bound of the open nodes; it never
exceeds the J of choosing nothing, a repair outside the LP.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workers.repair._greedy import grow_from
from workers.repair._lp import CutLp, fractional_nodes, rounded_choice
from workers.repair._problem import Choice, ContractedGraph, CountBounds

#: Separation rounds per node at most (a node's LP converges in a few).
_NODE_ROUNDS = 50


@dataclass(frozen=True)
class Branching:
    """The search's outcome: ``bound`` (a lower bound on J, at most ``upper``), ``choice``
    (a repair better than ``upper``, or None), ``status`` ("done": the tree is closed,
    ``bound`` is the optimum; "work", "capped": stopped with nodes open), the nodes
    solved and the nominal seconds spent."""

    bound: int
    choice: Choice | None
    status: str
    nodes: int
    seconds: float


def branch_and_cut(lp: CutLp, graph: ContractedGraph, limits: CountBounds, upper: int,
                   seconds: float, growth_seconds: float, deadline: float) -> Branching:
    """Search for a repair of J below ``upper`` on ``lp`` (solved to convergence).

    ``seconds``: the work limit in nominal seconds; ``growth_seconds``: the estimate
    charged per greedy growth; ``deadline``: the wall-clock cap (perf_counter). The LP's
    node bounds are restored at the end (its cuts stay: they are valid everywhere).
    """
    k = lp.cands.n_regions
    best, best_choice = upper, None
    # Depth first: (fixed node values, the parent's bound) on a stack.
    stack: list[tuple[dict[int, float], int]] = [({}, 0)]
    spent = 0.0
    nodes = 0
    status = "done"
    try:
        while stack:
            fixing, parent_bound = stack[-1]
            if parent_bound >= best:
                stack.pop()
                continue
            if spent >= seconds:
                status = "work"
                break
            lp.fix_nodes(np.fromiter(fixing, np.int64, len(fixing)),
                         np.fromiter(fixing.values(), np.float64, len(fixing)))
            out = lp.solve(_NODE_ROUNDS, seconds - spent, best, deadline)
            spent += out.seconds
            if out.status in ("work", "rounds", "capped", "failed"):
                status = "capped" if out.status == "capped" else "work"
                break  # the node stays open
            stack.pop()
            nodes += 1
            if out.status in ("infeasible", "proved"):
                continue
            grown, cost = grow_from(graph, limits, rounded_choice(lp.cands, out.y))
            spent += growth_seconds
            if cost < best:
                best, best_choice = cost, grown
            if out.bound >= best:
                continue
            v = _branching_node(out.y, k)
            if v is not None:
                stack.append(({**fixing, v: 0.0}, out.bound))
                stack.append(({**fixing, v: 1.0}, out.bound))
    finally:
        lp.fix_nodes()
    open_bounds = [b for _, b in stack if b < best]
    if not open_bounds:
        status = "done"
    # The empty choice is outside the LP (and so outside the tree).
    bound = min([best, lp.empty_cost] + open_bounds)
    return Branching(bound, best_choice, status, nodes, spent)


def _branching_node(y: np.ndarray, n_regions: int) -> int | None:
    """The most fractional region, else the most fractional cell, else None."""
    fraction = np.where(fractional_nodes(y), np.abs(y - np.round(y)), 0.0)
    for part in (fraction[:n_regions], fraction):
        if part.size and part.max() > 0.0:
            return int(np.argmax(part))
    return None
