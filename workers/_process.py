"""Running a child process with hard CPU and wall-clock deadlines and OS-measured CPU time."""

import ctypes
import functools
import os
import select
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass

_STDERR_TAIL = 2000
_CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
# The deadlines are checked this often (seconds) at most; the child's exit wakes the
# wait at once, so short runs pay no polling delay.
_CHECK_SECONDS = 0.02
_PR_SET_PDEATHSIG = 1
#: Niceness of a Ray worker process and the solvers it starts. On a node the coordinator
#: shares (a local cluster), its HTTP answers and search steps come first; the workers
#: still take every idle cycle, and their CPU-time limits and runtimes do not change.
WORKER_NICENESS = 10


@dataclass(frozen=True)
class ProcessOutcome:
    """How a child process ended.

    Attributes
    ----------
    returncode : int | None
        Exit code; negative for a signal; None when it was killed at the deadline.
    cpu_seconds : float
        User + system CPU time of the child and its waited-for descendants (from wait4).
    wall_seconds : float
        Wall-clock time from start to exit.
    killed : bool
        True when a deadline passed and the process group was killed.
    stderr : str
        The last characters the child wrote to stderr.
    """

    returncode: int | None
    cpu_seconds: float
    wall_seconds: float
    killed: bool
    stderr: str


def lower_priority(niceness: int = WORKER_NICENESS) -> None:
    """Raise this process's niceness to at least ``niceness`` (its children inherit it); calling again changes nothing."""
    if os.getpriority(os.PRIO_PROCESS, 0) < niceness:
        os.setpriority(os.PRIO_PROCESS, 0, niceness)


def run_process(
    argv: list[str], cpu_deadline: float, wall_deadline: float | None = None, cwd: str | None = None
) -> ProcessOutcome:
    """Run ``argv``, killing its whole process group past either deadline.

    ``cpu_deadline`` bounds the child's own CPU seconds, so a loaded machine does not
    cut a solver short that is still within its CPU budget; ``wall_deadline`` (default
    the CPU deadline) catches a child that hangs without using CPU. The child gets its
    own session so that a solver that forks helpers is killed whole, and the kernel
    kills it if this process dies first (a SIGKILLed Ray worker leaves no solver
    behind); its CPU time comes from the kernel's rusage, not from what it reports.
    """
    wall_deadline = cpu_deadline if wall_deadline is None else wall_deadline
    program = _executable(argv[0], cwd)
    setpriv = shutil.which("setpriv")
    # setpriv sets the death signal and execs the program in place; without it a preexec
    # function does, which costs a full fork of this (large) process on every run.
    launcher = [setpriv, "--pdeathsig", "KILL", "--"] if setpriv else []
    start = time.monotonic()
    with open(os.devnull, "rb") as stdin, subprocess.Popen(
        [*launcher, program, *argv[1:]],
        stdin=stdin,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        cwd=cwd,
        start_new_session=True,
        preexec_fn=None if setpriv else _die_with_parent(),
    ) as child:
        os.set_blocking(child.stderr.fileno(), False)
        stderr_chunks: list[bytes] = []
        killed = False
        try:
            with _ExitWatch(child.pid, child.stderr.fileno()) as watch:
                while True:
                    watch.wait(_CHECK_SECONDS)
                    _drain(child.stderr, stderr_chunks)
                    pid, status, usage = os.wait4(child.pid, os.WNOHANG)
                    if pid:
                        break
                    if time.monotonic() - start > wall_deadline or (process_cpu_seconds(child.pid) or 0.0) > cpu_deadline:
                        _kill_group(child.pid)
                        pid, status, usage = os.wait4(child.pid, 0)
                        killed = True
                        break
        except BaseException:
            # Interrupted (e.g. a cancelled Ray task): never leave the solver running.
            _kill_group(child.pid)
            child.wait()
            raise
        wall = time.monotonic() - start
        _drain(child.stderr, stderr_chunks)
        # wait4 reaped the child; tell Popen so its context exit does not wait again.
        child.returncode = os.waitstatus_to_exitcode(status)
        _kill_group(child.pid)
    stderr = b"".join(stderr_chunks).decode(errors="replace")[-_STDERR_TAIL:]
    return ProcessOutcome(
        returncode=None if killed else child.returncode,
        cpu_seconds=usage.ru_utime + usage.ru_stime,
        wall_seconds=wall,
        killed=killed,
        stderr=stderr,
    )


class _ExitWatch:
    """Sleeps until the child exits, writes to stderr, or a timeout passes (pidfd + poll)."""

    def __init__(self, pid: int, stderr_fd: int) -> None:
        self._pidfd = os.pidfd_open(pid)
        self._stderr_fd = stderr_fd
        self._poller = select.poll()
        self._poller.register(self._pidfd, select.POLLIN)
        self._poller.register(stderr_fd, select.POLLIN)

    def __enter__(self) -> "_ExitWatch":
        return self

    def __exit__(self, *details) -> None:
        os.close(self._pidfd)

    def wait(self, seconds: float) -> None:
        """Return after ``seconds`` or as soon as something happened."""
        for fd, event in self._poller.poll(seconds * 1000):
            if fd == self._stderr_fd and event & (select.POLLHUP | select.POLLERR | select.POLLNVAL):
                # The child closed stderr (usually: it exited); stop watching the pipe.
                self._poller.unregister(fd)


def _executable(name: str, cwd: str | None) -> str:
    """The program's path as the child will exec it; OSError when it cannot run."""
    if os.sep in name:
        path = os.path.join(cwd or os.getcwd(), name)
        if not os.path.isfile(path):
            raise FileNotFoundError(f"no such program: {name}")
        if not os.access(path, os.X_OK):
            raise PermissionError(f"not executable: {name}")
        return os.path.abspath(path)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f"no program {name!r} on PATH")
    return found


def _die_with_parent():
    """A preexec function asking the kernel to SIGKILL the child when this process dies.

    ctypes is resolved here, before the fork, so the child only makes the call. If this
    process died between the fork and the prctl, the child exits at once.
    """
    prctl = ctypes.CDLL(None, use_errno=True).prctl
    return functools.partial(_set_death_signal, prctl, os.getpid())


def _set_death_signal(prctl, parent_pid: int) -> None:
    if prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0 or os.getppid() != parent_pid:
        os._exit(127)


def _drain(stream, chunks: list[bytes]) -> None:
    """Read what the child has written so far, so a chatty child never blocks on a full pipe."""
    while True:
        try:
            data = stream.read(65536)
        except BlockingIOError:
            return
        if not data:
            return
        chunks.append(data)
        if sum(len(chunk) for chunk in chunks) > 4 * _STDERR_TAIL:
            joined = b"".join(chunks)[-_STDERR_TAIL:]
            chunks[:] = [joined]


def process_cpu_seconds(pid: int) -> float | None:
    """CPU seconds a running process (all its threads) has used so far, from /proc; None if unreadable."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as stream:
            fields = stream.read().rsplit(b")", 1)[1].split()
        # After the command name: state is field 3, utime field 14 and stime field 15.
        return (int(fields[11]) + int(fields[12])) / _CLOCK_TICKS
    except (OSError, IndexError, ValueError):
        return None


def _kill_group(pid: int) -> None:
    """Kill the child's process group (the child and anything it started)."""
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
