"""Tests of the store: decoded rows, one-query archives, lock-free reads, and upgrading yesterday's database."""

import sqlite3
import threading
from pathlib import Path

import pytest
from alembic import command
from alembic.config import Config
from alembic.script import ScriptDirectory
from sqlalchemy import create_engine, event

from services import Settings
from services._storage import _MIGRATIONS, ArchiveCellRow, EvaluationRow, JobStatus, RunRow, Store, upgrade_schema


def _store(tmp_path: Path) -> Store:
    return Store(f"sqlite:///{tmp_path / 'q.db'}")


def _repair(hamming: int, lower_bound: int, wall_capped: bool = False) -> dict:
    return {"method": "greedy", "hamming": hamming, "lower_bound": lower_bound, "optimal": hamming == lower_bound,
            "gap": hamming - lower_bound, "seconds": 0.01, "wall_capped": wall_capped}  # fmt: skip


def _evaluation(experiment_id: int, index: int, repair: dict | None = None) -> EvaluationRow:
    return EvaluationRow(
        experiment_id=experiment_id, iteration=0, batch_index=index, params=b"\0" * 4, success=True, raw_map="m",
        repaired_map="m", repair=_repair(index, index) if repair is None else repair, instance_seed=7,
        scens=["version 1\n"], objective=float(index),
        measures=[1.0, 2.0 * index], per_algorithm={"pibt": {"metric": 0.5}}, details={"hardness": 1.0}, agents=3,
        timings={"repair": 0.01}, node="node-a",
    )  # fmt: skip


def _filled_store(tmp_path: Path, cells: int = 3) -> tuple[Store, int]:
    store = _store(tmp_path)
    experiment_id = store.add_experiment("x", {"name": "x", "seed": 1}, 10)
    archive = []
    for index in range(cells):
        run = RunRow(algorithm="pibt", instance=0, status="solved", reason="", cpu_seconds=0.1, wall_seconds=0.1,
                     num_agents=3, agents_at_goal=3, soc=9, makespan=4, counters={"steps": 4})  # fmt: skip
        runs = [run]
        if index == 1:  # PBS proved two of this map's instances unsolvable
            runs += [RunRow(algorithm="pbs", instance=i, status="no_solution", reason="", cpu_seconds=0.2, wall_seconds=0.2,
                            num_agents=3, agents_at_goal=0, counters={}) for i in (0, 1)]  # fmt: skip
        evaluation_id = store.add_evaluation(_evaluation(experiment_id, index), runs)
        archive.append(ArchiveCellRow(experiment_id=experiment_id, cell_index=10 + index, grid_index=[1, index],
                                      measures=[1.0, 2.0 * index], objective=float(index), evaluation_id=evaluation_id))
    store.replace_archive(experiment_id, archive, iterations_done=1, qd_score=3.0, coverage=0.1)
    return store, experiment_id


def test_rows_come_back_decoded_with_enum_statuses(tmp_path):
    store, experiment_id = _filled_store(tmp_path)
    experiment = store.experiment(experiment_id)
    assert experiment.config == {"name": "x", "seed": 1} and experiment.status is JobStatus.QUEUED
    assert store.claim_next_queued().status is JobStatus.RUNNING
    (cell, evaluation), *_ = store.archive(experiment_id)
    assert cell.grid_index == [1, 0] and evaluation.repair == _repair(0, 0) and evaluation.node == "node-a"
    assert store.runs(evaluation.id)[0].counters == {"steps": 4}
    assert [row.batch_index for row in store.evaluations(experiment_id)] == [0, 1, 2]


def test_repairs_are_tallied_for_every_map_and_for_the_elites(tmp_path):
    store = _store(tmp_path)
    experiment_id = store.add_experiment("x", {"name": "x"}, 10)
    repairs = [_repair(5, 5), _repair(41, 40), _repair(30, 20, wall_capped=True), {}]  # the last: a failed repair
    ids = [store.add_evaluation(_evaluation(experiment_id, index, repair), []) for index, repair in enumerate(repairs)]
    every = {"maps": 3, "proved": 1, "within_5_percent": 2, "gap_total": 11, "max_gap": 10, "hamming_total": 76,
             "wall_capped": 1}  # fmt: skip
    assert store.experiment(experiment_id).repair_quality == {"evaluated": every}  # no archive yet
    archive = [ArchiveCellRow(experiment_id=experiment_id, cell_index=cell, grid_index=[0, cell], measures=[1.0, 2.0],
                              objective=1.0, evaluation_id=ids[index]) for cell, index in ((3, 1), (4, 2), (5, 3))]  # fmt: skip
    store.replace_archive(experiment_id, archive, iterations_done=1)
    elites = {"maps": 2, "proved": 0, "within_5_percent": 1, "gap_total": 11, "max_gap": 10, "hamming_total": 71,
              "wall_capped": 1}  # fmt: skip
    assert store.experiment(experiment_id).repair_quality == {"evaluated": every, "elites": elites}
    store.add_evaluation(_evaluation(experiment_id, 9, _repair(8, 8)), [])  # counted at once; the elites at the next rewrite
    quality = store.experiment(experiment_id).repair_quality
    assert quality["elites"] == elites and quality["evaluated"] == {**every, "maps": 4, "proved": 2, "within_5_percent": 3,
                                                                    "hamming_total": 84}  # fmt: skip
    # An experiment stored before tallies were kept has its maps counted in full with the next one.
    with sqlite3.connect(tmp_path / "q.db") as db:
        db.execute("update experiments set repair_quality_json = NULL")
    store.add_evaluation(_evaluation(experiment_id, 10, _repair(3, 2)), [])
    assert store.experiment(experiment_id).repair_quality == {"evaluated": {
        **every, "maps": 5, "proved": 2, "within_5_percent": 3, "gap_total": 12, "hamming_total": 87}}  # fmt: skip


def test_no_solution_runs_are_counted_per_elite_and_algorithm(tmp_path):
    store, experiment_id = _filled_store(tmp_path)
    by_cell = {cell.cell_index: evaluation.id for cell, evaluation in store.archive(experiment_id)}
    assert store.no_solution_runs(experiment_id) == {by_cell[11]: {"pbs": 2}}


def test_an_archive_is_read_in_one_query(tmp_path):
    store, experiment_id = _filled_store(tmp_path, cells=20)
    selects = []
    event.listen(store.engine, "before_cursor_execute", lambda *args: selects.append(args[2]) if args[2].startswith("SELECT") else None)
    pairs = store.archive(experiment_id)
    assert len(pairs) == 20 and len(selects) == 1
    assert [cell.cell_index for cell, _ in store.archive(experiment_id, 15)] == [15]


def test_a_history_reads_its_numbers_not_the_maps_and_scens(tmp_path):
    store, experiment_id = _filled_store(tmp_path)
    selects = []
    event.listen(store.engine, "before_cursor_execute", lambda *args: selects.append(args[2]) if args[2].startswith("SELECT") else None)
    rows = store.evaluations(experiment_id, ("iteration", "batch_index", "success", "objective", "measures"))
    assert [row.objective for row in rows] == [0.0, 1.0, 2.0] and rows[1].measures == [1.0, 2.0]
    (query,) = selects
    assert "objective" in query and not any(column in query for column in ("scen_json", "raw_map", "repaired_map", "params"))


def test_reads_do_not_wait_for_a_writer(tmp_path):
    store, experiment_id = _filled_store(tmp_path)
    reader = Store(store.engine.url.render_as_string(hide_password=False))
    seen = []
    with store.writing() as session:  # holds SQLite's write lock until the block ends
        session.get(EvaluationRow, 1).failure_reason = "being written"
        thread = threading.Thread(target=lambda: seen.append(len(reader.archive(experiment_id))))
        thread.start()
        thread.join(timeout=20)  # a read that took the write lock would block here for the 30 s busy timeout
        assert seen == [3], "the read waited for the writer's lock"


def test_yesterdays_database_is_upgraded_and_its_data_kept(tmp_path):
    path = tmp_path / "old.db"
    engine = create_engine(f"sqlite:///{path}")

    config = Config()
    config.set_main_option("script_location", str(_MIGRATIONS))
    with engine.begin() as connection:
        config.attributes["connection"] = connection
        command.upgrade(config, "0001")
        connection.exec_driver_sql("DROP TABLE alembic_version")  # as create_all left it: no version table
    with sqlite3.connect(path) as db:
        db.execute(
            "INSERT INTO experiments (id, name, config_json, status, error, cancel_requested, created_at, heartbeat_at,"
            " evaluations_total, evaluations_done, iterations_done, session_start_evaluations, qd_score, coverage,"
            " best_metric) VALUES (1, 'old', '{\"name\": \"old\"}', 'done', '', 0, '2026-12-01 10:00:00', NULL,"
            " 8, 8, 2, 0, 1.5, 0.25, NULL)"
        )
    store = Store(f"sqlite:///{path}")
    row = store.experiment(1)
    assert row.status is JobStatus.DONE and row.config == {"name": "old"} and row.coverage == 0.25
    assert row.archive_version == 0  # added by 0005 to rows stored before it
    assert row.coordinator_environments == [] and store.environments_of(1) == []  # 0006: none recorded then
    assert row.clipping is None  # 0008: not counted then
    assert row.repair_quality is None  # 0009: not counted then
    with sqlite3.connect(path) as db:
        head = ScriptDirectory.from_config(config).get_current_head()
        assert db.execute("select version_num from alembic_version").fetchall() == [(head,)]
        columns = {line[1] for line in db.execute("pragma table_info(experiments)")}
    assert "heartbeat_at" not in columns and "best_metric" not in columns
    upgrade_schema(store.engine)  # idempotent at head


def test_a_database_with_results_is_upgraded_with_every_row_and_key(tmp_path):
    store, experiment_id = _filled_store(tmp_path)
    url = store.engine.url.render_as_string(hide_password=False)
    store.engine.dispose()
    config = Config()
    config.set_main_option("script_location", str(_MIGRATIONS))
    with create_engine(url).begin() as connection:  # back to 0005, as a data folder of 2026-12-23 is
        config.attributes["connection"] = connection
        command.downgrade(config, "0005")
    # Rebuilding evaluations, which runs and archive cells point at, failed with foreign keys on.
    upgraded = Store(url)
    assert [row.batch_index for row in upgraded.evaluations(experiment_id)] == [0, 1, 2]
    assert len(upgraded.archive(experiment_id)) == 3 and upgraded.no_solution_runs(experiment_id)
    assert all(len(upgraded.runs(row.id)) for row in upgraded.evaluations(experiment_id))
    with upgraded.engine.connect() as connection:
        assert connection.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
        assert connection.exec_driver_sql("PRAGMA foreign_key_check").fetchall() == []
    # 0007: the rebuilt tables never give a deleted row's id again.
    upgraded.update_experiment(experiment_id, status=JobStatus.DONE)
    upgraded.delete_experiment(experiment_id)
    assert upgraded.add_experiment("next", {"name": "next"}, 1) == experiment_id + 1


def test_the_database_url_comes_from_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("QDMAPPER_DATABASE_URL", f"sqlite:///{tmp_path / 'elsewhere.db'}")
    settings = Settings.from_env(data_dir=tmp_path / "data")
    assert settings.database_url.endswith("elsewhere.db")
    Store(settings.database_url)
    assert (tmp_path / "elsewhere.db").is_file()


def test_a_worker_run_is_stored_whole_with_its_enum_status_and_startup(tmp_path):
    from workers import RunResult, RunStatus

    store, experiment_id = _filled_store(tmp_path, cells=1)
    batch_run = RunResult("ltf", 2, "makespan_limit", "", 0.4, 0.5, 3, 2, None, None, None, None, {"steps": 512},
                          startup_cpu_seconds=1.75)  # fmt: skip
    lost = RunResult.failed("ltf", 3, 3, "lost task: worker died", system=True)
    evaluation_id = store.add_evaluation(_evaluation(experiment_id, 5), [RunRow.from_result(batch_run), RunRow.from_result(lost)])
    stored, failed = store.runs(evaluation_id)
    assert stored.status is RunStatus.MAKESPAN_LIMIT and stored.startup_cpu_seconds == 1.75 and stored.counters == {"steps": 512}
    assert failed.status is RunStatus.FAILED and failed.system_failure and failed.reason == "lost task: worker died"


def test_deleting_a_job_drops_the_environment_records_no_one_else_names(tmp_path):
    from workers import Environment

    store = _store(tmp_path)
    coordinator, shared, alone, checked = (Environment.of({"role": role}) for role in ("coordinator", "shared", "alone", "checked"))
    first = store.add_experiment("first", {"name": "first"}, 2)
    store.add_coordinator_environment(first, coordinator)
    store.add_evaluation(_evaluation(first, 0), [], shared)
    store.add_evaluation(_evaluation(first, 1), [], alone)
    second = store.add_experiment("second", {"name": "second"}, 1)
    store.add_coordinator_environment(second, coordinator)
    store.add_evaluation(_evaluation(second, 0), [], None)  # stored before environments were recorded
    job = store.add_validation({"maps": []}, runs_total=1)
    named = [{"fingerprint": env.fingerprint, "instances": 1, "nodes": ["n"]} for env in (shared, checked)]
    store.update_validation(job, status=JobStatus.DONE, records=[shared, checked], environments=named)
    every = {env.fingerprint for env in (coordinator, shared, alone, checked)}
    assert set(store.environment_records(every)) == every
    for experiment_id in (first, second):
        store.update_experiment(experiment_id, status=JobStatus.DONE)
    store.delete_experiment(first)
    assert set(store.environment_records(every)) == every - {alone.fingerprint}  # the others are still named
    store.delete_experiment(second)
    assert set(store.environment_records(every)) == {shared.fingerprint, checked.fingerprint}
    store.delete_validation(job)
    assert store.environment_records(every) == {}


def test_no_solution_runs_of_one_elite(tmp_path):
    store, experiment_id = _filled_store(tmp_path)
    by_cell = {cell.cell_index: evaluation.id for cell, evaluation in store.archive(experiment_id)}
    assert store.no_solution_runs(experiment_id, by_cell[11]) == {by_cell[11]: {"pbs": 2}}
    assert store.no_solution_runs(experiment_id, by_cell[10]) == {}


def test_a_deleted_experiment_takes_its_rows_and_its_id_is_not_given_again(tmp_path):
    from services import JobInUse

    store, experiment_id = _filled_store(tmp_path)
    kept = store.add_experiment("kept", {"name": "kept"}, 1)
    store.add_evaluation(_evaluation(kept, 0), [])
    with pytest.raises(JobInUse, match="is queued: cancel it first"):
        store.delete_experiment(experiment_id)
    store.update_experiment(experiment_id, status=JobStatus.DONE)
    job = store.add_validation({"maps": [{"experiment_id": experiment_id, "cell": 10}]}, runs_total=1)
    with pytest.raises(JobInUse, match=f"validation {job} \\(queued\\) runs maps of experiment {experiment_id}"):
        store.delete_experiment(experiment_id)
    assert len(store.archive(experiment_id)) == 3  # refused: nothing went
    store.update_validation(job, status=JobStatus.DONE)

    store.update_experiment(kept, status=JobStatus.FAILED)
    deleted = store.delete_experiment(kept)  # the newest: its id is the one SQLite would reuse
    assert (deleted.evaluations, deleted.runs) == (1, 0) and store.experiment(kept) is None
    deleted = store.delete_experiment(experiment_id)
    assert (deleted.name, deleted.evaluations, deleted.runs) == ("x", 3, 5)
    assert store.archive(experiment_id) == [] and store.evaluations(experiment_id) == [] and store.delete_experiment(experiment_id) is None
    with sqlite3.connect(store.engine.url.database) as db:
        assert db.execute("select count(*) from runs").fetchone()[0] == 0
    assert store.add_experiment("next", {"name": "next"}, 1) == kept + 1


def test_cancelling_marks_a_queued_experiment_cancelled_and_asks_a_running_one_to_stop(tmp_path):
    store = _store(tmp_path)
    queued, running, done = (store.add_experiment(name, {"name": name}, 1) for name in ("q", "r", "d"))
    store.claim_next_queued(running)
    store.update_experiment(done, status=JobStatus.DONE)
    for experiment_id in (queued, running, done, 99):
        store.cancel_experiment(experiment_id)
    rows = [store.experiment(experiment_id) for experiment_id in (queued, running, done)]
    assert [(row.status, row.cancel_requested) for row in rows] == [
        (JobStatus.CANCELLED, True), (JobStatus.RUNNING, True), (JobStatus.DONE, False)]  # fmt: skip
    assert store.claim_next_queued() is None  # the cancelled one is never claimed
