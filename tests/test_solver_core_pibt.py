"""Tests of the C++ solver core (via the real pibt binary) and of the PIBT solver itself."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import benchmark_files, solver_binary, write_instance
from mapf import SolverResult, bfs_distances, format_map, read_map, read_scen, validate_paths

RESULT_KEYS = {
    "solver", "status", "message", "num_agents", "cpu_seconds",
    "first_solution_cpu_seconds", "soc", "makespan", "agents_at_goal",
    "lower_bound", "counters", "paths",
}


@pytest.fixture(scope="module")
def pibt() -> Path:
    """The built pibt binary; fails (not skips) when it has not been built."""
    return solver_binary("pibt")


def run_solver(binary: Path, out: Path, *args: str) -> tuple[subprocess.CompletedProcess, dict | None]:
    """Run the binary with `args` plus --output; return the process and parsed JSON (if any)."""
    proc = subprocess.run(
        [str(binary), *args, "--output", str(out)],
        capture_output=True, text=True, timeout=120, check=False,
    )
    data = json.loads(out.read_text()) if out.exists() else None
    return proc, data




def check_against_validator(map_path: Path, scen_path: Path, data: dict) -> None:
    """Validate the returned paths with the Python validator and compare its measures."""
    result = SolverResult.model_validate(data)
    n = result.num_agents
    entries = read_scen(scen_path)[:n]
    report = validate_paths(
        read_map(map_path), [e.start for e in entries], [e.goal for e in entries],
        result.paths_row_col(),
    )
    assert report.valid, report.reason
    assert report.agents_at_goal == result.agents_at_goal
    if result.status.value == "solved":
        assert report.agents_at_goal == n
        assert report.soc == result.soc
        assert report.makespan == result.makespan


def common_args(map_path: Path, scen_path: Path, agents: int, seed: int = 0,
                time_limit: float = 30.0, makespan_limit: int = 1000) -> list[str]:
    return ["--map", str(map_path), "--scen", str(scen_path), "--agents", str(agents),
            "--time-limit", str(time_limit), "--makespan-limit", str(makespan_limit),
            "--seed", str(seed)]


@pytest.fixture()
def open_instance(tmp_path: Path) -> tuple[Path, Path]:
    """A 5x6 map with a wall and four agents crossing it."""
    rows = ["......", ".@@@..", "......", "..@...", "......"]
    pairs = [((0, 0), (4, 5)), ((4, 5), (0, 0)), ((2, 0), (2, 5)), ((2, 5), (2, 0))]
    return write_instance(tmp_path, rows, pairs)


def test_core_self_test_passes(tmp_path):
    """The C++ checks of grid, readers, validator, options, JSON and run_solver."""
    proc = subprocess.run([str(solver_binary("mapf_core_test")), str(tmp_path)], capture_output=True, text=True,
                          timeout=60, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "FAIL" not in proc.stdout


# --- command-line contract -------------------------------------------------------------

@pytest.mark.parametrize("extra", [
    ["--no-such-flag", "1"],
    ["--agents", "abc"],
    ["--time-limit", "-1"],
    ["--time-limit", "nan"],
    ["--seed", "-3"],
    ["--makespan-limit", "0"],
    ["positional"],
])
def test_bad_command_line_exits_2_without_output(pibt, open_instance, tmp_path, extra):
    map_path, scen_path = open_instance
    out = tmp_path / "out.json"
    proc, data = run_solver(pibt, out, *common_args(map_path, scen_path, 2), *extra)
    assert proc.returncode == 2
    assert proc.stderr.strip()
    assert data is None


def test_missing_required_flag_exits_2(pibt, open_instance, tmp_path):
    map_path, _ = open_instance
    out = tmp_path / "out.json"
    proc, data = run_solver(pibt, out, "--map", str(map_path), "--agents", "2")
    assert proc.returncode == 2 and "--scen" in proc.stderr and data is None


@pytest.mark.parametrize("which", ["map", "scen"])
def test_missing_file_exits_2(pibt, open_instance, tmp_path, which):
    map_path, scen_path = open_instance
    if which == "map":
        map_path = tmp_path / "absent.map"
    else:
        scen_path = tmp_path / "absent.scen"
    out = tmp_path / "out.json"
    proc, data = run_solver(pibt, out, *common_args(map_path, scen_path, 2))
    assert proc.returncode == 2
    assert "absent" in proc.stderr and data is None


def test_too_many_agents_exits_2(pibt, open_instance, tmp_path):
    map_path, scen_path = open_instance
    out = tmp_path / "out.json"
    proc, data = run_solver(pibt, out, *common_args(map_path, scen_path, 5))
    assert proc.returncode == 2
    assert "4 rows" in proc.stderr and data is None


@pytest.mark.parametrize("problem, rows, pairs", [
    ("start on an obstacle", ["...", ".@.", "..."], [((1, 1), (0, 0))]),
    ("duplicate start", ["...", "...", "..."], [((0, 0), (2, 2)), ((0, 0), (2, 1))]),
    ("goal outside", ["...", "...", "..."], [((0, 0), (5, 5))]),
])
def test_bad_scenario_exits_2(pibt, tmp_path, problem, rows, pairs):
    map_path, scen_path = write_instance(tmp_path, rows, pairs)
    out = tmp_path / "out.json"
    proc, data = run_solver(pibt, out, *common_args(map_path, scen_path, len(pairs)))
    assert proc.returncode == 2, problem
    assert data is None


def test_scenario_size_mismatch_exits_2(pibt, tmp_path):
    map_path, _ = write_instance(tmp_path, ["....", "...."], [((0, 0), (1, 3))])
    scen_path = tmp_path / "other.scen"
    scen_path.write_text("version 1\n0\ttiny.map\t5\t2\t0\t0\t3\t1\t4\n")
    out = tmp_path / "out.json"
    proc, data = run_solver(pibt, out, *common_args(map_path, scen_path, 1))
    assert proc.returncode == 2 and "does not match" in proc.stderr and data is None


def test_malformed_map_exits_2(pibt, tmp_path):
    _, scen_path = write_instance(tmp_path, ["....", "...."], [((0, 0), (1, 3))])
    map_path = tmp_path / "short.map"
    map_path.write_text("type octile\nheight 3\nwidth 4\nmap\n....\n....\n")
    out = tmp_path / "out.json"
    proc, data = run_solver(pibt, out, *common_args(map_path, scen_path, 1))
    assert proc.returncode == 2 and "rows" in proc.stderr and data is None


def test_unwritable_output_exits_2(pibt, open_instance, tmp_path):
    map_path, scen_path = open_instance
    out = tmp_path / "no-such-dir" / "out.json"
    proc, _ = run_solver(pibt, out, *common_args(map_path, scen_path, 2))
    assert proc.returncode == 2 and not out.exists()


def test_help_exits_0(pibt):
    proc = subprocess.run([str(pibt), "--help"], capture_output=True, text=True, check=False)
    assert proc.returncode == 0 and "--makespan-limit" in proc.stdout


# --- file formats ----------------------------------------------------------------------

def test_crlf_map_and_spaced_tab_scen_are_read(pibt, tmp_path):
    map_path = tmp_path / "crlf.map"
    map_path.write_bytes(b"type octile\r\nHeight 3\r\nwidth 4  \r\nmap\r\n....  \r\n.@T.\r\n....\r\n\r\n")
    scen_path = tmp_path / "crlf.scen"
    scen_path.write_bytes(b"version 1\r\n0\tcrlf.map\t4\t3\t0\t0\t3\t2\t5 \r\n"
                          b"0\tcrlf.map\t4\t3\t3\t2\t0\t0\t5\r\n")
    out = tmp_path / "out.json"
    proc, data = run_solver(pibt, out, *common_args(map_path, scen_path, 2))
    assert proc.returncode == 0, proc.stderr
    assert data["status"] == "solved"
    for path in data["paths"]:
        assert [2, 1] not in path and [1, 1] not in path  # T and @ are blocked
    check_against_validator(map_path, scen_path, data)


def test_json_keys_and_types(pibt, open_instance, tmp_path):
    map_path, scen_path = open_instance
    out = tmp_path / "out.json"
    proc, data = run_solver(pibt, out, *common_args(map_path, scen_path, 4))
    assert proc.returncode == 0, proc.stderr
    assert set(data) == RESULT_KEYS
    assert data["solver"] == "pibt" and data["status"] == "solved" and data["message"] == ""
    assert data["num_agents"] == 4 and data["agents_at_goal"] == 4
    assert isinstance(data["cpu_seconds"], float) and data["cpu_seconds"] >= 0
    assert data["first_solution_cpu_seconds"] == data["cpu_seconds"]
    assert isinstance(data["soc"], int) and isinstance(data["makespan"], int)
    assert data["lower_bound"] is None
    assert set(data["counters"]) == {"steps"} and data["counters"]["steps"] == data["makespan"]
    assert len(data["paths"]) == 4
    assert all(isinstance(v, int) for path in data["paths"] for cell in path for v in cell)
    assert not list(tmp_path.glob("out.json.tmp*"))
    check_against_validator(map_path, scen_path, data)


# --- PIBT behaviour on small instances --------------------------------------------------

def test_agents_already_at_goals_cost_zero(pibt, tmp_path):
    map_path, scen_path = write_instance(tmp_path, ["...", "..."], [((0, 0), (0, 0)), ((1, 2), (1, 2))])
    proc, data = run_solver(pibt, tmp_path / "out.json", *common_args(map_path, scen_path, 2))
    assert proc.returncode == 0
    assert data["status"] == "solved" and data["soc"] == 0 and data["makespan"] == 0
    assert data["paths"] == [[[0, 0]], [[2, 1]]]


def test_single_agent_follows_a_shortest_path(pibt, tmp_path):
    rows = [".....", "@@@@.", ".....", ".@@@@", "....."]
    map_path, scen_path = write_instance(tmp_path, rows, [((0, 0), (4, 4))])
    proc, data = run_solver(pibt, tmp_path / "out.json", *common_args(map_path, scen_path, 1))
    assert data["status"] == "solved"
    expected = int(bfs_distances(read_map(map_path), (0, 0))[4, 4])
    assert data["soc"] == expected == 16


@pytest.mark.parametrize("seed", range(6))
def test_priority_inheritance_pushes_an_agent_off_its_goal(pibt, tmp_path, seed):
    # Agent 1 sits on its goal in the middle of agent 0's only shortest path; agent 0
    # has priority, so agent 1 must be pushed aside and come back.
    map_path, scen_path = write_instance(tmp_path, ["...", "...", "..."],
                                         [((0, 1), (2, 1)), ((1, 1), (1, 1))])
    proc, data = run_solver(pibt, tmp_path / "out.json",
                            *common_args(map_path, scen_path, 2, seed=seed))
    assert data["status"] == "solved", data["message"]
    assert data["paths"][0][:3] == [[1, 0], [1, 1], [1, 2]]
    assert len(data["paths"][1]) > 1 and data["paths"][1][1] != [1, 1]
    check_against_validator(map_path, scen_path, data)


def test_unreachable_goal_is_no_solution(pibt, tmp_path):
    map_path, scen_path = write_instance(tmp_path, ["..@..", "..@.."], [((0, 0), (0, 4))])
    proc, data = run_solver(pibt, tmp_path / "out.json", *common_args(map_path, scen_path, 1))
    assert proc.returncode == 0
    assert data["status"] == "no_solution" and "cannot reach" in data["message"]
    assert data["soc"] is None and data["paths"] is None


def test_makespan_limit_returns_partial_paths(pibt, tmp_path):
    rows = ["." * 12]
    map_path, scen_path = write_instance(tmp_path, rows, [((0, 0), (0, 11)), ((0, 11), (0, 10))])
    # Agent 1 blocks agent 0's goal direction; a limit of 3 steps cannot finish.
    proc, data = run_solver(pibt, tmp_path / "out.json",
                            *common_args(map_path, scen_path, 2, makespan_limit=3))
    assert data["status"] == "makespan_limit"
    assert data["soc"] is None and data["makespan"] is None
    assert data["first_solution_cpu_seconds"] is None
    assert all(len(path) == 4 for path in data["paths"])
    assert data["counters"]["steps"] == 3
    check_against_validator(map_path, scen_path, data)


def test_tiny_time_limit_is_timeout_without_paths(pibt, tmp_path):
    # 100 agents on a 150x150 grid: their distance tables alone take far more than 1 us.
    rows = ["." * 150] * 150
    pairs = [((i, 0), (149 - i, 149)) for i in range(100)]
    map_path, scen_path = write_instance(tmp_path, rows, pairs, name="big")
    proc, data = run_solver(pibt, tmp_path / "out.json",
                            *common_args(map_path, scen_path, 100, time_limit=1e-6))
    assert proc.returncode == 0
    assert data["status"] == "timeout" and data["soc"] is None
    # No paths: the contract reads none for a timeout, and writing them cost CPU past the limit.
    assert data["paths"] is None and data["agents_at_goal"] == 0


def test_generated_map_roundtrip_with_format_map(pibt, tmp_path):
    rng = np.random.default_rng(7)
    obstacles = rng.random((20, 20)) < 0.2
    free = np.argwhere(~obstacles)
    picks = rng.choice(len(free), size=40, replace=False)
    pairs = []
    for k in range(20):
        start, goal = tuple(free[picks[k]]), tuple(free[picks[20 + k]])
        if bfs_distances(obstacles, start)[goal] >= 0:
            pairs.append((start, goal))
    map_path = tmp_path / "gen.map"
    map_path.write_text(format_map(obstacles))
    _, scen_path = write_instance(tmp_path, ["." * 20] * 20, pairs, name="gen")
    proc, data = run_solver(pibt, tmp_path / "out.json",
                            *common_args(map_path, scen_path, len(pairs)))
    assert proc.returncode == 0, proc.stderr
    assert data["status"] in {"solved", "makespan_limit"}
    check_against_validator(map_path, scen_path, data)


# --- benchmark maps ---------------------------------------------------------------------

def strip_cpu(data: dict) -> dict:
    return {k: v for k, v in data.items() if k not in ("cpu_seconds", "first_solution_cpu_seconds")}


def test_deterministic_per_seed(pibt, tmp_path):
    map_path, scen_path = benchmark_files("random-32-32-10", tmp_path, "random-1")
    runs = []
    for k, seed in enumerate([3, 3, 4, 5, 6]):
        _, data = run_solver(pibt, tmp_path / f"out{k}.json",
                             *common_args(map_path, scen_path, 200, seed=seed))
        runs.append(strip_cpu(data))
    assert runs[0] == runs[1]
    assert any(run["paths"] != runs[0]["paths"] for run in runs[2:])


@pytest.mark.parametrize("name, scen, agents", [
    ("empty-32-32", "random-1", 400),
    ("random-32-32-10", "random-1", 150),
    ("maze-128-128-10", "random-1", 1000),
])
def test_solves_benchmark_instances(pibt, tmp_path, name, scen, agents):
    map_path, scen_path = benchmark_files(name, tmp_path, scen)
    proc, data = run_solver(pibt, tmp_path / "out.json", *common_args(map_path, scen_path, agents))
    assert proc.returncode == 0, proc.stderr
    assert data["status"] == "solved", data["message"]
    assert data["agents_at_goal"] == agents
    check_against_validator(map_path, scen_path, data)


@pytest.mark.parametrize("name, agents", [("maze-32-32-2", 300), ("maze-32-32-4", 395)])
def test_dense_mazes_hit_the_makespan_limit(pibt, tmp_path, name, agents):
    map_path, scen_path = benchmark_files(name, tmp_path, "random-1")
    proc, data = run_solver(pibt, tmp_path / "out.json", *common_args(map_path, scen_path, agents))
    assert proc.returncode == 0, proc.stderr
    assert data["status"] == "makespan_limit"
    assert data["counters"]["steps"] == 1000
    assert all(len(path) == 1001 for path in data["paths"])
    assert 0 < data["agents_at_goal"] < agents
    check_against_validator(map_path, scen_path, data)
