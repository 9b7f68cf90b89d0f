"""CP-SAT model of the contracted repair: keep/open nodes, connectivity by single-commodity flow.

One Boolean per candidate node (region kept / obstacle cell opened). A root region sends
one unit of flow to every other chosen node along arcs between chosen nodes. The root is
the largest region that every optimum keeps when there is one (``Candidates.fixed``);
otherwise a root variable per region, with the root the lowest-index chosen region
(symmetry breaking, through a chain of "a lower region is chosen" literals). Opened
cells need two chosen neighbours (inner nodes of a minimal tree). The objective is J
(``_problem``). The greedy choice is given as a complete hint.
"""
from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

import numpy as np
from ortools.sat.python import cp_model

from workers.repair._problem import Candidates, Choice, CountBounds


@dataclass(frozen=True)
class CpsatOutcome:
    """Best choice found (None if none), its objective, the proven bound and the status;
    ``capped``: the wall-clock cap, not the deterministic work limit, stopped it."""

    choice: Choice | None
    cost: int | None
    bound: int
    status: str
    capped: bool = False


@dataclass
class _Model:
    model: cp_model.CpModel
    chosen: list
    roots: dict
    supply: dict
    arcs: list
    flow: list
    surplus: object
    deficit: object
    root: int | None


def solve_cpsat(cands: Candidates, bounds: CountBounds, total_free: int, hint: Choice,
                deadline: float, seed: int, num_workers: int,
                deterministic_time: float | None = None,
                **parameters: object) -> CpsatOutcome:
    """Minimise J on the candidate graph, stopping at ``deadline`` (time.perf_counter).

    ``deterministic_time`` adds CP-SAT's reproducible work limit: when it is reached
    before the wall-clock deadline, the same input and seed give the same result (with
    one worker).
    """
    built = _build(cands, bounds, total_free)
    _add_hint(built, cands, bounds, hint)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = max(0.01, deadline - time.perf_counter())
    solver.parameters.num_workers = int(num_workers)
    if deterministic_time is not None:
        solver.parameters.max_deterministic_time = max(0.01, float(deterministic_time))
    solver.parameters.random_seed = int(seed)
    # Measured on noisy 32x32 maps: level 2 (cuts at every node) gives clearly better
    # bounds and sometimes better solutions than the default.
    solver.parameters.linearization_level = 2
    for key, value in parameters.items():
        setattr(solver.parameters, key, value)
    status = solver.Solve(built.model)
    name = solver.StatusName(status)
    capped = status not in (cp_model.OPTIMAL, cp_model.INFEASIBLE) and (
        deterministic_time is None
        or solver.deterministic_time < solver.parameters.max_deterministic_time * 0.999)
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return CpsatOutcome(None, None, 0, name, capped)
    picked = [v for v, var in enumerate(built.chosen) if solver.BooleanValue(var)]
    k = cands.n_regions
    choice = Choice(frozenset(int(cands.nodes[v]) for v in picked if v < k),
                    frozenset(int(cands.nodes[v]) for v in picked if v >= k))
    bound = int(np.ceil(solver.BestObjectiveBound() - 1e-6))
    return CpsatOutcome(choice, int(round(solver.ObjectiveValue())), bound, name, capped)


def _build(cands: Candidates, bounds: CountBounds, total_free: int) -> _Model:
    m = cp_model.CpModel()
    n = cands.nodes.size
    k = cands.n_regions
    chosen = [m.NewBoolVar(f"z{v}") for v in range(n)]
    for r in np.flatnonzero(cands.fixed):
        m.Add(chosen[int(r)] == 1)
    root = int(np.flatnonzero(cands.fixed)[0]) if cands.fixed.any() else None
    cap = n - 1
    neighbours: list[list[int]] = [[] for _ in range(n)]
    for u, v in cands.edges:
        neighbours[int(u)].append(int(v))
        neighbours[int(v)].append(int(u))
    arcs = [(u, v) for u in range(n) for v in neighbours[u] if v != root]
    flow = [m.NewIntVar(0, cap, f"f{u}_{v}") for u, v in arcs]
    for (u, v), f in zip(arcs, flow):
        m.Add(f == 0).OnlyEnforceIf(chosen[u].Not())
        m.Add(f == 0).OnlyEnforceIf(chosen[v].Not())
    roots: dict[int, cp_model.IntVar] = {}
    supply: dict[int, cp_model.IntVar] = {}
    if root is None:
        # earlier[r]: some region below r is chosen (a chain, so O(k) constraints).
        earlier = [m.NewBoolVar(f"earlier{r}") for r in range(k)]
        m.Add(earlier[0] == 0)
        for r in range(k):
            roots[r] = m.NewBoolVar(f"root{r}")
            supply[r] = m.NewIntVar(0, n, f"supply{r}")
            m.AddImplication(roots[r], chosen[r])
            m.AddImplication(roots[r], earlier[r].Not())
            m.Add(supply[r] == 0).OnlyEnforceIf(roots[r].Not())
            if r + 1 < k:
                m.AddImplication(earlier[r], earlier[r + 1])
                m.AddImplication(chosen[r], earlier[r + 1])
        m.AddExactlyOne(roots.values())
    inflow: list[list] = [[] for _ in range(n)]
    outflow: list[list] = [[] for _ in range(n)]
    for (u, v), f in zip(arcs, flow):
        outflow[u].append(f)
        inflow[v].append(f)
    for v in range(n):
        if v == root:
            continue
        m.Add(sum(inflow[v]) - sum(outflow[v]) == chosen[v] - supply.get(v, 0))
        if v >= k:
            m.Add(sum(chosen[u] for u in neighbours[v]) >= 2).OnlyEnforceIf(chosen[v])
        elif neighbours[v]:
            # A kept region other than the root opens at least one bordering cell.
            literals = [chosen[u] for u in neighbours[v]] + [chosen[v].Not()]
            if v in roots:
                literals.append(roots[v])
            m.AddBoolOr(literals)
        else:
            # An isolated region can only be the root.
            m.AddImplication(chosen[v], roots[v]) if v in roots else m.Add(chosen[v] == 0)
    sizes = [int(s) for s in cands.sizes]
    kept_size = sum(sizes[r] * chosen[r] for r in range(k))
    opened = sum(chosen[v] for v in range(k, n))
    free = kept_size + opened
    surplus = m.NewIntVar(0, total_free + n, "surplus")
    deficit = m.NewIntVar(0, bounds.free_lo, "deficit")
    m.Add(surplus >= free - bounds.free_hi)
    m.Add(deficit >= bounds.free_lo - free)
    m.Minimize(total_free - kept_size + opened + surplus + deficit)
    return _Model(m, chosen, roots, supply, arcs, flow, surplus, deficit, root)


def _add_hint(built: _Model, cands: Candidates, bounds: CountBounds, hint: Choice) -> None:
    """Hint every variable: the choice, its root, a BFS-tree flow, surplus and deficit."""
    n = cands.nodes.size
    k = cands.n_regions
    index = {int(node): i for i, node in enumerate(cands.nodes)}
    # A hint can hold nodes the candidate graph was reduced by (a leaf cell the reduced-
    # cost tests excluded): the hint is then the part the model has.
    picked = {index[v] for v in (*hint.kept, *hint.tunnel) if v in index}
    m = built.model
    for v, var in enumerate(built.chosen):
        m.AddHint(var, v in picked)
    root = built.root if built.root is not None else min(r for r in picked if r < k)
    for r, var in built.roots.items():
        m.AddHint(var, r == root)
    neighbours: list[list[int]] = [[] for _ in range(n)]
    for u, v in cands.edges:
        neighbours[int(u)].append(int(v))
        neighbours[int(v)].append(int(u))
    parent = {root: -1}
    order = [root]
    queue = deque([root])
    while queue:
        u = queue.popleft()
        for v in neighbours[u]:
            if v in picked and v not in parent:
                parent[v] = u
                order.append(v)
                queue.append(v)
    subtree = {v: 1 for v in order}
    for v in order[:0:-1]:
        subtree[parent[v]] += subtree[v]
    for (u, v), var in zip(built.arcs, built.flow):
        m.AddHint(var, subtree[v] if parent.get(v) == u else 0)
    for r, var in built.supply.items():
        m.AddHint(var, len(order) if r == root else 0)
    size = sum(int(cands.sizes[r]) for r in picked if r < k)
    free = size + sum(1 for v in picked if v >= k)
    m.AddHint(built.surplus, max(0, free - bounds.free_hi))
    m.AddHint(built.deficit, max(0, bounds.free_lo - free))
