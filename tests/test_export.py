"""An archive exported as a benchmark suite: .map files, even .scen files (10 per bucket), index CSV."""

import csv
import subprocess
import sys
from collections import Counter

import numpy as np
import pytest
from scipy import ndimage

from conftest import REPO
from mapf import is_connected, read_map, read_scen
from services import BenchmarkExporter, Coordinator
from services._export import even_scenarios
from workers.repair import repair_map


@pytest.fixture(scope="module")
def experiment(finished_tiny_experiment):
    """A finished tiny PIBT experiment: (settings, experiment id)."""
    return finished_tiny_experiment


def _check_even(entries, map_name, obstacles, per_bucket):
    assert entries and all(entry.map_name == map_name for entry in entries)
    assert [entry.bucket for entry in entries] == sorted(entry.bucket for entry in entries)
    assert len({e.start for e in entries}) == len(entries) and len({e.goal for e in entries}) == len(entries)
    assert not any(obstacles[e.start] or obstacles[e.goal] for e in entries)
    assert all(int(e.optimal_length // 4) == e.bucket for e in entries)
    return Counter(entry.bucket for entry in entries)


def test_an_open_map_gets_ten_pairs_in_every_bucket():
    obstacles = np.zeros((32, 32), dtype=bool)
    obstacles[8:24, 15] = True
    scenarios = even_scenarios(obstacles, "open.map", count=3, per_bucket=10, seed=4)
    assert len(scenarios) == 3
    for scenario in scenarios:
        counts = _check_even(scenario.entries, "open.map", obstacles, 10)
        assert set(counts.values()) == {10} and len(counts) >= 9
        assert sorted(counts) == list(range(len(counts)))  # buckets 0..B-1, as the benchmark's


def test_every_even_scenario_of_a_map_holds_the_same_buckets_without_a_gap():
    # A blobby 32x32 map (repaired) where one of ten scenarios could fill bucket 17 but not 16.
    rng = np.random.default_rng(56)
    field = ndimage.gaussian_filter(rng.random((32, 32)), 1.2)
    obstacles = repair_map(field < np.quantile(field, 0.5), (307, 717), 1.0).obstacles
    scenarios = even_scenarios(obstacles, "blobby.map", count=10, per_bucket=10, seed=56)
    shapes = set()
    for scenario in scenarios:
        counts = _check_even(scenario.entries, "blobby.map", obstacles, 10)
        assert set(counts.values()) == {10} and sorted(counts) == list(range(len(counts)))
        shapes.add(len(counts))
    assert len(shapes) == 1 and shapes.pop() >= 10


def test_export_writes_a_usable_suite(experiment, tmp_path):
    settings, experiment_id = experiment
    coordinator = Coordinator(settings)
    index = BenchmarkExporter(coordinator, scens=3).export(experiment_id, tmp_path / "suite")
    rows = list(csv.DictReader(index.open()))
    archive = {cell.cell_index: (cell, evaluation) for cell, evaluation in coordinator.archive(experiment_id)}
    assert len(rows) == len(archive) > 0
    assert [float(row["objective"]) for row in rows] == sorted((float(r["objective"]) for r in rows), reverse=True)
    for row in rows:
        cell, evaluation = archive[int(row["cell"])]
        map_path = tmp_path / "suite" / row["map"]
        obstacles = read_map(map_path)
        assert is_connected(obstacles) and obstacles.sum() == float(row["obstacles"]) == cell.measures[0]
        assert float(row["tile_kl"]) == pytest.approx(cell.measures[1])
        assert float(row["pibt_success_rate"]) == pytest.approx(evaluation.per_algorithm["pibt"]["success_rate"])
        stem = map_path.stem
        evens = sorted((tmp_path / "suite" / "scen-even").glob(f"{stem}-even-*.scen"))
        assert len(evens) == int(row["even_scens"]) == 3
        for path in evens:
            counts = _check_even(read_scen(path), map_path.name, obstacles, 10)
            assert sum(counts.values()) >= int(row["even_agents"]) and len(counts) >= int(row["even_buckets"])
            if row["even_per_bucket"]:  # a map large enough for the benchmark's ten per bucket
                assert set(counts.values()) == {10}
            else:  # a small map: the most agents it holds, dealt over all its buckets
                assert len(counts) == max(counts) + 1
        searched = sorted((tmp_path / "suite" / "scen-search").glob(f"{stem}-search-*.scen"))
        assert len(searched) == int(row["search_scens"]) == 2
        assert int(row["search_seed"]) == evaluation.instance_seed
        entries = read_scen(searched[0])
        assert len(entries) >= 20 and entries[0].map_name == map_path.name
    assert "10 start/goal pairs per octile-distance" in (tmp_path / "suite" / "README.txt").read_text()


def test_cli_export(experiment, tmp_path):
    settings, experiment_id = experiment
    target = tmp_path / "cli-suite"
    done = subprocess.run([sys.executable, "-m", "api.cli", "export", str(experiment_id), str(target), "--scens", "2",
                           "--data-dir", str(settings.data_dir)], cwd=REPO, capture_output=True, text=True, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert (target / "index.csv").is_file() and list((target / "maps").glob("finished-cell-*.map"))
    for args, message in ((["999", str(tmp_path / "x")], "no experiment 999"),
                          ([str(experiment_id), str(tmp_path / "y"), "--scens", "0"], "need scens >= 1")):  # fmt: skip
        bad = subprocess.run([sys.executable, "-m", "api.cli", "export", *args, "--data-dir", str(settings.data_dir)],
                             cwd=REPO, capture_output=True, text=True, timeout=120)  # fmt: skip
        assert bad.returncode == 2 and message in bad.stderr and "Traceback" not in bad.stderr
