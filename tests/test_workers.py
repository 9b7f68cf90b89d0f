"""Tests of the worker's solver runner: real PIBT runs and misbehaving fake solvers."""

import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import benchmark_files, solver_binary
from mapf import format_map, format_scen, read_map, ScenarioEntry
from workers import MapJob, SolverCommand, run_instance, run_map_job, run_process

FAKE = Path(__file__).parent / "fakes" / "fake_solver.py"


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
    job = MapJob(format_map(obstacles), (scen_path.read_text(),) * 3, 2, 7, (SolverCommand("pibt", (str(solver_binary("pibt")),), 5.0, 100),))
    results = run_map_job(job)
    assert [r.instance for r in results] == [0, 1, 2]
    assert all(r.status == "solved" for r in results), [r.reason for r in results]


def test_an_interrupted_run_kills_its_solver(tmp_path, monkeypatch):
    import workers._process as process

    class Cancelled(Exception):
        """Stands for the exception a cancelled Ray task raises in its thread."""

    class InterruptingClock:
        monotonic = staticmethod(time.monotonic)

        @staticmethod
        def sleep(seconds):
            raise Cancelled

    marker = tmp_path / "still-running"
    script = tmp_path / "slow.py"
    script.write_text(f"import time\ntime.sleep(2)\nopen({str(marker)!r}, 'w').close()\n")
    monkeypatch.setattr(process, "time", InterruptingClock)
    with pytest.raises(Cancelled):
        run_process([sys.executable, str(script)], 60.0, 60.0)
    monkeypatch.undo()
    time.sleep(2.5)
    assert not marker.exists()
