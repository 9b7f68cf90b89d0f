"""The HTTP API end to end: real app, real Ray (local), real SQLite file, real PIBT."""

import csv
import json
import sqlite3
import subprocess
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient

from api import create_app
from conftest import SOLVER_DIR, solver_binary
from mapf import is_connected, parse_map, parse_scen
from services import Settings
from tiny_config import tiny_config

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def client(tmp_path_factory, ray_cluster):
    solver_binary("pibt")
    settings = Settings(data_dir=tmp_path_factory.mktemp("api"), solver_dir=SOLVER_DIR, num_cpus=2)
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def _wait(client, experiment_id, statuses=("done", "failed", "cancelled"), seconds=300):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        view = client.get(f"/experiments/{experiment_id}").json()
        if view["status"] in statuses:
            return view
        time.sleep(0.5)
    raise AssertionError(f"experiment {experiment_id} still {view['status']} after {seconds} s")


def _error_locations(response):
    assert response.status_code == 422, response.text
    return [tuple(error["loc"]) for error in response.json()["detail"]]


@pytest.mark.parametrize(
    ("change", "location"),
    [
        ({"algorithms": []}, ("body", "algorithms")),
        ({"algorithms": [{"name": "no-such-solver"}]}, ("body", "algorithms", 0, "name")),
        ({"measures": [{"name": "obstacles", "low": 0, "high": 1, "bins": 0}]}, ("body", "measures", 0, "bins")),
        ({"measures": [{"name": "curvature", "low": 0, "high": 1, "bins": 3}]}, ("body", "measures", 0, "name")),
        ({"map": {"height": 16, "width": 16, "obstacle_bounds": [77, 300]}}, ("body", "map", "obstacle_bounds")),
        ({"instances": {"count": 2, "agents": 200}}, ("body", "instances", "agents")),
        ({"instances": {"count": 2, "agents": 20, "method": "uneven"}}, ("body", "instances", "method")),
        ({"surprise": 1}, ("body", "surprise")),
        ({"algorithms": [{"name": "eecbs", "suboptimality": 0.9}]}, ("body", "algorithms", 0, "suboptimality")),
        ({"algorithms": [{"name": "pibt", "suboptimality": 1.2}]}, ("body", "algorithms", 0, "suboptimality")),
    ],
)
def test_bad_configs_get_422_with_the_field(client, change, location):
    response = client.post("/experiments", json=tiny_config(**change))
    locations = _error_locations(response)
    assert location in locations, locations
    assert all(error["msg"] for error in response.json()["detail"])


def test_unknown_experiment_and_cell_are_404(client):
    assert client.get("/experiments/9999").status_code == 404
    assert client.get("/experiments/9999/archive").status_code == 404


def test_algorithms_lists_what_can_run(client):
    listing = {a["name"]: a for a in client.get("/algorithms").json()}
    assert listing["pibt"]["available"] and listing["pibt"]["metric"] == "rsr"
    assert {"cbs", "eecbs", "pbs", "lacam3", "ltf"} <= set(listing)
    assert listing["eecbs"]["suboptimality"] == 1.5
    assert listing["cbs"]["suboptimality"] is None and listing["pibt"]["suboptimality"] is None


def test_a_suboptimality_for_an_algorithm_without_one_is_refused_with_the_reason(client):
    response = client.post("/experiments", json=tiny_config(algorithms=[{"name": "cbs", "suboptimality": 1.2}]))
    assert response.status_code == 422, response.text
    (error,) = response.json()["detail"]
    assert tuple(error["loc"]) == ("body", "algorithms", 0, "suboptimality")
    assert "cbs takes no suboptimality bound" in error["msg"] and "eecbs" in error["msg"]


def test_a_pibt_experiment_end_to_end(client):
    response = client.post("/experiments", json=tiny_config())
    assert response.status_code == 201, response.text
    experiment_id = response.json()["id"]
    # A second experiment waits in the queue and can be cancelled there.
    queued = client.post("/experiments", json=tiny_config(name="to-cancel")).json()["id"]
    assert client.post(f"/experiments/{queued}/cancel").json()["status"] in ("cancelled", "running")

    view = _wait(client, experiment_id)
    assert view["status"] == "done", view["error"]
    assert view["evaluations_done"] == view["evaluations_total"] == 16
    assert view["progress"] == 1.0 and view["iterations_done"] == 2
    assert 0 < view["coverage"] <= 1 and view["qd_score"] > 0

    cells = client.get(f"/experiments/{experiment_id}/archive").json()
    assert cells and len(cells) == round(view["coverage"] * 36)
    config = client.get(f"/experiments/{experiment_id}/config").json()
    for cell in cells:
        assert 77 <= cell["measures"][0] <= 179
        elite = client.get(f"/experiments/{experiment_id}/archive/{cell['index']}").json()
        obstacles = parse_map(client.get(elite["map_url"]).text)
        assert is_connected(obstacles) and 77 <= obstacles.sum() <= 179
        assert obstacles.sum() == cell["measures"][0]
        entries = parse_scen(client.get(elite["scen_urls"][0]).text)
        assert entries[0].map_name == f"experiment-{experiment_id}-cell-{cell['index']}.map"
        starts = [e.start for e in entries[:20]]
        assert len(set(starts)) == 20 and not any(obstacles[s] for s in starts)
        assert len(elite["runs"]) == config["instances"]["count"]
        assert {run["status"] for run in elite["runs"]} <= {"solved", "makespan_limit", "timeout"}
    # A run is reproduced from what the API gives: its map, its scen, its seed (PIBT breaks ties at random).
    run = elite["runs"][0]
    tmp = client.app.state.coordinator.settings.data_dir / "rerun"
    tmp.mkdir(exist_ok=True)
    (tmp / "m.map").write_text(client.get(elite["map_url"]).text)
    (tmp / "m.scen").write_text(client.get(elite["scen_urls"][run["instance"]]).text)
    limit = config["algorithms"][0]["makespan_limit"]
    subprocess.run([str(solver_binary("pibt")), "--map", str(tmp / "m.map"), "--scen", str(tmp / "m.scen"),
                    "--agents", str(run["num_agents"]), "--time-limit", "20", "--makespan-limit", str(limit),
                    "--seed", str(run["seed"]), "--output", str(tmp / "out.json")], check=True, timeout=60)  # fmt: skip
    again = json.loads((tmp / "out.json").read_text())
    assert (again["agents_at_goal"], again["soc"], again["makespan"]) == (run["agents_at_goal"], run["soc"], run["makespan"])
    assert client.get(elite["png_url"]).content.startswith(PNG)
    assert client.get(elite["png_url"], params={"instance": 1}).content.startswith(PNG)
    assert client.get(f"/experiments/{experiment_id}/archive/{cells[0]['index']}/scen/9").status_code == 404
    assert client.get(f"/experiments/{experiment_id}/heatmap.png").content.startswith(PNG)

    # Everything is in the SQLite file: every map, every run.
    database = client.app.state.coordinator.settings.data_dir / "qdmapper.db"
    with sqlite3.connect(database) as connection:
        maps = connection.execute("select count(*), sum(success) from evaluations where experiment_id=?", (experiment_id,)).fetchone()
        runs = connection.execute(
            "select count(*) from runs join evaluations on runs.evaluation_id = evaluations.id where experiment_id=?",
            (experiment_id,),
        ).fetchone()[0]
    assert maps[0] == 16 and runs == 2 * maps[1]
    clipping = view["clipping"]  # the ranges hold every map here (tests/test_runner.py counts maps beyond them)
    assert clipping["elites"] == {"maps": len(cells), "clipped": 0, "share": 0.0, "per_measure": {"obstacles": 0.0, "tile_kl": 0.0}}
    assert clipping["evaluated"]["maps"] == maps[1] and clipping["evaluated"]["clipped"] == 0
    # How close the repairs came to the fewest changes, as the stored records say.
    with sqlite3.connect(database) as connection:
        records = [json.loads(r) for (r,) in connection.execute("select repair_json from evaluations where experiment_id=?",
                                                                 (experiment_id,))]  # fmt: skip
        elite_records = [json.loads(r) for (r,) in connection.execute(
            "select e.repair_json from archive_cells c join evaluations e on e.id = c.evaluation_id where c.experiment_id=?",
            (experiment_id,))]  # fmt: skip
    for part, stored in (("evaluated", records), ("elites", elite_records)):
        gaps = [r["hamming"] - r["lower_bound"] for r in stored]
        assert view["repairs"][part] == {
            "maps": len(stored), "proved": sum(r["optimal"] for r in stored),
            "within_5_percent": sum(r["hamming"] - r["lower_bound"] <= 0.05 * r["lower_bound"] for r in stored),
            "proved_share": sum(r["optimal"] for r in stored) / len(stored), "mean_gap": pytest.approx(np.mean(gaps)),
            "max_gap": max(gaps), "mean_hamming": pytest.approx(np.mean([r["hamming"] for r in stored])),
            "wall_capped": sum(r["wall_capped"] for r in stored)}  # fmt: skip

    files = view_after = client.get(f"/experiments/{experiment_id}").json()
    assert view_after["results_dir"]
    from pathlib import Path

    folder = Path(files["results_dir"])
    assert (folder / "heatmap.png").read_bytes().startswith(PNG)
    rows = list(csv.DictReader((folder / "archive.csv").read_text().splitlines()))
    assert len(rows) == len(cells)
    for row in rows:  # each elite's repair, as its stored record gives it
        repair = client.get(f"/experiments/{experiment_id}/archive/{row['cell']}").json()["repair"]
        assert (int(row["repair_changed_cells"]), int(row["repair_lower_bound"])) == (repair["hamming"], repair["lower_bound"])
    # The folder says what made it and what came of it: the stored config, runnable again, and the final figures.
    from services import ExperimentConfig, load_config

    assert load_config(folder / "config.yaml") == ExperimentConfig.model_validate(config)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary == {key: view_after[key] for key in summary} and summary["status"] == "done"
    assert {"qd_score", "coverage", "best_objective", "clipping", "evaluations_done"} <= set(summary)
    assert list((folder / "elites").glob("*.map"))


def test_cancelling_a_running_experiment_keeps_what_it_stored(client):
    experiment_id = client.post("/experiments", json=tiny_config(name="cancel-me", evaluations=64)).json()["id"]
    deadline = time.monotonic() + 300
    while client.get(f"/experiments/{experiment_id}").json()["evaluations_done"] < 2:
        assert time.monotonic() < deadline, "the experiment never started"
        time.sleep(0.3)
    assert client.post(f"/experiments/{experiment_id}/cancel").status_code == 200
    view = _wait(client, experiment_id, seconds=120)
    assert view["status"] == "cancelled"
    assert 2 <= view["evaluations_done"] < 64
    assert client.get(f"/experiments/{experiment_id}/archive").status_code == 200
    # The queue is free again: a new experiment runs to the end.
    after = client.post("/experiments", json=tiny_config(name="after-cancel", evaluations=8)).json()["id"]
    assert _wait(client, after)["status"] == "done"


def test_a_finished_experiment_is_deleted_whole_and_a_running_one_is_refused(client):
    from conftest import row_counts

    data_dir = client.app.state.coordinator.settings.data_dir
    experiment_id = client.post("/experiments", json=tiny_config(name="delete-me", evaluations=64)).json()["id"]
    deadline = time.monotonic() + 300
    while client.get(f"/experiments/{experiment_id}").json()["iterations_done"] < 1:  # a checkpoint is saved
        assert time.monotonic() < deadline, "the experiment never finished an iteration"
        time.sleep(0.3)
    before = row_counts(client.app)
    refused = client.delete(f"/experiments/{experiment_id}")
    assert refused.status_code == 409 and "cancel it first" in refused.json()["detail"]
    assert client.get(f"/experiments/{experiment_id}").json()["status"] == "running"
    assert row_counts(client.app)["evaluations"] >= before["evaluations"]  # nothing went; the run goes on

    client.post(f"/experiments/{experiment_id}/cancel")
    assert _wait(client, experiment_id, seconds=120)["status"] == "cancelled"
    assert (data_dir / "experiments" / str(experiment_id) / "archive.csv").is_file()
    assert (data_dir / "checkpoints" / f"experiment-{experiment_id}.pkl").is_file()
    with sqlite3.connect(data_dir / "qdmapper.db") as db:
        evaluations = db.execute("select count(*) from evaluations where experiment_id = ?", (experiment_id,)).fetchone()[0]
        runs = db.execute("select count(*) from runs join evaluations on runs.evaluation_id = evaluations.id"
                          " where experiment_id = ?", (experiment_id,)).fetchone()[0]  # fmt: skip
    before = row_counts(client.app)

    deleted = client.delete(f"/experiments/{experiment_id}")
    assert deleted.status_code == 200, deleted.text
    assert deleted.json() == {"id": experiment_id, "name": "delete-me", "evaluations": evaluations, "runs": runs, "files_left": []}
    after = row_counts(client.app)
    assert after["evaluations"] == before["evaluations"] - evaluations and after["runs"] == before["runs"] - runs
    assert after["experiments"] == before["experiments"] - 1 and evaluations > 0 and runs > 0
    with sqlite3.connect(data_dir / "qdmapper.db") as db:
        assert db.execute("select count(*) from archive_cells where experiment_id = ?", (experiment_id,)).fetchone()[0] == 0
    assert not (data_dir / "experiments" / str(experiment_id)).exists()
    assert not (data_dir / "checkpoints" / f"experiment-{experiment_id}.pkl").exists()
    for path in ("", "/archive", "/heatmap.png"):
        assert client.get(f"/experiments/{experiment_id}{path}").status_code == 404
    assert client.delete(f"/experiments/{experiment_id}").status_code == 404
    assert experiment_id not in [view["id"] for view in client.get("/experiments").json()]
    # The newest experiment was deleted; SQLite would give its id to the next one unless told not to.
    assert client.post("/experiments", json=tiny_config(name="next", evaluations=8)).json()["id"] == experiment_id + 1
