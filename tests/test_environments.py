"""Environments: what made an experiment's results (source, libraries, solver builds, machine), recorded, served, exported."""

import hashlib
import importlib.metadata
import json
import logging
import shutil
import stat
import subprocess

import yaml
from fastapi.testclient import TestClient

from api import create_app
from conftest import REPO, SOLVER_DIR, solver_binary
from services import Coordinator, ExperimentConfig, Settings
from tiny_config import tiny_config
from workers import RESULT_PACKAGES, current_environment, source_label


def _sha256(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_finished_experiment_names_its_source_libraries_solver_build_and_machine(finished_tiny_experiment):
    settings, experiment_id = finished_tiny_experiment
    with TestClient(create_app(settings, run_queue=False)) as client:
        entries = client.get(f"/experiments/{experiment_id}/environments").json()
        assert client.get("/experiments/999/environments").status_code == 404
    assert [entry["role"] for entry in entries] == ["coordinator", "worker"]
    coordinator, worker = entries
    assert worker["maps"] == 16 and len(worker["nodes"]) == 1 and coordinator["maps"] == 0
    assert worker["record"]["programs"] == {"pibt": _sha256(solver_binary("pibt"))}
    assert coordinator["record"]["programs"] == {}
    for entry in entries:
        record = entry["record"]
        assert record["packages"] == {name: importlib.metadata.version(name) for name in RESULT_PACKAGES}
        assert record["cpu"] and record["python"] and "cores" not in record
    source = coordinator["record"]["qdmapper"]
    assert worker["record"]["qdmapper"] == source and len(source["source_sha256"]) == 64
    if (REPO / ".git").exists() and shutil.which("git"):
        head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True, check=True)
        assert source["git_commit"] == head.stdout.strip()
    folder = Coordinator(settings).export(experiment_id)
    assert json.loads((folder / "environments.json").read_text()) == entries


def test_a_solver_rebuilt_between_sessions_shows_as_a_second_worker_environment(tmp_path, ray_cluster, caplog):
    program = tmp_path / "solver.sh"
    program.write_text(f'#!/bin/sh\nexec {solver_binary("pibt")} "$@"\n')
    program.chmod(program.stat().st_mode | stat.S_IXUSR)
    solvers = tmp_path / "solvers.yaml"
    solvers.write_text(yaml.safe_dump({"solvers": [{"name": "wrapped", "program": [str(program)], "metric": "rsr"}]}))
    coordinator = Coordinator(Settings(data_dir=tmp_path / "data", solver_dir=SOLVER_DIR, solvers_file=solvers))
    config = tiny_config(algorithms=[{"name": "wrapped", "time_limit": 5, "makespan_limit": 300}])
    experiment_id = coordinator.submit(ExperimentConfig.model_validate(config))
    first_build = _sha256(program)
    coordinator.store.claim_next_queued(experiment_id)
    stopped = coordinator.runner.run(experiment_id, should_stop=lambda: coordinator.experiment(experiment_id).evaluations_done >= 4)
    assert stopped.value == "queued"
    before = coordinator.experiment(experiment_id).evaluations_done
    program.write_text(program.read_text() + "# rebuilt\n")
    coordinator.store.claim_next_queued(experiment_id)
    with caplog.at_level(logging.WARNING, logger="qdmapper.runner"):
        assert coordinator.runner.run(experiment_id).value == "done"
    warnings = [record.getMessage() for record in caplog.records if "worker environment" in record.getMessage()]
    assert len(warnings) == 1 and "differs in programs: solver.sh from the first" in warnings[0], warnings
    workers = [entry for entry in coordinator.environments(experiment_id) if entry["role"] == "worker"]
    by_build = {entry["record"]["programs"]["solver.sh"]: entry["maps"] for entry in workers}
    assert by_build == {first_build: before, _sha256(program): 16 - before}


def test_the_fingerprint_follows_the_named_files_and_not_the_flags(tmp_path):
    weights = tmp_path / "weights.bin"
    weights.write_bytes(b"one")
    plain = current_environment([["sh", "--time-limit", "5"]])
    with_weights = current_environment([["sh", "--weights", str(weights)]])
    assert set(plain.record["programs"]) == {"sh"}
    assert with_weights.record["programs"] == {**plain.record["programs"], "weights.bin": _sha256(weights)}
    assert current_environment([["sh", "--time-limit", "9"]]).fingerprint == plain.fingerprint
    weights.write_bytes(b"other weights")
    assert current_environment([["sh", "--weights", str(weights)]]).fingerprint != with_weights.fingerprint


def test_the_source_label_names_the_commit_says_modified_and_falls_back_to_the_digest():
    commit, digest = "0123456789abcdef" * 2 + "01234567", "f" * 64
    assert source_label({"qdmapper": {"git_commit": commit, "git_dirty": False}}) == "0123456789"
    assert source_label({"qdmapper": {"git_commit": commit, "git_dirty": True}}) == "0123456789 (modified)"
    assert source_label({"qdmapper": {"source_sha256": digest}}) == "source ffffffffff"


def test_a_named_folder_is_digested_by_its_files(tmp_path):
    folder = tmp_path / "follower"
    (folder / "checkpoint_p0").mkdir(parents=True)
    (folder / "config.json").write_text("{}")
    (folder / "checkpoint_p0" / "checkpoint_1.pth").write_bytes(b"weights")
    first = current_environment([["sh", "--weights", str(folder)]]).record["programs"]["follower"]
    assert len(first) == 64 and current_environment([["sh", "--weights", str(folder)]]).record["programs"]["follower"] == first
    (folder / "checkpoint_p0" / "checkpoint_1.pth").write_bytes(b"retrained")
    assert current_environment([["sh", "--weights", str(folder)]]).record["programs"]["follower"] != first
