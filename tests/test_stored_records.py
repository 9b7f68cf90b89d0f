"""Stored records read back after the rules changed, and validation of archive cells the agents do not fit."""

import time

import pytest
from fastapi.testclient import TestClient

from api import create_app
from conftest import SOLVER_DIR, row_counts
from mapf import parse_map
from services import Coordinator, ExperimentConfig, JobStatus, Settings, ValidationRequest
from tiny_config import tiny_config


@pytest.fixture()
def old_experiment(tmp_path):
    """An app over a database holding an experiment stored before today's limits (10^9 evaluations)."""
    settings = Settings(data_dir=tmp_path, solver_dir=SOLVER_DIR, num_cpus=1)
    stored = ExperimentConfig.model_validate(tiny_config(name="old")).model_dump(mode="json")
    stored["search"]["evaluations"] = 10**9
    with TestClient(create_app(settings, run_queue=False)) as client:
        experiment_id = client.app.state.coordinator.store.add_experiment("old", stored, 10**9)
        yield client, experiment_id, stored


def test_a_stored_config_beyond_todays_limits_is_409_with_the_config_as_stored(old_experiment):
    client, experiment_id, stored = old_experiment
    before = row_counts(client.app)
    response = client.get(f"/experiments/{experiment_id}/config")
    assert response.status_code == 409, response.text
    body = response.json()
    assert body["stored"] == stored
    assert any(problem.startswith("search.evaluations:") for problem in body["problems"]), body
    assert f"experiment {experiment_id}" in body["detail"]
    assert client.get(f"/experiments/{experiment_id}/heatmap.png").status_code == 409  # drawn under the config
    for path in ("", "/archive"):  # what needs no config is served
        assert client.get(f"/experiments/{experiment_id}{path}").status_code == 200, path
    assert row_counts(client.app) == before


def test_running_a_stored_config_beyond_todays_limits_fails_with_the_field(old_experiment):
    client, experiment_id, stored = old_experiment
    coordinator: Coordinator = client.app.state.coordinator
    status = coordinator.queue.runner.run(experiment_id, should_stop=lambda: False)
    assert status is JobStatus.FAILED
    row = coordinator.experiment(experiment_id)
    assert row.status is JobStatus.FAILED
    assert "search.evaluations" in row.error and "StoredRecordError" in row.error, row.error
    assert row.config == stored  # the record is kept as it was


def test_a_stored_validation_request_that_no_longer_validates_fails_the_job(tmp_path):
    settings = Settings(data_dir=tmp_path, solver_dir=SOLVER_DIR, num_cpus=1)
    coordinator = Coordinator(settings)
    job_id = coordinator.store.add_validation({"maps": [], "algorithms": [{"name": "pibt", "time_limit": 1}]}, 0)
    coordinator.validations.start()
    deadline = time.monotonic() + 30
    while (row := coordinator.validation(job_id)).status is not JobStatus.FAILED and time.monotonic() < deadline:
        time.sleep(0.05)
    assert row.status is JobStatus.FAILED, row.status
    assert "maps" in row.error and "does not validate" in row.error, row.error


def test_validating_an_archive_cell_with_more_agents_than_free_cells_is_422(finished_tiny_experiment):
    settings, experiment_id = finished_tiny_experiment
    with TestClient(create_app(settings, run_queue=False)) as client:
        cell = client.get(f"/experiments/{experiment_id}/archive").json()[0]
        text = client.get(f"/experiments/{experiment_id}/archive/{cell['index']}/map").text
        free_cells = int((~parse_map(text)).sum())
        before = row_counts(client.app)
        body = {"maps": [{"experiment_id": experiment_id, "cell": cell["index"]}], "agents": free_cells + 1,
                "instances": 1, "algorithms": [{"name": "pibt", "time_limit": 1}]}  # fmt: skip
        response = client.post("/validations", json=body)
        assert response.status_code == 422, response.text
        (error,) = response.json()["detail"]
        assert error["loc"] == ["body", "agents"] and f"{free_cells} free cells of maps[0]" in error["msg"], error
        assert row_counts(client.app) == before
        # As many agents as free cells fit (checked without starting the job).
        client.app.state.coordinator.check_validation(ValidationRequest.model_validate({**body, "agents": free_cells}))


def test_at_most_two_validations_run_at_once_and_the_rest_wait_queued(tmp_path):
    import threading

    from services._validation import MAX_RUNNING_VALIDATIONS, ValidationJobs

    class BlockingValidator:
        """Runs nothing: holds each job until released, counting how many run at once."""

        def __init__(self) -> None:
            self.release, self.lock, self.running, self.most, self.runs = threading.Event(), threading.Lock(), 0, 0, 0

        def run(self, maps, request, progress, should_stop):
            with self.lock:
                self.running += 1
                self.runs += 1
                self.most = max(self.most, self.running)
            self.release.wait(30)
            with self.lock:
                self.running -= 1

    settings = Settings(data_dir=tmp_path, solver_dir=SOLVER_DIR, num_cpus=1)
    store = Coordinator(settings).store
    validator = BlockingValidator()
    jobs = ValidationJobs(store, validator, lambda source, index, request: None)
    jobs.start()
    request = ValidationRequest.model_validate({"maps": [{"map": "type octile\nheight 4\nwidth 4\nmap\n" + "....\n" * 4}],
                                                "algorithms": [{"name": "pibt"}], "agents": 2})  # fmt: skip
    ids = [jobs.submit(request) for _ in range(4)]
    deadline = time.monotonic() + 10
    while validator.running < MAX_RUNNING_VALIDATIONS and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)  # a job past the limit would have started by now
    statuses = [store.validation(job_id).status for job_id in ids]
    assert validator.running == MAX_RUNNING_VALIDATIONS == 2
    assert statuses.count(JobStatus.RUNNING) == 2 and statuses.count(JobStatus.QUEUED) == 2
    validator.release.set()  # the waiting ones run next
    deadline = time.monotonic() + 10
    while (validator.runs < 4 or validator.running) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert validator.runs == 4 and validator.most == 2
