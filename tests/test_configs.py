"""Every shipped config is valid, and every small one runs end to end (shrunk to one batch)."""

from pathlib import Path

import pytest

from conftest import REPO, SHARED, SOLVER_DIR
from services import Coordinator, ExperimentConfig, Settings, load_config

SMALL = sorted((REPO / "configs").glob("*.yaml"))
PAPER = sorted((REPO / "configs" / "paper").glob("*.yaml"))


def test_every_paper_experiment_has_a_config():
    names = {path.stem for path in PAPER}
    assert {"cbs", "eecbs", "pbs", "lacam3", "pibt", "ltf", "eecbs-vs-pbs", "pibt-vs-ltf", "pbs-64", "pibt-64"} <= names
    for path in PAPER:
        config = load_config(path)
        search = config.search
        assert (search.algorithm, search.es, search.evaluations, search.emitters, search.batch_size, search.sigma0) == (
            "cma-me", "cma_es", 10_000, 5, 20, 0.2), path.name  # the authors' runs
        assert config.instances.count == 5 and config.generator.iterations == 50
        assert config.instances.method == "far-bands", path.name  # the authors' start/goal rule
        for measure in config.measures:
            assert measure.bins == 80
            if measure.name == "obstacles":
                assert (measure.low, measure.high) == tuple(config.map.obstacle_bounds)


def test_paper_tile_kl_references_and_ranges():
    expected = {"cbs": "maze", "eecbs": "maze", "pbs": "maze", "eecbs-vs-pbs": "maze",
                "pibt": "all-mapf", "ltf": "all-mapf", "pibt-vs-ltf": "all-mapf"}
    for stem, reference in expected.items():
        kl = next(m for m in load_config(REPO / "configs" / "paper" / f"{stem}.yaml").measures if m.name == "tile_kl")
        assert (kl.low, kl.high, kl.reference) == (0.0, 1.0, reference), stem


def test_eecbs_configs_run_as_the_authors_did():
    """The one-algorithm run's w = 1.2 and the EECBS-vs-PBS run's 10 s limit (../shared/notes/authors-code.md)."""
    (eecbs,) = load_config(REPO / "configs" / "paper" / "eecbs.yaml").algorithms
    assert (eecbs.name, eecbs.suboptimality, eecbs.time_limit) == ("eecbs", 1.2, 20.0)
    pair = load_config(REPO / "configs" / "paper" / "eecbs-vs-pbs.yaml").algorithms
    assert [(a.name, a.time_limit) for a in pair] == [("eecbs", 10.0), ("pbs", 10.0)]


def test_pibt_vs_ltf_uses_makespan_512_for_both():
    config = load_config(REPO / "configs" / "paper" / "pibt-vs-ltf.yaml")
    assert [a.makespan_limit for a in config.algorithms] == [512, 512]


def test_appendix_configs_have_the_authors_ranges():
    ranges = {
        "appendix-obstacles-bc": {"obstacles": (307, 717), "penultimate_count_std": (3e-4, 8e-4)},
        "appendix-obstacles-lambda2": {"obstacles": (307, 717), "lambda2": (0.0, 1e-4)},
        "appendix-kl-entropy": {"tile_kl": (0.0, 1.5), "tile_entropy": (0.0, 1.0)},
    }
    for stem, wanted in ranges.items():
        config = load_config(REPO / "configs" / "paper" / f"{stem}.yaml")
        assert {m.name: (m.low, m.high) for m in config.measures} == wanted, stem
    assert load_config(REPO / "configs" / "paper" / "appendix-obstacles-lambda2.yaml").instances.agents == 50


def test_reference_is_refused_on_other_measures():
    with pytest.raises(ValueError, match="reference applies to tile_kl only"):
        ExperimentConfig(name="x", algorithms=[{"name": "pibt"}],
                         measures=[{"name": "obstacles", "low": 0, "high": 1, "bins": 2, "reference": "maze"}])


def _shrunk(path: Path) -> ExperimentConfig:
    """One batch of 4 maps, one instance, time limits of at most 2 s."""
    data = load_config(path).model_dump()
    data["search"].update(evaluations=4, emitters=1, batch_size=4)
    data["instances"]["count"] = 1
    for algorithm in data["algorithms"]:
        algorithm["time_limit"] = min(algorithm["time_limit"], 2.0 if algorithm["name"] != "ltf" else 120.0)
    return ExperimentConfig.model_validate(data)


WEIGHTS = SHARED / "data" / "ltf" / "follower-lite"


@pytest.fixture(scope="module")
def coordinator(tmp_path_factory, ray_cluster):
    weights = WEIGHTS if WEIGHTS.is_dir() else None
    settings = Settings(data_dir=tmp_path_factory.mktemp("configs"), solver_dir=SOLVER_DIR, num_cpus=2, ltf_weights=weights)
    return Coordinator(settings)


@pytest.mark.parametrize("path", SMALL, ids=[p.stem for p in SMALL])
def test_small_config_runs_to_completion(path, coordinator):
    config = _shrunk(path)
    if any(a.name == "ltf" for a in config.algorithms) and not WEIGHTS.is_dir():
        pytest.skip(f"LTF weights {WEIGHTS} are absent (they ship beside the project only for CI and developers)")
    row = coordinator.run_in_process(config)
    experiment_id = row.id
    assert row.status.value == "done", row.error
    assert row.evaluations_done == 4
    pairs = coordinator.archive(experiment_id)
    assert pairs, "no map entered the archive"
    for _, evaluation in pairs:
        runs = coordinator.runs(evaluation)
        assert len(runs) == len(config.algorithms)
        assert all(run.status != "failed" for run in runs), [run.reason for run in runs]
    assert (coordinator.export_dir(experiment_id) / "heatmap.png").is_file()
