"""Tests of the PBS solver binary (solvers/build/bin/pbs) against the Python validator."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import benchmark_files, released_map, solver_binary, write_instance
from mapf import SolverResult, free_components, read_map, read_scen, validate_paths

# Two agents swap the ends of a three-cell corridor with a one-cell pocket below its middle.
# Whichever agent has priority walks straight through and the other has nowhere to wait,
# so every priority order fails, yet the pocket makes the instance solvable.
POCKET_ROWS = ["...", "@.@"]
POCKET_PAIRS = [((0, 0), (0, 2)), ((0, 2), (0, 0))]
POCKET_SOLUTION = [
    [(0, 0), (0, 1), (1, 1), (1, 1), (0, 1), (0, 2)],
    [(0, 2), (0, 2), (0, 2), (0, 1), (0, 0)],
]


@pytest.fixture(scope="module")
def pbs() -> Path:
    """The built pbs binary; fails (not skips) when it has not been built."""
    return solver_binary("pbs")




def random_instance(directory: Path, size: int, density: float, agents: int,
                    seed: int) -> tuple[Path, Path]:
    """A random map (largest free component only) with distinct random starts and goals."""
    rng = np.random.default_rng(seed)
    obstacles = rng.random((size, size)) < density
    labels, count = free_components(obstacles)
    sizes = [(labels == k).sum() for k in range(1, count + 1)]
    keep = labels == 1 + int(np.argmax(sizes))
    rows = ["".join("." if keep[r, c] else "@" for c in range(size)) for r in range(size)]
    cells = np.argwhere(keep)
    picks = rng.choice(len(cells), size=2 * agents, replace=False)
    pairs = [(tuple(map(int, cells[picks[i]])), tuple(map(int, cells[picks[agents + i]])))
             for i in range(agents)]
    return write_instance(directory, rows, pairs, name=f"random{seed}")


def run_pbs(binary: Path, out: Path, map_path: Path, scen_path: Path, agents: int,
            time_limit: float = 20.0, seed: int = 0, makespan_limit: int = 1000) -> dict:
    """Run pbs on an instance and return its parsed JSON output."""
    proc = subprocess.run(
        [str(binary), "--map", str(map_path), "--scen", str(scen_path), "--agents", str(agents),
         "--time-limit", str(time_limit), "--makespan-limit", str(makespan_limit),
         "--seed", str(seed), "--output", str(out)],
        capture_output=True, text=True, timeout=120, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(out.read_text())


def assert_valid_solution(map_path: Path, scen_path: Path, data: dict) -> None:
    """The result is solved and its paths pass the independent Python validator."""
    result = SolverResult.model_validate(data)
    assert result.status.value == "solved", result.message
    entries = read_scen(scen_path)[: result.num_agents]
    report = validate_paths(read_map(map_path), [e.start for e in entries],
                            [e.goal for e in entries], result.paths_row_col())
    assert report.valid, report.reason
    assert report.agents_at_goal == result.num_agents
    assert report.soc == result.soc
    assert report.makespan == result.makespan


def test_solution_on_random_map_passes_validator(pbs: Path, tmp_path: Path) -> None:
    map_path, scen_path = random_instance(tmp_path, size=16, density=0.2, agents=30, seed=7)
    data = run_pbs(pbs, tmp_path / "out.json", map_path, scen_path, 30)
    assert_valid_solution(map_path, scen_path, data)
    assert data["solver"] == "pbs"
    assert data["counters"]["high_level_expanded"] >= 1
    assert data["counters"]["low_level_expanded"] > 0


def test_target_conflict_forces_the_goal_holder_aside(pbs: Path, tmp_path: Path) -> None:
    # Agent 0 stops in the middle of agent 1's only route; it must dodge into the pocket
    # and come back, which a planner that ignored target conflicts would get wrong.
    map_path, scen_path = write_instance(tmp_path, [".....", "@@.@@"],
                                         [((0, 1), (0, 2)), ((0, 0), (0, 4))])
    data = run_pbs(pbs, tmp_path / "out.json", map_path, scen_path, 2)
    assert_valid_solution(map_path, scen_path, data)
    assert (1, 2) in [tuple(cell) for cell in SolverResult.model_validate(data).paths_row_col()[0]]


def test_pocket_swap_is_no_solution_although_solvable(pbs: Path, tmp_path: Path) -> None:
    map_path, scen_path = write_instance(tmp_path, POCKET_ROWS, POCKET_PAIRS)
    # The instance is solvable: a hand-made plan passes the validator ...
    entries = read_scen(scen_path)
    report = validate_paths(read_map(map_path), [e.start for e in entries],
                            [e.goal for e in entries], POCKET_SOLUTION)
    assert report.valid, report.reason
    # ... but PBS, being incomplete, exhausts its priority tree.
    data = run_pbs(pbs, tmp_path / "out.json", map_path, scen_path, 2)
    assert data["status"] == "no_solution"
    assert data["paths"] is None and data["soc"] is None
    assert data["counters"]["high_level_expanded"] == 1  # the root; both children pruned


def test_truly_unsolvable_corridor_swap_is_no_solution(pbs: Path, tmp_path: Path) -> None:
    map_path, scen_path = write_instance(tmp_path, ["....."], [((0, 0), (0, 4)), ((0, 4), (0, 0))])
    data = run_pbs(pbs, tmp_path / "out.json", map_path, scen_path, 2)
    assert data["status"] == "no_solution"


def test_makespan_limit_bounds_path_length(pbs: Path, tmp_path: Path) -> None:
    map_path, scen_path = write_instance(tmp_path, ["......"], [((0, 0), (0, 5))])
    assert run_pbs(pbs, tmp_path / "a.json", map_path, scen_path, 1, makespan_limit=5)["status"] == "solved"
    short = run_pbs(pbs, tmp_path / "b.json", map_path, scen_path, 1, makespan_limit=4)
    assert short["status"] == "no_solution"
    assert "makespan limit" in short["message"]


def test_tiny_time_limit_reports_timeout(pbs: Path, tmp_path: Path) -> None:
    map_path, scen_path = random_instance(tmp_path, size=16, density=0.2, agents=30, seed=7)
    data = run_pbs(pbs, tmp_path / "out.json", map_path, scen_path, 30, time_limit=1e-6)
    assert data["status"] == "timeout"
    assert data["paths"] is None and data["soc"] is None


def test_same_seed_same_output(pbs: Path, tmp_path: Path) -> None:
    map_path, scen_path = random_instance(tmp_path, size=16, density=0.25, agents=40, seed=11)
    runs = [run_pbs(pbs, tmp_path / f"out{i}.json", map_path, scen_path, 40, seed=5) for i in range(2)]
    for run in runs:
        run.pop("cpu_seconds")
        run.pop("first_solution_cpu_seconds")
    assert runs[0] == runs[1]
    assert runs[0]["status"] == "solved"


def test_benchmark_maze_solution_passes_validator(pbs: Path, tmp_path: Path) -> None:
    map_path, scen_path = benchmark_files("maze-32-32-2", tmp_path, "random-1")
    data = run_pbs(pbs, tmp_path / "out.json", map_path, scen_path, 40)
    assert_valid_solution(map_path, scen_path, data)


def test_released_corridor_map_is_no_solution(pbs: Path, tmp_path: Path) -> None:
    # The paper's PBS archive cell 35_53: long corridors with one-tile entries, on which
    # PBS reports no solution rather than running out of time.
    released = released_map("PBS", "35_53")
    pairs = list(zip(*released.instance(0)))
    map_path, scen_path = write_instance(tmp_path, released.record["layout"], pairs, name="released")
    data = run_pbs(pbs, tmp_path / "out.json", map_path, scen_path, len(pairs))
    assert data["status"] == "no_solution", data["message"]


def test_both_low_level_rules_give_valid_solutions_and_search_differently(pbs: Path, tmp_path: Path) -> None:
    map_path, scen_path = random_instance(tmp_path, size=16, density=0.2, agents=40, seed=1)
    counters = {}
    for rules in ("reference", "exact"):
        out = tmp_path / f"{rules}.json"
        proc = subprocess.run([str(pbs), "--map", str(map_path), "--scen", str(scen_path), "--agents", "40",
                               "--time-limit", "20", "--output", str(out), "--low-level", rules],
                              capture_output=True, text=True, timeout=120, check=False)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        data = json.loads(out.read_text())
        assert_valid_solution(map_path, scen_path, data)
        counters[rules] = data["counters"]["low_level_expanded"]
    assert counters["reference"] != counters["exact"]  # the flag reaches the low level
    refused = subprocess.run([str(pbs), "--map", str(map_path), "--scen", str(scen_path), "--agents", "40",
                              "--output", str(tmp_path / "x.json"), "--low-level", "fast"], capture_output=True, text=True)  # fmt: skip
    assert refused.returncode == 2 and "--low-level must be reference or exact" in refused.stderr
    assert not (tmp_path / "x.json").exists()
