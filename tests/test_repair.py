"""Tests of workers.repair: validity, optimality against independent oracles, edge cases."""
from __future__ import annotations

import itertools
import time

import numpy as np
import pytest
from ortools.sat.python import cp_model
from scipy import ndimage

from conftest import released_maps
from workers.repair import RepairError, RepairResult, repair_map
from workers.repair._branch import branch_and_cut
from workers.repair._dual import ascend, dual_bound
from workers.repair._greedy import greedy_choice, grow_from
from workers.repair._local import _articulation_points, improve_choice
from workers.repair._lp import _SPARSE_CAPACITY, CutLp, _separate, rounded_choice
from workers.repair._mip import complete_integral, completion_fits, fractional_count
from workers.repair._problem import (
    ContractedGraph,
    candidates,
    chosen_mask,
    cost_of,
    count_bounds,
    realize,
    restricted,
    rooted_at,
)
from workers.repair._steiner import SteinerTimeout, solve_steiner, steiner_work


# ----------------------------------------------------------------------------- helpers
def noise_map(rng: np.random.Generator, h: int, w: int, density: float) -> np.ndarray:
    """Independent per-cell noise: many small free regions."""
    return rng.random((h, w)) < density


def blobby_map(rng: np.random.Generator, h: int, w: int, density: float,
               sigma: float = 1.2) -> np.ndarray:
    """Smoothed noise thresholded at a quantile: NCA-like blobs and corridors."""
    field = ndimage.gaussian_filter(rng.random((h, w)), sigma)
    return field < np.quantile(field, density)


def paper_bounds(n_cells: int) -> tuple[int, int]:
    """The paper's 30%-70% obstacle bounds ([307, 717] on 32x32)."""
    return int(round(0.3 * n_cells)), int(n_cells * 0.7)


def assert_valid(result: RepairResult, original: np.ndarray, bounds: tuple[int, int]) -> None:
    obst = result.obstacles
    assert obst.shape == original.shape and obst.dtype == bool
    _, count = ndimage.label(~obst)
    assert count == 1, "free cells must form one 4-connected component"
    assert (~obst).sum() >= 2
    assert bounds[0] <= obst.sum() <= bounds[1]
    assert result.hamming == int((obst != original).sum())
    assert 0 <= result.lower_bound <= result.hamming
    assert result.optimal == (result.hamming == result.lower_bound)
    assert result.method in {"unchanged", "steiner", "greedy", "local", "dual", "lp", "cpsat"}


def greedy_hamming(obst: np.ndarray, bounds: tuple[int, int]) -> int:
    graph = ContractedGraph(obst)
    limits = count_bounds(obst.size, bounds)
    return int((realize(graph, limits, greedy_choice(graph, limits)) != obst).sum())


def oracle_cpsat(obst: np.ndarray, bounds: tuple[int, int], upper: int) -> int:
    """Minimum Hamming distance by an independent cell-level CP-SAT model, solved to optimum.

    Free cell variables, a root variable per cell (the lowest-index free cell), single-
    commodity flow along grid edges between free cells (the root supplies every free
    cell one unit). ``upper`` (a known valid repair's distance) only prunes: the model
    still has to prove that nothing below its answer exists.
    """
    h, w = obst.shape
    n = h * w
    m = cp_model.CpModel()
    free = [m.NewBoolVar(f"x{c}") for c in range(n)]
    root = [m.NewBoolVar(f"r{c}") for c in range(n)]
    m.AddExactlyOne(root)
    arcs = []
    for r, c in itertools.product(range(h), range(w)):
        for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < h and 0 <= cc < w:
                arcs.append((r * w + c, rr * w + cc))
    flow = {a: m.NewIntVar(0, n, f"f{a}") for a in arcs}
    for (u, v), f in flow.items():
        m.Add(f == 0).OnlyEnforceIf(free[u].Not())
        m.Add(f == 0).OnlyEnforceIf(free[v].Not())
    for c in range(n):
        m.AddImplication(root[c], free[c])
        for before in range(c):
            m.AddImplication(root[c], free[before].Not())
        supply = m.NewIntVar(0, n, f"s{c}")
        m.Add(supply == 0).OnlyEnforceIf(root[c].Not())
        inflow = sum(f for (u, v), f in flow.items() if v == c)
        outflow = sum(f for (u, v), f in flow.items() if u == c)
        m.Add(inflow - outflow == free[c] - supply)
    n_free = sum(free)
    m.Add(n_free >= max(2, n - bounds[1]))
    m.Add(n_free <= n - bounds[0])
    flat = obst.ravel()
    distance = sum(free[c] if flat[c] else 1 - free[c] for c in range(n))
    m.Add(distance <= upper)
    m.Minimize(distance)
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = 2
    solver.parameters.max_time_in_seconds = 120.0
    status = solver.Solve(m)
    assert status == cp_model.OPTIMAL, solver.StatusName(status)
    return int(round(solver.ObjectiveValue()))


@pytest.fixture(scope="module")
def valid_4x4() -> tuple[np.ndarray, np.ndarray]:
    """Every 4x4 map whose free cells are one component of >= 2 cells: (maps bits, counts)."""
    codes = np.arange(1 << 16)
    bits = ((codes[:, None] >> np.arange(16)) & 1).astype(bool)
    keep = []
    for code, row in zip(codes, bits):
        free = ~row.reshape(4, 4)
        if free.sum() >= 2 and ndimage.label(free)[1] == 1:
            keep.append(code)
    keep = np.array(keep)
    return bits[keep], bits[keep].sum(axis=1)


# ----------------------------------------------------------------------------- validity
@pytest.mark.parametrize("size", [8, 12, 16, 24, 32])
@pytest.mark.parametrize("kind", ["noise", "blobby"])
def test_random_maps_valid_and_not_worse_than_greedy(size: int, kind: str) -> None:
    rng = np.random.default_rng(size * 7 + len(kind))
    bounds = paper_bounds(size * size)
    for _ in range(3):
        density = rng.uniform(0.3, 0.7)
        make = noise_map if kind == "noise" else blobby_map
        obst = make(rng, size, size, density)
        result = repair_map(obst, bounds, time_limit=2.0)
        assert_valid(result, obst, bounds)
        assert result.hamming <= greedy_hamming(obst, bounds)


def test_non_square_map() -> None:
    rng = np.random.default_rng(5)
    obst = blobby_map(rng, 10, 23, 0.5)
    bounds = paper_bounds(obst.size)
    result = repair_map(obst, bounds)
    assert_valid(result, obst, bounds)


# ----------------------------------------------------------------------------- optimality
def test_matches_brute_force_on_4x4(valid_4x4: tuple[np.ndarray, np.ndarray]) -> None:
    maps, counts = valid_4x4
    rng = np.random.default_rng(0)
    for trial in range(60):
        obst = rng.random((4, 4)) < rng.uniform(0.2, 0.8)
        lb = int(rng.integers(0, 9))
        ub = int(rng.integers(lb, 17))
        ok = (counts >= lb) & (counts <= ub)
        if not ok.any():
            with pytest.raises(RepairError):
                repair_map(obst, (lb, ub))
            continue
        best = int((maps[ok] != obst.ravel()).sum(axis=1).min())
        for work in (None, 0.0):  # exact DP, then CP-SAT forced
            kwargs = {} if work is None else {"max_steiner_work": work}
            result = repair_map(obst, (lb, ub), **kwargs)
            assert_valid(result, obst, (lb, ub))
            assert result.hamming == best, (trial, obst.astype(int), lb, ub)
            assert result.optimal


@pytest.mark.parametrize("size,seed", [(6, 1), (6, 2), (7, 3), (8, 4)])
def test_matches_cpsat_oracle(size: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    cases = [
        (blobby_map(rng, size, size, 0.5, sigma=0.8), paper_bounds(size * size)),
        (noise_map(rng, size, size, 0.45), paper_bounds(size * size)),
        (noise_map(rng, size, size, 0.2), (int(0.6 * size * size), size * size)),  # lb binds
        (noise_map(rng, size, size, 0.8), (0, int(0.5 * size * size))),  # ub binds
    ]
    for obst, bounds in cases:
        results = [repair_map(obst, bounds, time_limit=30.0),  # exact DP when it applies
                   repair_map(obst, bounds, time_limit=30.0, max_steiner_work=0.0),  # CP-SAT
                   repair_map(obst, bounds, time_limit=30.0, max_steiner_work=3e5)]  # relaxed
        best = oracle_cpsat(obst, bounds, upper=max(r.hamming for r in results))
        for result in results:
            assert_valid(result, obst, bounds)
            assert result.hamming == best
            assert result.optimal, result.message


@pytest.mark.parametrize("size", [5, 6])
def test_greedy_opens_cells_that_join_several_regions(size: int) -> None:
    """On a checkerboard a tunnel to any one-cell region costs what it saves; one opened
    cell joins up to four. The greedy finds the optimum (a growth that only attached
    regions one by one filled all but one: 10 and 15 flips)."""
    obst = np.add.outer(np.arange(size), np.arange(size)) % 2 == 1
    bounds = (0, size * size - 2)
    best = oracle_cpsat(obst, bounds, upper=size * size)
    assert greedy_hamming(obst, bounds) == best


def striped_map(size: int, seed: int, flip: float) -> np.ndarray:
    """Diagonal stripes two cells wide with a share of cells flipped: many one-cell regions, as the NCA's
    high-KL maps of configs/quick.yaml have."""
    row, col = np.indices((size, size))
    return (((col - row) % 4) >= 2) ^ (np.random.default_rng(seed).random((size, size)) < flip)


def is_connected_choice(graph: ContractedGraph, mask: np.ndarray) -> bool:
    ptr, idx = graph.adjacency
    start = int(np.flatnonzero(mask)[0])
    seen, stack = {start}, [start]
    while stack:
        v = stack.pop()
        for u in idx[ptr[v]:ptr[v + 1]].tolist():
            if mask[u] and u not in seen:
                seen.add(u)
                stack.append(u)
    return len(seen) == int(mask.sum())


def test_local_search_lowers_the_greedy_j_on_striped_maps() -> None:
    """One more opened cell closes redundant ones or joins regions the greedy left filled; the result is a connected
    choice of the J it reports, realised as a valid map, and never worse; on a 12x12 map it reaches the optimum."""
    improved = 0
    for size, seed, flip in itertools.product((12, 16, 20), range(5), (0.05, 0.1, 0.15)):
        obst = striped_map(size, seed, flip)
        bounds = paper_bounds(obst.size)
        graph, limits, greedy, upper, _ = contracted(obst, bounds)
        choice, cost, scans = improve_choice(graph, limits, greedy, 10**9)
        assert cost == cost_of(graph, limits, choice) <= upper and scans > 0
        assert is_connected_choice(graph, chosen_mask(graph, choice))
        repaired = realize(graph, limits, choice)
        assert ndimage.label(~repaired)[1] == 1 and bounds[0] <= repaired.sum() <= bounds[1]
        assert int((repaired != obst).sum()) <= cost
        improved += cost < upper
    assert improved >= 20  # of 45 (measured: 24)
    obst = striped_map(12, 0, 0.05)
    graph, limits, greedy, upper, _ = contracted(obst, paper_bounds(obst.size))
    cost = improve_choice(graph, limits, greedy, 10**9)[1]
    assert (upper, cost) == (8, 6) and cost == oracle_cpsat(obst, paper_bounds(obst.size), upper)


def test_local_search_keeps_to_its_work_limit() -> None:
    obst = striped_map(20, 1, 0.15)
    graph, limits, greedy, upper, _ = contracted(obst, paper_bounds(obst.size))
    full_cost, full_scans = improve_choice(graph, limits, greedy, 10**9)[1:]
    cost, scans = improve_choice(graph, limits, greedy, full_scans // 4)[1:]
    assert full_cost <= cost <= upper and full_scans // 4 <= scans < full_scans // 2  # stops within a candidate's work


def test_articulation_points_are_the_nodes_whose_removal_disconnects_the_choice() -> None:
    rng = np.random.default_rng(5)
    for _ in range(20):
        obst = striped_map(10, int(rng.integers(1000)), 0.1)
        graph, limits, greedy, _, _ = contracted(obst, paper_bounds(obst.size))
        root = min(greedy.kept)
        ptr, idx = graph.adjacency
        # A connected choice with cycles: the part around the root of a random node set.
        picked = rng.random(graph.n_nodes) < 0.7
        picked[root] = True
        mask = np.zeros(graph.n_nodes, dtype=bool)
        mask[root], stack = True, [root]
        while stack:
            v = stack.pop()
            for u in idx[ptr[v]:ptr[v + 1]].tolist():
                if picked[u] and not mask[u]:
                    mask[u] = True
                    stack.append(u)
        scratch = np.empty((6, graph.n_nodes), np.int64)
        _articulation_points(mask, ptr, idx, root, scratch)
        for v in np.flatnonzero(mask):
            rest = mask.copy()
            rest[v] = False
            expected = rest.any() and not is_connected_choice(graph, rest)
            assert bool(scratch[5][v]) == expected, v


def contracted(obst: np.ndarray, bounds: tuple[int, int]):
    """A map's contracted problem: graph, count limits, greedy choice, its cost J, candidates."""
    graph = ContractedGraph(obst)
    limits = count_bounds(obst.size, bounds)
    greedy = greedy_choice(graph, limits)
    upper = cost_of(graph, limits, greedy)
    return graph, limits, greedy, upper, candidates(graph, upper)


@pytest.mark.parametrize("seed", [21, 22, 23])
def test_relaxed_steiner_bound_is_a_lower_bound(seed: int) -> None:
    """The DP over only the largest regions never exceeds the true optimum."""
    rng = np.random.default_rng(seed)
    checked = 0
    for _ in range(8):
        obst = noise_map(rng, 7, 7, rng.uniform(0.35, 0.6))
        bounds = paper_bounds(obst.size)
        graph, limits, greedy, upper, cands = contracted(obst, bounds)
        if graph.n_regions < 4:
            continue
        best = oracle_cpsat(obst, bounds, upper=int((realize(graph, limits, greedy)
                                                     != obst).sum()))
        for terminals in (2, graph.n_regions // 2, graph.n_regions):
            relaxed = solve_steiner(cands, limits, graph.total_free, upper, terminals)
            assert relaxed.cost <= best
            if terminals == graph.n_regions:
                assert relaxed.cost == best
        checked += 1
    assert checked >= 2


def test_steiner_claims_are_exact_on_blobby_maps() -> None:
    """The DP's optimum equals what the forced-CP-SAT path (a different model) proves, and
    the whole repair (the dual ascent often proving the greedy optimal first) agrees."""
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(6):
        obst = blobby_map(rng, 12, 12, rng.uniform(0.4, 0.6), sigma=1.0)
        bounds = paper_bounds(obst.size)
        graph, limits, _, upper, cands = contracted(obst, bounds)
        if graph.n_regions < 2:
            continue
        exact = solve_steiner(cands, limits, graph.total_free, upper).cost
        repaired = repair_map(obst, bounds)
        cp = repair_map(obst, bounds, time_limit=30.0, max_steiner_work=0.0)
        assert_valid(repaired, obst, bounds)
        if cp.optimal:
            assert exact == cp.hamming == repaired.hamming
            assert repaired.optimal
            checked += 1
    assert checked >= 3


# ----------------------------------------------------------------------------- bounds
def test_lower_bound_binds_on_mostly_empty_map() -> None:
    rng = np.random.default_rng(3)
    obst = rng.random((20, 20)) < 0.05
    bounds = (240, 400)  # 60 % obstacles at least
    result = repair_map(obst, bounds)
    assert_valid(result, obst, bounds)
    assert result.obstacles.sum() == 240
    # Each missing obstacle costs a flip; closing originally free cells suffices.
    assert result.hamming == 240 - int(obst.sum())
    assert result.optimal


def test_upper_bound_binds_on_mostly_full_map() -> None:
    rng = np.random.default_rng(4)
    obst = rng.random((20, 20)) < 0.9
    bounds = (0, 200)
    result = repair_map(obst, bounds)
    assert_valid(result, obst, bounds)
    assert result.obstacles.sum() <= 200
    assert result.hamming >= int(obst.sum()) - 200


def test_all_obstacle_map() -> None:
    obst = np.ones((10, 10), dtype=bool)
    result = repair_map(obst, (30, 70))
    assert_valid(result, obst, (30, 70))
    assert result.hamming == 30 and result.optimal


def test_all_free_map_with_lower_bound() -> None:
    obst = np.zeros((10, 10), dtype=bool)
    result = repair_map(obst, (30, 70))
    assert_valid(result, obst, (30, 70))
    assert result.hamming == 30 and result.optimal


@pytest.mark.parametrize("bounds", [(99, 100), (100, 100), (60, 50), (-5, -1)])
def test_impossible_bounds_raise(bounds: tuple[int, int]) -> None:
    with pytest.raises(RepairError):
        repair_map(np.zeros((10, 10), dtype=bool), bounds)


def test_single_cell_grid_raises() -> None:
    with pytest.raises(RepairError):
        repair_map(np.zeros((1, 1), dtype=bool), (0, 1))


# ----------------------------------------------------------------------------- misc
def test_valid_map_is_unchanged() -> None:
    obst = np.zeros((8, 8), dtype=bool)
    obst[2:6, 3] = True
    result = repair_map(obst, (2, 40))
    assert result.method == "unchanged"
    assert result.hamming == 0 and result.lower_bound == 0 and result.optimal
    assert np.array_equal(result.obstacles, obst)
    assert result.obstacles is not obst


def test_out_of_bounds_connected_map_is_changed() -> None:
    obst = np.zeros((8, 8), dtype=bool)
    result = repair_map(obst, (5, 40))
    assert_valid(result, obst, (5, 40))
    assert result.hamming == 5 and result.method != "unchanged"


def test_input_not_modified_and_result_frozen() -> None:
    rng = np.random.default_rng(8)
    obst = noise_map(rng, 16, 16, 0.5)
    copy = obst.copy()
    result = repair_map(obst, paper_bounds(obst.size), time_limit=1.0)
    assert np.array_equal(obst, copy)
    with pytest.raises(AttributeError):
        result.hamming = 0  # type: ignore[misc]


class FakeClock:
    """A stand-in for ``time`` in the repair modules: ``perf_counter`` runs ``rate``
    times as fast as the real clock (0: frozen), plus ``jump`` seconds on every read."""

    def __init__(self, rate: float, jump: float = 0.0) -> None:
        self.rate, self.jump = rate, jump
        self.origin = time.perf_counter()
        self.extra = 0.0
        self.reads = 0

    def perf_counter(self) -> float:
        self.reads += 1
        self.extra += self.jump
        return self.origin + self.rate * (time.perf_counter() - self.origin) + self.extra


def use_clock(monkeypatch: pytest.MonkeyPatch, clock: FakeClock) -> None:
    """Every clock the repair package reads is ``clock`` (the safety cap's and the DP's)."""
    import workers.repair._budget as budget_module
    import workers.repair._lp as lp_module
    import workers.repair._mip as mip_module
    import workers.repair._steiner as steiner_module

    monkeypatch.setattr(budget_module, "time", clock)
    monkeypatch.setattr(lp_module, "time", clock)
    monkeypatch.setattr(mip_module, "time", clock)
    monkeypatch.setattr(steiner_module, "time", clock)


def reproducibility_maps() -> list[tuple[np.ndarray, tuple[int, int], float]]:
    """A map per path, with its time limit: reduced-cost restriction then exact DP
    (blobby); cut LP, integral completion, branch and cut stopped by its work limit
    (noise, 1 s); cut LP stopped by its work limit, then CP-SAT stopped unproved (a
    larger noise map: CP-SAT only gets what the LP leaves of a budget this large)."""
    rng = np.random.default_rng(9)
    for _ in range(22):  # maps the dual ascent or the local search prove, or that take another path
        blobby_map(rng, 24, 24, 0.5, sigma=0.8)
    blobby = blobby_map(rng, 24, 24, 0.5, sigma=0.8)
    rng = np.random.default_rng(117)
    noise = noise_map(rng, 24, 24, rng.uniform(0.35, 0.5))
    large = noise_map(np.random.default_rng(107), 32, 32, 0.5)
    return [(obst, paper_bounds(obst.size), limit)
            for obst, limit in ((blobby, 1.0), (noise, 1.0), (large, 8.0))]


def same_result(a: RepairResult, b: RepairResult) -> bool:
    return (a.method, a.hamming, a.lower_bound, a.optimal) == \
        (b.method, b.hamming, b.lower_bound, b.optimal) and np.array_equal(a.obstacles,
                                                                          b.obstacles)


def test_result_depends_on_the_input_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """Same map and seed, same repair, whatever the clock says: frozen (an infinitely
    fast machine), running 2.5 times fast (a machine 2.5 times slower) or jumping 0.3 s
    on every read. A stage decision reading the clock would change the result; only the
    wall-clock cap (5 x the limit + 1 s, not reached) may."""
    cases = reproducibility_maps()
    reference = [repair_map(obst, bounds, limit, seed=1) for obst, bounds, limit in cases]
    messages = [r.message for r in reference]
    assert "excluded by reduced costs" in messages[0] and "steiner optimum" in messages[0]
    assert "integral completion" in messages[1] and "branch and cut work" in messages[1]
    assert "cpsat FEASIBLE" in messages[2] and not reference[2].optimal, messages[2]
    for clock in (FakeClock(0.0), FakeClock(2.5), FakeClock(1.0, jump=0.3)):
        with monkeypatch.context() as patch:
            use_clock(patch, clock)
            for (obst, bounds, limit), ref in zip(cases, reference):
                again = repair_map(obst, bounds, limit, seed=1)
                assert not again.wall_capped and not ref.wall_capped, again.message
                assert same_result(again, ref), (clock.rate, again.message, ref.message)
        assert clock.reads > 0


def test_wall_clock_cap_stops_the_repair_and_says_so(monkeypatch: pytest.MonkeyPatch) -> None:
    """A clock that jumps past the cap at every read: the stages stop, the best repair
    found stands (valid, with its gap) and the result reports the cap."""
    obst, bounds, _ = reproducibility_maps()[1]
    use_clock(monkeypatch, FakeClock(1.0, jump=100.0))
    result = repair_map(obst, bounds)
    assert_valid(result, obst, bounds)
    assert result.wall_capped and "wall-clock cap" in result.message, result.message
    assert result.hamming <= greedy_hamming(obst, bounds)


def test_unproved_repair_stands_with_its_gap() -> None:
    """A map too hard to prove in the budget: the best repair found, with its gap, the
    work budget (not the clock) having stopped it (seed 31's map is proved since the
    LP's sparse cuts)."""
    rng = np.random.default_rng(32)
    obst = noise_map(rng, 32, 32, 0.5)
    bounds = paper_bounds(obst.size)
    result = repair_map(obst, bounds, time_limit=0.5)
    assert_valid(result, obst, bounds)
    assert result.gap == result.hamming - result.lower_bound
    assert result.gap > 0 and not result.optimal, result.message
    assert result.hamming <= greedy_hamming(obst, bounds)


def test_steiner_dp_stops_at_its_deadline() -> None:
    rng = np.random.default_rng(41)
    obst = blobby_map(rng, 24, 24, 0.55, sigma=1.0)
    graph = ContractedGraph(obst)
    assert graph.n_regions >= 4
    limits = count_bounds(obst.size, paper_bounds(obst.size))
    upper = cost_of(graph, limits, greedy_choice(graph, limits))
    cands = candidates(graph, upper)
    with pytest.raises(SteinerTimeout):
        solve_steiner(cands, limits, graph.total_free, upper, deadline=time.perf_counter())
    done = solve_steiner(cands, limits, graph.total_free, upper,
                         deadline=time.perf_counter() + 60.0)
    assert done.cost <= upper


def test_int_map_accepted() -> None:
    obst = np.zeros((6, 6), dtype=np.int64)
    obst[:, 3] = 1
    result = repair_map(obst, (3, 25))
    assert_valid(result, obst.astype(bool), (3, 25))
    assert result.hamming == 1 and result.optimal


def test_released_maps_unchanged_and_perturbed_repairable() -> None:
    rng = np.random.default_rng(12)
    for released in released_maps()[:10]:
        obst = released.obstacles
        bounds = (307, 717)
        assert repair_map(obst, bounds).method == "unchanged", released.path.name
        noisy = obst ^ (rng.random(obst.shape) < 0.03)
        result = repair_map(noisy, bounds, time_limit=5.0)
        assert_valid(result, noisy, bounds)


# ----------------------------------------------------------------------------- cut LP
def lp_cases(seed: int, count: int) -> list[tuple[np.ndarray, tuple[int, int]]]:
    """Small maps for the exact DP, rooted and unrooted, with binding count bounds too."""
    rng = np.random.default_rng(seed)
    cases = []
    for i in range(count):
        size = int(rng.integers(7, 11))
        kind = i % 4
        if kind == 0:
            obst, bounds = blobby_map(rng, size, size, 0.5, sigma=0.8), paper_bounds(size * size)
        elif kind == 1:
            obst, bounds = noise_map(rng, size, size, 0.55), paper_bounds(size * size)
        elif kind == 2:  # the lower obstacle bound binds (deficit term)
            obst, bounds = noise_map(rng, size, size, 0.2), (int(0.6 * size * size), size * size)
        else:  # the upper obstacle bound binds (surplus term)
            obst, bounds = noise_map(rng, size, size, 0.8), (0, int(0.5 * size * size))
        cases.append((obst, bounds))
    return cases


@pytest.mark.parametrize("seed", [51, 52])
def test_cut_lp_bound_never_exceeds_the_exact_optimum(seed: int) -> None:
    """The LP, run to its end (no violated cut), is a lower bound on the DP's optimum of
    J on the same candidate graph, on rooted and unrooted problems alike; it is often
    tight, and a rounded integral LP optimum is a repair of that cost."""
    checked = tight = 0
    rooted = set()
    for obst, bounds in lp_cases(seed, 16):
        graph, limits, _, upper, cands = contracted(obst, bounds)
        if graph.n_regions < 2:
            continue
        exact = solve_steiner(cands, limits, graph.total_free, upper).cost
        lp = CutLp(cands, limits, graph.total_free)
        out = lp.solve(500, 1e9, float("inf"), time.perf_counter() + 60.0)
        assert out.status in ("optimal", "stalled"), out
        assert out.bound <= exact, (out, exact)
        assert out.value <= exact + 1e-6
        rounded, rounded_cost = grow_from(graph, limits, rounded_choice(cands, out.y))
        assert rounded_cost == cost_of(graph, limits, rounded)
        assert rounded_cost >= exact  # a feasible choice
        if np.all((out.y < 1e-6) | (out.y > 1 - 1e-6)):
            assert rounded_cost <= round(out.value)
        rooted.add(lp.rooted)
        tight += out.bound == exact
        checked += 1
    assert checked >= 10 and rooted == {False, True}
    assert tight >= checked // 2, (tight, checked)


def test_cut_lp_stops_at_its_work_limit() -> None:
    """A work limit below the first solve: no LP value, bound 0 ("failed"); a little
    more: a bound, and the same one every time (the limit counts iterations)."""
    rng = np.random.default_rng(61)
    obst = noise_map(rng, 24, 24, 0.5)
    graph, limits, _, upper, cands = contracted(obst, paper_bounds(obst.size))
    far = time.perf_counter() + 60.0
    none = CutLp(cands, limits, graph.total_free).solve(100, 1e-3, upper, far)
    assert none.status == "failed" and none.bound == 0
    runs = [CutLp(cands, limits, graph.total_free).solve(100, 0.2, upper, far)
            for _ in range(2)]
    assert runs[0].status == "work" and 0 < runs[0].bound < upper
    assert (runs[0].bound, runs[0].iterations, runs[0].cuts) == \
        (runs[1].bound, runs[1].iterations, runs[1].cuts)


def test_sparse_cuts_cross_fewer_arcs_and_prove_what_back_cuts_alone_do_not() -> None:
    """The separation's second flow (a little capacity on every arc) finds violated cuts
    that cross fewer arcs than the support's back cuts; with them a 32x32 noise map of
    66 regions is proved within 0.5 s (its gap was 12 with back cuts alone)."""
    rng = np.random.default_rng(31)
    obst = noise_map(rng, 32, 32, 0.5)
    bounds = paper_bounds(obst.size)
    graph, limits, _, upper, cands = contracted(obst, bounds)
    lp = CutLp(cands, limits, graph.total_free)
    lp.highs.run()
    col = np.asarray(lp.highs.getSolution().col_value)
    y, x = np.r_[col[:lp.n], 0.0], col[lp.x0:lp.x0 + lp.tail.size]
    crossed = {}
    for extra in (0.0, _SPARSE_CAPACITY):
        ptr, members, targets, _ = _separate(lp.tail, lp.head, x, y, lp.root, lp.n + 1,
                                             cands.n_regions, 100, extra, 1 << 40)
        assert targets.size > 10
        inside = np.zeros(lp.n + 1, dtype=bool)
        counts = []
        for c in range(targets.size):
            inside[members[ptr[c]:ptr[c + 1]]] = True
            arcs = inside[lp.head] & ~inside[lp.tail]
            inside[:] = False
            assert x[arcs].sum() < y[targets[c]], "a reported cut is not violated"
            counts.append(arcs.sum())
        crossed[extra] = np.mean(counts)
    assert crossed[_SPARSE_CAPACITY] < 0.8 * crossed[0.0], crossed
    # Out of scans before the first target: no cut, and the scans say why (not "optimal").
    _, _, targets, scans = _separate(lp.tail, lp.head, x, y, lp.root, lp.n + 1,
                                     cands.n_regions, 100, _SPARSE_CAPACITY, 1)
    assert targets.size == 0 and scans >= 1
    result = repair_map(obst, bounds, time_limit=0.5)
    assert_valid(result, obst, bounds)
    assert result.optimal and "cut LP" in result.message, result.message


def LP_PROOF_MAP() -> tuple[np.ndarray, tuple[int, int]]:  # noqa: N802 - a constant
    """A 24x24 noise map of 19 regions (found by a search over seeds)."""
    rng = np.random.default_rng(1)
    blobby_map(rng, 24, 24, rng.uniform(0.4, 0.6), sigma=0.8)  # the search's first draw
    obst = rng.random((24, 24)) < rng.uniform(0.3, 0.45)
    return obst, (round(0.3 * 576), int(0.7 * 576))


def test_cut_lp_proves_what_the_dp_relaxation_cannot() -> None:
    """A map with too many regions for the exact DP: the relaxed DP's bound leaves a
    gap, the cut LP closes it (and its rounding finds the optimum)."""
    obst, bounds = LP_PROOF_MAP()
    result = repair_map(obst, bounds, time_limit=1.0)
    assert_valid(result, obst, bounds)
    assert result.optimal and "cut LP" in result.message, result.message
    relaxed = result.message.split("steiner bound over")[1].split(",")[0]
    assert int(relaxed.split()[-1]) < result.hamming, result.message
    assert result.hamming <= greedy_hamming(obst, bounds)


# ------------------------------------------------------------------------ dual ascent
@pytest.mark.parametrize("seed", [71, 72])
def test_dual_bound_never_exceeds_the_exact_optimum(seed: int) -> None:
    """The dual-ascent bound (every weight mu, split by the largest kept region) is a
    lower bound on the DP's optimum on rooted and unrooted problems with and without
    binding count bounds, and it is often tight."""
    checked = tight = 0
    kinds = set()
    for number, (obst, bounds) in enumerate(lp_cases(seed, 16)):
        graph, limits, _, upper, cands = contracted(obst, bounds)
        if graph.n_regions < 2:
            continue
        exact = solve_steiner(cands, limits, graph.total_free, upper).cost
        out = dual_bound(cands, limits, graph.total_free, upper, 10**9)
        assert out.complete
        assert out.bound <= exact, (number, out, exact)
        kinds.add((number % 4, bool(cands.fixed[0])))
        tight += out.bound == exact
        checked += 1
    assert checked >= 10 and {k for k, _ in kinds} == {0, 1, 2, 3}
    assert {f for _, f in kinds} == {False, True}
    assert tight >= checked // 3, (tight, checked)


def test_dual_ascent_is_a_dual_of_the_cut_lp() -> None:
    """Rooted at a region every optimum keeps, the ascent's bound never exceeds the cut
    LP's optimum (which holds every cut the ascent raises, and more rows)."""
    checked = 0
    for obst, bounds in lp_cases(73, 16):
        graph, limits, _, upper, cands = contracted(obst, bounds)
        if graph.n_regions < 2 or not cands.fixed[0]:
            continue
        if limits.free_lo > graph.total_free or graph.total_free > limits.free_hi:
            continue  # the count terms are outside the ascent with mu = 0
        ascent = ascend(cands, 1.0, 10**9)
        lp = CutLp(cands, limits, graph.total_free).solve(500, 1e9, float("inf"),
                                                          time.perf_counter() + 60.0)
        assert ascent.done and lp.status in ("optimal", "stalled")
        assert ascent.value <= lp.value + 1e-6, (ascent.value, lp.value)
        # The zero-reduced-cost tree around the root is connected and grows to a repair.
        assert cost_of(graph, limits, grow_from(graph, limits, ascent.tree(cands))[0]) >= lp.bound
        checked += 1
    assert checked >= 3


def test_dual_bound_stops_at_its_work_limit_and_stays_a_bound() -> None:
    """A work limit below what the ascents need: the bound says so, is at most the
    full one, and is the same every time (the limit counts arc scans)."""
    rng = np.random.default_rng(74)
    obst = noise_map(rng, 24, 24, 0.75)  # the deficit side: three weights, many branches
    bounds = paper_bounds(obst.size)
    graph, limits, _, upper, cands = contracted(obst, bounds)
    assert not cands.fixed[0] and limits.free_lo > graph.total_free
    full = dual_bound(cands, limits, graph.total_free, upper, 10**10)
    assert full.complete
    runs = [dual_bound(cands, limits, graph.total_free, upper, full.scans // 4)
            for _ in range(2)]
    assert not runs[0].complete and runs[0].bound <= full.bound
    assert runs[0] == runs[1]


def DUAL_PROOF_MAP() -> tuple[np.ndarray, tuple[int, int]]:  # noqa: N802 - a constant
    """A 32x32 blobby map of 30 regions (found by a search over seeds)."""
    rng = np.random.default_rng(23)
    obst = blobby_map(rng, 32, 32, rng.uniform(0.45, 0.6), sigma=0.7)
    return obst, paper_bounds(obst.size)


def test_dual_ascent_proves_a_many_region_map_before_the_lp() -> None:
    """A 32x32 NCA-like map (blobs of many sizes) of many regions: the dual bound meets
    the repair found, so no LP or CP-SAT runs."""
    obst, bounds = DUAL_PROOF_MAP()
    result = repair_map(obst, bounds, time_limit=1.0)
    assert_valid(result, obst, bounds)
    assert result.optimal, result.message
    assert "dual ascent" in result.message and "cut LP" not in result.message, result.message
    assert ContractedGraph(obst).n_regions >= 20


def test_reduced_cost_exclusion_keeps_the_optimum() -> None:
    """With a region every good repair keeps, the ascent's reduced costs exclude nodes
    (often many); the exact optimum on what is left is the optimum of the whole graph."""
    checked = excluded = 0
    for seed in (75, 76):
        for obst, bounds in lp_cases(seed, 16):
            graph, limits, _, upper, cands = contracted(obst, bounds)
            if graph.n_regions < 2 or not cands.fixed[0]:
                continue
            out = dual_bound(cands, limits, graph.total_free, upper, 10**9)
            assert out.excluded is not None and not out.excluded[0]
            reduced = restricted(cands, out.excluded)
            assert reduced.n_regions >= 1 and reduced.fixed[0]
            exact = solve_steiner(cands, limits, graph.total_free, upper).cost
            assert solve_steiner(reduced, limits, graph.total_free, upper).cost == exact
            excluded += int(out.excluded.sum())
            checked += 1
    assert checked >= 5 and excluded > 0, (checked, excluded)


def test_dual_ascent_with_one_region_has_nothing_to_raise() -> None:
    """A branch holding only its root region (the split's last): bound 0, the root alone."""
    obst = np.ones((6, 6), dtype=bool)
    obst[1, 1] = obst[4, 4] = False
    _, _, _, _, cands = contracted(obst, (0, 36))
    last = rooted_at(cands, 1)
    ascent = ascend(last, 1.0, 10**6)
    assert (ascent.value, ascent.done) == (0.0, True)
    assert ascent.tree(last).kept == {int(last.nodes[0])} and not ascent.tree(last).tunnel


# ----------------------------------------------------------------- integral completion
def least_agreeing_cost(graph, limits, cands, y: np.ndarray) -> int | None:
    """Brute force: the least J over the connected choices that agree with the integral
    values of ``y`` (every assignment of the fractional ones), or None."""
    fractional = np.flatnonzero(np.abs(y - np.round(y)) >= 1e-6)
    base = np.round(y).astype(bool)
    best = None
    for bits in itertools.product((False, True), repeat=fractional.size):
        chosen = base.copy()
        chosen[fractional] = bits
        part = rounded_choice(cands, chosen.astype(float))
        if len(part.kept) != int(chosen[:cands.n_regions].sum()):
            continue  # regions apart from the root (or no root)
        cost = cost_of(graph, limits, part)
        best = cost if best is None else min(best, cost)
    return best


def test_integral_completion_is_the_best_choice_agreeing_with_the_lp() -> None:
    """At the converged LP, the completion's choice is connected, keeps the regions the
    LP keeps and nothing the LP drops, and is the cheapest such choice (brute force over
    the fractional values), or at most a unit above it (an opened cell kept as a leaf
    is outside the MIP); never below the LP's bound. Noise maps of 12-18 cells a side:
    smaller maps' LP optima are nearly always integral."""
    rng = np.random.default_rng(81)
    checked = exact_hits = 0
    for _ in range(40):
        size = int(rng.integers(12, 19))
        obst, bounds = noise_map(rng, size, size, 0.5), paper_bounds(size * size)
        graph, limits, _, upper, cands = contracted(obst, bounds)
        lp = CutLp(cands, limits, graph.total_free)
        out = lp.solve(500, 1e9, float("inf"), time.perf_counter() + 60.0)
        fractional = fractional_count(out.y)
        if not 0 < fractional <= 14:
            continue
        least = least_agreeing_cost(graph, limits, cands, out.y)
        done = complete_integral(lp, out.y, time.perf_counter() + 60.0)
        assert done.status == "connected" and done.fractional == fractional, done
        regions = out.y[:cands.n_regions]
        kept_regions = {int(v) for v in cands.nodes[:cands.n_regions][np.abs(regions - 1) < 1e-6]}
        zeros = {int(v) for v in cands.nodes[np.abs(out.y) < 1e-6]}
        assert kept_regions <= done.start.kept
        assert not (done.start.kept | done.start.tunnel) & zeros
        cost = cost_of(graph, limits, done.start)
        assert least is not None and least <= cost <= least + 1, (cost, least)
        assert cost >= out.bound
        exact_hits += cost == least
        checked += 1
    assert checked >= 4, checked
    assert exact_hits >= checked - 1, (exact_hits, checked)


def one_round_completions():
    """The completion after a single LP round (no cut yet) on the maps of lp_cases 82
    and 83 with at least 3 regions: (graph, limits, upper, cands, completion) each."""
    for obst, bounds in lp_cases(82, 24) + lp_cases(83, 24):
        graph, limits, _, upper, cands = contracted(obst, bounds)
        if graph.n_regions < 3:
            continue
        lp = CutLp(cands, limits, graph.total_free)
        out = lp.solve(1, 1e9, float("inf"), time.perf_counter() + 60.0)
        if fractional_count(out.y) and not completion_fits(lp, out.y):
            continue
        yield graph, limits, upper, cands, complete_integral(lp, out.y, time.perf_counter() + 60.0)


def test_integral_completion_adds_the_cuts_a_disconnected_optimum_violates() -> None:
    """After a single LP round the MIP's first optimum leaves regions apart on some
    maps; the completion separates its cuts, runs again and ends connected (a valid
    repair, never below the exact optimum). On others the values fixed from so weak an
    LP admit no solution at all ("infeasible")."""
    reran = 0
    for graph, limits, upper, cands, done in one_round_completions():
        if done.status == "connected":
            repaired = realize(graph, limits, done.start)
            assert ndimage.label(~repaired)[1] == 1
            assert cost_of(graph, limits, done.start) >= \
                solve_steiner(cands, limits, graph.total_free, upper).cost
        reran += done.rounds >= 2 and done.status == "connected"
    assert reran >= 2, reran


def test_integral_completion_repeats_no_costly_mip_run(monkeypatch: pytest.MonkeyPatch) -> None:
    """HiGHS's MIP has no iteration limit: a run is repeated only when the one before
    took few simplex iterations. With no run cheap enough, the disconnected optima of
    the test above stay disconnected after one run."""
    monkeypatch.setattr("workers.repair._mip._RERUN_ITERATIONS", -1)
    disconnected = 0
    for *_, done in one_round_completions():
        assert done.rounds == 1, done
        disconnected += done.status == "disconnected"
    assert disconnected >= 2, disconnected


def COMPLETION_PROOF_MAP() -> tuple[np.ndarray, tuple[int, int]]:  # noqa: N802 - a constant
    """A 24x24 noise map (found by a search over seeds)."""
    rng = np.random.default_rng(398)
    obst = noise_map(rng, 24, 24, rng.uniform(0.35, 0.5))
    return obst, paper_bounds(obst.size)


@pytest.mark.parametrize("limit", ["MAX_FRACTIONAL", "MAX_LIVE_ARCS"])
def test_integral_completion_proves_what_the_roundings_do_not(
        monkeypatch: pytest.MonkeyPatch, limit: str) -> None:
    """The LP converges at 27.5 with five fractional values: the roundings grow to 29 (as
    the greedy repair with the local search does), the completion finds 28, which the LP's
    bound proves optimal. Either of its size limits at 0 leaves the roundings alone."""
    obst, bounds = COMPLETION_PROOF_MAP()
    result = repair_map(obst, bounds, time_limit=1.0)
    assert_valid(result, obst, bounds)
    assert result.optimal and result.method == "lp", result.message
    assert "integral completion over 5 values connected" in result.message, result.message
    monkeypatch.setattr(f"workers.repair._mip.{limit}", 0)  # roundings only
    monkeypatch.setattr("workers.repair._repair._BRANCH_SHARE", 0.0)  # (branch and cut finds 28 too)
    rounded = repair_map(obst, bounds, time_limit=1.0)
    assert rounded.hamming > result.hamming and rounded.lower_bound == result.hamming, \
        rounded.message


def test_completion_fits_counts_the_arcs_the_fixing_leaves_free(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The live arcs are the LP's arcs between nodes whose value is not fixed to 0:
    both arcs of every candidate edge between such nodes (none into a fixed root
    region) and, without one, the artificial root's arc to every such region. The
    completion fits at exactly that many and not at one fewer."""
    obst, bounds = COMPLETION_PROOF_MAP()
    graph, limits, _, upper, cands = contracted(obst, bounds)
    lp = CutLp(cands, limits, graph.total_free)
    out = lp.solve(500, 1e9, float("inf"), time.perf_counter() + 60.0)
    assert fractional_count(out.y) == 5
    kept = out.y >= 1e-6
    u, v = cands.edges.T
    between = kept[u] & kept[v]
    live = 2 * int(between.sum())
    if lp.rooted:
        live -= int(between[(u == 0) | (v == 0)].sum())
    else:
        live += int(kept[:cands.n_regions].sum())
    monkeypatch.setattr("workers.repair._mip.MAX_LIVE_ARCS", live)
    assert completion_fits(lp, out.y)
    monkeypatch.setattr("workers.repair._mip.MAX_LIVE_ARCS", live - 1)
    assert not completion_fits(lp, out.y)


# ------------------------------------------------------------------- branch and cut
def test_branch_and_cut_closes_on_the_exact_optimum() -> None:
    """Run to its end from the converged LP, branch and cut finds the DP's optimum and
    proves it (its bound is that optimum): on rooted and unrooted maps with and without
    binding count bounds, and on small noise maps whose LP optimum is fractional."""
    rng = np.random.default_rng(93)
    noise = [noise_map(rng, size, size, 0.5) for size in rng.integers(10, 14, size=80)]
    cases = lp_cases(91, 24) + [(obst, paper_bounds(obst.size)) for obst in noise]
    checked = fractional = 0
    for obst, bounds in cases:
        graph, limits, greedy, upper, cands = contracted(obst, bounds)
        if graph.n_regions < 2 or steiner_work(cands, cands.n_regions) > 3e8:
            continue
        lp = CutLp(cands, limits, graph.total_free)
        out = lp.solve(500, 1e9, float("inf"), time.perf_counter() + 60.0)
        exact = solve_steiner(cands, limits, graph.total_free, upper).cost
        tree = branch_and_cut(lp, graph, limits, upper, 1e9, 0.0, time.perf_counter() + 60.0)
        assert tree.status == "done" and tree.bound == exact, (tree, exact)
        if exact < upper:
            assert tree.choice is not None and cost_of(graph, limits, tree.choice) == exact
            assert ndimage.label(~realize(graph, limits, tree.choice))[1] == 1
        fractional += fractional_count(out.y) > 0
        checked += 1
    assert checked >= 40 and fractional >= 5, (checked, fractional)


def test_branch_and_cut_stops_at_its_work_limit_with_a_bound() -> None:
    """A work limit of a few nodes: stopped with nodes open, its bound (the least of
    theirs) at most the optimum found with no limit, and the same every time."""
    obst = noise_map(np.random.default_rng(371), 16, 16, 0.5)  # 5 nodes (a seed search)
    bounds = paper_bounds(obst.size)
    graph, limits, _, upper, cands = contracted(obst, bounds)
    far = time.perf_counter() + 60.0

    def search(seconds: float):
        lp = CutLp(cands, limits, graph.total_free)
        lp.solve(500, 1e9, float("inf"), far)
        return branch_and_cut(lp, graph, limits, upper, seconds, 1e-3, far)

    full = search(1e9)
    assert full.status == "done" and full.nodes >= 4, full
    runs = [search(full.seconds / 3) for _ in range(2)]
    assert runs[0].status == "work" and 0 < runs[0].nodes < full.nodes, (runs[0], full)
    assert runs[0].bound <= full.bound
    assert (runs[0].bound, runs[0].nodes, runs[0].choice) == \
        (runs[1].bound, runs[1].nodes, runs[1].choice)


def BRANCH_PROOF_MAP() -> tuple[np.ndarray, tuple[int, int]]:  # noqa: N802 - a constant
    """A 24x24 noise map whose converged LP is integral-valued below the optimum (found
    by a search over seeds)."""
    rng = np.random.default_rng(197)
    obst = noise_map(rng, 24, 24, rng.uniform(0.35, 0.5))
    return obst, paper_bounds(obst.size)


def test_branch_and_cut_proves_what_the_lp_bound_cannot(monkeypatch: pytest.MonkeyPatch) -> None:
    """The LP converges at 22.0 and the best repair is 23: only branching raises the
    bound to 23 (without it the repair stays unproved)."""
    obst, bounds = BRANCH_PROOF_MAP()
    result = repair_map(obst, bounds, time_limit=1.0)
    assert_valid(result, obst, bounds)
    assert result.optimal and "branch and cut done" in result.message, result.message
    lp_value = float(result.message.split("cut LP ")[1].split()[0])
    assert np.ceil(lp_value - 1e-5) < result.hamming, result.message
    monkeypatch.setattr("workers.repair._repair._BRANCH_SHARE", 0.0)
    unbranched = repair_map(obst, bounds, time_limit=1.0)
    assert not unbranched.optimal and unbranched.hamming == result.hamming, unbranched.message
