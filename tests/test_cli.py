"""The command line: clear messages and exit code 2 on bad input, never a traceback."""

import contextlib
import socket
import subprocess
import sys
import threading

import yaml

from conftest import REPO, SOLVER_DIR, solver_binary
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


@contextlib.contextmanager
def _served(app):
    """The real app behind uvicorn on a free loopback port, in a thread; yields its URL."""
    import uvicorn

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(30)


def _queue_only_app(data_dir):
    """The app with its queue stopped: what is submitted stays queued."""
    from api import create_app
    from conftest import SOLVER_DIR
    from services import Settings

    return create_app(Settings(data_dir=data_dir, solver_dir=SOLVER_DIR, num_cpus=1), run_queue=False)


def test_submit_is_validated_by_the_server(tmp_path):
    app = _queue_only_app(tmp_path)
    bad = tiny_config()
    bad["search"]["sigma0"] = -1
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(bad))
    (tmp_path / "dated.yaml").write_text(yaml.safe_dump(tiny_config()) + "created: 2026-12-24\n")  # a YAML date
    (tmp_path / "ok.yaml").write_text(yaml.safe_dump(tiny_config(name="over-http")))
    with _served(app) as url:
        refused = _qdmapper("submit", str(tmp_path / "bad.yaml"), "--url", url, "--wait-for-server", "30")
        assert refused.returncode == 2 and "Traceback" not in refused.stderr
        assert "bad.yaml: invalid config" in refused.stderr and "search.sigma0" in refused.stderr
        assert "greater than 0" in refused.stderr
        dated = _qdmapper("submit", str(tmp_path / "dated.yaml"), "--url", url)
        assert dated.returncode == 2 and "not JSON serializable (quote the value)" in dated.stderr
        assert app.state.coordinator.experiments() == []  # nothing was stored
        done = _qdmapper("submit", str(tmp_path / "ok.yaml"), "--url", url, "--no-wait")
        assert done.returncode == 0, done.stderr
        assert done.stdout == f"submitted experiment 1 (over-http) to {url}\n"
    stored = app.state.coordinator.experiments()
    assert [(row.id, row.name, row.status) for row in stored] == [(1, "over-http", "queued")]


# Run in the CLI's process: after main() returns, it prints which heavy packages it imported.
_IMPORT_PROBE = ("import sys; from api.cli import main; code = main(sys.argv[1:]); "
                 "print('imported:', sorted({'services', 'workers', 'torch', 'ray'} & set(sys.modules))); sys.exit(code)")


def test_submit_follows_the_experiment_and_prints_the_servers_set_up_lines_without_the_service(tmp_path, ray_cluster):
    from api import create_app
    from services import Settings, environment_lines

    solver_binary("pibt")
    app = create_app(Settings(data_dir=tmp_path, solver_dir=SOLVER_DIR, num_cpus=2))
    (tmp_path / "ok.yaml").write_text(yaml.safe_dump(tiny_config(name="followed")))
    with _served(app) as url:
        done = subprocess.run([sys.executable, "-c", _IMPORT_PROBE, "submit", str(tmp_path / "ok.yaml"), "--url", url,
                               "--wait-for-server", "30"], cwd=REPO, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == f"submitted experiment 1 (followed) to {url}" and lines[-1] == "imported: []"
    expected = environment_lines(app.state.coordinator.environments(1), "maps")
    assert expected and expected[0].startswith("set-up ") and " (16 maps on 1 node(s)): QD-MAPPER " in expected[0]
    assert [line for line in lines if line.startswith(("set-up ", "warning: set-up "))] == expected
    assert any(line.startswith("repairs proved to change the fewest cells: ") for line in lines)


def test_cancel_over_http_then_delete_in_the_data_folder(tmp_path):
    from services import ExperimentConfig

    app = _queue_only_app(tmp_path)
    experiment_id = app.state.coordinator.submit(ExperimentConfig.model_validate(tiny_config(name="unwanted")))
    with _served(app) as url:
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
