"""Tests of the worker's solver runner: real PIBT runs, batch runs and misbehaving fake solvers."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import benchmark_files, shared_data, solver_binary
from mapf import ScenarioEntry, format_map, format_scen, read_map
from workers import MapJob, SolverCommand, run_instance, run_map_job, run_process

FAKE = Path(__file__).parent / "fakes" / "fake_solver.py"
FAKE_BATCH = Path(__file__).parent / "fakes" / "fake_batch_solver.py"


def _tiny(tmp_path):
    obstacles = np.zeros((4, 4), dtype=bool)
    entries = [ScenarioEntry(0, "m.map", 4, 4, (0, 0), (3, 3), 6.0), ScenarioEntry(0, "m.map", 4, 4, (3, 0), (0, 3), 6.0)]
    map_path, scen_path = tmp_path / "m.map", tmp_path / "m.scen"
    map_path.write_text(format_map(obstacles))
    scen_path.write_text(format_scen(entries))
    return obstacles, map_path, scen_path


def _fake(mode, time_limit=2.0, grace=1.0, wall_factor=4.0):
    return SolverCommand("fake", (sys.executable, str(FAKE), mode), time_limit, 100, grace, wall_factor)


@pytest.mark.parametrize(
    ("mode", "reason"),
    [
        ("crash", "exit code 3: fake solver: something broke"),
        ("segfault", "exit code -11"),
        ("garbage", "unreadable output"),
        ("jump", "invalid paths"),
    ],
)
def test_misbehaving_solvers_become_failed_runs(tmp_path, mode, reason):
    obstacles, map_path, scen_path = _tiny(tmp_path)
    result = run_instance(_fake(mode), obstacles, map_path, scen_path, 2, 0, 0)
    assert result.status == "failed" and reason in result.reason
    assert result.success_rate == 0.0


def test_a_sleeping_hung_solver_is_killed_at_the_wall_deadline(tmp_path):
    obstacles, map_path, scen_path = _tiny(tmp_path)
    result = run_instance(_fake("hang", time_limit=0.5, grace=0.5, wall_factor=2.0), obstacles, map_path, scen_path, 2, 0, 0)
    assert result.status == "failed" and "killed" in result.reason
    assert 2.0 <= result.wall_seconds < 10.0


def test_a_spinning_solver_is_killed_once_its_cpu_budget_is_spent(tmp_path):
    obstacles, map_path, scen_path = _tiny(tmp_path)
    result = run_instance(_fake("spin", time_limit=0.3, grace=0.3, wall_factor=100.0), obstacles, map_path, scen_path, 2, 0, 0)
    assert result.status == "failed" and "killed" in result.reason
    assert 0.6 <= result.cpu_seconds < 5.0


def test_cpu_time_comes_from_the_os_not_the_solver(tmp_path):
    obstacles, map_path, scen_path = _tiny(tmp_path)
    result = run_instance(_fake("busy"), obstacles, map_path, scen_path, 2, 0, 0)
    assert result.status == "timeout"
    assert result.cpu_seconds >= 0.4  # the fake reports 0.0


def test_a_chatty_solver_does_not_block_on_its_pipe(tmp_path):
    obstacles, map_path, scen_path = _tiny(tmp_path)
    result = run_instance(_fake("chatty", time_limit=5.0), obstacles, map_path, scen_path, 2, 0, 0)
    assert result.status == "timeout"


def test_a_missing_binary_is_a_failed_run(tmp_path):
    obstacles, map_path, scen_path = _tiny(tmp_path)
    command = SolverCommand("ghost", (str(tmp_path / "no-such-solver"),), 1.0, 10)
    result = run_instance(command, obstacles, map_path, scen_path, 2, 0, 0)
    assert result.status == "failed" and "could not start" in result.reason


def test_run_process_kills_the_whole_process_group(tmp_path):
    marker = tmp_path / "child-alive"
    child = tmp_path / "child.py"
    child.write_text(f"import time\ntime.sleep(2)\nopen({str(marker)!r}, 'w').close()\n")
    parent = tmp_path / "parent.py"
    parent.write_text(f"import subprocess, sys, time\nsubprocess.Popen([sys.executable, {str(child)!r}])\ntime.sleep(60)\n")
    outcome = run_process([sys.executable, str(parent)], 5.0, 0.5)
    assert outcome.killed and outcome.returncode is None
    time.sleep(2.5)
    assert not marker.exists()


def test_real_pibt_runs_are_validated(tmp_path):
    map_path, scen_path = benchmark_files("random-32-32-10", tmp_path, "random-1")
    command = SolverCommand("pibt", (str(solver_binary("pibt")),), 10.0, 1000)
    result = run_instance(command, read_map(map_path), map_path, scen_path, 100, 0, 0)
    assert result.status == "solved", result.reason
    assert result.agents_at_goal == 100 and result.soc > 0 and result.success_rate == 1.0


def test_run_map_job_runs_every_instance(tmp_path):
    obstacles, _, scen_path = _tiny(tmp_path)
    command = SolverCommand("pibt", (str(solver_binary("pibt")),), 5.0, 100)
    job = MapJob(format_map(obstacles), (scen_path.read_text(),) * 3, 2, 7, (command,))
    results = run_map_job(job)
    assert [r.instance for r in results] == [0, 1, 2]
    assert all(r.status == "solved" for r in results), [r.reason for r in results]


def test_an_interrupted_run_kills_its_solver(tmp_path, monkeypatch):
    import workers._process as process

    class Cancelled(Exception):
        """Stands for the exception a cancelled Ray task raises in its thread."""

    def interrupted(pid):
        raise Cancelled

    marker = tmp_path / "still-running"
    script = tmp_path / "slow.py"
    script.write_text(f"import time\ntime.sleep(2)\nopen({str(marker)!r}, 'w').close()\n")
    monkeypatch.setattr(process, "process_cpu_seconds", interrupted)
    with pytest.raises(Cancelled):
        run_process([sys.executable, str(script)], 60.0, 60.0)
    monkeypatch.undo()
    time.sleep(2.5)
    assert not marker.exists()


def _alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie waiting for its new parent to reap it is dead)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ("Z", "X")


@pytest.mark.parametrize("launcher", ["setpriv", "preexec"])
def test_a_killed_worker_leaves_no_solver_running(tmp_path, launcher):
    pid_file = tmp_path / "solver.pid"
    solver = tmp_path / "solver.py"
    solver.write_text(f"import os, time\nopen({str(pid_file)!r}, 'w').write(str(os.getpid()))\ntime.sleep(120)\n")
    worker = tmp_path / "worker.py"
    worker.write_text(
        "import shutil, sys\n"
        "import workers._process as process\n"
        "if sys.argv[1] == 'preexec':\n"
        "    which = shutil.which\n"
        "    process.shutil = type('NoSetpriv', (), {'which': staticmethod(lambda name: None if name == 'setpriv' else which(name))})\n"
        f"process.run_process([sys.executable, {str(solver)!r}], 300.0, 300.0)\n"
    )
    parent = subprocess.Popen([sys.executable, str(worker), launcher])
    try:
        deadline = time.monotonic() + 60
        while not pid_file.exists() or not pid_file.read_text():
            assert time.monotonic() < deadline and parent.poll() is None, "the solver never started"
            time.sleep(0.05)
        solver_pid = int(pid_file.read_text())
        assert _alive(solver_pid)
    finally:
        parent.kill()
        parent.wait()
    deadline = time.monotonic() + 5
    while _alive(solver_pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(solver_pid), "the solver outlived its killed parent"


def test_real_pibt_moves_match_its_readable_paths(tmp_path):
    map_path, scen_path = benchmark_files("random-32-32-10", tmp_path, "random-1")
    obstacles = read_map(map_path)
    runs = {}
    for path_format in ("xy", "moves"):
        command = SolverCommand("pibt", (str(solver_binary("pibt")),), 10.0, 1000, path_format=path_format)
        runs[path_format] = run_instance(command, obstacles, map_path, scen_path, 200, 3, 0)
        written = json.loads(scen_path.with_suffix(".pibt.json").read_text())
        assert (written["paths"] is None) == (path_format == "moves")
    assert runs["moves"].status == runs["xy"].status == "solved", runs["moves"].reason
    assert (runs["moves"].soc, runs["moves"].makespan) == (runs["xy"].soc, runs["xy"].makespan)


@pytest.mark.parametrize(
    ("path_moves", "reason"),
    [
        ({"starts": [[0, 0], [0, 3]], "moves": ["rx", "u"]}, "malformed paths: agent 0 has move 'x'"),
        ({"starts": [[0, 0]], "moves": ["r", "u"]}, "malformed paths: 1 starts but 2 move strings"),
        ({"starts": [[0, 0], [0, 3]], "moves": ["ré", "u"]}, "non-ASCII"),
        ({"starts": [[0, 0], [0, 3]], "moves": ["l", "u"]}, "invalid paths: agent 0 leaves the map"),
        ({"starts": [[0, 0], [0, 3]], "moves": 7}, "unreadable output"),
        ({"starts": [[0, 0], [0, 3]], "moves": ["", ""], "extra": 1}, "unreadable output"),
    ],
)
def test_garbled_moves_are_failed_runs_with_a_reason(tmp_path, path_moves, reason):
    obstacles, map_path, scen_path = _tiny(tmp_path)
    script = tmp_path / "moves_solver.py"
    result = {
        "solver": "m", "status": "makespan_limit", "num_agents": 2, "cpu_seconds": 0.0, "agents_at_goal": 0,
        "paths": None, "path_moves": path_moves,
    }  # fmt: skip
    script.write_text(
        "import json, sys\n"
        "out = sys.argv[sys.argv.index('--output') + 1]\n"
        f"json.dump({result!r}, open(out, 'w'))\n"
    )
    command = SolverCommand("m", (sys.executable, str(script)), 2.0, 100, path_format="moves")
    run = run_instance(command, obstacles, map_path, scen_path, 2, 0, 0)
    assert run.status == "failed" and reason in run.reason, run.reason


_STAYING = {"solver": "w", "status": "solved", "num_agents": 2, "cpu_seconds": 0.0, "agents_at_goal": 2, "soc": 0, "makespan": 0}


@pytest.mark.parametrize(
    ("fields", "reason"),
    [
        ({"paths": [[[0, 0], [0, -(2**31)]], [[3, 3]]], "soc": 1, "makespan": 1}, "invalid paths: agent 0 leaves the map"),
        ({"paths": [[[0, 0], [0, -(2**63)]], [[3, 3]]], "soc": 1, "makespan": 1}, "unreadable output"),
        ({"paths": [[[0, 0], [2**64, 0]], [[3, 3]]]}, "unreadable output"),
        ({"path_moves": {"starts": [[2**64, 0], [3, 3]], "moves": ["", ""]}}, "unreadable output"),
        ({"paths": [[[0, 0]] * 45, [[3, 3]]]}, "paths reach timestep 44, past the makespan limit 10"),
        ({"path_moves": {"starts": [[0, 0], [3, 3]], "moves": ["w" * 11, ""]}}, "past the makespan limit 10"),
        ({"paths": [[[0, 0]], [[3, 3]]], "soc": "0"}, "unreadable output"),
        ({"paths": [[["0", 0]], [[3, 3]]]}, "unreadable output"),
        ({"paths": [[[0, 0]], [[3, 3]]], "first_solution_cpu_seconds": -5.0}, "unreadable output"),
        ({"paths": [[[0, 0]], [[3, 3]]], "first_solution_cpu_seconds": float("nan")}, "unreadable output"),
        ({"paths": [[[0, 0]], [[3, 3]]], "cpu_seconds": float("inf")}, "unreadable output"),
        ({"path_moves": {"starts": [[0, 0], [3, 3]], "moves": ["w" * 2_000_000, ""]}}, "more than paths of 2 agents"),
    ],
)
def test_out_of_contract_numbers_are_failed_runs_with_a_reason(tmp_path, fields, reason):
    obstacles = np.zeros((4, 4), dtype=bool)
    entries = [ScenarioEntry(0, "m.map", 4, 4, (0, 0), (0, 0), 0.0), ScenarioEntry(0, "m.map", 4, 4, (3, 3), (3, 3), 0.0)]
    map_path, scen_path = tmp_path / "m.map", tmp_path / "m.scen"
    map_path.write_text(format_map(obstacles))
    scen_path.write_text(format_scen(entries))
    script = tmp_path / "wild_solver.py"
    script.write_text(
        "import sys\n"
        "out = sys.argv[sys.argv.index('--output') + 1]\n"
        f"open(out, 'w').write({json.dumps({**_STAYING, **fields})!r})\n"  # NaN and Infinity as JSON has them
    )
    command = SolverCommand("w", (sys.executable, str(script)), 2.0, 10)
    run = run_map_job(MapJob(format_map(obstacles), (format_scen(entries),), 2, 0, (command,)))[0]
    assert run.status == "failed" and reason in run.reason, run.reason
    assert not run.system_failure


def _staying_job(mode: str, count: int = 3, time_limit: float = 2.0, wall_factor: float = 4.0):
    """A map job whose agents start on their goals, run by the fake batch solver."""
    obstacles = np.zeros((4, 4), dtype=bool)
    entries = [ScenarioEntry(0, "m.map", 4, 4, (0, 0), (0, 0), 0.0), ScenarioEntry(0, "m.map", 4, 4, (3, 3), (3, 3), 0.0)]
    command = SolverCommand("fb", (sys.executable, str(FAKE_BATCH), mode), time_limit, 100, 0.5, wall_factor, batch=True)
    return MapJob(format_map(obstacles), (format_scen(entries),) * count, 2, 10, (command,))


def test_a_batch_solver_runs_once_for_every_instance():
    runs = run_map_job(_staying_job("record"))
    assert [run.instance for run in runs] == [0, 1, 2]
    assert all(run.status == "solved" and run.soc == 0 for run in runs), [run.reason for run in runs]
    # Each instance got its own scen, output and seed, in order.
    assert [run.reason for run in runs] == [f"seed {10 + i} scen instance-{i}.scen" for i in range(3)]
    # About 0.1 s each as reported; the 0.3 s start-up (plus interpreter start) recorded in every run.
    assert all(0.08 <= run.cpu_seconds < 0.3 for run in runs)
    assert len({run.startup_cpu_seconds for run in runs}) == 1 and runs[0].startup_cpu_seconds >= 0.3


def test_batch_reports_above_the_os_figure_are_scaled_down():
    runs = run_map_job(_staying_job("overreport"))
    total = sum(run.cpu_seconds for run in runs)
    assert all(run.status == "solved" for run in runs)
    assert 0.5 < total < 5.0 and runs[0].startup_cpu_seconds == 0.0  # each reported 100 s
    assert len({run.cpu_seconds for run in runs}) == 1


def test_one_wild_batch_report_leaves_the_others_their_share():
    runs = run_map_job(_staying_job("wild-first"))
    assert all(run.status == "solved" for run in runs)
    # The first claims 100 s, more than the whole process used; each other burned 0.1 s.
    assert runs[0].cpu_seconds < 5.0 and all(run.cpu_seconds > 0.02 for run in runs[1:]), [run.cpu_seconds for run in runs]


def test_a_batch_that_crashes_midway_keeps_the_instances_it_finished():
    runs = run_map_job(_staying_job("crash-after-first"))
    assert runs[0].status == "solved"
    assert [run.status for run in runs[1:]] == ["failed", "failed"]
    assert all("exit code 3" in run.reason and "no output file" in run.reason for run in runs[1:])


def test_a_hung_batch_is_killed_at_k_times_its_deadline():
    start = time.monotonic()
    runs = run_map_job(_staying_job("hang-after-first", count=2, time_limit=0.5, wall_factor=2.0))
    elapsed = time.monotonic() - start
    assert runs[0].status == "solved" and runs[1].status == "failed" and "killed" in runs[1].reason
    assert "2 x 0.5 s" in runs[1].reason
    assert 4.0 <= elapsed < 15.0  # wall deadline 2 x (2 x (0.5 + 0.5)) s


def test_a_batch_command_beside_a_single_one_keeps_the_run_order(tmp_path):
    job = _staying_job("ok", count=2)
    single = SolverCommand("pibt", (str(solver_binary("pibt")),), 5.0, 100, path_format="moves")
    runs = run_map_job(MapJob(job.map_text, job.scen_texts, 2, 0, (job.commands[0], single)))
    assert [(run.instance, run.algorithm) for run in runs] == [(0, "fb"), (0, "pibt"), (1, "fb"), (1, "pibt")]
    assert all(run.status == "solved" for run in runs), [run.reason for run in runs]
    assert [run.startup_cpu_seconds > 0 for run in runs] == [True, False, True, False]


def test_the_real_ltf_cli_in_one_batch_matches_its_single_runs():
    weights = shared_data() / "ltf" / "follower-lite"
    if not (weights / "config.json").is_file():
        pytest.skip(f"FollowerLite checkpoint not found in {weights}")
    rows = ["........", "..@@....", "........", "....@...", "........", ".@......", "........", "........"]
    obstacles = np.array([[c == "@" for c in row] for row in rows])
    pairs = [((0, 0), (7, 7)), ((7, 0), (0, 7)), ((0, 7), (7, 1)), ((4, 4), (1, 1))]
    scen = format_scen([ScenarioEntry(0, "map.map", 8, 8, s, g, 0.0) for s, g in pairs])
    argv = (sys.executable, "-m", "ltf.cli", "--weights", str(weights))
    runs = {}
    for batch in (True, False):
        command = SolverCommand("ltf", argv, 30.0, 64, batch=batch)
        runs[batch] = run_map_job(MapJob(format_map(obstacles), (scen, scen, scen), 4, 3, (command,)))
    assert all(run.status in ("solved", "makespan_limit") for run in runs[True]), [run.reason for run in runs[True]]
    pick = lambda run: (run.instance, run.status, run.soc, run.agents_at_goal)  # noqa: E731
    assert [pick(run) for run in runs[True]] == [pick(run) for run in runs[False]]
    assert all(run.startup_cpu_seconds > 0 for run in runs[True]) and all(run.startup_cpu_seconds == 0 for run in runs[False])
    # Start-up (torch, weights) is paid once instead of three times.
    assert sum(run.cpu_seconds for run in runs[True]) < sum(run.cpu_seconds for run in runs[False])


def test_a_worker_lowers_its_priority_once_and_its_solvers_inherit_it():
    # In a fresh process, as a Ray worker runs a task: twice, as it runs many.
    code = ("import os, subprocess; from workers import lower_priority; lower_priority(); lower_priority(); "
            "child = subprocess.run(['sh', '-c', 'cut -d\" \" -f19 /proc/$$/stat'], capture_output=True, text=True); "
            "print(os.getpriority(os.PRIO_PROCESS, 0), child.stdout.strip())")  # fmt: skip
    from workers import WORKER_NICENESS

    own, child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    expected = max(WORKER_NICENESS, os.getpriority(os.PRIO_PROCESS, 0))
    assert int(own) == int(child) == expected
