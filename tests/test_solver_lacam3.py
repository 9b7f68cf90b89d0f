"""Tests of the lacam3 (LaCAM*) solver binary: contract, validity, completeness, determinism."""

import json
import subprocess
from pathlib import Path

import pytest

from conftest import benchmark_files, solver_binary
from mapf import SolverResult, read_map, read_scen, validate_paths

# LaCAM's first solutions on the dense 32x32 mazes are long (maze-32-32-4 with 395 agents:
# makespan > 1000), so benchmark-scale tests lift the contract's default makespan limit.
NO_MAKESPAN_LIMIT = "1000000"

# The largest agent counts of the MAPF benchmark's random-1 scenarios used as the bar.
MAX_AGENT_CASES = [("maze-32-32-4", 395), ("random-32-32-20", 409), ("maze-32-32-2", 333)]


@pytest.fixture(scope="module")
def lacam3() -> Path:
    """The built binary; fails with the build command when it is missing."""
    return solver_binary("lacam3")


def run(binary: Path, out: Path, map_path: Path, scen_path: Path, agents: int,
        *extra: str, time_limit: float = 30.0) -> tuple[subprocess.CompletedProcess, dict | None]:
    """Run lacam3 on an instance; return the process and the parsed JSON output (if any)."""
    args = [str(binary), "--map", str(map_path), "--scen", str(scen_path), "--agents", str(agents),
            "--time-limit", str(time_limit), "--output", str(out), *extra]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=120, check=False)
    data = json.loads(out.read_text()) if out.exists() else None
    return proc, data


def write_instance(directory: Path, rows: list[str],
                   pairs: list[tuple[tuple[int, int], tuple[int, int]]]) -> tuple[Path, Path]:
    """Write a map (rows of '.'/'@') and a scen of ((row, col) start, (row, col) goal) pairs."""
    height, width = len(rows), len(rows[0])
    map_path = directory / "tiny.map"
    map_path.write_text(f"type octile\nheight {height}\nwidth {width}\nmap\n" + "\n".join(rows) + "\n")
    lines = ["version 1"]
    for (sr, sc), (gr, gc) in pairs:
        lines.append(f"0\ttiny.map\t{width}\t{height}\t{sc}\t{sr}\t{gc}\t{gr}\t1.0")
    scen_path = directory / "tiny.scen"
    scen_path.write_text("\n".join(lines) + "\n")
    return map_path, scen_path


def assert_valid(map_path: Path, scen_path: Path, data: dict) -> SolverResult:
    """Check the returned paths with the Python validator and compare its measures."""
    result = SolverResult.model_validate(data)
    entries = read_scen(scen_path)[: result.num_agents]
    report = validate_paths(read_map(map_path), [e.start for e in entries], [e.goal for e in entries],
                            result.paths_row_col())
    assert report.valid, report.reason
    assert report.agents_at_goal == result.agents_at_goal
    if result.status.value == "solved":
        assert report.agents_at_goal == result.num_agents
        assert (report.soc, report.makespan) == (result.soc, result.makespan)
        assert result.lower_bound is not None and result.soc >= result.lower_bound
    return result


def test_two_agents_swapping_on_two_cells_have_no_solution(lacam3: Path, tmp_path: Path) -> None:
    map_path, scen_path = write_instance(tmp_path, [".."], [((0, 0), (0, 1)), ((0, 1), (0, 0))])
    proc, data = run(lacam3, tmp_path / "out.json", map_path, scen_path, 2)
    assert proc.returncode == 0, proc.stderr
    assert data["status"] == "no_solution"
    assert data["paths"] is None and data["soc"] is None
    assert data["counters"]["search_exhausted"] == 1


def test_goal_in_another_component_is_no_solution(lacam3: Path, tmp_path: Path) -> None:
    map_path, scen_path = write_instance(tmp_path, ["..@.."], [((0, 0), (0, 4))])
    _, data = run(lacam3, tmp_path / "out.json", map_path, scen_path, 1)
    assert data["status"] == "no_solution"
    assert "cannot reach" in data["message"]


def test_swap_through_a_side_cell_is_solved(lacam3: Path, tmp_path: Path) -> None:
    # Corridor with one side pocket: the agents can only pass each other via the pocket.
    rows = ["....", "@.@@"]
    map_path, scen_path = write_instance(tmp_path, rows, [((0, 0), (0, 3)), ((0, 3), (0, 0))])
    _, data = run(lacam3, tmp_path / "out.json", map_path, scen_path, 2)
    assert data["status"] == "solved", data["message"]
    result = assert_valid(map_path, scen_path, data)
    assert result.first_solution_cpu_seconds is not None
    assert result.first_solution_cpu_seconds <= result.cpu_seconds


def test_makespan_limit_bounds_the_search(lacam3: Path, tmp_path: Path) -> None:
    map_path, scen_path = write_instance(tmp_path, ["....."], [((0, 0), (0, 4))])
    _, data = run(lacam3, tmp_path / "out.json", map_path, scen_path, 1, "--makespan-limit", "2")
    assert data["status"] == "makespan_limit"
    result = assert_valid(map_path, scen_path, data)
    assert all(len(path) <= 3 for path in result.paths)


def test_anytime_search_proves_optimality_on_a_small_instance(lacam3: Path, tmp_path: Path) -> None:
    # Two agents trading opposite corners of a ring: optimal SoC equals the distance bound.
    rows = ["...", ".@.", "..."]
    map_path, scen_path = write_instance(tmp_path, rows, [((0, 0), (2, 2)), ((2, 2), (0, 0))])
    _, data = run(lacam3, tmp_path / "out.json", map_path, scen_path, 2, "--anytime", time_limit=5.0)
    result = assert_valid(map_path, scen_path, data)
    assert result.status.value == "solved"
    assert result.counters["search_exhausted"] == 1
    assert result.counters["final_loss"] <= result.counters["initial_loss"]
    assert result.soc == result.lower_bound == 8


@pytest.mark.parametrize(("name", "agents"), MAX_AGENT_CASES)
def test_benchmark_maximum_agents_are_solved(lacam3: Path, tmp_path: Path, name: str,
                                            agents: int) -> None:
    map_path, scen_path = benchmark_files(name, tmp_path, "random-1")
    _, data = run(lacam3, tmp_path / "out.json", map_path, scen_path, agents,
                  "--makespan-limit", NO_MAKESPAN_LIMIT)
    assert data["status"] == "solved", data["message"]
    assert_valid(map_path, scen_path, data)


@pytest.mark.parametrize("extra", [
    ["--improve-time", "0.3"],
    ["--improve-time", "0.3", "--refiners", "2"],
    ["--improve-time", "0.3", "--refiners", "2", "--threads", "2"],
    ["--scatter", "--pibt-runs", "4", "--threads", "2"],
    ["--no-swap"],
])
def test_options_give_valid_solutions(lacam3: Path, tmp_path: Path, extra: list[str]) -> None:
    map_path, scen_path = benchmark_files("random-32-32-20", tmp_path, "random-1")
    _, data = run(lacam3, tmp_path / "out.json", map_path, scen_path, 150, *extra,
                  "--makespan-limit", NO_MAKESPAN_LIMIT)
    result = assert_valid(map_path, scen_path, data)
    assert result.status.value == "solved", result.message
    assert result.counters["final_loss"] <= result.counters["initial_loss"]


def test_improvement_does_not_worsen_the_loss(lacam3: Path, tmp_path: Path) -> None:
    map_path, scen_path = benchmark_files("maze-32-32-2", tmp_path, "random-1")
    _, data = run(lacam3, tmp_path / "out.json", map_path, scen_path, 100,
                  "--improve-time", "0.5", "--refiners", "1")
    result = assert_valid(map_path, scen_path, data)
    assert result.counters["refinements_applied"] >= 1
    assert result.counters["final_loss"] <= result.counters["initial_loss"]


def test_same_seed_gives_the_same_output(lacam3: Path, tmp_path: Path) -> None:
    map_path, scen_path = benchmark_files("maze-32-32-4", tmp_path, "random-1")
    outputs = []
    for k in range(2):
        _, data = run(lacam3, tmp_path / f"out{k}.json", map_path, scen_path, 200, "--seed", "7",
                      "--makespan-limit", NO_MAKESPAN_LIMIT)
        assert data["status"] == "solved"
        outputs.append((data["paths"], data["counters"]))
    assert outputs[0] == outputs[1]


@pytest.mark.parametrize(("flag", "value"), [("--pibt-runs", "0"), ("--restart-prob", "2"), ("--jump-prob", "-1"),
                                           ("--restart-prob", "nan")])
def test_bad_flag_value_exits_2_without_output(lacam3: Path, tmp_path: Path, flag: str, value: str) -> None:
    map_path, scen_path = write_instance(tmp_path, [".."], [((0, 0), (0, 1))])
    out = tmp_path / "out.json"
    proc, data = run(lacam3, out, map_path, scen_path, 1, flag, value)
    assert proc.returncode == 2
    assert data is None and flag.removeprefix("--") in proc.stderr


def test_a_plan_within_the_makespan_limit_is_found_when_the_least_loss_one_is_longer(lacam3: Path, tmp_path: Path) -> None:
    # Agent 0 waits on its goal in agent 1's way: the least-loss chain of configurations
    # found here takes 5 timesteps, a known chain 4 (found by a review: it said makespan_limit).
    map_path, scen_path = write_instance(tmp_path, ["....", "....", "@@@."], [((0, 1), (0, 1)), ((0, 0), (0, 3))])
    proc, data = run(lacam3, tmp_path / "out.json", map_path, scen_path, 2, "--makespan-limit", "4")
    assert proc.returncode == 0 and data["status"] == "solved", data["message"]
    assert data["makespan"] <= 4
    report = validate_paths(read_map(map_path), [(0, 1), (0, 0)], [(0, 1), (0, 3)],
                            [[(y, x) for x, y in path] for path in data["paths"]])
    assert report.valid and report.makespan == data["makespan"]
