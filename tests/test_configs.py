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
        assert config.search.evaluations == 10_000 and config.search.emitters == 5 and config.search.batch_size == 10
        assert config.instances.count == 5 and config.generator.iterations == 50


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
    experiment_id = coordinator.submit(config)
    coordinator.store.claim_next_queued(experiment_id)
    status = coordinator.runner.run(experiment_id, finalize=coordinator.export)
    row = coordinator.experiment(experiment_id)
    assert status.value == "done", row.error
    assert row.evaluations_done == 4
    pairs = coordinator.archive(experiment_id)
    assert pairs, "no map entered the archive"
    for _, evaluation in pairs:
        runs = coordinator.store.runs(evaluation.id)
        assert len(runs) == len(config.algorithms)
        assert all(run.status != "failed" for run in runs), [run.reason for run in runs]
    assert (coordinator.export_dir(experiment_id) / "heatmap.png").is_file()
