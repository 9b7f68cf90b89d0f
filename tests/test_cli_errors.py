"""Bad input to `qdmapper` is exit code 2 and one `qdmapper:` line naming the problem: no traceback, no silent default.

Every case here is refused before any work starts (no Ray, no solver run), so the file runs in seconds.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from api.cli import _progress_line, main
from conftest import REPO, run_python
from services import JobStatus
from tiny_config import tiny_config

HUGE = "99999999999999999999"  # past SQLite's 64-bit integers


@pytest.fixture(autouse=True)
def isolated(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """No QDMAPPER_* setting of the caller's, and HOME, caches and the default data dir under tmp_path."""
    for variable in [name for name in os.environ if name.startswith("QDMAPPER_")]:
        monkeypatch.delenv(variable)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.chdir(tmp_path)  # the default data directory, if anything fell back to it


def refused(capsys: pytest.CaptureFixture, *argv: str) -> str:
    """Run the CLI in process; assert exit 2 with exactly one `qdmapper:` line on stderr, and return that line."""
    capsys.readouterr()
    assert main([str(arg) for arg in argv]) == 2
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("qdmapper: "), err
    return lines[0]


def a_file(tmp_path: Path) -> Path:
    """A regular file where a data directory is expected; its content must survive."""
    path = tmp_path / "not-a-dir"
    path.write_text("keep me\n")
    return path


def a_map(tmp_path: Path) -> Path:
    path = tmp_path / "ok.map"
    path.write_text("type octile\nheight 4\nwidth 4\nmap\n....\n....\n....\n....\n")
    return path


def a_config(tmp_path: Path, text: str | None = None, **overrides) -> Path:
    """A config file: the tiny config (with overrides) or the given text."""
    path = tmp_path / "config.yaml"
    path.write_text(text if text is not None else yaml.safe_dump(tiny_config(**overrides)))
    return path


# a. a config that is not UTF-8
def test_a_config_that_is_not_utf8(tmp_path, capsys):
    path = tmp_path / "bad_utf8.yaml"
    path.write_bytes(b"name: \xff\xfe\n")
    line = refused(capsys, "run", path, "--data-dir", tmp_path / "data")
    assert f"cannot read config {path}" in line and "not UTF-8" in line and "0xff" in line


# b. --data-dir naming a file, for every command that opens the data directory
@pytest.mark.parametrize("command", ["figure", "validate", "run", "export", "serve"])
def test_data_dir_that_is_a_file(tmp_path, capsys, command):
    data_dir = a_file(tmp_path)
    argv = {
        "figure": ["figure", "1", "archive"],
        "validate": ["validate", a_map(tmp_path), "--algorithm", "pibt:1", "--agents", "2", "--instances", "1"],
        "run": ["run", a_config(tmp_path)],
        "export": ["export", "1", tmp_path / "out"],
        "serve": ["serve"],
    }[command]
    line = refused(capsys, *argv, "--data-dir", data_dir)
    assert f"--data-dir {data_dir} is not a directory" in line
    assert data_dir.read_text() == "keep me\n"


def test_data_dir_from_the_environment_that_is_a_file(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("QDMAPPER_DATA_DIR", str(a_file(tmp_path)))
    assert "$QDMAPPER_DATA_DIR" in refused(capsys, "figure", "1", "archive")


def test_data_dir_below_a_file(tmp_path, capsys):
    line = refused(capsys, "figure", "1", "archive", "--data-dir", a_file(tmp_path) / "data")
    assert "cannot create it" in line


# c. a bad QDMAPPER_* variable
@pytest.mark.parametrize(("value", "reason"), [("abc", "valid integer"), ("0", "greater than or equal to 1")])
@pytest.mark.parametrize("command", ["figure", "run"])
def test_bad_environment_variable(tmp_path, capsys, monkeypatch, command, value, reason):
    monkeypatch.setenv("QDMAPPER_NUM_CPUS", value)
    argv = ["figure", "1", "archive"] if command == "figure" else ["run", a_config(tmp_path)]
    line = refused(capsys, *argv, "--data-dir", tmp_path / "data")
    assert f"$QDMAPPER_NUM_CPUS={value!r}" in line and reason in line


# d. ids past SQLite's integers
@pytest.mark.parametrize(
    ("argv", "argument"),
    [
        (["figure", HUGE, "archive"], "argument id"),
        (["export", HUGE, "out2"], "argument id"),
        (["figure", "1", "growth", "--cell", HUGE], "argument --cell"),
        (["figure", "0", "archive"], "argument id"),
        (["figure", "1", "growth", "--cell", "-1"], "argument --cell"),
    ],
)
def test_ids_out_of_range(tmp_path, capsys, argv, argument):
    line = refused(capsys, *argv, "--data-dir", tmp_path / "data")
    assert argument in line and "out of range" in line and "9223372036854775807" in line


@pytest.mark.parametrize("command", [["figure", "1", "archive"], ["serve"]])
def test_a_bad_solvers_file_is_a_usage_error(tmp_path, capsys, monkeypatch, command):
    solvers = tmp_path / "solvers.yaml"
    solvers.write_text("solvers:\n  - {name: pibt, program: [/bin/true], metric: runtime}\n")  # a built-in's name
    monkeypatch.setenv("QDMAPPER_SOLVERS_FILE", str(solvers))
    line = refused(capsys, *command, "--data-dir", tmp_path / "data")
    assert "$QDMAPPER_SOLVERS_FILE" in line and "names already taken: pibt" in line
    solvers.write_text("solvers:\n  - {name: mine, command: [x]}\n")
    line = refused(capsys, *command, "--data-dir", tmp_path / "data")
    assert "solvers file" in line and "command: Extra inputs are not permitted" in line


# e. a URL httpx cannot parse
@pytest.mark.parametrize("url", ["http://[::1", "ftp://example.org", "localhost:8000", "http://host:99999"])
def test_bad_url(tmp_path, capsys, url):
    assert "argument --url" in refused(capsys, "status", "--url", url)
    assert "argument --url" in refused(capsys, "submit", a_config(tmp_path), "--url", url)


# f. a --csv that cannot be written: refused before anything runs
@pytest.mark.parametrize(("csv", "said"), [("missing/r.csv", "does not exist"), ("not-a-dir/r.csv", "is not a directory"),
                                           (".", "is a directory")])  # fmt: skip
def test_validate_csv_checked_before_running(tmp_path, capsys, csv, said):
    a_file(tmp_path)
    # 'nosuch' would also be refused, but only after the --csv check (today's code ran first and lost the CSV)
    line = refused(capsys, "validate", a_map(tmp_path), "--algorithm", "nosuch", "--agents", "2", "--csv", tmp_path / csv,
                   "--data-dir", tmp_path / "data")  # fmt: skip
    assert "--csv" in line and said in line


def test_csv_write_failure_is_a_usage_error(tmp_path):
    from api.cli import UsageError, _write_text

    with pytest.raises(UsageError, match="--csv .*cannot write it"):
        _write_text(tmp_path / "gone" / "r.csv", "a,b\n", "--csv")


# g. serve on a port or host that cannot be
@pytest.mark.parametrize(("argv", "argument"), [(["--port", "99999"], "--port"), (["--port", "0"], "--port"), (["--host", ""], "--host")])
def test_serve_refuses_bad_port_and_host(tmp_path, capsys, monkeypatch, argv, argument):
    import uvicorn

    def must_not_serve(*args, **kwargs):
        raise AssertionError("serve started with a bad address")

    monkeypatch.setattr(uvicorn, "run", must_not_serve)
    assert f"argument {argument}" in refused(capsys, "serve", *argv, "--data-dir", tmp_path / "data")


# h. an empty time limit after the colon
def test_empty_time_limit_is_refused(tmp_path, capsys):
    # an unknown name, so that today's code (which took the default limit) stops too, but on the name
    line = refused(capsys, "validate", a_map(tmp_path), "--algorithm", "nosuch:", "--agents", "2", "--data-dir", tmp_path / "data")
    assert "--algorithm nosuch:" in line and "time limit" in line


# i. --cell where the figure shows fewer cells
@pytest.mark.parametrize(
    ("argv", "said"),
    [
        (["archive", "--cell", "5"], "figure archive takes no --cell, got 1"),
        (["history", "--cell", "5"], "figure history takes no --cell, got 1"),
        (["growth", "--cell", "2", "--cell", "77"], "figure growth takes one --cell, got 2"),
        (["maps", *[arg for cell in range(5) for arg in ("--cell", str(cell))]], "figure maps takes at most 4 --cell, got 5"),
    ],
)
def test_figure_refuses_cells_it_would_ignore(tmp_path, capsys, argv, said):
    assert said in refused(capsys, "figure", "1", *argv, "--data-dir", tmp_path / "data")


# j. one line on stderr: the database's migration log stays quiet, our progress log does not
def test_an_error_is_the_only_line_on_stderr(tmp_path):
    done = subprocess.run([sys.executable, "-m", "api.cli", "figure", "1", "archive", "--data-dir", str(tmp_path / "data")],
                          cwd=REPO, capture_output=True, text=True, timeout=120, env=dict(os.environ))  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.splitlines() == ["qdmapper: no experiment 1"], done.stderr


def test_logging_keeps_our_progress_and_quiets_alembic_and_matplotlib():
    # matplotlib is imported after the logging is set up (the command that draws imports it), so its
    # "generated new fontManager" of a first run would reach stderr.
    probe = ("import logging; from api.cli import _configure_logging; _configure_logging(); "
             "logging.getLogger('qdmapper.runner').info('our progress'); "
             "logging.getLogger('alembic.runtime.migration').info('migration noise'); "
             "logging.getLogger('matplotlib.font_manager').info('font noise')")  # fmt: skip
    done = run_python(probe)
    assert done.returncode == 0, done.stderr
    assert "our progress" in done.stderr and "migration noise" not in done.stderr and "font noise" not in done.stderr


# k. the progress line says `done`, not `JobStatus.DONE`
def test_progress_line_prints_the_status_value():
    view = {"id": 1, "status": JobStatus.DONE, "evaluations_done": 16, "evaluations_total": 16, "progress": 1.0,
            "evaluations_per_second": None, "eta_seconds": None, "coverage": 0.5, "qd_score": 3.0, "best_objective": 0.9}  # fmt: skip
    assert _progress_line(view).startswith("[1] done, 16/16 maps")


# l. duplicate keys in a YAML config
def test_duplicate_yaml_keys_are_refused(tmp_path, capsys):
    config = tiny_config(algorithms=[{"name": "astar9000"}])  # today's code took the last seed, then stopped on the name
    text = yaml.safe_dump(config, sort_keys=False).replace("seed: 3\n", "seed: 3\nseed: 4\n")
    line = refused(capsys, "run", a_config(tmp_path, text), "--data-dir", tmp_path / "data")
    assert "duplicate key 'seed' on line 3 (first on line 2)" in line


def test_duplicate_keys_in_a_nested_mapping(tmp_path, capsys):
    text = "name: x\nsearch:\n  emitters: 2\n  emitters: 3\n"
    line = refused(capsys, "measure", "--config", a_config(tmp_path, text), tmp_path / "none.map")
    assert "duplicate key 'emitters' on line 4 (first on line 3)" in line


def test_yaml_merge_keys_may_be_overridden():
    from api.cli import _UniqueKeyLoader

    text = "base: &b {seed: 1, name: x}\nother:\n  <<: *b\n  seed: 2\n"
    assert yaml.load(text, Loader=_UniqueKeyLoader)["other"] == {"seed": 2, "name": "x"}


def test_yaml_errors_are_one_line(tmp_path, capsys):
    line = refused(capsys, "run", a_config(tmp_path, "name: [unclosed\n"), "--data-dir", tmp_path / "data")
    assert "not valid YAML" in line and "line 2" in line


def test_parse_errors_are_one_qdmapper_line(capsys):
    assert "invalid choice: 'nope'" in refused(capsys, "figure", "1", "nope")
    assert "arguments are required" in refused(capsys)
