"""Property-based fuzz of the HTTP API from its OpenAPI schema (schemathesis): no 500, nothing stored for a non-2xx."""

import pytest
import schemathesis
from hypothesis import HealthCheck, settings

from api import create_app
from conftest import SOLVER_DIR, row_counts
from services import ExperimentConfig, Settings
from tiny_config import tiny_config

EXAMPLES_PER_OPERATION = 30  # x about 25 operations: under a minute on 2 cores


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    # No queue (nothing runs, so the row counts move only by requests), one stored
    # experiment so that generated ids sometimes hit a real one.
    settings = Settings(data_dir=tmp_path_factory.mktemp("fuzz"), solver_dir=SOLVER_DIR, num_cpus=1)
    application = create_app(settings, run_queue=False)
    application.state.coordinator.submit(ExperimentConfig.model_validate(tiny_config()))
    return application


@pytest.fixture(scope="module")
def api_schema(app):
    loaded = schemathesis.openapi.from_asgi("/openapi.json", app)
    loaded.config.generation.update(
        modes=[schemathesis.GenerationMode.POSITIVE, schemathesis.GenerationMode.NEGATIVE],
        max_examples=EXAMPLES_PER_OPERATION,
        deterministic=True,
    )
    return loaded


schema = schemathesis.pytest.from_fixture("api_schema")


@schema.parametrize()
@settings(max_examples=EXAMPLES_PER_OPERATION, deadline=None, derandomize=True, database=None,
          suppress_health_check=list(HealthCheck))  # fmt: skip
def test_no_input_gives_a_500_or_stores_anything_when_refused(case, app):
    before = row_counts(app)
    response = case.call()
    assert response.status_code < 500, f"{case.method} {case.formatted_path}: {response.status_code} {response.text[:500]}"
    if not 200 <= response.status_code < 300:
        assert row_counts(app) == before, f"{case.method} {case.formatted_path} answered {response.status_code} but stored rows"
    if response.status_code == 422:
        for error in response.json()["detail"]:
            assert set(error) == {"loc", "msg", "type"}, error
