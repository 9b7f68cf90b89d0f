"""Running a child process with hard CPU and wall-clock deadlines and OS-measured CPU time."""

import ctypes
import functools
import os
import secrets
import select
import shutil
import signal
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

_STDERR_TAIL = 2000
_CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
# The deadlines are checked this often (seconds) at most; the child's exit wakes the
# wait at once, so short runs pay no polling delay.
_CHECK_SECONDS = 0.02
_PR_SET_PDEATHSIG = 1
# Every process a solver starts inherits this variable (a per-run random token), so one that
# left the solver's session and lost its parent is still recognised on /proc as this run's.
_RUN_VARIABLE = "QD_MAPPER_RUN"
# Reading one /proc/<pid>/stat costs ~12 us CPU here (2 cores, load ~4.5), so a scan of all
# ~100 processes takes ~1.3 ms CPU: at every 20 ms check, 6% of a 40 ms solver run. A scan
# reads only the pids allocated since the solver started (its descendants have no others),
# ~0.2 ms CPU here. It runs when the tree could reach the CPU deadline (it cannot use more than
# one CPU second per core per wall second, and the solver's own figure is read at every check),
# at least every _TRACK_SECONDS (what finds a descendant that leaves the session and clears
# its environment is being seen while its parent lives), and at most once per
# _SCAN_COST_FACTOR times its own cost (<= 2% of this worker's time however busy /proc is).
# A 40 ms run is scanned once, at its end.
_CORES = os.cpu_count() or 1
_TRACK_SECONDS = 0.25
_SCAN_COST_FACTOR = 50
# Killing repeats while a member forked between a scan and its kill; each round waits this
# long at most for the killed processes to exit (SIGKILL is quick unless in a D state).
_KILL_ROUNDS = 5
_EXIT_WAIT_SECONDS = 2.0
#: Niceness of a Ray worker process and the solvers it starts. On a node the coordinator
#: shares (a local cluster), its HTTP answers and search steps come first; the workers
#: still take every idle cycle, and their CPU-time limits and runtimes do not change.
WORKER_NICENESS = 10


class JobStopped(BaseException):
    """Raised by :func:`run_process` when its ``should_stop`` answered yes: the child was killed.

    A BaseException, as KeyboardInterrupt is, so that the handlers that turn a
    misbehaving solver into a failed run let it through: a stopped job records nothing.
    """


@dataclass(frozen=True)
class ProcessOutcome:
    """How a child process ended.

    Attributes
    ----------
    returncode : int | None
        Exit code; negative for a signal; None when it was killed at the deadline.
    cpu_seconds : float
        User + system CPU time of the child and its waited-for descendants (from wait4); if
        the whole process tree was charged more at a check (descendants the child never
        waited for, such as those killed with it at the deadline), that figure.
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
    argv: list[str],
    cpu_deadline: float,
    wall_deadline: float | None = None,
    cwd: str | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> ProcessOutcome:
    """Run ``argv``, killing it and every process it started past either deadline.

    ``cpu_deadline`` bounds the CPU seconds of the child and all its descendants, so a
    loaded machine does not cut a solver short that is still within its CPU budget, and a
    solver that forks its work out is held to the same budget; ``wall_deadline`` (default
    the CPU deadline) catches a child that hangs without using CPU. The child gets its own
    session, and the kernel kills it if this process dies first (a SIGKILLed Ray worker
    leaves no solver behind). When it exits or is killed, so is every process of its
    session and every descendant found on /proc (see `_ProcessTree`). Its CPU time comes
    from the kernel's rusage, not from what it reports. ``should_stop`` (called at every
    check; it must answer at once) ends the run early: the tree is killed and
    :class:`JobStopped` raised.
    """
    wall_deadline = cpu_deadline if wall_deadline is None else wall_deadline
    should_stop = should_stop or _never
    if should_stop():
        raise JobStopped()
    program = _executable(argv[0], cwd)
    setpriv = shutil.which("setpriv")
    # setpriv sets the death signal and execs the program in place; without it a preexec
    # function does, which costs a full fork of this (large) process on every run.
    launcher = [setpriv, "--pdeathsig", "KILL", "--"] if setpriv else []
    token = secrets.token_hex(16)
    start = time.monotonic()
    with open(os.devnull, "rb") as stdin, subprocess.Popen(
        [*launcher, program, *argv[1:]],
        stdin=stdin,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        cwd=cwd,
        env=_run_environment(token),
        start_new_session=True,
        preexec_fn=None if setpriv else _die_with_parent(),
    ) as child:
        os.set_blocking(child.stderr.fileno(), False)
        stderr_chunks: list[bytes] = []
        tree = _ProcessTree(child.pid, token, cpu_deadline)
        try:
            with _ExitWatch(child.pid, child.stderr.fileno()) as watch:
                killed = _wait_for_exit(child, watch, tree, cpu_deadline, start + wall_deadline, stderr_chunks, should_stop)
            # The child is not reaped yet, so its pid (and session id) cannot be reused meanwhile.
            tree.kill()
            _, status, usage = os.wait4(child.pid, 0)
        except BaseException:
            # Stopped or interrupted (JobStopped, Ctrl-C): never leave the solver running.
            tree.kill()
            child.wait()
            raise
        wall = time.monotonic() - start
        _drain(child.stderr, stderr_chunks)
        # wait4 reaped the child; tell Popen so its context exit does not wait again.
        child.returncode = os.waitstatus_to_exitcode(status)
    stderr = b"".join(stderr_chunks).decode(errors="replace")[-_STDERR_TAIL:]
    return ProcessOutcome(
        returncode=None if killed else child.returncode,
        cpu_seconds=max(usage.ru_utime + usage.ru_stime, tree.peak_cpu_seconds),
        wall_seconds=wall,
        killed=killed,
        stderr=stderr,
    )


def _run_environment(token: str) -> dict[str, str]:
    """This process's environment plus the run's token (appended, so a run inside a run keeps both)."""
    outer = os.environ.get(_RUN_VARIABLE)
    return {**os.environ, _RUN_VARIABLE: f"{outer}:{token}" if outer else token}


def _wait_for_exit(
    child: subprocess.Popen,
    watch: "_ExitWatch",
    tree: "_ProcessTree",
    cpu_deadline: float,
    wall_end: float,
    stderr_chunks: list[bytes],
    should_stop: Callable[[], bool],
) -> bool:
    """Wait until the child exits (False) or a deadline passes (True); the child is left unreaped.

    Raises JobStopped when ``should_stop`` says so (the caller kills the tree).
    """
    while True:
        watch.wait(_CHECK_SECONDS)
        _drain(child.stderr, stderr_chunks)
        if os.waitid(os.P_PID, child.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) is not None:
            return False
        now = time.monotonic()
        if now > wall_end or tree.charge(process_cpu_seconds(child.pid) or 0.0, now) > cpu_deadline:
            return True
        if should_stop():
            raise JobStopped()


def _never() -> bool:
    return False


class _Stat(NamedTuple):
    """The fields of /proc/<pid>/stat a process tree needs (CPU in seconds)."""

    pid: int
    state: str
    ppid: int
    pgrp: int
    session: int
    start: int  # clock ticks after boot: with the pid, names one process even after pid reuse
    own_cpu: float  # utime + stime of all its threads
    reaped_cpu: float  # cutime + cstime: the children it has waited for


class _ProcessTree:
    """The child and its descendants, found on /proc: what they used and how to kill them all.

    A process belongs to the tree when it is the child, is in the child's session or
    process group, carries the run's token in its environment, was seen in the tree
    before (by pid and start time), or is a child of a member. The token finds a process
    that called setsid() and whose parent has exited (the kernel gave it to init, and
    the parent-death signal does not pass across fork); a process that also cleared its
    environment is found only if a scan saw it while its parent was still a member.
    """

    def __init__(self, root: int, token: str, cpu_deadline: float) -> None:
        self._root = root
        self._token = token.encode()
        self._cpu_deadline = cpu_deadline
        self._seen: set[tuple[int, int]] = set()
        self._unmarked: set[tuple[int, int]] = set()
        self._members: dict[int, _Stat] = {}
        self._rest = 0.0  # CPU at the last scan that the child's own utime + stime does not hold
        self._next_scan = time.monotonic() + self._scan_interval(0.0, 0.0)
        self.peak_cpu_seconds = 0.0

    def charge(self, own_cpu: float, now: float) -> float:
        """CPU seconds of the whole tree, given the child's own figure now; scans /proc when due."""
        if now >= self._next_scan:
            cost = self._scan()
            self._next_scan = now + self._scan_interval(own_cpu + self._rest, cost)
        total = own_cpu + self._rest
        self.peak_cpu_seconds = max(self.peak_cpu_seconds, total)
        return total

    def _scan_interval(self, charged: float, cost: float) -> float:
        """Wall seconds to the next scan, given the CPU charged now and the last scan's cost."""
        until_deadline = (self._cpu_deadline - charged) / _CORES
        return max(_CHECK_SECONDS, _SCAN_COST_FACTOR * cost, min(until_deadline, _TRACK_SECONDS))

    def kill(self) -> None:
        """SIGKILL every live member and wait until they have exited (bounded)."""
        _kill_group(self._root)
        for _ in range(_KILL_ROUNDS):
            self._scan()
            alive = [stat for stat in self._members.values() if stat.state not in ("Z", "X")]
            if not alive:
                return
            _kill_and_wait(alive)

    def _scan(self) -> float:
        """Find the members and their CPU on /proc; return the CPU seconds the scan took."""
        began = time.thread_time()
        stats = {stat.pid: stat for stat in map(_read_stat, _pids_since(self._root)) if stat is not None}
        members = {pid for pid, stat in stats.items() if self._known(stat)}
        _add_descendants(stats, members)
        marked = [pid for pid, stat in stats.items() if pid not in members and self._marked(stat)]
        if marked:
            members.update(marked)
            _add_descendants(stats, members)
        self._members = {pid: stats[pid] for pid in members}
        self._seen.update((stat.pid, stat.start) for stat in self._members.values())
        root = self._members.get(self._root)
        others = sum(stat.own_cpu + stat.reaped_cpu for pid, stat in self._members.items() if pid != self._root)
        self._rest = others + (root.reaped_cpu if root else 0.0)
        self.peak_cpu_seconds = max(self.peak_cpu_seconds, self._rest + (root.own_cpu if root else 0.0))
        return time.thread_time() - began

    def _known(self, stat: _Stat) -> bool:
        """Whether a process belongs to the tree by the cheap tests (no environment read)."""
        root = self._root
        return stat.pid == root or stat.session == root or stat.pgrp == root or (stat.pid, stat.start) in self._seen

    def _marked(self, stat: _Stat) -> bool:
        """Whether a process's environment holds the run's token."""
        key = (stat.pid, stat.start)
        if key in self._unmarked:
            return False
        if self._token in _environment(stat.pid):
            return True
        # Environments do not change after exec, so each process is read once per run.
        self._unmarked.add(key)
        return False


def _add_descendants(stats: dict[int, _Stat], members: set[int]) -> None:
    """Add to ``members`` every process in ``stats`` whose ancestry leads to a member."""
    # A parent starts before its child, so one pass in start order finds almost all.
    ordered = sorted(stats.values(), key=lambda stat: stat.start)
    grown = True
    while grown:
        grown = False
        for stat in ordered:
            if stat.pid not in members and stat.ppid in members:
                members.add(stat.pid)
                grown = True


def _pids_since(first: int) -> list[int]:
    """The pids on /proc allocated since ``first`` was (the allocator counts up to pid_max, then wraps).

    A process allocated a pid range's worth of pids ago cannot be told from an old one;
    a member seen before is still kept by `_ProcessTree`'s memory of it.
    """
    pids = [int(name) for name in os.listdir("/proc") if name.isdigit()]
    try:
        with open("/proc/loadavg", "rb") as stream:
            last = int(stream.read().split()[-1])  # the pid most recently allocated
    except (OSError, IndexError, ValueError):
        return pids
    if last >= first:
        return [pid for pid in pids if first <= pid <= last]
    return [pid for pid in pids if pid >= first or pid <= last]


def _read_stat(pid: int) -> _Stat | None:
    """A process's /proc/<pid>/stat, or None when it is gone or unreadable."""
    try:
        descriptor = os.open(f"/proc/{pid}/stat", os.O_RDONLY)
        try:
            data = os.read(descriptor, 4096)
        finally:
            os.close(descriptor)
        # After the command name (which may hold spaces or parentheses), from field 3 on.
        fields = data.rsplit(b")", 1)[1].split()
        ticks = [int(field) / _CLOCK_TICKS for field in fields[11:15]]
        return _Stat(pid, fields[0].decode(), int(fields[1]), int(fields[2]), int(fields[3]), int(fields[19]),
                     ticks[0] + ticks[1], ticks[2] + ticks[3])  # fmt: skip
    except (OSError, IndexError, ValueError):
        return None


def _environment(pid: int) -> bytes:
    """A process's environment as it was exec'd with; empty when unreadable (another user's, a zombie)."""
    try:
        with open(f"/proc/{pid}/environ", "rb") as stream:
            return stream.read()
    except OSError:
        return b""


def _kill_and_wait(stats: list[_Stat]) -> None:
    """SIGKILL these processes through pidfds (a reused pid is never hit) and wait until they exit."""
    pidfds = [pidfd for pidfd in map(_signal_kill, stats) if pidfd is not None]
    poller = select.poll()
    for pidfd in pidfds:
        poller.register(pidfd, select.POLLIN)
    pending, end = set(pidfds), time.monotonic() + _EXIT_WAIT_SECONDS
    try:
        while pending and time.monotonic() < end:
            for pidfd, _ in poller.poll(max(0.0, end - time.monotonic()) * 1000):
                poller.unregister(pidfd)
                pending.discard(pidfd)
    finally:
        for pidfd in pidfds:
            os.close(pidfd)


def _signal_kill(stat: _Stat) -> int | None:
    """SIGKILL one process if it is still the one scanned; its pidfd (readable once it exits), or None."""
    try:
        pidfd = os.pidfd_open(stat.pid)
    except OSError:
        return None
    # The pidfd pins the process: if its start time still matches, the signal cannot go astray.
    now = _read_stat(stat.pid)
    try:
        if now is None or now.start != stat.start:
            raise ProcessLookupError(stat.pid)
        signal.pidfd_send_signal(pidfd, signal.SIGKILL)
    except OSError:
        os.close(pidfd)
        return None
    return pidfd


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
    """CPU seconds a running process (all its threads, not its children) has used so far, from /proc; None if unreadable."""
    stat = _read_stat(pid)
    return None if stat is None else stat.own_cpu


def _kill_group(pid: int) -> None:
    """Kill the child's process group (the child and what it started that kept the group) at once."""
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
