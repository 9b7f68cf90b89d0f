"""Bad input is refused with the field and the reason (HTTP 422, CLI exit 2), never read as a default or ignored.

Released `.json` layouts with unknown tiles, work limits without the work metric,
instances.agents beside agents_range, measure ranges no map can reach, out-of-range or
repeated figure cells, and maps too big to measure.
"""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from fastapi.testclient import TestClient
from pydantic import ValidationError

from api import create_app
from api.cli import main
from conftest import SOLVER_DIR, released_maps, row_counts
from mapf import format_map
from services import ExperimentConfig, Settings, ValidationRequest, read_map_file
from services._config import MAX_MAP_SIDE, read_stored
from services._map_measures import MapMeasurer
from tiny_config import tiny_config

OPEN_MAP = format_map(np.zeros((4, 4), dtype=bool))


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    # No queue, and every request below is refused: nothing runs, Ray is never started.
    settings = Settings(data_dir=tmp_path_factory.mktemp("input-checks"), solver_dir=SOLVER_DIR, num_cpus=1)
    with TestClient(create_app(settings, run_queue=False)) as test_client:
        yield test_client


def assert_422(response, location: tuple, reason: str) -> None:
    """A 422 whose errors include one at ``location`` whose message holds ``reason``."""
    assert response.status_code == 422, response.text
    messages = [error["msg"] for error in response.json()["detail"] if tuple(error["loc"]) == location]
    assert messages, response.json()["detail"]
    assert any(reason in message for message in messages), messages


def refused(data: dict) -> dict:
    """The one error of the config ``data``, which ExperimentConfig refuses: its loc and msg."""
    with pytest.raises(ValidationError) as caught:
        ExperimentConfig.model_validate(data)
    errors = caught.value.errors()
    assert len(errors) == 1, errors
    return {"loc": errors[0]["loc"], "msg": errors[0]["msg"]}


def agents_config(instances: dict, agents_measure: tuple[float, float] = (5, 10)) -> dict:
    """The tiny config with an 'agents' measure over ``agents_measure`` and the given instances section."""
    low, high = agents_measure
    measures = [{"name": "obstacles", "low": 76.8, "high": 179.2, "bins": 6}, {"name": "agents", "low": low, "high": high, "bins": 5}]
    return tiny_config(instances=instances, measures=measures)


# -- 1. released .json layouts: only '.' and '@' ----------------------------------------------------------


def write_released(directory: Path, layout: list[str]) -> Path:
    path = directory / "map.json"
    path.write_text(json.dumps({"layout": layout}))
    return path


def test_a_released_layout_with_unknown_tiles_is_refused_naming_row_and_col(tmp_path):
    path = write_released(tmp_path, ["....", "..T.", "xxxx", "...."])
    with pytest.raises(ValueError, match=r"row 1, col 2: unknown tile 'T'"):
        read_map_file(path)


def test_measure_exits_2_on_an_unknown_released_tile(tmp_path, capsys):
    config = tmp_path / "config.yaml"
    config.write_text(yaml.safe_dump(tiny_config()))
    path = write_released(tmp_path, ["....", "....", "...x", "...."])
    assert main(["measure", "--config", str(config), str(path)]) == 2
    assert "row 2, col 3: unknown tile 'x'" in capsys.readouterr().err


def test_released_layouts_read_dots_free_and_ats_blocked(tmp_path):
    _, obstacles = read_map_file(write_released(tmp_path, ["..@@", "@..."]))
    assert obstacles.tolist() == [[False, False, True, True], [True, False, False, False]]


def test_every_released_map_still_reads():
    maps = released_maps()
    assert len(maps) == 48
    for released in maps:
        _, obstacles = read_map_file(released.path)
        assert obstacles.shape == (32, 32) and 0 < obstacles.sum() < 32 * 32, released.path
        assert np.array_equal(obstacles, released.obstacles), released.path


# -- 2. work_limit only with the work metric ---------------------------------------------------------------


def test_a_validation_work_limit_is_422(client):
    before = row_counts(client.app)
    body = {"maps": [{"map": OPEN_MAP}], "algorithms": [{"name": "pibt", "work_limit": 7}], "agents": 2}
    assert_422(client.post("/validations", json=body), ("body", "algorithms", 0, "work_limit"), "only applies with metric work")
    assert row_counts(client.app) == before


@pytest.mark.parametrize("metric", [None, "runtime", "rsr"])
def test_an_experiment_work_limit_without_the_work_metric_is_422(client, metric):
    algorithms = [{"name": "pibt", "time_limit": 5}, {"name": "cbs", "time_limit": 5, "work_limit": 1000}]
    config = tiny_config(algorithms=algorithms, objective={"realization": "difference", "metric": metric})
    response = client.post("/experiments", json=config)
    assert_422(response, ("body", "algorithms", 1, "work_limit"), "work_limit only applies with objective.metric work")


def test_work_limits_with_the_work_metric_are_accepted():
    algorithms = [{"name": "cbs", "time_limit": 5, "work_limit": 1000}]
    config = ExperimentConfig.model_validate(tiny_config(algorithms=algorithms, objective={"metric": "work"}))
    assert config.algorithms[0].work_limit == 1000


# -- 3. instances.agents or instances.agents_range, not both -----------------------------------------------


def test_agents_beside_agents_range_is_422(client):
    response = client.post("/experiments", json=agents_config({"count": 2, "agents": 20, "agents_range": [5, 10]}))
    assert_422(response, ("body", "instances", "agents"), "give agents or agents_range, not both")


def test_agents_equal_to_the_default_beside_agents_range_is_refused_too():
    error = refused(agents_config({"count": 2, "agents": 150, "agents_range": [5, 10]}))
    assert error["loc"] == ("instances", "agents") and "not both" in error["msg"]


def test_agents_range_alone_is_accepted_and_its_dump_reads_back():
    config = ExperimentConfig.model_validate(agents_config({"count": 2, "agents_range": [5, 10]}))
    assert config.instances.max_agents == 10
    stored = config.model_dump(mode="json")
    assert "agents" not in stored["instances"]  # the unused default is not stored beside the range
    assert ExperimentConfig.model_validate(stored) == config


def test_records_stored_before_these_checks_read_back_as_they_ran(tmp_path):
    # As stored before: every default dumped (agents beside the range), an unused work
    # limit, an obstacle range no map reaches. Refused when submitted, read when stored.
    stored = agents_config({"count": 2, "agents": 150, "agents_range": [5, 10]})
    stored["algorithms"][0]["work_limit"] = 1000
    stored["measures"][0].update(low=5000.0, high=6000.0)
    with pytest.raises(ValidationError):
        ExperimentConfig.model_validate(stored)
    config = read_stored(ExperimentConfig, stored, "config of experiment 1")
    assert config.instances.agents_range == (5, 10) and config.algorithms[0].work_limit == 1000
    request = {"maps": [{"map": OPEN_MAP}], "algorithms": [{"name": "pibt", "work_limit": 7}], "agents": 2}
    assert read_stored(ValidationRequest, request, "request of validation 1").algorithms[0].work_limit == 7


def test_fixed_agents_still_dump_their_number():
    config = ExperimentConfig.model_validate(tiny_config())
    assert config.model_dump()["instances"]["agents"] == 20


# -- 4. measure ranges must overlap what the config allows ------------------------------------------------


def test_an_obstacle_range_beyond_the_bounds_is_422(client):
    config = tiny_config(measures=[{"name": "obstacles", "low": 5000, "high": 6000, "bins": 6}])
    response = client.post("/experiments", json=config)
    assert_422(response, ("body", "measures", 0, "low"), "does not overlap map.obstacle_bounds [77, 179]")


def test_an_obstacle_range_below_the_bounds_names_high():
    error = refused(tiny_config(measures=[{"name": "obstacles", "low": 0, "high": 50, "bins": 6}]))
    assert error["loc"] == ("measures", 0, "high") and "does not overlap map.obstacle_bounds" in error["msg"]


def test_an_agents_range_beyond_agents_range_is_422(client):
    response = client.post("/experiments", json=agents_config({"count": 2, "agents_range": [5, 10]}, (500, 600)))
    assert_422(response, ("body", "measures", 1, "low"), "does not overlap instances.agents_range [5, 10]")


@pytest.mark.parametrize(("low", "high"), [(0.0, 100.0), (150.0, 1000.0), (76.8, 179.2), (77.0, 179.0), (0.0, 77.0)])
def test_partly_overlapping_obstacle_ranges_are_accepted(low, high):
    config = ExperimentConfig.model_validate(tiny_config(measures=[{"name": "obstacles", "low": low, "high": high, "bins": 4}]))
    assert config.measures[0].low == low


# -- 5. figure cells: bounded, distinct --------------------------------------------------------------------


@pytest.mark.parametrize("query", ["cells=-1", f"cells=0&cells={2**63}"])
def test_figure_cells_out_of_range_are_422(client, query):
    response = client.get(f"/experiments/1/figures/maps.png?{query}")
    assert response.status_code == 422, response.text
    assert response.json()["detail"][0]["loc"][:2] == ["query", "cells"]


def test_repeated_figure_cells_are_422(client):
    assert_422(client.get("/experiments/1/figures/maps.png?cells=2&cells=2"), ("query", "cells"), "cells repeat [2]")


def test_distinct_figure_cells_pass_validation(client):
    response = client.get("/experiments/1/figures/maps.png?cells=0&cells=3")
    assert response.status_code == 404, response.text  # no experiment 1: the cells themselves were accepted


# -- 6. map files to measure: at most MAX_MAP_SIDE a side ---------------------------------------------------


def write_map(directory: Path, height: int, width: int) -> Path:
    path = directory / f"open-{height}x{width}.map"
    path.write_text(format_map(np.zeros((height, width), dtype=bool)))
    return path


@pytest.mark.parametrize("name", ["betweenness_std", "penultimate_count_std", "lambda2"])
def test_measure_refuses_a_map_over_max_map_side_for_all_pairs_measures_with_exit_2(tmp_path, capsys, name):
    config = tmp_path / "config.yaml"
    measures = [{"name": "obstacles", "low": 76.8, "high": 179.2, "bins": 6}, {"name": name, "low": 0, "high": 1, "bins": 6}]
    config.write_text(yaml.safe_dump(tiny_config(measures=measures)))
    path = write_map(tmp_path, MAX_MAP_SIDE + 1, 8)
    assert main(["measure", "--config", str(config), str(path)]) == 2
    assert f"is {MAX_MAP_SIDE + 1}x8; {name} take at most {MAX_MAP_SIDE} a side" in capsys.readouterr().err


def test_linear_measures_take_maps_over_max_map_side(tmp_path):
    measures = [{"name": "obstacles", "low": 76.8, "high": 179.2, "bins": 6}, {"name": "tile_entropy", "low": 0, "high": 1, "bins": 6}]
    config = ExperimentConfig.model_validate(tiny_config(measures=measures))
    measurement = MapMeasurer(config, Settings(data_dir=tmp_path)).measure(write_map(tmp_path, MAX_MAP_SIDE + 1, 8))
    assert measurement.values[0] == 0.0
