"""The command line: clear messages and exit code 2 on bad input, never a traceback."""

import subprocess
import sys

import yaml

from conftest import REPO
from tiny_config import tiny_config


def _qdmapper(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "api.cli", *args], cwd=REPO, capture_output=True, text=True, timeout=timeout)


def test_missing_config_file(tmp_path):
    done = _qdmapper("run", str(tmp_path / "nope.yaml"), "--data-dir", str(tmp_path))
    assert done.returncode == 2 and "cannot read config" in done.stderr and "Traceback" not in done.stderr


def test_invalid_config_names_the_field(tmp_path):
    config = tiny_config()
    config["search"]["sigma0"] = -1
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(config))
    done = _qdmapper("run", str(path), "--data-dir", str(tmp_path))
    assert done.returncode == 2
    assert "search.sigma0" in done.stderr and "greater than 0" in done.stderr
    assert "Traceback" not in done.stderr


def test_unparseable_yaml(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: [unclosed\n")
    done = _qdmapper("run", str(path))
    assert done.returncode == 2 and "not valid YAML" in done.stderr


def test_unknown_algorithm_is_refused_before_anything_runs(tmp_path):
    path = tmp_path / "unknown.yaml"
    path.write_text(yaml.safe_dump(tiny_config(algorithms=[{"name": "astar9000"}])))
    done = _qdmapper("run", str(path), "--data-dir", str(tmp_path))
    assert done.returncode == 2 and "algorithms.0.name" in done.stderr and "unknown algorithm" in done.stderr


def test_submit_without_a_server(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text(yaml.safe_dump(tiny_config()))
    done = _qdmapper("submit", str(path), "--url", "http://127.0.0.1:9")
    assert done.returncode == 2 and "no QD-MAPPER server" in done.stderr


def test_shipped_configs_are_valid():
    from services import load_config

    for path in sorted((REPO / "configs").rglob("*.yaml")):
        load_config(path)


def test_shipped_configs_survive_their_stored_round_trip():
    """The runner reads a config back from its stored form, every default filled in."""
    from services import ExperimentConfig, load_config

    for path in sorted((REPO / "configs").rglob("*.yaml")):
        config = load_config(path)
        assert ExperimentConfig.model_validate(config.model_dump(mode="json")) == config, path


def test_delete_removes_a_finished_experiment_and_refuses_a_queued_one(tmp_path):
    from services import JobStatus, Store

    store = Store(f"sqlite:///{tmp_path / 'qdmapper.db'}")
    finished, queued = store.add_experiment("old", {"name": "old"}, 4), store.add_experiment("waiting", {"name": "waiting"}, 4)
    store.update_experiment(finished, status=JobStatus.DONE)
    results = tmp_path / "experiments" / str(finished)
    results.mkdir(parents=True)
    (results / "archive.csv").write_text("cell\n")
    store.engine.dispose()

    deleted = _qdmapper("delete", str(finished), "--data-dir", str(tmp_path))
    assert deleted.returncode == 0, deleted.stderr
    assert f"deleted experiment {finished} (old): 0 maps, 0 solver runs" in deleted.stdout and not results.exists()
    again = _qdmapper("delete", str(finished), "--data-dir", str(tmp_path))
    assert again.returncode == 2 and f"no experiment {finished}" in again.stderr and "Traceback" not in again.stderr
    refused = _qdmapper("delete", str(queued), "--data-dir", str(tmp_path))
    assert refused.returncode == 2 and "is queued: cancel it first" in refused.stderr
    assert Store(f"sqlite:///{tmp_path / 'qdmapper.db'}").experiment(queued).name == "waiting"
