"""Tests that the Python MovingAI readers are exactly as strict as the solvers' C++ reader (solvers/core/movingai.cpp)."""

import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from conftest import shared_data, solver_binary
from mapf import MapFormatError, ScenarioEntry, format_scen, parse_map, parse_scen, read_map, read_scen

_ROWS = "....\n.@..\n....\n"  # 4 wide, 3 high: x = col, y = row; (x 1, y 1) is blocked
_MAP = "type octile\nheight 3\nwidth 4\nmap\n" + _ROWS


def _row(sx: str = "0", sy: str = "0", gx: str = "3", gy: str = "2", *, bucket: str = "0", name: str = "m.map",
         size: tuple[str, str] = ("4", "3"), length: str = "3.0", sep: str = "\t") -> str:
    """One scen row on the 4x3 map, its fields given as text so that each can be malformed."""
    return sep.join([bucket, name, *size, sx, sy, gx, gy, length]) + "\n"


_SECOND = _row("3", "0", "0", "2")
_SCEN = "version 1\n" + _row() + _SECOND


def _map_with(header: str = "type octile\nheight 3\nwidth 4\nmap\n", rows: str = _ROWS) -> str:
    """The 4x3 map with another header or other rows."""
    return header + rows


# Each was accepted by the readers before they followed the C++ rules: (text, line named, what is said).
MAP_REFUSED = [
    pytest.param(_map_with(rows="..@@@@\n.@..\n....\n"), 5, "row 0 has 6 cells, expected 4", id="row-longer-than-width"),
    pytest.param(_map_with(rows=_ROWS + "....\n"), 8, "more rows than the declared height 3", id="row-after-height"),
    pytest.param(_map_with(header="type octile\nheight 3\nwidth -1\nmap\n"), 4, "positive height and width", id="width-negative"),
    pytest.param("type octile\nheight 0\nwidth 4\nmap\n", 4, "positive height and width (height 0, width 4)", id="height-zero"),
    pytest.param("type octile\nheight 3\nwidth 0\nmap\n\n\n\n", 4, "positive height and width (height 3, width 0)", id="width-zero"),
    pytest.param(_map_with(header="type octile\nfoo bar\nheight 3\nwidth 4\nmap\n"), 2, "unexpected header line 'foo bar'", id="foo-bar"),
    pytest.param(_map_with(header="type octile\nheight \u0663\nwidth 4\nmap\n"), 2, "the height must be an integer", id="arabic-indic"),
    pytest.param(_map_with(header="type octile\nheight 0_3\nwidth 4\nmap\n"), 2, "the height must be an integer", id="underscore-digits"),
    pytest.param(_map_with(header="type octile\nheight\u00a03\nwidth 4\nmap\n"), 2, "unexpected header line", id="no-break-space"),
    pytest.param(_MAP.replace("\n", "\r"), 1, "without the 'map' line", id="lone-cr-line-ends"),
]

# Each was accepted by the readers before they followed the C++ rules: (text, line named, what is said).
SCEN_REFUSED = [
    pytest.param("Version 1\n" + _row(), 1, "expected at least 8 fields, found 2 (the version line must be lowercase", id="Version"),
    pytest.param("VERSION 1\n" + _row(), 1, "expected at least 8 fields, found 2", id="VERSION"),
    pytest.param("version 1\n" + _row(sx="0_1"), 2, "field 5 '0_1' is not an integer", id="underscore-digits"),
    pytest.param("version 1\n" + _row(gx="\u0663"), 2, "field 7 '\u0663' is not an integer", id="arabic-indic-digit"),
    pytest.param("version 1\n" + _row(size=("\u0664", "3")), 2, "field 3 '\u0664' is not an integer", id="arabic-indic-width"),
    pytest.param("version 1\n" + _row(sx="2147483648"), 2, "field 5 '2147483648' is not an integer", id="int-overflow"),
    pytest.param("version 1\n" + _row(sx="4"), 2, "the start (x 4, y 0) is outside the stated 4x3 map", id="x-outside"),
    pytest.param("version 1\n" + _row(gy="-1"), 2, "the goal (x 3, y -1) is outside the stated 4x3 map", id="y-negative"),
    pytest.param("version 1\n" + _row(size=("0", "0"), sx="0", gx="0", gy="0"), 2, "map size 0x0", id="size-zero"),
    pytest.param("version 1\n" + _row(bucket="1_0"), 2, "field 1 '1_0' is not an integer", id="bucket-underscore"),
    pytest.param("version 1\n" + _row(length="1_0.5"), 2, "field 9 '1_0.5' is not a decimal number", id="length-underscore"),
    pytest.param("version 1\n" + _row(length="nan"), 2, "field 9 'nan' is not a decimal number", id="length-nan"),
    pytest.param("version 1\n" + _row(sep="\u00a0"), 2, "expected at least 8 fields, found 1", id="no-break-space-separated"),
]


@pytest.mark.parametrize(("text", "line", "said"), MAP_REFUSED)
def test_malformed_map_is_refused_naming_its_line(text, line, said):
    with pytest.raises(MapFormatError) as caught:
        parse_map(text)
    assert str(caught.value).startswith(f"line {line}: ") and said in str(caught.value), caught.value


@pytest.mark.parametrize(("text", "line", "said"), SCEN_REFUSED)
def test_malformed_scen_is_refused_naming_its_line(text, line, said):
    with pytest.raises(MapFormatError) as caught:
        parse_scen(text)
    assert str(caught.value).startswith(f"line {line}: ") and said in str(caught.value), caught.value


@pytest.mark.parametrize(
    "text",
    [
        pytest.param(_MAP.replace("\n", "\r\n"), id="crlf"),
        pytest.param(_map_with(rows="....  \n.@..\t\n....\r\n\n  \n\r\n"), id="trailing-spaces-and-blank-lines"),
        pytest.param(_map_with(header="\nWIDTH 4\nHeight 3\nMap\n"), id="keys-in-any-order-and-case-no-type"),
        pytest.param(_map_with(header="type octile\nheight +3\nwidth 04\nmap\n"), id="plus-sign-and-leading-zero"),
        pytest.param(_map_with(rows=".G..\n.@..\n...."), id="no-final-newline"),
    ],
)
def test_standard_map_variants_are_read(text):
    expected = np.zeros((3, 4), dtype=bool)
    expected[1, 1] = True
    assert np.array_equal(parse_map(text), expected)


def test_only_dot_and_g_are_free_and_at_otsw_blocked():
    obstacles = parse_map("type octile\nheight 2\nwidth 7\nmap\n.G@OTSW\n@OTSW.G\n")
    assert obstacles.tolist() == [[False, False, True, True, True, True, True], [True, True, True, True, True, False, False]]


@pytest.mark.parametrize(
    "text",
    [
        pytest.param(_SCEN, id="tab-separated"),
        pytest.param(_SCEN.replace("\t", " "), id="space-separated"),
        pytest.param(_SCEN.replace("\t", "  \t "), id="tab-separated-padded"),
        pytest.param(_SCEN.replace("\n", "\r\n"), id="crlf"),
        pytest.param(_row() + _SECOND, id="no-version-line"),
        pytest.param("  version 1\n" + _row() + "\n" + _SECOND, id="indented-version-and-blank-line"),
        pytest.param("version 1\n" + _row() + "version 1\n" + _SECOND, id="version-line-again"),
        pytest.param("version 1\n" + _row(length="3.0\textra") + _SECOND, id="fields-after-the-ninth"),
        pytest.param("version 1\n" + _row(sx="+0", gx="03") + _SECOND, id="plus-sign-and-leading-zero"),
    ],
)
def test_standard_scen_variants_are_read(text):
    entries = parse_scen(text)
    assert [(e.start, e.goal) for e in entries] == [((0, 0), (2, 3)), ((0, 3), (2, 0))]  # (row, col) = (y, x)
    assert {(e.bucket, e.map_name, e.width, e.height, e.optimal_length) for e in entries} == {(0, "m.map", 4, 3, 3.0)}


def test_the_rows_format_scen_writes_read_as_the_same_rows_written_otherwise():
    rng = np.random.default_rng(3)
    entries = [
        ScenarioEntry(int(rng.integers(100)), name, 32, 24, (int(rng.integers(24)), int(rng.integers(32))),
                      (int(rng.integers(24)), int(rng.integers(32))), float(rng.integers(1000)) / 8)
        for name in ("m.map", "a map.map", "x")
    ]  # fmt: skip
    text = format_scen(entries)
    assert parse_scen(text) == entries
    # Padded fields (read field by field, not by the one-match form) give the same entries.
    assert parse_scen(text.replace("\t", " \t ")) == entries
    with pytest.raises(MapFormatError, match="line 1: the start .* is outside the stated"):
        parse_scen("0\tm.map\t4\t3\t4\t0\t0\t0\t1.0\n")  # x 4 on a map 4 wide, in the one-match form


def test_map_names_with_spaces_need_tab_separated_fields():
    (entry,) = parse_scen("version 1\n" + _row(name="my maps/room 1.map"))
    assert entry.map_name == "my maps/room 1.map"
    with pytest.raises(MapFormatError, match="line 2: field 3 'maps/room' is not an integer"):
        parse_scen("version 1\n" + _row(name="my maps/room 1.map", sep=" "))


def test_file_readers_keep_line_endings(tmp_path):
    crlf, lone_cr = tmp_path / "crlf.map", tmp_path / "cr.map"
    crlf.write_bytes(_MAP.replace("\n", "\r\n").encode())
    lone_cr.write_bytes(_MAP.replace("\n", "\r").encode())  # text mode would read '\r' as a line break; the C++ does not
    assert read_map(crlf).shape == (3, 4)
    with pytest.raises(MapFormatError, match="without the 'map' line"):
        read_map(lone_cr)
    scen = tmp_path / "m.scen"
    scen.write_bytes(_SCEN.replace("\n", "\r").encode())
    assert read_scen(scen) == []  # one line, starting with 'version': skipped, as the C++ skips it


# (id, map text, scen text, agents): each pair run by Python and by the C++ reader of a solver binary.
AGREEMENT = [
    ("standard", _MAP, _SCEN, 2),
    ("tiles", _map_with(rows="..O.\nS@TW\n.G..\n"), _SCEN, 2),
    ("unknown-tile", _map_with(rows="....\n.x..\n....\n"), _SCEN, 2),
    *((f"map-{p.id}", p.values[0], _SCEN, 2) for p in MAP_REFUSED),
    ("map-crlf", _MAP.replace("\n", "\r\n"), _SCEN, 2),
    ("map-trailing-spaces", _map_with(rows="....  \n.@..\t\n....\r\n\n  \n"), _SCEN, 2),
    ("map-keys-any-order", _map_with(header="\nWIDTH 4\nHeight 3\nMap\n"), _SCEN, 2),
    ("map-plus-sign", _map_with(header="type octile\nheight +3\nwidth 4\nmap\n"), _SCEN, 2),
    ("map-short-row", _map_with(rows="...\n.@..\n....\n"), _SCEN, 2),
    ("map-missing-row", _map_with(rows="....\n.@..\n"), _SCEN, 2),
    ("map-blank-line-before-rows", _map_with(rows="\n" + _ROWS), _SCEN, 2),
    ("map-no-map-line", "type octile\nheight 3\nwidth 4\n", _SCEN, 2),
    ("map-height-without-value", _map_with(header="type octile\nheight\nwidth 4\nmap\n"), _SCEN, 2),
    ("map-height-decimal", _map_with(header="type octile\nheight 3.0\nwidth 4\nmap\n"), _SCEN, 2),
    ("map-width-overflow", _map_with(header="type octile\nheight 3\nwidth 2147483648\nmap\n"), _SCEN, 2),
    ("map-too-large", "type octile\nheight 10001\nwidth 10001\nmap\n", _SCEN, 2),
    *((f"scen-{p.id}", _MAP, p.values[0], 1) for p in SCEN_REFUSED if not p.id.startswith(("bucket", "length"))),
    ("scen-space-separated", _MAP, _SCEN.replace("\t", " "), 2),
    ("scen-padded-tabs", _MAP, _SCEN.replace("\t", "  \t "), 2),
    ("scen-crlf", _MAP, _SCEN.replace("\n", "\r\n"), 2),
    ("scen-no-version", _MAP, _row() + _SECOND, 2),
    ("scen-version-again", _MAP, "version 1\n" + _row() + "version 9\n" + _SECOND, 2),
    ("scen-indented-version", _MAP, "  version 1\n" + _row() + _SECOND, 2),
    ("scen-name-with-spaces", _MAP, "version 1\n" + _row(name="my map.map") + _SECOND, 2),
    ("scen-name-with-spaces-space-separated", _MAP, "version 1\n" + _row(name="my map.map", sep=" "), 1),
    ("scen-extra-field", _MAP, "version 1\n" + _row(length="3.0\tx") + _SECOND, 2),
    ("scen-plus-sign", _MAP, "version 1\n" + _row(sx="+0"), 1),
    ("scen-decimal-coordinate", _MAP, "version 1\n" + _row(sx="0.0"), 1),
    ("scen-seven-fields", _MAP, "version 1\n0\tm.map\t4\t3\t0\t0\t3\n", 1),
    ("scen-too-few-rows", _MAP, _SCEN, 3),
    ("scen-lone-cr", _MAP, _SCEN.replace("\n", "\r"), 1),
]

# Where Python refuses what the C++ would run: values the C++ never reads (bucket, optimal length, rows past
# the agents it runs).
PYTHON_ONLY = [
    ("bucket-not-integer", _MAP, "version 1\n" + _row(bucket="b"), 1),
    ("bucket-underscore", _MAP, "version 1\n" + _row(bucket="1_0"), 1),
    ("eight-fields", _MAP, "version 1\n0\tm.map\t4\t3\t0\t0\t3\t2\n", 1),
    ("length-nan", _MAP, "version 1\n" + _row(length="nan"), 1),
    ("bad-row-past-the-agents", _MAP, _SCEN + "garbage\n", 2),
]


def _python_accepts(map_path: Path, scen_path: Path, agents: int) -> bool:
    """Whether the Python readers read the pair, with at least ``agents`` rows (what the C++ asks of a run)."""
    try:
        read_map(map_path)
        return len(read_scen(scen_path)) >= agents
    except ValueError:
        return False


def _cpp_accepts(binary: Path, map_path: Path, scen_path: Path, agents: int) -> bool:
    """Whether the solver binary loads the pair (exit 0), or refuses it in its readers (exit 2)."""
    output = map_path.with_suffix(".json")
    done = subprocess.run(
        [str(binary), "--map", str(map_path), "--scen", str(scen_path), "--agents", str(agents), "--time-limit", "5",
         "--output", str(output)],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert done.returncode in (0, 2), done.stderr
    assert done.returncode == 0 or " map " in done.stderr or " scenario " in done.stderr, done.stderr
    return done.returncode == 0


def _verdicts(cases: list[tuple[str, str, str, int]], directory: Path) -> dict[str, tuple[bool, bool]]:
    """(Python accepts, C++ accepts) of each case, the pair written as bytes to files."""
    binary = solver_binary("pibt")
    verdicts = {}
    for name, map_text, scen_text, agents in cases:
        folder = directory / name
        folder.mkdir()
        map_path, scen_path = folder / "m.map", folder / "m.scen"
        map_path.write_bytes(map_text.encode())
        scen_path.write_bytes(scen_text.encode())
        verdicts[name] = (_python_accepts(map_path, scen_path, agents), _cpp_accepts(binary, map_path, scen_path, agents))
    return verdicts


def test_python_and_cpp_readers_refuse_the_same_files(tmp_path):
    verdicts = _verdicts(AGREEMENT, tmp_path)
    differ = {name: f"python {'accepts' if py else 'refuses'}, C++ {'accepts' if cpp else 'refuses'}"
              for name, (py, cpp) in verdicts.items() if py != cpp}  # fmt: skip
    assert not differ, differ
    assert sum(py for py, _ in verdicts.values()) >= 15 and sum(not py for py, _ in verdicts.values()) >= 30  # both sides tried


def test_python_is_stricter_than_cpp_only_where_documented(tmp_path):
    assert _verdicts(PYTHON_ONLY, tmp_path) == {name: (False, True) for name, *_ in PYTHON_ONLY}


def test_malformed_files_are_a_422_field_error_and_cli_exit_code_2(tmp_path, capsys):
    from api.cli import main
    from services import MapSource

    text = MAP_REFUSED[0].values[0]
    with pytest.raises(ValidationError, match="line 5: row 0 has 6 cells, expected 4") as caught:
        MapSource.model_validate({"map": text})  # the API answers a request's ValidationError with 422
    assert caught.value.errors()[0]["loc"] == ("map",)
    with pytest.raises(ValidationError, match="line 1: expected at least 8 fields") as caught:
        MapSource.model_validate({"map": _MAP, "scens": ["Version 1\n" + _row()]})
    assert caught.value.errors()[0]["loc"] == ("scens", 0)
    path = tmp_path / "long.map"
    path.write_text(text)
    assert main(["validate", str(path), "--algorithm", "pibt", "--agents", "1", "--data-dir", str(tmp_path)]) == 2
    assert "line 5: row 0 has 6 cells" in capsys.readouterr().err


def test_every_shared_map_and_a_scen_of_each_still_parse():
    data = shared_data()
    maps = scens = 0
    for archive in sorted((data / "mapf-benchmark").glob("*.zip")):
        with zipfile.ZipFile(archive) as bundle:
            for member in bundle.namelist():
                if member.endswith((".map", "-random-1.scen")):  # test_mapf reads each even-1 scen
                    text = bundle.read(member).decode()
                    if member.endswith(".map"):
                        maps += parse_map(text).size > 0
                    else:
                        scens += len(parse_scen(text)) > 0
    for path in sorted((data / "movingai-mazes").glob("*.map")):
        maps += read_map(path).size > 0
    assert (maps, scens) == (33 + 60, 33)
