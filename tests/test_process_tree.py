"""Tests of run_process with solvers that start processes of their own: CPU deadlines over the tree, and no survivors."""

import os
import resource
import signal
import sys
from pathlib import Path

import numpy as np
import pytest

from mapf import ScenarioEntry, format_map, format_scen
from workers import JobStopped, SolverCommand, run_instance, run_process

FAKE = Path(__file__).parent / "fakes" / "fake_solver.py"

# The helpers below are pasted into the fake solvers: a CPU burn and an atomic pid file.
_HELPERS = """
import os, sys, time

def burn(seconds):
    end = time.process_time() + seconds
    while time.process_time() < end:
        pass

def write_pid(path):
    with open(path + '.tmp', 'w') as stream:
        stream.write(str(os.getpid()))
    os.replace(path + '.tmp', path)

def wait_for(path):
    while not os.path.exists(path):
        time.sleep(0.01)
"""


def _solver(tmp_path: Path, body: str) -> list[str]:
    """The argv of a fake solver: the helpers, then ``body``."""
    script = tmp_path / "solver.py"
    script.write_text(_HELPERS + body)
    return [sys.executable, str(script)]


def _running(pid: int) -> bool:
    """True while ``pid`` runs (a zombie waiting for its new parent to reap it has stopped)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ("Z", "X")


def _clean_up(pid_file: Path) -> None:
    """Kill what a test's fake left behind (on the old code, or when an assertion failed)."""
    if pid_file.exists() and _running(pid := int(pid_file.read_text())):
        os.kill(pid, signal.SIGKILL)


@pytest.mark.parametrize("parent", ["waits for it", "sleeps while its setsid child works"])
def test_cpu_burnt_by_a_child_counts_towards_the_deadline(tmp_path, parent):
    pid_file, output = tmp_path / "child.pid", tmp_path / "output"
    argv = _solver(tmp_path, f"""
pid = os.fork()
if pid == 0:
    if {parent.startswith("sleeps")}:
        os.setsid()
    write_pid({str(pid_file)!r})
    burn(4.0)
    open({str(output)!r}, 'w').close()
    os._exit(0)
if {parent.startswith("waits")}:
    os.waitpid(pid, 0)
else:
    time.sleep(60)
""")
    try:
        outcome = run_process(argv, 1.5, 20.0)
        # Killed for CPU (at the wall deadline the charge would be the parent's ~0.05 s).
        assert outcome.killed and outcome.returncode is None
        assert 1.5 <= outcome.cpu_seconds < 3.0
        assert not output.exists() and not _running(int(pid_file.read_text()))
    finally:
        _clean_up(pid_file)


def test_a_forking_solver_is_a_failed_run_killed_at_its_cpu_limit(tmp_path):
    # The reviewer's case: the child does all the work and writes the output while the parent waits.
    obstacles = np.zeros((4, 4), dtype=bool)
    entries = [ScenarioEntry(0, "m.map", 4, 4, (0, 0), (3, 3), 6.0)]
    map_path, scen_path = tmp_path / "m.map", tmp_path / "m.scen"
    map_path.write_text(format_map(obstacles))
    scen_path.write_text(format_scen(entries))
    argv = _solver(tmp_path, f"""
pid = os.fork()
if pid == 0:
    burn(4.0)
    os.execv(sys.executable, [sys.executable, {str(FAKE)!r}, 'jump', *sys.argv[1:]])
sys.exit(os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]))
""")
    command = SolverCommand("forking", tuple(argv), 1.0, 100, grace_seconds=0.5, wall_factor=10.0)
    result = run_instance(command, obstacles, map_path, scen_path, 1, 0, 0)
    assert result.status == "failed" and "killed" in result.reason and "1.0 s limit" in result.reason
    assert 1.5 <= result.cpu_seconds < 3.0


@pytest.mark.parametrize(
    ("parent", "environment"),
    [("exits at once", "inherited"), ("exits after a second", "cleared"), ("hangs until the wall deadline", "inherited")],
)
def test_a_setsid_grandchild_does_not_outlive_the_run(tmp_path, parent, environment):
    pid_file = tmp_path / "grandchild.pid"
    linger = {"exits at once": 0.0, "exits after a second": 1.0, "hangs until the wall deadline": 60.0}[parent]
    sleeper = f"import time\n{_HELPERS}\nwrite_pid({str(pid_file)!r})\ntime.sleep(60)\n"
    argv = _solver(tmp_path, f"""
if os.fork() == 0:
    os.setsid()
    # A cleared environment hides the run's token: only its ancestry, seen while its parent lived, tells.
    os.execve(sys.executable, [sys.executable, '-c', {sleeper!r}], {{}} if {environment == "cleared"} else os.environ)
wait_for({str(pid_file)!r})
time.sleep({linger})
""")
    try:
        outcome = run_process(argv, 30.0, 2.0)
        assert outcome.killed == (parent == "hangs until the wall deadline")
        assert pid_file.exists() and not _running(int(pid_file.read_text()))
    finally:
        _clean_up(pid_file)


@pytest.mark.parametrize("shape", ["alone", "waits for a child"])
def test_a_solver_that_waits_for_what_it_starts_is_charged_the_os_figure(tmp_path, shape):
    body = "burn(0.3)\n" if shape == "alone" else "pid = os.fork()\nif pid == 0:\n    burn(0.3)\n    os._exit(0)\nos.waitpid(pid, 0)\n"
    argv = _solver(tmp_path, body)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    outcome = run_process(argv, 30.0, 60.0)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    # This process reaped only the solver, so what it gained is the solver's wait4 rusage (to rounding of µs).
    expected = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    assert not outcome.killed and outcome.returncode == 0
    assert outcome.cpu_seconds == pytest.approx(expected, abs=1e-5) and outcome.cpu_seconds >= 0.3



def test_a_stop_kills_the_run_and_everything_it_started(tmp_path):
    pid_file = tmp_path / "grandchild.pid"
    sleeper = f"import time\n{_HELPERS}\nwrite_pid({str(pid_file)!r})\ntime.sleep(60)\n"
    argv = _solver(tmp_path, f"""
if os.fork() == 0:
    os.execv(sys.executable, [sys.executable, '-c', {sleeper!r}])
time.sleep(60)
""")
    asked = []

    def stop_once_started() -> bool:
        asked.append(1)
        return pid_file.exists()

    try:
        with pytest.raises(JobStopped):
            run_process(argv, 30.0, 60.0, should_stop=stop_once_started)
        assert len(asked) > 1 and not _running(int(pid_file.read_text()))
    finally:
        _clean_up(pid_file)


def test_a_job_stopped_before_its_run_starts_nothing(tmp_path):
    marker = tmp_path / "ran"
    with pytest.raises(JobStopped):
        run_process(_solver(tmp_path, f"open({str(marker)!r}, 'w').close()\n"), 5.0, should_stop=lambda: True)
    assert not marker.exists()
