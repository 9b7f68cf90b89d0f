"""Tests of the adapters for the reference EECBS, PBS, lacam3 and pibt2 programs, against fakes.

The fakes in tests/fakes/ mimic each program's command line and output files (the real
programs are not built in CI); they move every agent along its own BFS path.
"""

import json
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from mapf import ScenarioEntry, SolverResult, format_scen, parse_map, validate_paths
from workers import SolverCommand, run_instance
from workers.adapters import ADAPTER_KINDS, AdapterSpec
from workers.adapters.cli import main

FAKES = Path(__file__).parent / "fakes"
_FAKE_PROGRAMS = {
    "eecbs": ("fake_li.py", "eecbs"),
    "pbs": ("fake_li.py", "pbs"),
    "lacam3": ("fake_lacam3.py",),
    "pibt2": ("fake_pibt2.py",),
}
# The runtime each fake reports, in the program's own unit, as the adapter should pass it on.
_REPORTED_SECONDS = {"eecbs": 0.012345, "pbs": 0.012345, "lacam3": 0.012, "pibt2": 0.003}
# 3 rows x 5 columns, not square, so that a (row, col) / (x, y) mix-up leaves the map;
# the `G` (free for MovingAI, blocked for EECBS and PBS) must be normalised away.
_MAP_TEXT = "type octile\nheight 3\nwidth 5\nmap\n.....\n.@@@.\n..G..\n"
_ENTRIES = [
    ScenarioEntry(0, "tiny.map", 5, 3, (0, 0), (0, 4), 4.0),  # along the top row
    ScenarioEntry(0, "tiny.map", 5, 3, (2, 4), (2, 0), 4.0),  # along the bottom row
    ScenarioEntry(0, "tiny.map", 5, 3, (0, 4), (0, 0), 4.0),  # swaps with agent 0
]


def _instance(tmp_path: Path) -> tuple[Path, Path]:
    map_path, scen_path = tmp_path / "tiny.map", tmp_path / "tiny.scen"
    map_path.write_text(_MAP_TEXT)
    scen_path.write_text(format_scen(_ENTRIES))
    return map_path, scen_path


def _program(tmp_path: Path, kind: str, mode: str) -> Path:
    """An executable that runs the fake of ``kind`` in ``mode`` (what the adapter sees as the binary)."""
    script, *prefix = _FAKE_PROGRAMS[kind]
    words = [sys.executable, str(FAKES / script), *prefix]
    wrapper = tmp_path / f"{kind}-{mode}"
    env = f"QDM_FAKE_MODE={mode} QDM_FAKE_LOG={shlex.quote(str(_log_path(tmp_path, kind)))}"
    wrapper.write_text(f'#!/bin/sh\n{env} exec {" ".join(shlex.quote(w) for w in words)} "$@"\n')
    wrapper.chmod(0o755)
    return wrapper


def _log_path(tmp_path: Path, kind: str) -> Path:
    return tmp_path / f"{kind}-log.json"


def _contract_flags(tmp_path: Path, agents: int = 2, time_limit: float = 1.2, makespan_limit: int = 100) -> list[str]:
    map_path, scen_path = _instance(tmp_path)
    return [
        "--map", str(map_path), "--scen", str(scen_path), "--agents", str(agents),
        "--time-limit", str(time_limit), "--makespan-limit", str(makespan_limit), "--seed", "7",
        "--output", str(tmp_path / "out.json"),
    ]  # fmt: skip


def _run(tmp_path: Path, kind: str, mode: str = "solved", extra: str = "", **flags) -> dict:
    """Run the adapter in-process on the tiny instance; return its JSON (exit code 0 asserted)."""
    argv = ["--kind", kind, "--binary", str(_program(tmp_path, kind, mode)), f"--extra={extra}"]
    assert main(argv + _contract_flags(tmp_path, **flags)) == 0
    result = json.loads((tmp_path / "out.json").read_text())
    SolverResult.model_validate(result)
    return result


def _fake_log(tmp_path: Path, kind: str) -> dict:
    return json.loads(_log_path(tmp_path, kind).read_text())


# --- translation of the contract's flags -------------------------------------------------


def test_eecbs_gets_its_own_flags_and_the_extras(tmp_path):
    _run(tmp_path, "eecbs", extra="--suboptimality 1.5")
    argv = _fake_log(tmp_path, "eecbs")["argv"]
    assert argv[0] == "-m" and argv[1].endswith("/map.map")
    assert argv[2] == "-a" and argv[3].endswith("/instance.scen")
    assert argv[4:] == ["-k", "2", "-t", "1.2", "-o", "stats.csv", "--outputPaths=paths.txt", "--suboptimality", "1.5"]


def test_pbs_gets_the_same_command_line(tmp_path):
    _run(tmp_path, "pbs")
    assert _fake_log(tmp_path, "pbs")["argv"][4:] == ["-k", "2", "-t", "1.2", "-o", "stats.csv", "--outputPaths=paths.txt"]


def test_the_program_reads_a_normalised_copy_of_the_instance(tmp_path):
    _run(tmp_path, "eecbs", agents=2)
    log = _fake_log(tmp_path, "eecbs")
    assert "G" not in log["map"] and parse_map(log["map"]).tolist() == parse_map(_MAP_TEXT).tolist()
    rows = log["scen"].splitlines()
    assert rows[0] == "version 1" and len(rows) == 3  # exactly N rows
    assert rows[1].split("\t")[1:8] == ["map.map", "5", "3", "0", "0", "4", "0"]


def test_lacam3_gets_whole_seconds_rounded_up_and_the_seed(tmp_path):
    _run(tmp_path, "lacam3", time_limit=1.2)
    argv = _fake_log(tmp_path, "lacam3")["argv"]
    assert argv[0] == "-m" and argv[2] == "-i"
    assert argv[4:] == ["-N", "2", "-t", "2", "-s", "7", "-o", "result.txt", "-v", "2"]


def test_pibt2_gets_an_instance_file_that_finds_the_map_through_its_map_directory(tmp_path):
    result = _run(tmp_path, "pibt2", time_limit=1.2, makespan_limit=50)
    assert result["status"] == "solved"  # the fake opened map_file prefixed with its own directory
    log = _fake_log(tmp_path, "pibt2")
    assert log["argv"][0] == "-i" and log["argv"][2:] == ["-s", "PIBT", "-o", "result.txt"]
    lines = log["instance"].splitlines()
    assert lines[0].startswith("map_file=../../") and lines[0].endswith("/map.map")
    assert lines[1:6] == ["agents=2", "seed=7", "random_problem=0", "max_timestep=50", "max_comp_time=1200"]
    assert lines[6:] == ["0,0,4,0", "4,2,0,2"]  # sx,sy,gx,gy: x is the column


def test_pibt2_solver_can_be_chosen_by_the_extras(tmp_path):
    _run(tmp_path, "pibt2", extra="-s PIBT_PLUS")
    assert _fake_log(tmp_path, "pibt2")["argv"][2:] == ["-o", "result.txt", "-s", "PIBT_PLUS"]


# --- parsing of the programs' outputs ------------------------------------------------------


@pytest.mark.parametrize("kind", ADAPTER_KINDS)
def test_a_solution_becomes_valid_contract_paths(tmp_path, kind):
    result = _run(tmp_path, kind)
    assert result["status"] == "solved" and result["message"] == ""
    assert result["solver"] == kind and result["num_agents"] == 2
    assert result["cpu_seconds"] == pytest.approx(_REPORTED_SECONDS[kind])
    assert result["first_solution_cpu_seconds"] is not None
    assert result["paths"][0][:2] == [[0, 0], [1, 0]] and result["paths"][1][0] == [4, 2]  # [x, y]
    paths = SolverResult.model_validate(result).paths_row_col()
    report = validate_paths(parse_map(_MAP_TEXT), [e.start for e in _ENTRIES[:2]], [e.goal for e in _ENTRIES[:2]], paths)
    assert report.valid, report.reason
    assert (result["soc"], result["makespan"], result["agents_at_goal"]) == (report.soc, report.makespan, 2) == (8, 4, 2)
    assert result["lower_bound"] == 8


@pytest.mark.parametrize("kind", ADAPTER_KINDS)
def test_a_timeout_is_reported_as_timeout_without_paths(tmp_path, kind):
    result = _run(tmp_path, kind, "timeout")
    assert result["status"] == "timeout", result["message"]
    assert result["paths"] is None and result["soc"] is None and result["agents_at_goal"] == 0
    assert result["first_solution_cpu_seconds"] is None


@pytest.mark.parametrize("kind", ["eecbs", "pbs", "lacam3"])
def test_an_exhausted_search_is_no_solution(tmp_path, kind):
    result = _run(tmp_path, kind, "no_solution")
    assert result["status"] == "no_solution", result["message"]
    assert result["paths"] is None


@pytest.mark.parametrize("kind", ["eecbs", "pbs"])
def test_unconnected_start_and_goal_is_no_solution(tmp_path, kind):
    result = _run(tmp_path, kind, "disconnected")
    assert result["status"] == "no_solution" and "not connected" in result["message"]


def test_li_counters_and_lower_bound_come_from_the_stats(tmp_path):
    result = _run(tmp_path, "eecbs")
    expected = {"high_level_expanded": 7, "high_level_generated": 9, "low_level_expanded": 123, "low_level_generated": 150}
    assert result["counters"] == expected


def test_li_stdout_result_line_stands_in_for_a_missing_stats_file(tmp_path):
    result = _run(tmp_path, "pbs", "no_csv")
    assert result["status"] == "solved" and result["cpu_seconds"] == pytest.approx(0.012345)
    assert result["counters"] == {"high_level_expanded": 7, "low_level_expanded": 123}


def test_lacam3_reports_its_time_to_first_solution_and_counters(tmp_path):
    result = _run(tmp_path, "lacam3")
    assert result["first_solution_cpu_seconds"] == pytest.approx(0.005)
    assert result["counters"] == {"high_level_expanded": 42, "high_level_generated": 17, "low_level_generated": 99}


def test_lacam3_first_solution_after_a_fractional_limit_is_a_timeout(tmp_path):
    result = _run(tmp_path, "lacam3", "late", time_limit=1.2)  # -t 2; first solution at 1.8 s
    assert result["status"] == "timeout" and "after the time limit" in result["message"]


def test_lacam3_without_a_status_word_is_taken_as_a_timeout(tmp_path):
    assert _run(tmp_path, "lacam3", "quiet")["status"] == "timeout"


def test_pibt2_stuck_at_the_step_limit_is_makespan_limit_with_partial_paths(tmp_path):
    result = _run(tmp_path, "pibt2", "stuck", makespan_limit=6)
    assert result["status"] == "makespan_limit" and result["agents_at_goal"] == 0
    assert [len(path) for path in result["paths"]] == [7, 7] and result["counters"] == {"steps": 6}
    assert result["soc"] is None and result["makespan"] is None


@pytest.mark.parametrize("kind", ["eecbs", "lacam3"])
def test_a_search_solution_past_the_makespan_limit_is_cut_there(tmp_path, kind):
    result = _run(tmp_path, kind, makespan_limit=2)
    assert result["status"] == "makespan_limit" and "past the makespan limit 2" in result["message"]
    assert [len(path) for path in result["paths"]] == [3, 3] and result["agents_at_goal"] == 0


@pytest.mark.parametrize("kind", ADAPTER_KINDS)
def test_colliding_paths_are_an_error(tmp_path, kind):
    argv = ["--kind", kind, "--binary", str(_program(tmp_path, kind, "solved"))] + _contract_flags(tmp_path)
    (tmp_path / "tiny.scen").write_text(format_scen([_ENTRIES[0], _ENTRIES[2]]))  # BFS paths along one row: a swap
    assert main(argv) == 0
    result = json.loads((tmp_path / "out.json").read_text())
    assert result["status"] == "error" and "invalid paths" in result["message"] and result["paths"] is None


# --- garbage, crashes, overruns, bad input -------------------------------------------------


@pytest.mark.parametrize("kind", ADAPTER_KINDS)
def test_garbage_output_is_an_error(tmp_path, kind):
    result = _run(tmp_path, kind, "garbage")
    assert result["status"] == "error" and "unreadable" in result["message"]
    assert result["paths"] is None


def test_unreadable_li_paths_are_an_error(tmp_path):
    result = _run(tmp_path, "eecbs", "garbage_paths")
    assert result["status"] == "error" and "paths are unreadable" in result["message"]


@pytest.mark.parametrize("kind", ADAPTER_KINDS)
def test_a_crash_without_output_is_an_error_with_the_exit_code(tmp_path, kind):
    result = _run(tmp_path, kind, "crash")
    assert result["status"] == "error" and "exit code -11" in result["message"]


def test_a_program_that_ignores_its_limit_is_killed_and_times_out(tmp_path):
    result = _run(tmp_path, "pibt2", "busy", time_limit=0.1)
    assert result["status"] == "timeout" and "killed" in result["message"]
    assert result["cpu_seconds"] > 0.1  # the OS figure, since the program reported none


def test_a_missing_binary_is_an_error_not_a_crash(tmp_path):
    argv = ["--kind", "pbs", "--binary", str(tmp_path / "no-such-pbs")] + _contract_flags(tmp_path)
    assert main(argv) == 0
    result = json.loads((tmp_path / "out.json").read_text())
    assert result["status"] == "error" and "cannot run pbs" in result["message"]


def _cli(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    argv = [sys.executable, "-m", "workers.adapters.cli", *args]
    return subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize(
    ("change", "stderr"),
    [
        (lambda a: a[: a.index("--map") + 1] + ["/nonexistent.map"] + a[a.index("--map") + 2 :], "nonexistent.map"),
        (lambda a: [*a, "--suboptimality", "1.5"], "unrecognized arguments"),
        (lambda a: [w if w != "2" else "4" for w in a], "fewer than --agents 4"),
        (lambda a: [*a, "--extra=-t 99"], "may not set -t"),
        (lambda a: [w if w != "1.2" else "0" for w in a], "--time-limit must be a positive"),
    ],
)
def test_bad_input_exits_with_2_and_writes_nothing(tmp_path, change, stderr):
    args = ["--kind", "eecbs", "--binary", str(_program(tmp_path, "eecbs", "solved")), *_contract_flags(tmp_path)]
    completed = _cli(change(args), tmp_path)
    assert completed.returncode == 2 and stderr in completed.stderr
    assert not (tmp_path / "out.json").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no run dir left behind


def test_an_agent_on_an_obstacle_is_bad_input(tmp_path):
    args = ["--kind", "pbs", "--binary", str(_program(tmp_path, "pbs", "solved")), *_contract_flags(tmp_path)]
    (tmp_path / "tiny.scen").write_text(format_scen([ScenarioEntry(0, "tiny.map", 5, 3, (1, 2), (0, 0), 1.0)]))
    args[args.index("--agents") + 1] = "1"
    completed = _cli(args, tmp_path)
    assert completed.returncode == 2 and "not a free cell" in completed.stderr


# --- registration and the worker --------------------------------------------------------------


def test_adapter_spec_refuses_relative_paths_and_unknown_kinds():
    with pytest.raises(ValueError, match="absolute"):
        AdapterSpec("eecbs", "bin/eecbs")
    with pytest.raises(ValueError, match="unknown adapter kind"):
        AdapterSpec("cbsh2", "/opt/cbsh2")


def test_adapter_spec_says_when_its_binary_is_missing(tmp_path):
    assert "does not exist" in AdapterSpec("lacam3", str(tmp_path / "main")).problem()
    assert AdapterSpec("lacam3", str(_program(tmp_path, "lacam3", "solved"))).problem() is None


@pytest.mark.parametrize("kind", ADAPTER_KINDS)
def test_the_worker_runs_a_reference_program_through_its_adapter(tmp_path, kind):
    map_path, scen_path = _instance(tmp_path)
    spec = AdapterSpec(kind, str(_program(tmp_path, kind, "solved")))
    command = SolverCommand(f"ref-{kind}", tuple(spec.argv()), 5.0, 100)
    result = run_instance(command, parse_map(_MAP_TEXT), map_path, scen_path, 2, 3, 0)
    assert result.status == "solved", result.reason
    assert (result.soc, result.makespan, result.agents_at_goal) == (8, 4, 2)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []

