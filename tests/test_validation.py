"""Validation runs (Table 3 of the paper) over HTTP and on the command line, on fresh or given instances."""

import hashlib
import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient

from api import create_app
from conftest import REPO, SOLVER_DIR, released_map, released_maps, solver_binary
from mapf import bfs_distances, format_map, parse_scen
from services import Settings, ValidationRow, read_map_file, read_stored_scens, report_csv, report_text

EMPTY = format_map(np.zeros((8, 8), dtype=bool))
# A one-wide corridor of 6 cells: two agents that must swap ends cannot (PBS proves it,
# EECBS searches until T); two agents walking the same way can.
CORRIDOR = format_map(np.zeros((1, 6), dtype=bool))


def _scen(pairs: list[tuple[int, int]], width: int = 6, height: int = 1) -> str:
    """A .scen on the corridor: (start col, goal col) per agent, row 0."""
    rows = [f"0\tcorridor.map\t{width}\t{height}\t{s}\t0\t{g}\t0\t{abs(s - g)}" for s, g in pairs]
    return "version 1\n" + "\n".join(rows) + "\n"


SWAP = _scen([(0, 5), (5, 0)])
FOLLOW = _scen([(1, 5), (0, 4)])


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


def _finished(client, request: dict) -> dict:
    """Submit a validation and wait for it to end; its view."""
    response = client.post("/validations", json=request)
    assert response.status_code == 201, response.text
    url = response.json()["url"]
    deadline = time.monotonic() + 300
    while (view := client.get(url).json())["status"] not in ("done", "failed"):
        assert time.monotonic() < deadline, view
        time.sleep(0.5)
    assert view["status"] == "done", view["error"]
    return view


def test_validation_job_reports_per_map_and_algorithm(client):
    view = _finished(client, _request())
    url = f"/validations/{view['id']}"
    assert view["runs_done"] == view["runs_total"] == 12 and view["progress"] == 1.0
    lines = {line["map"]: line for line in view["report"]}
    assert lines["empty"]["instances"] == 6 and lines["empty"]["solved_fraction"] == 1.0
    assert lines["empty"]["solved_runs"] == 6 and lines["corridor"]["solved_runs"] < 6
    for line in lines.values():
        statuses = ("solved_runs", "timeout_runs", "no_solution_runs", "makespan_limit_runs", "failed_runs")
        assert sum(line[status] for status in statuses) == line["instances"]
    assert lines["empty"]["mean_runtime"] < 5.0
    # Four agents in a one-lane corridor with one side pocket: PIBT cannot solve every instance.
    assert lines["corridor"]["solved_fraction"] < 1.0 and lines["corridor"]["failed_runs"] == 0
    csv = client.get(view["csv_url"]).text.splitlines()
    assert csv[0].startswith("map,algorithm,instances,solved_fraction") and len(csv) == 3
    assert "corridor" in client.get(f"{url}/report.txt").text


def test_a_validation_submitted_to_an_app_that_runs_no_jobs_waits_for_one_that_does(tmp_path, ray_cluster):
    solver_binary("pibt")
    settings = Settings(data_dir=tmp_path, solver_dir=SOLVER_DIR, num_cpus=2)
    with TestClient(create_app(settings, run_queue=False)) as replica:
        url = replica.post("/validations", json=_request(instances=1)).json()["url"]
        time.sleep(1.0)  # long enough for a started job to leave 'queued' (it did, before)
        assert replica.get(url).json()["status"] == "queued"
    with TestClient(create_app(settings)) as coordinator:
        deadline = time.monotonic() + 300
        while (view := coordinator.get(url).json())["status"] not in ("done", "failed"):
            assert time.monotonic() < deadline, view
            time.sleep(0.5)
    assert view["status"] == "done" and view["runs_done"] == 2, view


def test_a_validation_is_deleted_once_it_has_ended_and_its_id_is_not_given_again(client, tmp_path):
    done = _finished(client, _request(instances=1))
    deleted = client.delete(f"/validations/{done['id']}")
    assert deleted.status_code == 200, deleted.text
    assert deleted.json() == {"id": done["id"], "status": "done", "runs_done": 2, "runs_total": 2}
    for path in ("", "/report.csv", "/report.txt", "/environments"):
        assert client.get(f"/validations/{done['id']}{path}").status_code == 404
    assert client.delete(f"/validations/{done['id']}").status_code == 404

    settings = Settings(data_dir=tmp_path, solver_dir=SOLVER_DIR, num_cpus=1)
    with TestClient(create_app(settings, run_queue=False)) as replica:  # runs no job: it stays queued
        job = replica.post("/validations", json=_request(instances=1)).json()["id"]
        refused = replica.delete(f"/validations/{job}")
        assert refused.status_code == 409 and refused.json()["detail"] == f"validation {job} is queued: cancel it first, then delete it"
        assert replica.get(f"/validations/{job}").json()["status"] == "queued"  # nothing went
        assert replica.post(f"/validations/{job}/cancel").json()["status"] == "cancelled"
        assert replica.delete(f"/validations/{job}").json()["status"] == "cancelled"
        assert replica.post("/validations", json=_request(instances=1)).json()["id"] == job + 1


def test_a_validation_names_the_worker_set_up_of_its_runs(client):
    view = _finished(client, _request())
    (entry,) = client.get(f"/validations/{view['id']}/environments").json()
    pibt = hashlib.sha256(solver_binary("pibt").read_bytes()).hexdigest()
    assert entry["role"] == "worker" and entry["instances"] == 12 and len(entry["nodes"]) == 1
    assert entry["record"]["programs"] == {"pibt": pibt} and entry["record"]["packages"]["numpy"] == np.__version__
    last = client.get(f"/validations/{view['id']}/report.txt").text.splitlines()[-1]
    assert last.startswith(f"set-up {entry['fingerprint']} (12 instances on 1 node(s)): QD-MAPPER ")
    assert f"pibt {pibt[:10]}" in last
    assert client.get("/validations/999/environments").status_code == 404


def test_given_scens_run_instead_of_fresh_instances_and_statuses_are_counted(client):
    """Each map runs exactly its scens (2 and 1 of them, not K = 200 fresh ones); PBS's
    no_solution and EECBS's timeouts on the swap are counted as such."""
    solver_binary("pbs"), solver_binary("eecbs")
    view = _finished(client, {
        "maps": [{"name": "swap", "map": CORRIDOR, "scens": [SWAP, SWAP]},
                 {"name": "follow", "map": CORRIDOR, "scens": [FOLLOW]}],
        "algorithms": [{"name": "pbs", "time_limit": 5}, {"name": "eecbs", "time_limit": 1}],
    })  # fmt: skip
    assert view["runs_total"] == view["runs_done"] == 6
    lines = {(line["map"], line["algorithm"]): line for line in view["report"]}
    swap_pbs, swap_eecbs = lines["swap", "pbs"], lines["swap", "eecbs"]
    assert swap_pbs["instances"] == 2 and swap_pbs["no_solution_runs"] == 2 and swap_pbs["solved_runs"] == 0
    assert swap_eecbs["timeout_runs"] == 2 and swap_eecbs["failed_runs"] == 0
    # A timeout counts as T; PBS's "no solution" its own (short) time, as the authors recorded it.
    assert swap_eecbs["mean_runtime"] == pytest.approx(1.0) and swap_pbs["mean_runtime"] < 1.0
    for algorithm in ("pbs", "eecbs"):
        follow = lines["follow", algorithm]
        assert follow["instances"] == 1 and follow["solved_runs"] == 1 and follow["solved_fraction"] == 1.0
    text = client.get(f"/validations/{view['id']}/report.txt").text
    assert "no_sol" in text and "timeout" in text


def test_fewer_agents_run_the_first_ones_of_a_given_scen(client):
    solver_binary("pbs")
    view = _finished(client, {"maps": [{"map": CORRIDOR, "scens": [SWAP]}], "agents": 1,
                              "algorithms": [{"name": "pbs", "time_limit": 5}]})  # fmt: skip
    (line,) = view["report"]
    assert line["solved_runs"] == 1  # agent 0 alone walks to the far end


_OBSTACLE_MAP = format_map(np.array([[False, False, True], [False, False, False]]))


@pytest.mark.parametrize(
    ("change", "location"),
    [
        ({"algorithms": [{"name": "nope"}]}, ["body", "algorithms", 0, "name"]),
        ({"maps": [{"experiment_id": 77, "cell": 3}]}, ["body", "maps", 0]),
        ({"maps": [{"map": format_map(np.array([[False, True, False]]))}]}, ["body", "maps", 0, "map"]),
        ({"maps": [{"experiment_id": 1}]}, ["body", "maps", 0, "cell"]),
        ({"instances": 0}, ["body", "instances"]),
        # Given scens: each must parse, fit its map and keep starts and goals distinct.
        ({"maps": [{"map": CORRIDOR, "scens": ["version 1\nnot a scen line\n"]}]}, ["body", "maps", 0, "scens", 0]),
        ({"maps": [{"map": CORRIDOR, "scens": [SWAP, "version 1\n"]}]}, ["body", "maps", 0, "scens", 1]),
        ({"maps": [{"map": CORRIDOR, "scens": [_scen([(0, 9)])]}]}, ["body", "maps", 0, "scens", 0]),
        ({"maps": [{"map": CORRIDOR, "scens": [_scen([(0, 5)], width=7)]}]}, ["body", "maps", 0, "scens", 0]),
        ({"maps": [{"map": CORRIDOR, "scens": [_scen([(0, 5), (0, 4)])]}]}, ["body", "maps", 0, "scens", 0]),
        ({"maps": [{"map": CORRIDOR, "scens": [_scen([(0, 5), (1, 5)])]}]}, ["body", "maps", 0, "scens", 0]),
        ({"maps": [{"map": _OBSTACLE_MAP, "scens": [_scen([(2, 0)], width=3, height=2)]}]}, ["body", "maps", 0, "scens", 0]),
        ({"maps": [{"experiment_id": 1, "cell": 0, "scens": [SWAP]}]}, ["body", "maps", 0, "scens"]),
        ({"maps": [{"map": CORRIDOR, "scens": []}]}, ["body", "maps", 0, "scens"]),
        ({"maps": [{"map": CORRIDOR, "scens": [SWAP] * 1001}]}, ["body", "maps", 0, "scens"]),
        ({"maps": [{"map": CORRIDOR, "scens": [SWAP + "\n" * 200_000]}]}, ["body", "maps", 0, "scens", 0]),
        ({"maps": [{"map": CORRIDOR, "scens": [SWAP]}], "agents": 3}, ["body", "agents"]),
        ({"maps": [{"map": CORRIDOR, "scens": [SWAP]}, {"map": CORRIDOR}], "agents": None}, ["body", "agents"]),
    ],
)
def test_bad_validation_requests_get_422(client, change, location):
    response = client.post("/validations", json=_request(**change))
    assert response.status_code == 422, response.text
    assert location in [error["loc"] for error in response.json()["detail"]]


def test_a_scen_with_more_agents_than_the_limit_is_refused(client):
    rows = "".join(f"0\tm\t128\t128\t{i % 128}\t{i // 128}\t{i % 128}\t{i // 128 + 64}\t64\n" for i in range(2049))
    request = _request(maps=[{"map": format_map(np.zeros((128, 128), dtype=bool)), "scens": ["version 1\n" + rows]}])
    response = client.post("/validations", json=request)
    assert response.status_code == 422, response.text
    (error,) = response.json()["detail"]
    assert error["loc"] == ["body", "maps", 0, "scens", 0] and "2049 agents; at most 2048" in error["msg"]


def test_unknown_validation_is_404(client):
    assert client.get("/validations/999").status_code == 404


def test_stored_instances_of_a_released_map_are_read_exactly():
    for released in (released_map("PBS_EECBS", "0_79"), released_map("PIBT_LTF", "47_28")):
        path, record = released.path, released.record
        _, obstacles = read_map_file(path)
        scens = read_stored_scens(path)
        assert len(scens) == len(record["start"]) == 5
        for text, start_ids, goal_ids in zip(scens, record["start"], record["goal"]):
            entries = parse_scen(text)
            assert [e.start for e in entries] == [divmod(cell, record["n_col"]) for cell in start_ids]
            assert [e.goal for e in entries] == [divmod(cell, record["n_col"]) for cell in goal_ids]
            assert {(e.height, e.width) for e in entries} == {(record["n_row"], record["n_col"])}
            for entry in entries[:5]:  # the benchmark's octile length: between Chebyshev and 4-connected
                steps = bfs_distances(obstacles, entry.start)[entry.goal]
                chebyshev = max(abs(a - b) for a, b in zip(entry.start, entry.goal))
                assert chebyshev <= entry.optimal_length <= steps
                assert entry.bucket == int(entry.optimal_length // 4)
    assert len(parse_scen(read_stored_scens(path)[0])) == 150


def test_stored_instances_that_do_not_fit_their_map_are_refused(tmp_path):
    record = released_map("PBS", "7_79").record
    record["start"][1][3] = 32 * 32
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(record))
    with pytest.raises(ValueError, match=r"`start\[1\]` has cell id 1024, outside the 32 x 32 map"):
        read_stored_scens(path)
    with pytest.raises(ValueError, match="stores no instances"):
        read_stored_scens(tmp_path / "plain.map")


def test_reports_stored_before_the_status_counts_still_read():
    old = ValidationRow(map="m", algorithm="pbs", instances=5, solved_fraction=0.4, mean_success_rate=0.4,
                        mean_runtime=12.0, failed_runs=0)  # fmt: skip
    assert "      -" in report_text([old]).splitlines()[-1]
    assert report_csv([old]).splitlines()[1] == "m,pbs,5,0.4,0.4,12.0,,,,,0,"


def _cli(*args: str, cwd=REPO) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "api.cli", "validate", *args], cwd=cwd, capture_output=True, text=True, timeout=600,
        env={**os.environ, "QDMAPPER_SOLVER_DIR": str(SOLVER_DIR)},
    )  # fmt: skip


def test_cli_runs_the_stored_instances(tmp_path):
    solver_binary("pbs")
    released = released_map("PBS_EECBS", "6_30").path
    csv = tmp_path / "report.csv"
    done = _cli(str(released), "--stored-instances", "--instances", "2", "--algorithm", "pbs:5", "--csv", str(csv),
                "--data-dir", str(tmp_path))  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    header, line = csv.read_text().splitlines()
    assert header.endswith("solved_runs,timeout_runs,no_solution_runs,makespan_limit_runs,failed_runs,instance_method")
    assert line.startswith("PBS_EECBS/6_30,pbs,2,")  # 2 stored instances of 50 agents, not 200 fresh ones
    assert line.endswith(",given")
    assert "no_sol" in done.stdout


@pytest.mark.parametrize(
    ("change", "args", "said"),
    [
        (lambda r: r["start"][0].__setitem__(1, r["start"][0][0]), [], "maps.0.scens.0: two agents share a start cell"),
        (lambda r: r["goal"][2].append("x"), [], "`goal[2]` must be a list of integer cell ids"),
        (lambda r: None, ["--instances", "6"], "stores 5 instances; give 1 to 5"),
        (lambda r: None, ["--instances", "-1"], "stores 5 instances; give 1 to 5"),
        (lambda r: None, ["--agents", "51"], "agents: 51 agents, but a scen of maps[0] has only 50"),
    ],
)
def test_cli_refuses_bad_stored_instances_with_exit_code_2(tmp_path, change, args, said):
    record = released_map("PBS_EECBS", "6_30").record
    change(record)
    path = tmp_path / "6_30.json"
    path.write_text(json.dumps(record))
    done = _cli(str(path), "--stored-instances", "--algorithm", "pbs:5", *args, "--data-dir", str(tmp_path))
    assert done.returncode == 2 and said in done.stderr, done.stderr[-2000:]
    assert "Traceback" not in done.stderr


def test_cli_without_agents_needs_stored_instances(tmp_path):
    done = _cli(str(released_map("PBS", "7_79").path), "--algorithm", "pbs:5")
    assert done.returncode == 2 and "--agents is needed unless --stored-instances" in done.stderr


def test_cli_validates_released_maps(tmp_path):
    solver_binary("pibt")
    released = [released.path for released in released_maps("PIBT")[:2]]
    csv = tmp_path / "report.csv"
    done = subprocess.run(
        [sys.executable, "-m", "api.cli", "validate", *map(str, released), "--algorithm", "pibt:5",
         "--agents", "150", "--instances", "2", "--csv", str(csv), "--data-dir", str(tmp_path)],
        cwd=REPO, capture_output=True, text=True, timeout=600,
        env={**__import__("os").environ, "QDMAPPER_SOLVER_DIR": str(SOLVER_DIR)},
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert "PIBT/" in done.stdout and "agent SR" in done.stdout
    assert "set-up " in done.stdout and " (4 instances on 1 node(s)): QD-MAPPER " in done.stdout
    assert len(csv.read_text().splitlines()) == 3


def test_fresh_instances_are_drawn_by_the_requests_method():
    from mapf import format_scen
    from services._validation import ValidationMap, ValidationRequest, ValidationRunner
    from workers.instances import generate_instances, instance_to_scen_entries

    obstacles = np.zeros((8, 8), dtype=bool)
    obstacles[3:5, 1:7] = True
    source = {"name": "wall", "map": format_map(obstacles)}
    for method in ("even", "far-bands"):
        request = ValidationRequest(maps=[source], algorithms=[{"name": "pibt"}], instances=3, agents=6, seed=4, method=method)
        validated = ValidationMap.resolved(request.maps[0], "wall", obstacles, request, experiment_method="far-bands")
        assert validated.instance_method == method  # the request's method wins over an experiment's
        scens = ValidationRunner._scens(request.maps[0], validated, request, 1)
        expected = generate_instances(method, obstacles, 6, 3, 5)  # the request's seed + the map's index
        assert scens == [format_scen(instance_to_scen_entries(instance, "wall.map", obstacles)) for instance in expected]
    request = ValidationRequest(maps=[source], algorithms=[{"name": "pibt"}], agents=6)
    assert ValidationMap.resolved(request.maps[0], "wall", obstacles, request).instance_method == "even"


def _archived_map(store, obstacles: np.ndarray, method: str) -> int:
    """An experiment of ``method`` whose cell 0 holds ``obstacles``; its id."""
    import yaml

    from services import ExperimentConfig
    from services._storage import ArchiveCellRow, EvaluationRow, JobStatus

    config = ExperimentConfig.model_validate({**yaml.safe_load((REPO / "configs" / "quick.yaml").read_text()),
                                              "instances": {"method": method}})  # fmt: skip
    experiment_id = store.add_experiment(config.name, config.model_dump(mode="json"), 1)
    store.update_experiment(experiment_id, status=JobStatus.DONE)
    text = format_map(obstacles)
    evaluation = EvaluationRow(
        experiment_id=experiment_id, iteration=0, batch_index=0, params=b"\0" * 4, success=True, raw_map=text,
        repaired_map=text, repair={}, instance_seed=0, scens=[], objective=0.0, measures=[0.0, 0.0], per_algorithm={},
        details={}, agents=2, timings={}, node="",
    )  # fmt: skip
    evaluation_id = store.add_evaluation(evaluation, [])
    cell = ArchiveCellRow(experiment_id=experiment_id, cell_index=0, grid_index=[0, 0], measures=[0.0, 0.0], objective=0.0,
                          evaluation_id=evaluation_id)  # fmt: skip
    store.replace_archive(experiment_id, [cell], iterations_done=1, qd_score=0.0, coverage=0.0)
    return experiment_id


def test_an_archive_cell_is_validated_on_instances_drawn_as_its_experiment_drew_its_own(tmp_path, ray_cluster):
    from mapf import format_scen
    from services import ValidationRequest
    from services._validation import ValidationRunner
    from workers.instances import generate_instances, instance_to_scen_entries

    solver_binary("pibt")
    obstacles = np.zeros((12, 12), dtype=bool)
    obstacles[5:7, 2:10] = True
    settings = Settings(data_dir=tmp_path, solver_dir=SOLVER_DIR, num_cpus=2)
    with TestClient(create_app(settings, run_queue=False)) as app:
        coordinator = app.app.state.coordinator
        far, even = _archived_map(coordinator.store, obstacles, "far-bands"), _archived_map(coordinator.store, obstacles, "even")
        maps = [{"experiment_id": far, "cell": 0}, {"experiment_id": even, "cell": 0}, {"name": "text", "map": format_map(obstacles)},
                {"name": "given", "map": CORRIDOR, "scens": [SWAP]}]  # fmt: skip
        request = ValidationRequest(maps=maps, algorithms=[{"name": "pibt", "time_limit": 5}], instances=2, agents=2, seed=3)
        resolved = [coordinator.resolve_map(source, index, request) for index, source in enumerate(request.maps)]
        assert [m.instance_method for m in resolved] == ["far-bands", "even", "even", None]
        drawn = ValidationRunner._scens(request.maps[0], resolved[0], request, 0)
        expected = generate_instances("far-bands", obstacles, 2, 2, 3)
        assert drawn == [format_scen(instance_to_scen_entries(i, f"{resolved[0].name}.map", obstacles)) for i in expected]
        assert drawn != ValidationRunner._scens(request.maps[1], resolved[1], request, 0)

        report = coordinator.validate_in_process(request)
        assert [row.instance_method for row in report.rows] == ["far-bands", "even", "even", "given"]
        assert report_csv(report.rows).splitlines()[1].endswith(",far-bands")
        assert "far-bands" in report_text(report.rows).splitlines()[2]

        named = request.model_copy(update={"method": "even"})  # the request's method is every fresh map's
        assert coordinator.resolve_map(named.maps[0], 0, named).instance_method == "even"


def test_an_instance_method_without_fresh_instances_is_refused(client):
    response = client.post("/validations", json={"maps": [{"map": CORRIDOR, "scens": [SWAP]}], "method": "far-bands",
                                                 "algorithms": [{"name": "pibt"}]})  # fmt: skip
    assert response.status_code == 422, response.text
    (error,) = response.json()["detail"]
    assert error["loc"] == ["body", "method"] and "no fresh instance is drawn" in error["msg"]
    stored = _cli(str(released_map("PBS", "7_79").path), "--algorithm", "pbs:5",
                  "--stored-instances", "--instance-method", "far-bands")  # fmt: skip
    assert stored.returncode == 2 and "--instance-method draws fresh instances" in stored.stderr


def test_the_command_lines_instance_methods_are_the_workers():
    from workers.instances import INSTANCE_METHODS

    done = _cli("--help")
    assert done.returncode == 0 and "{" + ",".join(INSTANCE_METHODS) + "}" in done.stdout
