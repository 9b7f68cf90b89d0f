"""Validation runs (Table 3 of the paper) over HTTP and on the command line."""

import subprocess
import sys
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient

from api import create_app
from conftest import REPO, SOLVER_DIR, shared_data, solver_binary
from mapf import format_map
from services import Settings

EMPTY = format_map(np.zeros((8, 8), dtype=bool))


def _corridor() -> str:
    obstacles = np.ones((5, 9), dtype=bool)
    obstacles[2, :] = False
    obstacles[1:4, 0] = False
    return format_map(obstacles)


@pytest.fixture(scope="module")
def client(tmp_path_factory, ray_cluster):
    solver_binary("pibt")
    settings = Settings(data_dir=tmp_path_factory.mktemp("validation"), solver_dir=SOLVER_DIR, num_cpus=2)
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def _request(**change):
    request = {
        "maps": [{"name": "empty", "map": EMPTY}, {"name": "corridor", "map": _corridor()}],
        "algorithms": [{"name": "pibt", "time_limit": 5, "makespan_limit": 64}],
        "instances": 6,
        "agents": 4,
    }
    request.update(change)
    return request


def test_validation_job_reports_per_map_and_algorithm(client):
    response = client.post("/validations", json=_request())
    assert response.status_code == 201, response.text
    url = response.json()["url"]
    deadline = time.monotonic() + 300
    while (view := client.get(url).json())["status"] not in ("done", "failed"):
        assert time.monotonic() < deadline, view
        time.sleep(0.5)
    assert view["status"] == "done", view["error"]
    assert view["runs_done"] == view["runs_total"] == 12 and view["progress"] == 1.0
    lines = {line["map"]: line for line in view["report"]}
    assert lines["empty"]["instances"] == 6 and lines["empty"]["solved_fraction"] == 1.0
    assert lines["empty"]["mean_runtime"] < 5.0
    # Four agents in a one-lane corridor with one side pocket: PIBT cannot solve every instance.
    assert lines["corridor"]["solved_fraction"] < 1.0 and lines["corridor"]["failed_runs"] == 0
    csv = client.get(view["csv_url"]).text.splitlines()
    assert csv[0].startswith("map,algorithm,instances,solved_fraction") and len(csv) == 3
    assert "corridor" in client.get(f"{url}/report.txt").text


@pytest.mark.parametrize(
    ("change", "location"),
    [
        ({"algorithms": [{"name": "nope"}]}, ["body", "algorithms", 0, "name"]),
        ({"maps": [{"experiment_id": 77, "cell": 3}]}, ["body", "maps", 0]),
        ({"maps": [{"map": format_map(np.array([[False, True, False]]))}]}, ["body", "maps", 0, "map"]),
        ({"maps": [{"experiment_id": 1}]}, ["body", "maps", 0, "cell"]),
        ({"instances": 0}, ["body", "instances"]),
    ],
)
def test_bad_validation_requests_get_422(client, change, location):
    response = client.post("/validations", json=_request(**change))
    assert response.status_code == 422, response.text
    assert location in [error["loc"] for error in response.json()["detail"]]


def test_unknown_validation_is_404(client):
    assert client.get("/validations/999").status_code == 404


def test_cli_validates_released_maps(tmp_path):
    solver_binary("pibt")
    released = sorted((shared_data() / "qdmapper-released" / "PIBT").glob("*.json"))[:2]
    csv = tmp_path / "report.csv"
    done = subprocess.run(
        [sys.executable, "-m", "api.cli", "validate", *map(str, released), "--algorithm", "pibt:5",
         "--agents", "150", "--instances", "2", "--csv", str(csv), "--data-dir", str(tmp_path)],
        cwd=REPO, capture_output=True, text=True, timeout=600,
        env={**__import__("os").environ, "QDMAPPER_SOLVER_DIR": str(SOLVER_DIR)},
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert "PIBT/" in done.stdout and "agent SR" in done.stdout
    assert len(csv.read_text().splitlines()) == 3
