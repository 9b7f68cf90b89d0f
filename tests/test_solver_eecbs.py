"""Tests of the CBS/EECBS solver binary (solvers/build/bin/eecbs): validity, optimality, bounds."""

import heapq
import itertools
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import benchmark_files, solver_binary, write_instance
from mapf import SolverResult, free_components, read_map, read_scen, validate_paths

Cell = tuple[int, int]

# Hand-made instances where each enhancement matters: a pocket that lets two agents swap
# ends of a corridor (corridor reasoning), a goal inside another agent's only route
# (target reasoning), a crossing in open space (rectangle reasoning), a dead end.
HAND_MADE: dict[str, tuple[list[str], list[tuple[Cell, Cell]]]] = {
    "pocket": (["...", "@.@"], [((0, 0), (0, 2)), ((0, 2), (0, 0))]),
    "corridor": (["......", "@@.@@@"], [((0, 0), (0, 5)), ((0, 5), (0, 1))]),
    "target": ([".....", "@.@@@"], [((0, 0), (0, 4)), ((0, 2), (0, 1))]),
    "target_blocks": (["....", ".@..", "...."], [((0, 0), (0, 3)), ((0, 2), (0, 1)), ((2, 3), (0, 0))]),
    "rectangle": (["....", "....", "...."], [((0, 1), (2, 1)), ((1, 0), (1, 3))]),
    "open_cross": (["....", "....", "....", "...."], [((0, 0), (3, 3)), ((3, 0), (0, 3)), ((0, 3), (3, 0))]),
    "dead_end": (["@.@@", "....", "@.@@"], [((1, 0), (1, 3)), ((1, 3), (1, 0)), ((0, 1), (2, 1))]),
}

# Every enhancement switched off once (each must keep CBS optimal on its own).
VARIANTS = [
    [],
    ["--corridor-reasoning", "0"],
    ["--target-reasoning", "0"],
    ["--rectangle-reasoning", "0"],
    ["--bypass", "0"],
    ["--prioritize-conflicts", "0"],
    ["--heuristic", "zero"],
    ["--heuristic", "cg"],
]


@pytest.fixture(scope="module")
def eecbs() -> Path:
    """The built eecbs binary; fails (not skips) when it has not been built."""
    return solver_binary("eecbs")




def random_tiny(seed: int) -> tuple[list[str], list[tuple[Cell, Cell]]]:
    """A small random map (largest free component) with 2-3 agents, distinct starts/goals."""
    rng = np.random.default_rng(seed)
    height, width = int(rng.integers(2, 5)), int(rng.integers(3, 5))
    agents = 3 if height * width <= 12 else 2
    while True:
        obstacles = rng.random((height, width)) < 0.25
        labels, count = free_components(obstacles)
        if count == 0:
            continue
        sizes = [(labels == k).sum() for k in range(1, count + 1)]
        keep = labels == 1 + int(np.argmax(sizes))
        cells = [tuple(int(v) for v in cell) for cell in np.argwhere(keep)]
        if len(cells) >= agents + 2:
            break
    rows = ["".join("." if keep[r, c] else "@" for c in range(width)) for r in range(height)]
    starts = rng.permutation(len(cells))[:agents]
    goals = rng.permutation(len(cells))[:agents]
    return rows, [(cells[s], cells[g]) for s, g in zip(starts, goals)]


def brute_force_soc(rows: list[str], pairs: list[tuple[Cell, Cell]]) -> int | None:
    """Optimal sum of costs by Dijkstra over joint states (positions, which agents parked).

    An agent on its goal may park (free); parked agents stay forever; each step costs one
    per unparked agent, so an agent's cost is the time it parks. None if unsolvable.
    """
    height, width = len(rows), len(rows[0])
    free = {(r, c) for r in range(height) for c in range(width) if rows[r][c] == "."}
    moves = {cell: [cell] + [(cell[0] + dr, cell[1] + dc) for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0))
                             if (cell[0] + dr, cell[1] + dc) in free] for cell in free}
    goals = tuple(g for _, g in pairs)
    start = (tuple(s for s, _ in pairs), (False,) * len(pairs))
    best = {start: 0}
    heap = [(0, start)]
    while heap:
        cost, state = heapq.heappop(heap)
        if cost > best[state]:
            continue
        positions, parked = state
        if all(parked):
            return cost
        # Parking is a free transition for any agent standing on its goal.
        for agent, pos in enumerate(positions):
            if not parked[agent] and pos == goals[agent]:
                nxt = (positions, parked[:agent] + (True,) + parked[agent + 1:])
                if cost < best.get(nxt, 1 << 30):
                    best[nxt] = cost
                    heapq.heappush(heap, (cost, nxt))
        options = [[pos] if parked[a] else moves[pos] for a, pos in enumerate(positions)]
        step = cost + parked.count(False)
        for nxt_pos in itertools.product(*options):
            if len(set(nxt_pos)) < len(nxt_pos):
                continue
            if any(nxt_pos[i] == positions[j] and nxt_pos[j] == positions[i]
                   for i in range(len(pairs)) for j in range(i + 1, len(pairs))
                   if positions[i] != nxt_pos[i]):
                continue
            nxt = (tuple(nxt_pos), parked)
            if step < best.get(nxt, 1 << 30):
                best[nxt] = step
                heapq.heappush(heap, (step, nxt))
    return None


def run(binary: Path, map_path: Path, scen_path: Path, agents: int, out: Path, *extra: str,
        time_limit: float = 10.0, seed: int = 0) -> dict:
    """Run the solver and return its JSON output (checked against the result model)."""
    cmd = [str(binary), "--map", str(map_path), "--scen", str(scen_path), "--agents", str(agents),
           "--time-limit", str(time_limit), "--seed", str(seed), "--output", str(out), *extra]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    SolverResult.model_validate(data)
    return data


def check_valid(data: dict, obstacles: np.ndarray, starts: list[Cell], goals: list[Cell]) -> None:
    """The reported solution passes the independent validator and its SoC matches."""
    assert data["status"] == "solved", data["message"]
    paths = [[(y, x) for x, y in path] for path in data["paths"]]
    report = validate_paths(obstacles, starts, goals, paths)
    assert report.valid, report.reason
    assert report.agents_at_goal == len(starts)
    assert report.soc == data["soc"]


def tiny_cases() -> list[tuple[str, list[str], list[tuple[Cell, Cell]]]]:
    cases = [(name, rows, pairs) for name, (rows, pairs) in HAND_MADE.items()]
    cases += [(f"random{seed}", *random_tiny(seed)) for seed in range(10)]
    return cases


@pytest.mark.parametrize("name,rows,pairs", tiny_cases(), ids=[c[0] for c in tiny_cases()])
def test_cbs_matches_brute_force_optimum(eecbs: Path, tmp_path: Path, name: str, rows: list[str],
                                         pairs: list[tuple[Cell, Cell]]) -> None:
    optimum = brute_force_soc(rows, pairs)
    assert optimum is not None, f"{name} should be solvable"
    map_path, scen_path = write_instance(tmp_path, rows, pairs)
    obstacles = np.array([[ch == "@" for ch in row] for row in rows])
    starts, goals = [s for s, _ in pairs], [g for _, g in pairs]
    for variant in VARIANTS:
        data = run(eecbs, map_path, scen_path, len(pairs), tmp_path / "out.json",
                   "--suboptimality", "1", *variant)
        check_valid(data, obstacles, starts, goals)
        assert data["soc"] == optimum, f"{name} {variant}: soc {data['soc']} != optimum {optimum}"
        assert data["lower_bound"] <= optimum
        eecbs_data = run(eecbs, map_path, scen_path, len(pairs), tmp_path / "out.json",
                         "--suboptimality", "1.5", *variant)
        check_valid(eecbs_data, obstacles, starts, goals)
        assert eecbs_data["lower_bound"] <= optimum <= eecbs_data["soc"] <= 1.5 * eecbs_data["lower_bound"]




@pytest.mark.parametrize("name,agents", [("random-32-32-20", 40), ("maze-32-32-4", 15),
                                         ("room-32-32-4", 30), ("empty-32-32", 60)])
def test_benchmark_solutions_valid_and_bounded(eecbs: Path, tmp_path: Path, name: str, agents: int) -> None:
    map_path, scen_path = benchmark_files(name, tmp_path, "random-1")
    obstacles = read_map(map_path)
    entries = read_scen(scen_path)[:agents]
    starts, goals = [e.start for e in entries], [e.goal for e in entries]
    cbs = run(eecbs, map_path, scen_path, agents, tmp_path / "cbs.json", "--suboptimality", "1",
              time_limit=30)
    check_valid(cbs, obstacles, starts, goals)
    assert cbs["lower_bound"] == cbs["soc"]
    for w in (1.2, 1.5):
        data = run(eecbs, map_path, scen_path, agents, tmp_path / "w.json", "--suboptimality", str(w))
        check_valid(data, obstacles, starts, goals)
        assert data["lower_bound"] <= cbs["soc"] <= data["soc"] <= w * data["lower_bound"]
        assert data["counters"]["high_level_expanded"] >= 0
        assert data["counters"]["low_level_expanded"] > 0


def test_timeout_on_hard_instance(eecbs: Path, tmp_path: Path) -> None:
    map_path, scen_path = benchmark_files("random-32-32-20", tmp_path, "random-1")
    data = run(eecbs, map_path, scen_path, 150, tmp_path / "out.json", "--suboptimality", "1",
               time_limit=0.3)
    assert data["status"] == "timeout"
    assert data["paths"] is None and data["soc"] is None
    assert data["lower_bound"] is not None and data["lower_bound"] > 0
    assert data["counters"]["low_level_expanded"] > 0


def test_deadline_binds_inside_the_wdg_heuristic(eecbs: Path, tmp_path: Path) -> None:
    """With 200 agents most CPU goes to the pair searches of WDG; the limit still binds."""
    map_path, scen_path = benchmark_files("random-32-32-20", tmp_path, "random-1")
    data = run(eecbs, map_path, scen_path, 200, tmp_path / "out.json", "--suboptimality", "1",
               time_limit=2.0)
    assert data["status"] == "timeout"
    assert data["counters"]["pair_searches"] > 100
    assert data["cpu_seconds"] <= 2.0 + 0.5


def test_deterministic_for_a_seed(eecbs: Path, tmp_path: Path) -> None:
    map_path, scen_path = benchmark_files("maze-32-32-2", tmp_path, "even-1")
    runs = [run(eecbs, map_path, scen_path, 30, tmp_path / f"out{i}.json", "--suboptimality", "1.2",
                seed=7) for i in range(2)]
    assert runs[0]["status"] == "solved"
    assert runs[0]["paths"] == runs[1]["paths"]
    assert runs[0]["counters"] == runs[1]["counters"]


def test_no_solution_within_makespan_limit(eecbs: Path, tmp_path: Path) -> None:
    # Two agents swapping the ends of a two-cell corridor can never pass each other; the
    # makespan limit makes the constraint tree finite, so CBS proves it.
    map_path, scen_path = write_instance(tmp_path, [".."], [((0, 0), (0, 1)), ((0, 1), (0, 0))])
    for w in ("1", "1.5"):
        data = run(eecbs, map_path, scen_path, 2, tmp_path / "out.json", "--suboptimality", w,
                   "--makespan-limit", "6")
        assert data["status"] == "no_solution"
        assert data["paths"] is None


def test_rejects_bad_suboptimality(eecbs: Path, tmp_path: Path) -> None:
    map_path, scen_path = write_instance(tmp_path, ["..."], [((0, 0), (0, 2))])
    out = tmp_path / "out.json"
    proc = subprocess.run([str(eecbs), "--map", str(map_path), "--scen", str(scen_path), "--agents", "1",
                           "--output", str(out), "--suboptimality", "0.5"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert not out.exists()
