"""Shared parts of the fake reference programs (EECBS, PBS, lacam3, pibt2) used by tests/test_adapters.py.

The fakes mimic each program's command line and output files, not its search: every
agent follows its own BFS shortest path, ignoring the others. The environment says what
to do: QDM_FAKE_MODE (solved, timeout, no_solution, garbage, crash, busy, ...) and
QDM_FAKE_LOG (a JSON file receiving the argv and the input files the fake read).
"""

import json
import os
import signal
import time
from collections import deque
from pathlib import Path

Cell = tuple[int, int]  # (row, col)


def mode() -> str:
    """What the test asked this fake to do."""
    return os.environ.get("QDM_FAKE_MODE", "solved")


def log(argv: list[str], **files: str) -> None:
    """Record the argv and the texts of the input files, for the test to check the translation."""
    target = os.environ.get("QDM_FAKE_LOG")
    if target:
        Path(target).write_text(json.dumps({"argv": argv, "cwd": os.getcwd(), **files}))


def misbehave(current: str) -> None:
    """Modes shared by every fake: crash before writing anything, or burn CPU past any limit."""
    if current == "crash":
        os.kill(os.getpid(), signal.SIGSEGV)
    if current == "busy":
        end = time.monotonic() + 60
        while time.monotonic() < end:
            pass


def read_grid(path: str) -> list[str]:
    """Rows of a MovingAI map ('.' free, anything else blocked, as EECBS reads it)."""
    lines = Path(path).read_text().splitlines()
    height = int(lines[1].split()[1])
    start = lines.index("map") + 1
    return lines[start : start + height]


def bfs_path(grid: list[str], start: Cell, goal: Cell) -> list[Cell] | None:
    """A shortest 4-connected path from start to goal, or None when unreachable."""
    parents: dict[Cell, Cell | None] = {start: None}
    queue = deque([start])
    while queue:
        cell = queue.popleft()
        if cell == goal:
            path = [cell]
            while parents[path[-1]] is not None:
                path.append(parents[path[-1]])
            return path[::-1]
        row, col = cell
        for nxt in ((row - 1, col), (row + 1, col), (row, col - 1), (row, col + 1)):
            r, c = nxt
            if 0 <= r < len(grid) and 0 <= c < len(grid[r]) and grid[r][c] == "." and nxt not in parents:
                parents[nxt] = cell
                queue.append(nxt)
    return None


def padded(paths: list[list[Cell]]) -> list[list[Cell]]:
    """Paths made equally long by waiting at the last cell (a configuration per timestep)."""
    horizon = max(len(path) for path in paths)
    return [path + [path[-1]] * (horizon - len(path)) for path in paths]


def kei_cells(cells: list[Cell]) -> str:
    """``(x,y),(x,y),`` as lacam3 and pibt2 print configurations."""
    return "".join(f"({col},{row})," for row, col in cells)


def kei_solution(paths: list[list[Cell]]) -> str:
    """The ``solution=`` block of lacam3 / pibt2: one ``t:(x,y),...`` line per timestep."""
    lines = ["solution="]
    if paths:
        full = padded(paths)
        for t in range(len(full[0])):
            lines.append(f"{t}:" + kei_cells([path[t] for path in full]))
    return "\n".join(lines) + "\n"
