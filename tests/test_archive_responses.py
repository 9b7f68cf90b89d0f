"""Archive reads served from a body kept per version: ETag, 304, a fresh listing after every rewrite, a fresh cell with a new elite."""

import sqlite3

import pytest
from fastapi.testclient import TestClient

from api import create_app
from conftest import SOLVER_DIR
from services import Settings
from services._storage import ArchiveCellRow


@pytest.fixture()
def copied(finished_tiny_experiment, tmp_path):
    """An app over a copy of the finished tiny experiment's database (the tests rewrite its archive)."""
    settings, experiment_id = finished_tiny_experiment
    with sqlite3.connect(settings.data_dir / "qdmapper.db") as source, sqlite3.connect(tmp_path / "qdmapper.db") as target:
        source.backup(target)  # with what the write-ahead log holds
    copy = Settings(data_dir=tmp_path, solver_dir=SOLVER_DIR, num_cpus=1)
    with TestClient(create_app(copy, run_queue=False)) as client:
        yield client, experiment_id


def test_the_archive_listing_has_an_etag_and_304_for_a_client_that_has_it(copied):
    client, experiment_id = copied
    first = client.get(f"/experiments/{experiment_id}/archive")
    assert first.status_code == 200 and first.headers["content-type"] == "application/json"
    etag = first.headers["etag"]
    again = client.get(f"/experiments/{experiment_id}/archive", headers={"If-None-Match": etag})
    assert again.status_code == 304 and again.content == b""
    assert client.get(f"/experiments/{experiment_id}/archive").json() == first.json()
    # The summary rows serve the same figures the full rows hold.
    coordinator = client.app.state.coordinator
    full = {cell.cell_index: evaluation for cell, evaluation in coordinator.archive(experiment_id)}
    for cell in first.json():
        evaluation = full[cell["index"]]
        assert (cell["evaluation_id"], cell["per_algorithm"], cell["node"]) == (evaluation.id, evaluation.per_algorithm, evaluation.node)


def test_a_rewritten_archive_is_served_anew(copied):
    client, experiment_id = copied
    coordinator = client.app.state.coordinator
    before = client.get(f"/experiments/{experiment_id}/archive")
    cells = before.json()
    assert len(cells) >= 2
    dropped = cells[0]["index"]
    elite = client.get(f"/experiments/{experiment_id}/archive/{dropped}")
    assert elite.status_code == 200 and elite.json()["index"] == dropped
    kept = [ArchiveCellRow(experiment_id=experiment_id, cell_index=c.cell_index, grid_index=c.grid_index, measures=c.measures,
                           objective=c.objective, evaluation_id=c.evaluation_id)
            for c, _ in coordinator.archive(experiment_id, maps=False) if c.cell_index != dropped]  # fmt: skip
    coordinator.store.replace_archive(experiment_id, kept)

    after = client.get(f"/experiments/{experiment_id}/archive", headers={"If-None-Match": before.headers["etag"]})
    assert after.status_code == 200 and after.headers["etag"] != before.headers["etag"]
    assert [c["index"] for c in after.json()] == [c["index"] for c in cells[1:]]
    assert client.get(f"/experiments/{experiment_id}/archive/{dropped}").status_code == 404
    assert client.get(f"/experiments/{experiment_id}/archive/{cells[1]['index']}").json()["index"] == cells[1]["index"]


def test_a_cell_keeps_its_etag_while_its_elite_stays_and_changes_it_with_the_elite(copied):
    client, experiment_id = copied
    coordinator = client.app.state.coordinator
    rows = coordinator.archive(experiment_id, maps=False)
    assert len(rows) >= 2
    (first, _), (second, _) = rows[0], rows[1]
    url = f"/experiments/{experiment_id}/archive/{first.cell_index}"
    kept_url = f"/experiments/{experiment_id}/archive/{second.cell_index}"
    before, kept_before = client.get(url), client.get(kept_url)
    # A rewrite that gives the first cell another elite (the second's evaluation) and keeps the second's.
    elite = {c.cell_index: c.evaluation_id for c, _ in rows} | {first.cell_index: second.evaluation_id}
    cells = [ArchiveCellRow(experiment_id=experiment_id, cell_index=c.cell_index, grid_index=c.grid_index, measures=c.measures,
                            objective=c.objective, evaluation_id=elite[c.cell_index])
             for c, _ in rows]  # fmt: skip
    coordinator.store.replace_archive(experiment_id, cells)

    assert client.get(kept_url, headers={"If-None-Match": kept_before.headers["etag"]}).status_code == 304
    after = client.get(url, headers={"If-None-Match": before.headers["etag"]})
    assert after.status_code == 200 and after.headers["etag"] != before.headers["etag"]
    assert after.json()["evaluation_id"] == second.evaluation_id != before.json()["evaluation_id"]
    cells = coordinator.config(coordinator.experiment(experiment_id)).cell_count
    beyond = client.get(f"/experiments/{experiment_id}/archive/{cells}")
    assert beyond.status_code == 404
    assert beyond.json()["detail"] == f"experiment {experiment_id} has no cell {cells}: its archive's cells are 0 to {cells - 1}"
    unfilled = min(set(range(cells)) - {c.cell_index for c, _ in rows})
    empty = client.get(f"/experiments/{experiment_id}/archive/{unfilled}")
    assert empty.status_code == 404 and empty.json()["detail"] == f"cell {unfilled} of experiment {experiment_id} is empty"
    assert client.get("/experiments/99999999/archive/0").status_code == 404


def test_one_body_is_kept_per_key_and_the_oldest_key_goes_first():
    import asyncio

    from starlette.requests import Request

    from api._archive_responses import ArchiveResponses

    responses = ArchiveResponses(max_entries=2)
    request = Request({"type": "http", "headers": []})
    built = []

    def build(text):
        return lambda: built.append(text) or text.encode()

    async def serve(key, version, text):
        return (await responses.respond(request, key, version, build(text))).body

    async def scenario():
        assert await serve(("archive", 1), 1, "a1") == b"a1"
        assert await serve(("archive", 1), 1, "unused") == b"a1"  # a hit: not built again
        assert await serve(("archive", 1), 2, "a2") == b"a2"  # a new version replaces the old
        assert await serve(("cell", 1, 5), 2, "c5") == b"c5"
        assert await serve(("cell", 1, 6), 2, "c6") == b"c6"  # the third key: the least recent goes
        assert await serve(("archive", 1), 2, "a2 again") == b"a2 again"

    asyncio.run(scenario())
    assert built == ["a1", "a2", "c5", "c6", "a2 again"]


def test_requests_that_miss_one_version_together_share_one_build():
    import asyncio
    import threading

    from starlette.requests import Request

    from api._archive_responses import ArchiveResponses

    responses = ArchiveResponses()
    request = Request({"type": "http", "headers": []})
    builds, release = [], threading.Event()

    def slow_build():
        builds.append(1)
        release.wait(10)
        return b"body"

    async def scenario():
        waiting = [asyncio.create_task(responses.respond(request, ("archive", 1), 3, slow_build)) for _ in range(20)]
        await asyncio.sleep(0.2)
        release.set()
        return [(await task).body for task in waiting]

    assert asyncio.run(scenario()) == [b"body"] * 20
    assert len(builds) == 1


def test_a_serving_coordinator_keeps_its_start_up_objects_out_of_full_collections(tmp_path):
    import gc

    gc.unfreeze()  # whatever an earlier test froze: this one sees its own start-up
    assert gc.get_freeze_count() == 0
    with TestClient(create_app(Settings(data_dir=tmp_path, solver_dir=SOLVER_DIR, num_cpus=1))) as client:
        assert client.get("/health").status_code == 200
        # The imports' objects (torch, SQLAlchemy, FastAPI: hundreds of thousands) are frozen.
        assert gc.get_freeze_count() > 100_000


def test_a_key_whose_last_build_was_cheap_is_rebuilt_on_the_event_loop_and_a_costly_one_in_a_thread():
    import asyncio
    import threading
    import time

    from starlette.requests import Request

    from api._archive_responses import ArchiveResponses

    responses = ArchiveResponses()
    request = Request({"type": "http", "headers": []})
    threads: dict[str, list[str]] = {"cheap": [], "costly": []}

    def build(name: str, cpu_seconds: float):
        def run() -> bytes:
            threads[name].append(threading.current_thread().name)
            end = time.thread_time() + cpu_seconds
            while time.thread_time() < end:  # CPU, not sleep: the cost is CPU time
                pass
            return name.encode()

        return run

    async def scenario() -> str:
        for version in (1, 2, 3):
            await responses.respond(request, ("cheap",), version, build("cheap", 0.0))
            await responses.respond(request, ("costly",), version, build("costly", 2 * ArchiveResponses.INLINE_BUILD_SECONDS))
        return threading.current_thread().name

    loop_thread = asyncio.run(scenario())
    assert threads["cheap"][0] != loop_thread  # the first build of a key: its cost is unknown
    assert threads["cheap"][1:] == [loop_thread, loop_thread]
    assert loop_thread not in threads["costly"]
