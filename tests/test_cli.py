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


def test_cancel_over_http_then_delete_in_the_data_folder(tmp_path):
    import socket
    import threading

    import uvicorn

    from api import create_app
    from conftest import SOLVER_DIR
    from services import ExperimentConfig, Settings

    app = create_app(Settings(data_dir=tmp_path, solver_dir=SOLVER_DIR, num_cpus=1), run_queue=False)  # nothing runs: it stays queued
    experiment_id = app.state.coordinator.submit(ExperimentConfig.model_validate(tiny_config(name="unwanted")))
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        url = f"http://127.0.0.1:{port}"
        refused = _qdmapper("delete", str(experiment_id), "--data-dir", str(tmp_path))
        assert refused.returncode == 2 and "is queued: cancel it first" in refused.stderr
        cancelled = _qdmapper("cancel", str(experiment_id), "--url", url, "--wait-for-server", "30")
        assert cancelled.returncode == 0, cancelled.stderr
        assert cancelled.stdout.startswith(f"[{experiment_id}] cancelled, 0/")
        absent = _qdmapper("cancel", "99", "--url", url)
        assert absent.returncode == 2 and "no experiment 99" in absent.stderr and "Traceback" not in absent.stderr
        huge = _qdmapper("status", str(2**70), "--url", url)  # past SQLite's integers: the server judges the id
        assert huge.returncode == 2 and "not found" in huge.stderr and "Traceback" not in huge.stderr
        results = tmp_path / "experiments" / str(experiment_id)
        results.mkdir(parents=True)
        (results / "archive.csv").write_text("cell\n")
        deleted = _qdmapper("delete", str(experiment_id), "--data-dir", str(tmp_path))
        assert deleted.returncode == 0, deleted.stderr
        assert f"deleted experiment {experiment_id} (unwanted): 0 maps, 0 solver runs" in deleted.stdout and not results.exists()
        again = _qdmapper("delete", str(experiment_id), "--data-dir", str(tmp_path))
        assert again.returncode == 2 and f"no experiment {experiment_id}" in again.stderr and "Traceback" not in again.stderr
    finally:
        server.should_exit = True
        thread.join(30)
