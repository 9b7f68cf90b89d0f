"""A coordinator killed mid-experiment resumes where it stopped and loses no evaluation."""

import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time

import httpx
import pytest

from conftest import REPO, SOLVER_DIR, solver_binary
from tiny_config import tiny_config

EVALUATIONS = 40  # 5 iterations of 2 emitters x 4 maps


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _serve(data_dir, port) -> subprocess.Popen:
    env = dict(os.environ, QDMAPPER_SOLVER_DIR=str(SOLVER_DIR), QDMAPPER_NUM_CPUS="2")
    return subprocess.Popen(
        [sys.executable, "-m", "api.cli", "serve", "--port", str(port), "--data-dir", str(data_dir)],
        cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=open(data_dir / f"server-{port}.log", "w"),
        start_new_session=True,
    )  # fmt: skip


def _wait_until(predicate, seconds, what):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            value = predicate()
        except (httpx.TransportError, sqlite3.OperationalError):
            value = None
        if value:
            return value
        time.sleep(0.3)
    raise AssertionError(f"timed out waiting for {what}")


def _rows(database):
    with sqlite3.connect(database) as connection:
        return connection.execute(
            "select id, iteration, batch_index, params, raw_map, objective from evaluations order by iteration, batch_index"
        ).fetchall()


def _kill(process):
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()


@pytest.fixture()
def reference_rows(tmp_path_factory):
    """The same experiment run straight through, in-process, without a kill."""
    solver_binary("pibt")
    import yaml

    data = tmp_path_factory.mktemp("straight")
    config = data / "config.yaml"
    config.write_text(yaml.safe_dump(tiny_config(name="resume", evaluations=EVALUATIONS)))
    env = dict(os.environ, QDMAPPER_SOLVER_DIR=str(SOLVER_DIR), QDMAPPER_NUM_CPUS="2")
    done = subprocess.run([sys.executable, "-m", "api.cli", "run", str(config), "--data-dir", str(data)],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    return _rows(data / "qdmapper.db")


def test_killed_coordinator_resumes_without_losing_evaluations(tmp_path, reference_rows):
    database = tmp_path / "qdmapper.db"
    port = _free_port()
    server = _serve(tmp_path, port)
    try:
        client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30)
        _wait_until(lambda: client.get("/health").status_code == 200, 120, "the server")
        response = client.post("/experiments", json=tiny_config(name="resume", evaluations=EVALUATIONS))
        assert response.status_code == 201, response.text
        # Kill in the middle of an iteration: after more than one full batch, not on a boundary.
        _wait_until(lambda: len(_rows(database)) >= 11, 300, "11 stored evaluations")
        _kill(server)
    finally:
        if server.poll() is None:
            _kill(server)
    before = _rows(database)
    assert 11 <= len(before) < EVALUATIONS

    port = _free_port()
    server = _serve(tmp_path, port)
    try:
        client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30)
        view = _wait_until(
            lambda: (v := client.get("/experiments/1").json())["status"] in ("done", "failed") and v, 600, "the resumed run"
        )
    finally:
        _kill(server)
    assert view["status"] == "done", view["error"]
    after = _rows(database)
    assert len(after) == EVALUATIONS == view["evaluations_done"]
    assert sorted((r[1], r[2]) for r in after) == [(i, b) for i in range(5) for b in range(8)]
    # Nothing stored before the kill was redone or changed.
    by_id = {r[0]: r for r in after}
    assert all(by_id[r[0]] == r for r in before)
    # And the search continued exactly as an uninterrupted run does.
    assert [r[1:] for r in after] == [r[1:] for r in reference_rows]
