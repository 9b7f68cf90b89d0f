"""The experiment runner: reproducible asynchronous tells, system failures, cancel, resume, shared clusters."""

import json
import os
import sqlite3
import stat
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from fastapi.testclient import TestClient

from api import create_app
from conftest import REPO, SOLVER_DIR, solver_binary
from services import ClusterLoad, Coordinator, ExperimentConfig, ExperimentQueue, MapSearch, Settings
from tiny_config import tiny_config

PNG = b"\x89PNG\r\n\x1a\n"


def _archive(database):
    """Each filled cell with its elite's objective, measures and (iteration, map) position."""
    with sqlite3.connect(database) as connection:
        return connection.execute(
            "select c.cell_index, c.objective, c.measures_json, e.iteration, e.batch_index from archive_cells c "
            "join evaluations e on e.id = c.evaluation_id order by c.cell_index"
        ).fetchall()


def _evaluations(database):
    with sqlite3.connect(database) as connection:
        return connection.execute(
            "select iteration, batch_index, params, objective, measures_json from evaluations order by iteration, batch_index"
        ).fetchall()


def _script(path, body: str):
    path.write_text("#!/bin/sh\n" + body + "\n")
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return path


def _solvers_file(tmp_path, program):
    path = tmp_path / "solvers.yaml"
    path.write_text(yaml.safe_dump({"solvers": [{"name": "wrapped", "program": [str(program)], "metric": "rsr"}]}))
    return path


def _wrapped_config(**overrides):
    return tiny_config(algorithms=[{"name": "wrapped", "time_limit": 5, "makespan_limit": 300}], **overrides)


def _wait(client, url, statuses=("done", "failed", "cancelled"), seconds=300):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        view = client.get(url).json()
        if view["status"] in statuses:
            return view
        time.sleep(0.3)
    raise AssertionError(f"{url} still {view['status']} after {seconds} s")


def _run_cli(config_path, data_dir, cpus):
    env = dict(os.environ, QDMAPPER_SOLVER_DIR=str(SOLVER_DIR), QDMAPPER_NUM_CPUS=str(cpus))
    done = subprocess.run([sys.executable, "-m", "api.cli", "run", str(config_path), "--data-dir", str(data_dir)],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    (setup,) = [line for line in done.stdout.splitlines() if line.startswith("set-up ")]  # one worker set-up
    (clipping,) = [line for line in done.stdout.splitlines() if line.startswith("beyond the measure ranges")]
    (repairs,) = [line for line in done.stdout.splitlines() if line.startswith("repairs proved")]
    return data_dir / "qdmapper.db", setup + "\n" + clipping + "\n" + repairs


def test_one_worker_and_two_workers_give_the_same_archive(tmp_path):
    solver_binary("pibt")
    config = tmp_path / "config.yaml"
    # Ranges narrower than the maps' spread: some maps lie beyond an edge, stored in the edge cell and counted.
    measures = [{"name": "obstacles", "low": 90.0, "high": 179.2, "bins": 6}, {"name": "tile_kl", "low": 0.0, "high": 3.0, "bins": 6}]
    config.write_text(yaml.safe_dump(tiny_config(name="reproducible", evaluations=40, measures=measures)))
    (one, one_setup), (two, two_setup) = _run_cli(config, tmp_path / "one", cpus=1), _run_cli(config, tmp_path / "two", cpus=2)
    assert one_setup == two_setup and " (40 maps on 1 node(s)): QD-MAPPER " in one_setup  # the same set-up, clipping, repairs
    one_setup, repairs = one_setup.rsplit("\n", 1)
    with sqlite3.connect(one) as connection:
        maps = np.array([json.loads(m) for (m,) in connection.execute("select measures_json from evaluations where success")])
        elites = np.array([json.loads(m) for (m,) in connection.execute("select measures_json from archive_cells")])
        records = [json.loads(r) for (r,) in connection.execute("select repair_json from evaluations")]
        elite_records = [json.loads(r) for (r,) in connection.execute(
            "select e.repair_json from archive_cells c join evaluations e on e.id = c.evaluation_id")]  # fmt: skip
    # The repairs line counts what the stored repair records say.
    gaps = [r["hamming"] - r["lower_bound"] for r in records]
    assert len(records) == 40 and all(gap == r["gap"] >= 0 for gap, r in zip(gaps, records))
    within = sum(r["hamming"] - r["lower_bound"] <= 0.05 * r["lower_bound"] for r in records)
    assert repairs == (f"repairs proved to change the fewest cells: {sum(r['optimal'] for r in elite_records)} of "
                       f"{len(elite_records)} elites, {sum(r['optimal'] for r in records)} of 40 maps ({within} within 5 % "
                       f"of their lower bound, at most {max(gaps)} cells above it)")  # fmt: skip
    low, high = np.array([[90.0, 0.0]]), np.array([[179.2, 3.0]])
    beyond, elites_beyond = (maps < low) | (maps > high), (elites < low) | (elites > high)
    assert 0 < beyond.any(axis=1).sum() < len(maps)
    obstacles, tile_kl = 100 * beyond.mean(axis=0)
    assert one_setup.endswith(f"\nbeyond the measure ranges, in edge cells: {elites_beyond.any(axis=1).sum()} of {len(elites)} elites, "
                              f"{beyond.any(axis=1).sum()} of {len(maps)} maps (obstacles {obstacles:.1f}%, tile_kl {tile_kl:.1f}%)")
    assert len(_evaluations(one)) == 40
    assert _evaluations(one) == _evaluations(two)
    assert _archive(one) and _archive(one) == _archive(two)
    with sqlite3.connect(two) as connection:
        # With two workers the maps were stored in another order than they were asked.
        order = [tuple(row) for row in connection.execute("select iteration, batch_index from evaluations order by id")]
    assert sorted(order) == [(i, b) for i in range(5) for b in range(8)]


def test_asking_an_emitter_early_does_not_change_the_search():
    """An emitter asks its next batch right after its tell, before the others are told."""
    config = ExperimentConfig.model_validate(tiny_config(evaluations=24))
    rng = np.random.default_rng(0)
    results = {}

    def evaluate(solutions):
        key = solutions.tobytes()
        if key not in results:
            results[key] = (rng.random(len(solutions)), rng.random((len(solutions), 2)) * [100, 6] + [77, 0])
        return results[key]

    def tell(search, emitter):
        objectives, measures = evaluate(search.pending(emitter))
        search.tell_emitter(emitter, objectives, measures, np.ones(len(objectives), bool), np.arange(len(objectives)))

    lockstep, eager = MapSearch(config, 12), MapSearch(config, 12)
    for _ in range(3):
        lockstep.ask()
        for emitter in (0, 1):
            tell(lockstep, emitter)
    eager.ask_emitter(0)
    eager.ask_emitter(1)
    for _ in range(3):
        tell(eager, 0)
        eager.ask_emitter(0)  # before emitter 1 is told
        with pytest.raises(RuntimeError, match="out of turn"):
            tell(eager, 0)
        tell(eager, 1)
        eager.ask_emitter(1)
    assert lockstep.iteration == eager.iteration == 3
    for field in ("objective", "measures", "solution"):
        assert np.array_equal(lockstep.result_archive.data(field), eager.result_archive.data(field))


def test_a_solver_gone_after_submission_fails_the_experiment_with_the_reason(tmp_path, ray_cluster):
    program = _script(tmp_path / "solver.sh", f'exec {solver_binary("pibt")} "$@"')
    coordinator = Coordinator(Settings(data_dir=tmp_path / "data", solver_dir=SOLVER_DIR,
                                       solvers_file=_solvers_file(tmp_path, program)))  # fmt: skip
    experiment_id = coordinator.submit(ExperimentConfig.model_validate(_wrapped_config()))
    program.unlink()
    coordinator.store.claim_next_queued(experiment_id)
    coordinator.runner.run(experiment_id, finalize=coordinator.export)
    row = coordinator.experiment(experiment_id)
    assert row.status.value == "failed"
    assert "failed for the system's reasons" in row.error and "could not start solver" in row.error
    assert coordinator.archive(experiment_id) == [] and row.best_objective is None
    with sqlite3.connect(tmp_path / "data" / "qdmapper.db") as connection:
        stored = connection.execute("select success, system_failure from evaluations").fetchall()
    assert stored and all(tuple(entry) == (0, 1) for entry in stored)


def test_usage_errors_are_retried_then_fail_the_experiment(tmp_path, ray_cluster):
    calls = tmp_path / "calls"
    program = _script(tmp_path / "solver.sh", f'echo "$*" >> {calls}\necho "bad --makespan-limit" >&2\nexit 2')
    coordinator = Coordinator(Settings(data_dir=tmp_path / "data", solver_dir=SOLVER_DIR,
                                       solvers_file=_solvers_file(tmp_path, program)))  # fmt: skip
    row = coordinator.run_in_process(ExperimentConfig.model_validate(_wrapped_config()), export=False)
    assert row.status.value == "failed" and "exit code 2" in row.error, row.error
    with sqlite3.connect(tmp_path / "data" / "qdmapper.db") as connection:
        failures = connection.execute("select count(*) from evaluations where system_failure").fetchone()[0]
    # More than 20 % of the round's 8 maps: the second failure ends it; each was tried 1 + 2 times.
    assert failures == 2
    assert len(calls.read_text().splitlines()) >= 3 * failures * 2  # two instances per map, one process each
    assert coordinator.archive(row.id) == []


def test_a_crashing_solver_is_the_solvers_failure_not_the_systems(tmp_path, ray_cluster):
    program = _script(tmp_path / "solver.sh", "exit 1")
    coordinator = Coordinator(Settings(data_dir=tmp_path / "data", solver_dir=SOLVER_DIR,
                                       solvers_file=_solvers_file(tmp_path, program)))  # fmt: skip
    row = coordinator.run_in_process(ExperimentConfig.model_validate(_wrapped_config(evaluations=8)), export=False)
    assert row.status.value == "done", row.error
    (cell, evaluation), *_ = coordinator.archive(row.id)
    assert all(run.status == "failed" and "exit code 1" in run.reason for run in coordinator.runs(evaluation))


@pytest.mark.parametrize("spoil", ["other experiment", "garbage"])
def test_a_checkpoint_that_disagrees_with_the_database_is_reported_and_the_run_goes_on(tmp_path, ray_cluster, spoil):
    solver_binary("pibt")
    coordinator = Coordinator(Settings(data_dir=tmp_path, solver_dir=SOLVER_DIR))
    config = ExperimentConfig.model_validate(tiny_config(evaluations=16))
    first = coordinator.run_in_process(config, export=False)
    assert first.status.value == "done", first.error
    second = coordinator.submit(config)
    checkpoint = coordinator.runner.checkpoint_path(second)
    if spoil == "garbage":
        checkpoint.write_bytes(b"not a pickle")
    else:
        # The first experiment's finished search: told maps this experiment never stored.
        checkpoint.write_bytes(coordinator.runner.checkpoint_path(first.id).read_bytes())
    coordinator.store.claim_next_queued(second)
    coordinator.runner.run(second)
    row = coordinator.experiment(second)
    assert row.status.value == "done"
    assert row.error.startswith("resume: the checkpoint and the database disagree")
    assert checkpoint.with_suffix(".stale").exists()
    database = tmp_path / "qdmapper.db"
    with sqlite3.connect(database) as connection:
        rows = connection.execute(
            "select experiment_id, iteration, batch_index, params, objective from evaluations order by iteration, batch_index"
        ).fetchall()
    assert [r[1:] for r in rows if r[0] == second] == [r[1:] for r in rows if r[0] == first.id]


@pytest.fixture()
def slow_app(tmp_path, ray_cluster):
    """The HTTP app with a solver that waits 3 s before each PIBT run (starts.log: a line as each starts and as it ends the wait)."""
    log = tmp_path / "starts.log"
    program = _script(tmp_path / "slow.sh", f'echo started >> {log}\nsleep 3\necho waited >> {log}\nexec {solver_binary("pibt")} "$@"')
    settings = Settings(data_dir=tmp_path / "data", solver_dir=SOLVER_DIR, solvers_file=_solvers_file(tmp_path, program))
    with TestClient(create_app(settings)) as client:
        yield client


def test_cancel_in_the_first_iteration_is_cancelled_with_an_empty_heatmap(slow_app):
    experiment_id = slow_app.post("/experiments", json=_wrapped_config()).json()["id"]
    _wait(slow_app, f"/experiments/{experiment_id}", statuses=("running",))
    assert slow_app.post(f"/experiments/{experiment_id}/cancel").status_code == 200
    view = _wait(slow_app, f"/experiments/{experiment_id}")
    assert view["status"] == "cancelled", view["error"]
    assert view["iterations_done"] == 0
    heatmap = slow_app.get(f"/experiments/{experiment_id}/heatmap.png")
    assert heatmap.status_code == 200 and heatmap.content.startswith(PNG)
    assert slow_app.get(f"/experiments/{experiment_id}/archive").json() == []


def _wait_until_idle(ray, seconds=120):
    """Wait until every CPU of the test's Ray has been free for two seconds (earlier tests' maps finish too)."""
    deadline, idle_since = time.monotonic() + seconds, None
    while time.monotonic() < deadline:
        if ray.available_resources().get("CPU", 0) >= ray.cluster_resources()["CPU"]:
            idle_since = idle_since or time.monotonic()
            if time.monotonic() - idle_since >= 2:
                return
        else:
            idle_since = None
        time.sleep(0.2)
    raise AssertionError(f"Ray still busy after {seconds} s")


def test_a_validation_can_be_cancelled(slow_app, tmp_path, ray_cluster):
    maps = [{"map": "type octile\nheight 8\nwidth 8\nmap\n" + "........\n" * 8}]
    body = {"maps": maps, "algorithms": [{"name": "wrapped", "time_limit": 5}], "instances": 12, "agents": 4}
    response = slow_app.post("/validations", json=body)
    assert response.status_code == 201, response.text
    job = response.json()["id"]
    _wait(slow_app, f"/validations/{job}", statuses=("running",))
    starts, deadline = tmp_path / "starts.log", time.monotonic() + 120
    while not starts.exists():  # a run is under way
        assert time.monotonic() < deadline, "no run started"
        time.sleep(0.1)
    cancelled = slow_app.post(f"/validations/{job}/cancel")
    assert cancelled.status_code == 200 and cancelled.json()["status"] == "cancelled"
    _wait_until_idle(ray_cluster)  # the runs under way end; the job must stay cancelled, with no report
    view = slow_app.get(f"/validations/{job}").json()
    assert view["status"] == "cancelled" and view["report"] == []
    # Only the runs submitted before the cancel started (two per CPU of the test's 2-CPU Ray),
    # not the twelve: none is cancelled in Ray, the rest were never submitted; and those
    # under way were stopped (their solver killed in its 3 s wait) by the validation's stop signal.
    lines = starts.read_text().splitlines()
    assert 1 <= lines.count("started") <= 4 and lines.count("waited") < lines.count("started"), lines
    assert slow_app.post("/validations/999/cancel").status_code == 404


def test_a_lost_task_in_a_validation_is_a_failed_run(tmp_path, ray_cluster):
    # The "solver" kills the Ray worker that runs it, every time: Ray's retry is lost too.
    program = _script(tmp_path / "killer.sh", "kill -9 $PPID\nsleep 5")
    coordinator = Coordinator(Settings(data_dir=tmp_path / "data", solver_dir=SOLVER_DIR,
                                       solvers_file=_solvers_file(tmp_path, program)))  # fmt: skip
    from services import ValidationRequest

    request = ValidationRequest.model_validate({
        "maps": [{"map": "type octile\nheight 8\nwidth 8\nmap\n" + "........\n" * 8}],
        "algorithms": [{"name": "wrapped", "time_limit": 5}], "instances": 1, "agents": 4,
    })  # fmt: skip
    report = coordinator.validate_in_process(request, progress=lambda done, total: None)
    (line,) = report.rows
    assert line.failed_runs == 1 and line.solved_fraction == 0.0
    assert report.environments == []  # the lost task's worker never reported one


class _OneCpuLarger(ClusterLoad):
    """The test's Ray seen one CPU larger: one experiment's two-map rounds can never fill it.

    On the real 2-CPU Ray a round leaves a CPU idle only in its tail, for milliseconds on
    these tiny maps, which a loaded machine may never show the queue.
    """

    def has_room(self, cpus: float, now: float) -> bool:
        return super().has_room(cpus + 1, now)


def test_experiments_share_a_cluster_one_cannot_fill(tmp_path, ray_cluster):
    solver_binary("pibt")
    coordinator = Coordinator(Settings(data_dir=tmp_path / "data", solver_dir=SOLVER_DIR))
    # Start the next experiment as soon as a CPU is idle (by default after 2 s idle).
    coordinator.queue = ExperimentQueue(coordinator.store, coordinator.runner, load=_OneCpuLarger(idle_seconds=0.0))
    # One emitter of two maps: one experiment leaves a CPU idle at every round's tail. (Ten
    # maps: the eleventh goes to CP-SAT, whose wall-clock limit is not reproducible.)
    small = tiny_config(evaluations=10, search={"evaluations": 10, "emitters": 1, "batch_size": 2})
    ids = [coordinator.submit(ExperimentConfig.model_validate({**small, "name": f"small-{i}"})) for i in range(2)]
    coordinator.start()
    try:
        deadline = time.monotonic() + 300
        while any(coordinator.experiment(i).status.value in ("queued", "running") for i in ids):
            assert time.monotonic() < deadline, "the experiments did not end"
            time.sleep(0.3)
    finally:
        coordinator.stop()
    assert all(coordinator.experiment(i).status.value == "done" for i in ids)
    with sqlite3.connect(tmp_path / "data" / "qdmapper.db") as connection:
        spans = [connection.execute("select min(id), max(id) from evaluations where experiment_id = ?", (i,)).fetchone()
                 for i in ids]  # fmt: skip
        shared = [
            connection.execute(
                "select iteration, batch_index, params, objective, measures_json from evaluations "
                "where experiment_id = ? order by iteration, batch_index", (i,)
            ).fetchall()
            for i in ids
        ]  # fmt: skip
    # The second experiment stored maps while the first was still storing its own.
    assert spans[1][0] < spans[0][1]
    # Same config but the name: the same results, however the two interleaved.
    assert shared[0] == shared[1] and len(shared[0]) == 10
