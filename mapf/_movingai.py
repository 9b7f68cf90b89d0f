"""Reading and writing MovingAI `.map` and `.scen` files, exactly as strictly as the solvers' C++ reader."""

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

# The C++ reader (solvers/core/movingai.cpp) is the reference: every rule below mirrors one of its checks, so
# that a file accepted here never makes the solver binaries fail to load it. Where it reads bytes with
# std::getline, std::isspace ("C" locale) and std::stol, these read str with the same ASCII-only rules.
_C_SPACE = " \t\n\v\f\r"  # std::isspace in the "C" locale; Python's str.split() also splits on Unicode spaces
_C_WORDS = re.compile(r"[^ \t\n\v\f\r]+")  # what `stream >> word` reads
_C_INTEGER = re.compile(r"[ \t\n\v\f\r]*[+-]?[0-9]+")  # what std::stol consumes; int() would also take '1_0' and '١'
_DECIMAL = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?")
_INT_LIMIT = 2_147_483_647  # the C++ keeps |value| <= INT_MAX (so -2**31 is refused too)
_MAX_CELLS = 100_000_000  # the C++ refuses larger maps as "map too large"
_FREE_TILES = ".G"
_BLOCKED_TILES = "@OTSW"  # any other character is refused, here and in the C++
#: A row of nine tab-separated fields, none padded: non-negative ints of at most 9 ASCII
#: digits (within the C++ int range), a map name without tabs or edge spaces, a plain
#: decimal length. Such a row is read by this one match; any other goes field by field.
_CANONICAL_ROW = re.compile(r"([0-9]{1,9})\t([^\t\s](?:[^\t]*[^\t\s])?)" + r"\t([0-9]{1,9})" * 6 + r"\t([0-9]+(?:\.[0-9]+)?)")
_SCEN_INTEGER_FIELDS = (2, 3, 4, 5, 6, 7)  # width, height, start x, start y, goal x, goal y: the fields the C++ reads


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


def _lines(text: str) -> list[str]:
    """Split ``text`` into lines as ``std::getline`` does.

    Only '\\n' ends a line (``str.splitlines`` also splits on '\\r', '\\f', '\\x1c', U+2028, ...),
    and a final '\\n' does not start an empty last line.
    """
    lines = text.split("\n")
    if lines[-1] == "":
        lines.pop()
    return lines


def _trim_right(line: str) -> str:
    """``line`` without trailing C spaces (this drops the '\\r' of CRLF), like the C++ ``trim_right``."""
    return line.rstrip(_C_SPACE)


def _trim(line: str) -> str:
    """``line`` trimmed like the C++ ``trim``: C spaces on the right, only ' ' and '\\t' on the left."""
    return _trim_right(line).lstrip(" \t")


def _words(text: str) -> list[str]:
    """The whitespace-separated words of ``text``, split on C spaces only."""
    return _C_WORDS.findall(text)


def _ascii_lower(word: str) -> str:
    """``word`` lowercased like ``std::tolower`` in the "C" locale (the Kelvin sign must not become 'k')."""
    return word.lower() if word.isascii() else word


def _c_int(text: str) -> int | None:
    """``text`` as the C++ ``parse_int`` reads it: a base-10 int in [-INT_MAX, INT_MAX], else None."""
    if text.isascii() and text.isdigit():
        value = int(text)  # the common case, without the regex: ASCII digits only
    elif _C_INTEGER.fullmatch(text):
        value = int(text.lstrip(_C_SPACE))
    else:
        return None
    return value if -_INT_LIMIT <= value <= _INT_LIMIT else None


def _map_header(lines: list[str]) -> tuple[int, int, int]:
    """Read the header of a `.map` up to its 'map' line.

    Returns
    -------
    tuple of int
        Height, width, and the index in ``lines`` of the first map row.

    Raises
    ------
    MapFormatError
        For a line other than ``type ...``, ``height N``, ``width N`` or ``map`` (keys in any order and
        case, blank lines skipped, a repeated key's last value kept, as in C++), a missing 'map' line, a
        missing or non-positive height or width, or more than 10^8 cells.
    """
    size: dict[str, int | None] = {"height": None, "width": None}
    for index, line in enumerate(lines):
        words = _words(line)
        if not words:
            continue
        key = _ascii_lower(words[0])
        if key == "map":
            return (*_map_size(size["height"], size["width"], index + 1), index + 1)
        if key == "type":
            continue  # the C++ ignores the type's value; every MovingAI map says 'octile'
        if key not in size:
            raise MapFormatError(f"line {index + 1}: unexpected header line {_trim(line)!r} (expected type, height, width or map)")
        value = _c_int(words[1]) if len(words) > 1 else None
        if value is None:
            raise MapFormatError(f"line {index + 1}: bad header line {_trim(line)!r}: the {key} must be an integer")
        size[key] = value
    raise MapFormatError(f"line {len(lines)}: the file ends there, without the 'map' line that closes the header")


def _map_size(height: int | None, width: int | None, number: int) -> tuple[int, int]:
    """The height and width (None if missing) of the header closed at line ``number``, checked as the C++ checks them."""
    if height is None or width is None or height <= 0 or width <= 0:
        shown = ", ".join(f"{key} {'missing' if value is None else value}" for key, value in (("height", height), ("width", width)))
        raise MapFormatError(f"line {number}: the header needs a positive height and width ({shown})")
    if height * width > _MAX_CELLS:
        raise MapFormatError(f"line {number}: the map is too large ({height} x {width} cells, at most {_MAX_CELLS:,})")
    return height, width


def _map_rows(lines: list[str], first: int, height: int, width: int) -> list[str]:
    """The ``height`` rows from ``lines[first]`` on, each exactly ``width`` characters once trailing spaces are cut."""
    rows = [_trim_right(line) for line in lines[first : first + height]]
    for r, row in enumerate(rows):  # row by row before the count, as the C++ reads them
        if len(row) != width:
            raise MapFormatError(f"line {first + r + 1}: row {r} has {len(row)} cells, expected {width}")
    if len(rows) < height:
        raise MapFormatError(f"line {first + len(rows) + 1}: expected {height} rows, found {len(rows)} before the end of the file")
    for number, line in enumerate(lines[first + height :], start=first + height + 1):
        if _trim(line):
            raise MapFormatError(f"line {number}: more rows than the declared height {height} (only blank lines may follow the map)")
    return rows


def _obstacles(rows: list[str], first: int) -> np.ndarray:
    """The boolean obstacle array of checked rows (True = blocked); ``first`` is the line index of row 0."""
    cells = "".join(rows)
    unknown = set(cells) - set(_FREE_TILES + _BLOCKED_TILES)
    if unknown:
        r, c = next((r, c) for r, row in enumerate(rows) for c, tile in enumerate(row) if tile in unknown)
        raise MapFormatError(
            f"line {first + r + 1}: unknown tile {rows[r][c]!r} at row {r}, col {c} (free: {_FREE_TILES}, blocked: {_BLOCKED_TILES})"
        )
    tiles = np.frombuffer(cells.encode("ascii"), dtype=np.uint8).reshape(len(rows), len(rows[0]))
    return ~np.isin(tiles, np.frombuffer(_FREE_TILES.encode("ascii"), dtype=np.uint8))


def parse_map(text: str) -> np.ndarray:
    """Parse the text of a `.map` file into a boolean obstacle array (True = blocked).

    The rules are the C++ reader's: a header of ``type``, ``height N`` and ``width N`` lines closed by
    ``map`` (see `_map_header`), then exactly ``height`` rows of exactly ``width`` tiles (trailing spaces
    and the '\\r' of CRLF cut), then only blank lines. '.' and 'G' are free, '@OTSW' blocked.

    Raises
    ------
    MapFormatError
        A ValueError naming the line and what is wrong (a tile outside '.G@OTSW' included).
    """
    lines = _lines(text)
    height, width, first = _map_header(lines)
    return _obstacles(_map_rows(lines, first, height, width), first)


def format_map(obstacles: np.ndarray) -> str:
    """Render a boolean obstacle array as the text of a `.map` file."""
    obstacles = np.asarray(obstacles, dtype=bool)
    height, width = obstacles.shape
    rows = ["".join("@" if cell else "." for cell in row) for row in obstacles]
    return f"type octile\nheight {height}\nwidth {width}\nmap\n" + "\n".join(rows) + "\n"


def _read_text(path: str | Path) -> str:
    """The text of a file with its line endings untouched (text mode would turn a lone '\\r' into a line break)."""
    with open(path, encoding="utf-8", newline="") as file:
        return file.read()


def read_map(path: str | Path) -> np.ndarray:
    """Read a `.map` file into a boolean obstacle array (True = blocked)."""
    return parse_map(_read_text(path))


def write_map(path: str | Path, obstacles: np.ndarray) -> None:
    """Write a boolean obstacle array as a `.map` file."""
    Path(path).write_text(format_map(obstacles))


def _scen_fields(row: str) -> list[str]:
    """The fields of a trimmed scen row: tab-separated (each trimmed) if it holds a tab, else its words.

    Only the tab form can carry a map name with spaces, as in the C++.
    """
    if "\t" in row:
        return [_trim(field) for field in row.split("\t")]
    return _words(row)


def _scen_integer(fields: list[str], index: int, number: int) -> int:
    """Field ``index`` (0-based) of the row at line ``number`` as a C++ int."""
    value = _c_int(fields[index])
    if value is None:
        raise MapFormatError(f"line {number}: field {index + 1} {fields[index]!r} is not an integer")
    return value


def _optimal_length(fields: list[str], number: int) -> float:
    """The optimal length (9th field) of the row at line ``number``: a finite ASCII decimal number."""
    if len(fields) < 9:
        raise MapFormatError(f"line {number}: expected 9 fields, found {len(fields)} (the 9th is the optimal length)")
    if not _DECIMAL.fullmatch(fields[8]) or not math.isfinite(float(fields[8])):
        raise MapFormatError(f"line {number}: field 9 {fields[8]!r} is not a decimal number (the optimal length)")
    return float(fields[8])


def _check_inside(entry: ScenarioEntry, number: int) -> None:
    """Refuse a row whose stated size is not positive or whose start or goal lies outside it."""
    if entry.width <= 0 or entry.height <= 0:
        raise MapFormatError(f"line {number}: the stated map size {entry.width}x{entry.height} (width x height) is not positive")
    for kind, (row, col) in (("start", entry.start), ("goal", entry.goal)):
        if not (0 <= row < entry.height and 0 <= col < entry.width):
            raise MapFormatError(
                f"line {number}: the {kind} (x {col}, y {row}) is outside the stated {entry.width}x{entry.height} map (width x height)"
            )


def _scen_entry(row: str, number: int) -> ScenarioEntry:
    """The entry of one trimmed, non-blank scen row at line ``number``."""
    canonical = _CANONICAL_ROW.fullmatch(row)
    if canonical:  # the rows format_scen writes (and most files hold): the checks the pattern leaves
        bucket, name, width, height, sx, sy, gx, gy = canonical.group(1, 2, 3, 4, 5, 6, 7, 8)
        entry = ScenarioEntry(int(bucket), name, int(width), int(height), (int(sy), int(sx)), (int(gy), int(gx)),
                              float(canonical.group(9)))  # fmt: skip
        _check_inside(entry, number)
        return entry
    fields = _scen_fields(row)
    if len(fields) < 8:
        hint = " (the version line must be lowercase 'version 1')" if _ascii_lower(row).startswith("version") else ""
        raise MapFormatError(f"line {number}: expected at least 8 fields, found {len(fields)}{hint}")
    width, height, sx, sy, gx, gy = (_scen_integer(fields, index, number) for index in _SCEN_INTEGER_FIELDS)
    bucket = _scen_integer(fields, 0, number)
    entry = ScenarioEntry(bucket, fields[1], width, height, (sy, sx), (gy, gx), _optimal_length(fields, number))
    _check_inside(entry, number)
    return entry


def parse_scen(text: str) -> list[ScenarioEntry]:
    """Parse the text of a `.scen` file (version 1).

    The rules are the C++ reader's: blank lines and lines starting with lowercase 'version' are skipped
    (wherever they are; 'Version 1' is a malformed row); a row's fields are tab-separated if it holds a
    tab (so map names may hold spaces), else space-separated; fields 3 to 8 (width, height, start x,
    start y, goal x, goal y) are ASCII base-10 ints, and extra fields after the 9th are ignored.

    Raises
    ------
    MapFormatError
        A ValueError naming the line and what is wrong. Stricter than the C++ where it needs values the
        C++ ignores or checks later: the bucket must be an integer and the 9th field (optimal length) a
        decimal number; and every row is checked (the C++ reads only the rows of the agents it runs). A start
        or goal outside the row's stated size is refused here already; the C++ refuses it against the map,
        whose size the stated one must match (checked with the map by the callers, as are blocked cells).
    """
    entries = []
    for number, line in enumerate(_lines(text), start=1):
        row = _trim(line)
        if row and not row.startswith("version"):
            entries.append(_scen_entry(row, number))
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
    return parse_scen(_read_text(path))


def write_scen(path: str | Path, entries: list[ScenarioEntry]) -> None:
    """Write scenario entries as a `.scen` file."""
    Path(path).write_text(format_scen(entries))
