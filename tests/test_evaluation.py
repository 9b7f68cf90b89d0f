"""One map's evaluation without Ray: repair, instances, runs, measures, objective."""

import numpy as np

from conftest import SOLVER_DIR, solver_binary
from mapf import format_scen, is_connected, parse_scen, write_map
from services import AlgorithmRegistry, ExperimentConfig, Settings, build_evaluation_spec
from tiny_config import tiny_config
from workers import evaluate_map
from workers.instances import generate_instances, instance_to_scen_entries


def _spec(tmp_path, measures=None, **settings):
    solver_binary("pibt")
    config = ExperimentConfig.model_validate(tiny_config(**({"measures": measures} if measures else {})))
    return config, build_evaluation_spec(config, AlgorithmRegistry(SOLVER_DIR), Settings(data_dir=tmp_path, **settings))


def test_an_unrepaired_map_is_repaired_evaluated_and_scored(tmp_path):
    config, spec = _spec(tmp_path)
    raw = np.zeros((16, 16), dtype=bool)  # all free: below the lower obstacle bound
    outcome = evaluate_map(raw, spec, seed=5, agents=20)
    assert outcome.success, outcome.failure_reason
    repaired = outcome.repaired_map
    assert is_connected(repaired) and 77 <= repaired.sum() <= 179
    assert outcome.repair["hamming"] == int((repaired != raw).sum()) >= 77
    assert outcome.repair["optimal"] and outcome.repair["wall_capped"] is False  # its work budget, not the clock, ended it
    assert len(outcome.scen_texts) == 2 and all(len(parse_scen(t)) >= 20 for t in outcome.scen_texts)
    assert [run.instance for run in outcome.runs] == [0, 1]
    assert outcome.measures[0] == repaired.sum()
    pibt = outcome.per_algorithm["pibt"]
    assert 0.0 <= pibt["success_rate"] <= 1.0 and pibt["failed_runs"] == 0
    assert outcome.objective == spec.rule.score([pibt["metric"]], 20).objective


def test_a_configs_instance_method_makes_the_maps_instances(tmp_path):
    solver_binary("pibt")
    data = tiny_config()
    data["instances"]["method"] = "far-bands"
    config = ExperimentConfig.model_validate(data)
    spec = build_evaluation_spec(config, AlgorithmRegistry(SOLVER_DIR), Settings(data_dir=tmp_path))
    assert spec.instance_method == "far-bands"
    raw = np.zeros((16, 16), dtype=bool)
    far = evaluate_map(raw, spec, seed=5, agents=20)
    even = evaluate_map(raw, spec.__class__(**{**spec.__dict__, "instance_method": "even"}), seed=5, agents=20)
    assert far.success and even.success and np.array_equal(far.repaired_map, even.repaired_map)
    expected = generate_instances("far-bands", far.repaired_map, 20, 2, seed=5)
    assert far.scen_texts == tuple(format_scen(instance_to_scen_entries(i, "map.map", far.repaired_map)) for i in expected)
    assert far.scen_texts != even.scen_texts


def test_an_unrepairable_map_is_a_failed_evaluation(tmp_path):
    _, spec = _spec(tmp_path)
    impossible = spec.__class__(**{**spec.__dict__, "obstacle_bounds": (300, 300)})
    outcome = evaluate_map(np.zeros((16, 16), dtype=bool), impossible, seed=1, agents=20)
    assert not outcome.success and "repair failed" in outcome.failure_reason and outcome.runs == []


def test_a_folder_of_user_maps_can_replace_the_generated_reference(tmp_path):
    folder = tmp_path / "reference"
    folder.mkdir()
    stripes = np.zeros((16, 16), dtype=bool)
    stripes[::2, 1:] = True
    stripes[1::4, 0] = True
    write_map(folder / "stripes.map", stripes)
    # The padded tile KL (the project's own variant) takes its reference from the folder;
    # the paper's tile_kl always compares against its shipped reference vector.
    measures = [{"name": "obstacles", "low": 76.8, "high": 179.2, "bins": 6},
                {"name": "tile_kl_padded", "low": 0.0, "high": 6.0, "bins": 6}]  # fmt: skip
    _, own = _spec(tmp_path, measures, reference_maps=folder)
    _, generated = _spec(tmp_path, measures)
    # Zero against a reference made of the map itself.
    assert own.map_measures.compute(stripes)[1] < 1e-3 < generated.map_measures.compute(stripes)[1]
    _, paper = _spec(tmp_path, reference_maps=folder)
    assert paper.map_measures.compute(stripes)[1] == _spec(tmp_path)[1].map_measures.compute(stripes)[1]
