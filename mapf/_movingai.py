"""Reading and writing MovingAI `.map` and `.scen` files."""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

_FREE_CODES = np.frombuffer(b".G", dtype=np.uint8)
_BLOCKED_CODES = np.frombuffer(b"@OTSW", dtype=np.uint8)


class MapFormatError(ValueError):
    """A `.map` or `.scen` text that does not follow the MovingAI format."""


@dataclass(frozen=True)
class ScenarioEntry:
    """One row of a MovingAI scenario: a start/goal pair on a map.

    Coordinates are (row, col); the file stores x = col, y = row.
    """

    bucket: int
    map_name: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal_length: float


def parse_map(text: str) -> np.ndarray:
    """Parse the text of a `.map` file into a boolean obstacle array."""
    lines = [line.rstrip() for line in text.splitlines()]
    header: dict[str, str] = {}
    index = 0
    while index < len(lines) and lines[index].strip().lower() != "map":
        parts = lines[index].split()
        if len(parts) == 2:
            header[parts[0].lower()] = parts[1]
        elif parts:
            raise MapFormatError(f"unexpected header line {index + 1}: {lines[index]!r}")
        index += 1
    if index == len(lines):
        raise MapFormatError("no 'map' line")
    try:
        height, width = int(header["height"]), int(header["width"])
    except (KeyError, ValueError) as error:
        raise MapFormatError("header needs integer 'height' and 'width'") from error
    rows = lines[index + 1 : index + 1 + height]
    if len(rows) != height:
        raise MapFormatError(f"expected {height} rows, found {len(rows)}")
    for r, row in enumerate(rows):
        if len(row) < width:
            raise MapFormatError(f"row {r} has {len(row)} characters, expected {width}")
    tiles = np.frombuffer("".join(row[:width] for row in rows).encode("latin-1", "replace"), dtype=np.uint8)
    tiles = tiles.reshape(height, width)
    blocked = np.isin(tiles, _BLOCKED_CODES)
    unknown = ~blocked & ~np.isin(tiles, _FREE_CODES)
    if unknown.any():
        r, c = np.argwhere(unknown)[0]
        raise MapFormatError(f"unknown tile {rows[r][c]!r} at row {r}, col {c}")
    return blocked


def format_map(obstacles: np.ndarray) -> str:
    """Render a boolean obstacle array as the text of a `.map` file."""
    obstacles = np.asarray(obstacles, dtype=bool)
    height, width = obstacles.shape
    rows = ["".join("@" if cell else "." for cell in row) for row in obstacles]
    return f"type octile\nheight {height}\nwidth {width}\nmap\n" + "\n".join(rows) + "\n"


def read_map(path: str | Path) -> np.ndarray:
    """Read a `.map` file into a boolean obstacle array (True = blocked)."""
    return parse_map(Path(path).read_text())


def write_map(path: str | Path, obstacles: np.ndarray) -> None:
    """Write a boolean obstacle array as a `.map` file."""
    Path(path).write_text(format_map(obstacles))


def parse_scen(text: str) -> list[ScenarioEntry]:
    """Parse the text of a `.scen` file (version 1)."""
    entries = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lower().startswith("version"):
            continue
        fields = line.rstrip("\r\n").split("\t")
        if len(fields) != 9:
            fields = line.split()
        if len(fields) != 9:
            raise MapFormatError(f"scen line {number}: expected 9 fields, found {len(fields)}")
        try:
            bucket, width, height, sx, sy, gx, gy = (int(fields[i]) for i in (0, 2, 3, 4, 5, 6, 7))
            length = float(fields[8])
        except ValueError as error:
            raise MapFormatError(f"scen line {number}: {error}") from error
        entries.append(ScenarioEntry(bucket, fields[1], width, height, (sy, sx), (gy, gx), length))
    return entries


def format_scen(entries: list[ScenarioEntry]) -> str:
    """Render scenario entries as the text of a `.scen` file."""
    lines = ["version 1"]
    for e in entries:
        lines.append(
            f"{e.bucket}\t{e.map_name}\t{e.width}\t{e.height}\t{e.start[1]}\t{e.start[0]}"
            f"\t{e.goal[1]}\t{e.goal[0]}\t{e.optimal_length:.8f}"
        )
    return "\n".join(lines) + "\n"


def read_scen(path: str | Path) -> list[ScenarioEntry]:
    """Read a `.scen` file."""
    return parse_scen(Path(path).read_text())


def write_scen(path: str | Path, entries: list[ScenarioEntry]) -> None:
    """Write scenario entries as a `.scen` file."""
    Path(path).write_text(format_scen(entries))
