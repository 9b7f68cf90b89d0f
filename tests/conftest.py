"""Shared test fixtures: paths, benchmark files, released maps, real solver binaries, stored row counts, one local Ray."""

import json
import sqlite3
import subprocess
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SOLVER_DIR = REPO / "solvers" / "build" / "bin"
SHARED = REPO.parent / "shared"
TABLES = ("experiments", "evaluations", "runs", "archive_cells", "validations")
BUILD_HINT = "build the solvers first: cmake -S solvers -B solvers/build && cmake --build solvers/build -j2 (or `make solvers`)"


def shared_data() -> Path:
    """The reference data folder, or skip the test where it is absent (a user's clone)."""
    data = SHARED / "data"
    if not data.is_dir():
        pytest.skip(f"reference data {data} is absent (it ships beside the project only for CI and developers)")
    return data


def run_python(code: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """Run ``python -c code`` in a fresh interpreter at the repository's root; its output as text."""
    return subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=timeout)


def solver_binary(name: str) -> Path:
    """A compiled solver or C++ test of solvers/build/bin; fails (not skips) when missing, since CI always builds them."""
    path = SOLVER_DIR / name
    if not path.is_file():
        pytest.fail(f"binary {path} is missing: {BUILD_HINT}")
    return path


def benchmark_files(name: str, destination: Path, scen: str = "even-1") -> tuple[Path, Path]:
    """Extract `<name>.map` and `<name>-<scen>.scen` from the benchmark zip."""
    archive = shared_data() / "mapf-benchmark" / f"{name}.zip"
    with zipfile.ZipFile(archive) as bundle:
        members = {Path(member).name: member for member in bundle.namelist()}
        paths = []
        for wanted in (f"{name}.map", f"{name}-{scen}.scen"):
            target = destination / wanted
            target.write_bytes(bundle.read(members[wanted]))
            paths.append(target)
    return paths[0], paths[1]


@dataclass(frozen=True)
class ReleasedMap:
    """A released QD-MAPPER map as the tests read it, apart from the product's reader: its file, its JSON
    record and its obstacles (`layout` rows, `@` blocked)."""

    path: Path
    record: dict
    obstacles: np.ndarray

    def instance(self, number: int = 0, agents: int | None = None) -> tuple[list[tuple[int, int]], list[tuple[int, int]]]:
        """The starts and goals in (row, col) of stored instance ``number``, its first ``agents`` (all by default)."""
        width = self.obstacles.shape[1]
        return tuple([divmod(cell, width) for cell in self.record[key][number][:agents]] for key in ("start", "goal"))


def released_maps(folder: str = "*", stem: str = "*") -> list[ReleasedMap]:
    """The released maps of one set (`PIBT`, `PBS_EECBS`, ...; every set by default) sorted by path; fails
    where none matches (the reference data holds 48)."""
    paths = sorted((shared_data() / "qdmapper-released").glob(f"{folder}/{stem}.json"))
    if not paths:
        pytest.fail(f"no released map {folder}/{stem}.json in the reference data")
    maps = []
    for path in paths:
        record = json.loads(path.read_text())
        maps.append(ReleasedMap(path, record, np.array([[tile == "@" for tile in row] for row in record["layout"]])))
    return maps


def released_map(folder: str, stem: str) -> ReleasedMap:
    """One released map, e.g. ``released_map("PBS", "35_53")``."""
    return released_maps(folder, stem)[0]


def write_instance(directory: Path, rows: list[str], pairs: list[tuple[tuple[int, int], tuple[int, int]]],
                   name: str = "tiny") -> tuple[Path, Path]:
    """Write a map (rows of '.'/'@') and a scen of ((sr, sc), (gr, gc)) pairs; return their paths."""
    height, width = len(rows), len(rows[0])
    map_path = directory / f"{name}.map"
    map_path.write_text(f"type octile\nheight {height}\nwidth {width}\nmap\n" + "\n".join(rows) + "\n")
    lines = ["version 1"]
    for (sr, sc), (gr, gc) in pairs:
        lines.append(f"0\t{name}.map\t{width}\t{height}\t{sc}\t{sr}\t{gc}\t{gr}\t1.0")
    scen_path = directory / f"{name}.scen"
    scen_path.write_text("\n".join(lines) + "\n")
    return map_path, scen_path


def row_counts(app) -> dict[str, int]:
    """Rows in every table of an app's SQLite file (a refused request must leave them as they were)."""
    database = app.state.coordinator.settings.data_dir / "qdmapper.db"
    with sqlite3.connect(database) as connection:
        return {table: connection.execute(f"select count(*) from {table}").fetchone()[0] for table in TABLES}


@pytest.fixture(scope="session")
def ray_cluster():
    """One local Ray for the whole test session, shut down at the end (never `ray stop`)."""
    import ray

    from services._cluster import start_local_ray

    if not ray.is_initialized():
        start_local_ray(2)  # as a coordinator starts it: loopback only, token on, stopped at exit
    yield ray
    ray.shutdown()


@pytest.fixture(scope="session")
def finished_tiny_experiment(tmp_path_factory, ray_cluster):
    """A finished tiny PIBT experiment in its own data folder, for tests that only read it: (settings, id)."""
    from services import Coordinator, ExperimentConfig, Settings
    from tiny_config import tiny_config

    solver_binary("pibt")
    settings = Settings(data_dir=tmp_path_factory.mktemp("finished"), solver_dir=SOLVER_DIR, num_cpus=2)
    row = Coordinator(settings).run_in_process(ExperimentConfig.model_validate(tiny_config(name="finished")), export=False)
    assert row.status == "done", row.error
    return settings, row.id
