"""Stops a local Ray's leftover processes when the coordinator that started them dies (stdlib only).

The coordinator starts this script with a pipe on its stdin and writes one line per
process to watch: ``PID START_TICKS`` (field 22 of ``/proc/PID/stat``). End of input
means the coordinator has gone, however it went (SIGKILL included); after a grace
period for Ray's own shutdown, every watched process still running with the same
start time (not a reused pid) gets SIGTERM, then SIGKILL.
"""

import os
import signal
import sys
import time

GRACE_SECONDS = 2.0
KILL_AFTER_SECONDS = 3.0


def start_ticks(pid: int) -> int | None:
    """When a process started, in clock ticks since boot; None when it does not exist."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as stat:
            text = stat.read().decode(errors="replace")
    except OSError:
        return None
    # The command name (field 2) may hold spaces and parentheses: split after its last ')'.
    return int(text.rsplit(")", 1)[1].split()[19])


def parent_of(pid: int) -> int | None:
    """The parent pid of a process; None when it does not exist."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as stat:
            text = stat.read().decode(errors="replace")
    except OSError:
        return None
    return int(text.rsplit(")", 1)[1].split()[1])


def descendants(pid: int) -> list[int]:
    """Every process below ``pid`` in the process tree (children, their children, ...)."""
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            parent = parent_of(int(entry))
            if parent is not None:
                parents.setdefault(parent, []).append(int(entry))
    found, frontier = [], [pid]
    while frontier:
        children = parents.get(frontier.pop(), [])
        found.extend(children)
        frontier.extend(children)
    return found


def command_line(pid: int) -> str:
    """A process's command line as one string ('' when it is gone)."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as cmdline:
            return cmdline.read().replace(b"\0", b" ").decode(errors="replace").strip()
    except OSError:
        return ""


def still_ours(pid: int, ticks: int) -> bool:
    """True while ``pid`` is the process that was recorded (not exited, pid not reused)."""
    return start_ticks(pid) == ticks


def signal_all(watched: list[tuple[int, int]], signum: int) -> list[tuple[int, int]]:
    """Send ``signum`` to each watched process still ours; return those."""
    hit = []
    for pid, ticks in watched:
        if still_ours(pid, ticks):
            try:
                os.kill(pid, signum)
                hit.append((pid, ticks))
            except OSError:
                pass
    return hit


def reap(watched: list[tuple[int, int]]) -> None:
    """SIGTERM the watched processes still running, SIGKILL those left after a while."""
    alive = signal_all(watched, signal.SIGTERM)
    deadline = time.monotonic() + KILL_AFTER_SECONDS
    while alive and time.monotonic() < deadline:
        time.sleep(0.1)
        alive = [(pid, ticks) for pid, ticks in alive if still_ours(pid, ticks)]
    signal_all(alive, signal.SIGKILL)


def main() -> None:
    """Read the watch list until end of input, then reap."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    watched = []
    for line in sys.stdin:
        pid, ticks = line.split()
        watched.append((int(pid), int(ticks)))
    time.sleep(GRACE_SECONDS)
    reap(watched)


if __name__ == "__main__":
    main()
