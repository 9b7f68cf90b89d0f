"""Server-side limits over the real HTTP app: 422 naming the field, 404 for unstorable ids, 413 for big bodies."""

import json
import sqlite3

import numpy as np
import pytest
import yaml
from fastapi.testclient import TestClient

from api import create_app
from api.app import MAX_BODY_BYTES
from conftest import REPO, SOLVER_DIR, row_counts
from mapf import format_map
from services import ExperimentConfig, Settings
from tiny_config import tiny_config

PIBT = [{"name": "pibt", "time_limit": 5}]


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    # No queue: nothing runs, so every row a test finds was stored by the request itself.
    settings = Settings(data_dir=tmp_path_factory.mktemp("limits"), solver_dir=SOLVER_DIR, num_cpus=1)
    with TestClient(create_app(settings, run_queue=False)) as test_client:
        yield test_client


def post_raw(client, path: str, text: str):
    """POST a JSON text as it is (NaN, Infinity and 1e400 are not expressible through json=)."""
    return client.post(path, content=text.encode(), headers={"content-type": "application/json"})


def assert_refused(response, location: tuple) -> None:
    """A 422 that names ``location`` and echoes no input."""
    assert response.status_code == 422, response.text
    errors = response.json()["detail"]
    assert location in [tuple(error["loc"]) for error in errors], errors
    for error in errors:
        assert set(error) == {"loc", "msg", "type"} and error["msg"], error
    assert len(response.content) < 4000


def with_section(section: str, **changes) -> dict:
    """The tiny config with some fields of one section changed."""
    config = tiny_config()
    config[section] = {**config[section], **changes}
    return config


def archive_sources(count: int) -> list[dict]:
    return [{"experiment_id": 1, "cell": index} for index in range(count)]


def big_measures(bins: int) -> list[dict]:
    return [{"name": "obstacles", "low": 76.8, "high": 179.2, "bins": bins}, {"name": "tile_kl", "low": 0.0, "high": 6.0, "bins": bins}]


def text_map(height: int, width: int) -> str:
    return format_map(np.zeros((height, width), dtype=bool))


EXPERIMENT_LIMITS = [
    # what is too big (and what it protects)
    (with_section("map", height=3000, width=3000), ("body", "map", "height")),  # all-pairs measures, repair
    (with_section("search", evaluations=10**9), ("body", "search", "evaluations")),  # stored evaluations
    (with_section("search", evaluations=2**62), ("body", "search", "evaluations")),
    (with_section("search", emitters=100, batch_size=200), ("body", "search", "emitters")),
    (with_section("search", emitters=20, batch_size=100), ("body", "search", "batch_size")),  # maps per iteration
    (tiny_config(measures=big_measures(300)), ("body", "measures")),  # 90,000 archive cells
    ({**tiny_config(measures=big_measures(250)), "generator": {"hidden_channels": 64}}, ("body", "measures")),  # archive bytes
    ({**with_section("search", es="cma_es", emitters=20), "generator": {"hidden_channels": 64}}, ("body", "search", "es")),
    (with_section("generator", hidden_channels=256), ("body", "generator", "hidden_channels")),
    (with_section("instances", count=1000), ("body", "instances", "count")),
    (with_section("instances", count=100, agents=300), ("body", "instances", "count")),  # start/goal pairs per map
    (with_section("instances", agents=100_000), ("body", "instances", "agents")),
    (with_section("instances", count=2, agents=200), ("body", "instances", "agents")),  # more agents than free cells
    (tiny_config(algorithms=[{"name": "pibt", "time_limit": 1e6}]), ("body", "algorithms", 0, "time_limit")),
    (tiny_config(algorithms=[{"name": "pibt", "makespan_limit": 10**18}]), ("body", "algorithms", 0, "makespan_limit")),
    ({**with_section("instances", count=10), "algorithms": [{"name": "pibt", "time_limit": 600}]}, ("body", "algorithms")),
    (tiny_config(algorithms=[{"name": "pibt"}] * 9), ("body", "algorithms")),
    (tiny_config(name="x" * 300), ("body", "name")),
    (tiny_config(seed=2**64), ("body", "seed")),
    # whole-model checks name their field
    (with_section("map", obstacle_bounds=[150, 100]), ("body", "map", "obstacle_bounds")),
    (with_section("map", obstacle_bounds=[77, 300]), ("body", "map", "obstacle_bounds")),
    (tiny_config(measures=[{"name": "obstacles", "low": 5, "high": 5, "bins": 3}]), ("body", "measures", 0, "high")),
    (tiny_config(measures=[{"name": "obstacles", "low": 0, "high": 5, "bins": 3, "reference": "maze"}]),
     ("body", "measures", 0, "reference")),
    (with_section("search", algorithm="cma-me", learning_rate=0.5), ("body", "search", "learning_rate")),
    # no coercion of seeds, counts or numbers
    (tiny_config(seed="1"), ("body", "seed")),
    (tiny_config(seed=True), ("body", "seed")),
    (with_section("search", evaluations=20.0), ("body", "search", "evaluations")),
    (with_section("instances", count="2"), ("body", "instances", "count")),
    (with_section("search", sigma0="0.2"), ("body", "search", "sigma0")),
    (with_section("map", obstacle_bounds=[77, True]), ("body", "map", "obstacle_bounds", 1)),
]


@pytest.mark.parametrize(
    ("section", "field", "literal"),
    [
        ("search", "sigma0", "NaN"),
        ("search", "sigma0", "Infinity"),
        ("search", "learning_rate", "NaN"),
        ("search", "threshold_min", "NaN"),
        ("search", "threshold_min", "-Infinity"),
        ("repair", "time_limit", "Infinity"),
        ("map", "width", "1e400"),
        ("search", "evaluations", "NaN"),
    ],
)
def test_non_finite_numbers_are_422_without_the_input(client, section, field, literal):
    config = with_section(section, **{field: "@@"})
    text = json.dumps(config).replace('"@@"', literal)
    before = row_counts(client.app)
    response = post_raw(client, "/experiments", text)
    assert_refused(response, ("body", section, field))
    assert literal.lstrip("-") not in response.text and "inf" not in response.text.lower()
    assert row_counts(client.app) == before


def test_non_finite_measure_ranges_and_algorithm_limits_are_422(client):
    config = tiny_config(measures=[{"name": "obstacles", "low": "@low", "high": "@high", "bins": 3}])
    text = json.dumps(config).replace('"@low"', "-Infinity").replace('"@high"', "Infinity")
    response = post_raw(client, "/experiments", text)
    assert_refused(response, ("body", "measures", 0, "low"))
    assert_refused(response, ("body", "measures", 0, "high"))
    text = json.dumps(tiny_config(algorithms=[{"name": "pibt", "time_limit": "@"}])).replace('"@"', "NaN")
    assert_refused(post_raw(client, "/experiments", text), ("body", "algorithms", 0, "time_limit"))


VALIDATION_LIMITS = [
    ({"maps": archive_sources(1), "algorithms": PIBT * 2, "agents": 5}, ("body", "algorithms")),
    ({"maps": [{"map": text_map(4, 4)}], "algorithms": PIBT, "agents": 17}, ("body", "agents")),  # 16 free cells
    ({"maps": archive_sources(50), "algorithms": PIBT, "instances": 1000, "agents": 5}, ("body", "instances")),  # runs
    ({"maps": archive_sources(10), "algorithms": PIBT, "instances": 1000, "agents": 1000}, ("body", "instances")),  # pairs
    ({"maps": archive_sources(1), "algorithms": PIBT, "instances": 10_000, "agents": 5}, ("body", "instances")),
    ({"maps": archive_sources(1001), "algorithms": PIBT, "agents": 5}, ("body", "maps")),
    ({"maps": [{"map": text_map(130, 130)}], "algorithms": PIBT, "agents": 5}, ("body", "maps", 0, "map")),  # side
    ({"maps": [{"map": text_map(200, 200)}], "algorithms": PIBT, "agents": 5}, ("body", "maps", 0, "map")),  # text
    ({"maps": [{"map": "type octile\nheight 1\nwidth 1\nmap\n.\n"}], "algorithms": PIBT, "agents": 1}, ("body", "maps", 0, "map")),
    ({"maps": [{"experiment_id": 2**63, "cell": 0}], "algorithms": PIBT, "agents": 5}, ("body", "maps", 0, "experiment_id")),
    ({"maps": [{"experiment_id": 1, "cell": -1}], "algorithms": PIBT, "agents": 5}, ("body", "maps", 0, "cell")),
    ({"maps": [{"experiment_id": "1", "cell": 0}], "algorithms": PIBT, "agents": 5}, ("body", "maps", 0, "experiment_id")),
    ({"maps": archive_sources(1), "algorithms": PIBT, "agents": 5.0}, ("body", "agents")),
    ({"maps": archive_sources(1), "algorithms": PIBT, "agents": 5, "seed": True}, ("body", "seed")),
]


@pytest.mark.parametrize(
    ("path", "body", "location"),
    [("/experiments", config, location) for config, location in EXPERIMENT_LIMITS]
    + [("/validations", body, location) for body, location in VALIDATION_LIMITS],
)
def test_limits_are_422_naming_the_field_and_store_nothing(client, path, body, location):
    before = row_counts(client.app)
    assert_refused(client.post(path, json=body), location)
    assert row_counts(client.app) == before


@pytest.mark.parametrize(
    "path",
    [
        f"/experiments/{2**63}",
        f"/experiments/{2**64}/config",
        f"/experiments/{2**63}/archive",
        f"/experiments/1/archive/{2**63}",
        f"/experiments/1/archive/0/scen/{2**70}",
        f"/experiments/{2**63}/heatmap.png",
        f"/experiments/{2**63}/figures/cells.json",
        f"/validations/{2**63}",
        f"/validations/{2**63}/report.csv",
        "/experiments/0",
        "/experiments/-1",
        "/experiments/abc",
        "/validations/1e3",
    ],
)
def test_ids_that_cannot_be_stored_are_404(client, path):
    response = client.get(path)
    assert response.status_code == 404, response.text
    assert response.json()["detail"]


@pytest.mark.parametrize(
    ("path", "location"),
    [
        (f"/experiments/1/figures/growth.png?cell={2**63}", ("query", "cell")),
        ("/experiments/1/figures/growth.png?cell=-1", ("query", "cell")),
        (f"/experiments/1/archive/0/png?instance={2**63}", ("query", "instance")),
    ],
)
def test_query_numbers_beyond_sqlite_are_422(client, path, location):
    assert_refused(client.get(path), location)


@pytest.mark.parametrize(
    ("path", "location", "reason"),
    [
        ("/experiments/1/figures/growth.png?cels=3", ("query", "cels"), "unknown query parameter (this endpoint takes: cell)"),
        ("/experiments/1/figures/growth.png?cell=1&cell=2", ("query", "cell"), "given more than once"),
        ("/experiments?status=done", ("query", "status"), "unknown query parameter (this endpoint takes: none)"),
        ("/experiments/1/archive/0/png?instance=0&agents=5", ("query", "agents"), "this endpoint takes: instance"),
    ],
)
def test_unknown_and_repeated_query_parameters_are_422(client, path, location, reason):
    response = client.get(path)
    assert_refused(response, location)
    assert reason in response.json()["detail"][0]["msg"]


def test_a_list_query_parameter_may_repeat(client):
    # maps.png takes several cells: repeating its name is how a list is given (404: no such experiment).
    assert client.get("/experiments/1/figures/maps.png?cells=1&cells=2").status_code == 404


def test_cancel_of_an_unstorable_id_is_404(client):
    assert client.post(f"/experiments/{2**63}/cancel").status_code == 404


def test_a_50_mb_body_is_413_and_not_echoed(client):
    before = row_counts(client.app)
    body = json.dumps(tiny_config(name="x" * (50 * 2**20)))
    response = post_raw(client, "/experiments", body)
    assert response.status_code == 413, response.text[:200]
    assert len(response.content) < 200 and str(MAX_BODY_BYTES) in response.json()["detail"]
    assert row_counts(client.app) == before


def test_a_streamed_body_without_length_is_cut_at_the_limit(client):
    chunk = b" " * 2**20

    def chunks():
        yield b'{"name": "streamed", '
        for _ in range(MAX_BODY_BYTES // len(chunk) + 2):
            yield chunk
        yield b"}"

    response = client.post("/experiments", content=chunks(), headers={"content-type": "application/json"})
    assert "content-length" not in {key.lower() for key in response.request.headers}
    assert response.status_code == 413, response.text[:200]


@pytest.mark.parametrize("path", ["/experiments", "/validations"])
def test_a_body_nested_past_the_parser_is_a_422(client, path):
    before = row_counts(client.app)
    response = post_raw(client, path, '{"name": "deep", "algorithms": ' + "[" * 100_000 + "]" * 100_000 + "}")
    assert_refused(response, ("body",))
    assert "nested too deeply" in response.json()["detail"][0]["msg"]
    assert row_counts(client.app) == before


def test_a_body_under_the_limit_is_parsed(client):
    # A 3 MB name is inside the body limit but beyond the name's: a short 422, not an echo.
    response = client.post("/experiments", json=tiny_config(name="y" * (3 * 2**20)))
    assert_refused(response, ("body", "name"))
    assert "yyyy" not in response.text


def test_every_paper_config_is_accepted_over_the_api(client):
    # The limits must leave the paper's full-size experiments expressible; only algorithms
    # that cannot run on this machine (e.g. LTF without weights) may be refused, by name.
    for path in sorted((REPO / "configs" / "paper").glob("*.yaml")):
        response = client.post("/experiments", json=yaml.safe_load(path.read_text()))
        if response.status_code != 201:
            locations = [tuple(error["loc"][:2]) for error in response.json()["detail"]]
            assert response.status_code == 422 and locations == [("body", "algorithms")], (path.name, response.text)
        else:  # cancelled, it may store nothing more: the next one needs only its own 0.5-0.9 GB of disk
            client.post(f"/experiments/{response.json()['id']}/cancel")


def test_the_tiny_config_itself_is_accepted(client):
    before = row_counts(client.app)
    response = client.post("/experiments", json=tiny_config(name="accepted"))
    assert response.status_code == 201, response.text
    assert row_counts(client.app)["experiments"] == before["experiments"] + 1
    stored = client.get(response.json()["url"] + "/config").json()
    assert stored["search"]["evaluations"] == 16 and stored["seed"] == 3


def test_a_web_page_of_another_origin_cannot_cancel_or_submit(client):
    experiment_id = client.post("/experiments", json=tiny_config()).json()["id"]
    # A form POST (no preflight) from another site, as any open web page could send it.
    foreign = {"origin": "http://evil.example", "content-type": "application/x-www-form-urlencoded"}
    assert client.post(f"/experiments/{experiment_id}/cancel", headers=foreign).status_code == 403
    as_json = {**foreign, "content-type": "application/json"}
    assert client.post("/experiments", content=json.dumps(tiny_config()), headers=as_json).status_code == 403
    assert client.get(f"/experiments/{experiment_id}").json()["status"] == "queued"  # nothing changed
    assert client.get(f"/experiments/{experiment_id}", headers=foreign).status_code == 200  # reading is not refused
    # The dashboard (same origin) and clients without an Origin (the CLI) may.
    assert client.post(f"/experiments/{experiment_id}/cancel", headers={"origin": "http://testserver"}).status_code == 200


def test_a_loopback_server_answers_only_to_its_own_names(tmp_path):
    settings = Settings(data_dir=tmp_path, solver_dir=SOLVER_DIR, num_cpus=1)
    app = create_app(settings, run_queue=False, allowed_hosts=("127.0.0.1", "localhost"))
    with TestClient(app, base_url="http://127.0.0.1:8000") as local:
        assert local.get("/algorithms").status_code == 200
        assert local.get("/algorithms", headers={"host": "localhost:8000"}).status_code == 200
        # A name made to resolve to 127.0.0.1 (DNS rebinding) reaches the socket, not the app.
        assert local.get("/algorithms", headers={"host": "rebind.evil.example:8000"}).status_code == 400


def test_past_the_unfinished_job_caps_submissions_get_429_and_nothing_is_stored(tmp_path, monkeypatch):
    import services._service as service

    monkeypatch.setattr(service, "MAX_UNFINISHED_EXPERIMENTS", 2)
    monkeypatch.setattr(service, "MAX_UNFINISHED_VALIDATIONS", 1)
    settings = Settings(data_dir=tmp_path, solver_dir=SOLVER_DIR, num_cpus=1)
    with TestClient(create_app(settings, run_queue=False)) as client:  # nothing runs: submissions stay queued
        first = [client.post("/experiments", json=tiny_config()).status_code for _ in range(2)]
        before = row_counts(client.app)
        refused = client.post("/experiments", json=tiny_config())
        assert first == [201, 201] and refused.status_code == 429 and "2 experiments are queued or running" in refused.json()["detail"]
        body = {"maps": [{"map": format_map(np.zeros((4, 4), dtype=bool))}], "algorithms": PIBT, "agents": 2}
        assert client.post("/validations", json=body).status_code == 201
        assert client.post("/validations", json=body).status_code == 429
        assert row_counts(client.app)["validations"] == before["validations"] + 1
        client.post("/experiments/1/cancel")  # a cancelled one has ended: room for another
        assert client.post("/experiments", json=tiny_config()).status_code == 201


def test_an_experiment_that_may_not_fit_the_disk_is_422_and_stores_nothing(tmp_path):
    import shutil

    config = tiny_config(evaluations=10_000)  # never run (no queue): only its estimate matters
    need = ExperimentConfig.model_validate(config).stored_bytes
    assert need > 100e6  # margins of tens of MB: what else writes to the disk meanwhile does not decide
    free = shutil.disk_usage(tmp_path).free
    # The reserve leaves half of what the experiment may store: a real disk, no mock.
    settings = Settings(data_dir=tmp_path, solver_dir=SOLVER_DIR, num_cpus=1, disk_reserve=free - need // 2)
    with TestClient(create_app(settings, run_queue=False)) as client:
        before = row_counts(client.app)
        refused = client.post("/experiments", json=config)
        assert_refused(refused, ("body", "search", "evaluations"))
        message = refused.json()["detail"][0]["msg"]
        assert "GB free beyond the" in message and "QDMAPPER_DISK_RESERVE" in message
        assert row_counts(client.app) == before
    # Room for one and a half: the first fits; the second does not beside what the first, queued, may still store.
    settings = Settings(data_dir=tmp_path, solver_dir=SOLVER_DIR, num_cpus=1, disk_reserve=free - 3 * need // 2)
    with TestClient(create_app(settings, run_queue=False)) as client:
        first = client.post("/experiments", json=config)
        assert first.status_code == 201, first.text
        second = client.post("/experiments", json=config)
        assert_refused(second, ("body", "search", "evaluations"))
        assert "the 1 queued or running experiment may still store" in second.json()["detail"][0]["msg"]
        client.post(f"/experiments/{first.json()['id']}/cancel")  # it will store nothing more
        assert client.post("/experiments", json=config).status_code == 201


def test_the_storage_estimate_is_above_what_an_experiment_stores(finished_tiny_experiment):
    settings, experiment_id = finished_tiny_experiment
    from services import Coordinator

    coordinator = Coordinator(settings)
    config = coordinator.config(coordinator.experiment(experiment_id))
    with sqlite3.connect(settings.data_dir / "qdmapper.db") as db:
        db.execute("PRAGMA wal_checkpoint(TRUNCATE)")  # the journal's few MB are the reserve's, not the experiment's
    stored = sum(path.stat().st_size for path in settings.data_dir.rglob("*") if path.is_file())  # its own folder: only it
    assert 0.5 * config.stored_bytes < stored < config.stored_bytes, (stored, config.stored_bytes)
