"""Every built-in algorithm runs as the registry calls it (its binary, fixed flags, path format) and solves a small instance."""

import numpy as np
import pytest

from conftest import SHARED, SOLVER_DIR
from mapf import ScenarioEntry, format_map, format_scen
from services import BUILTIN_ALGORITHMS, AlgorithmRegistry
from services._config import AlgorithmSpec
from workers import RunStatus, run_instance

WEIGHTS = SHARED / "data" / "ltf" / "follower-lite"


@pytest.mark.parametrize("info", BUILTIN_ALGORITHMS, ids=lambda info: info.name)
def test_the_registry_command_of_every_builtin_solves_a_small_instance(info, tmp_path):
    registry = AlgorithmRegistry(SOLVER_DIR, weights_dir=WEIGHTS if WEIGHTS.is_dir() else None)
    problem = registry.problem(info.name)
    if info.needs_weights and problem:
        pytest.skip(f"{info.name}: {problem}")
    assert problem is None, problem
    obstacles = np.zeros((6, 6), dtype=bool)
    obstacles[2, 1:5] = True
    pairs = [((0, 0), (5, 5)), ((5, 0), (0, 5)), ((0, 5), (5, 0))]
    map_path, scen_path = tmp_path / "m.map", tmp_path / "m.scen"
    map_path.write_text(format_map(obstacles))
    scen_path.write_text(format_scen([ScenarioEntry(0, "m.map", 6, 6, s, g, 0.0) for s, g in pairs]))
    command = registry.command(AlgorithmSpec(name=info.name, time_limit=60.0))
    assert command.path_format == info.path_format and command.anytime == info.anytime
    run = run_instance(command, obstacles, map_path, scen_path, len(pairs), 1, 0)
    assert run.status is RunStatus.SOLVED, run.reason


def test_a_configs_suboptimality_reaches_eecbs_and_bounds_its_cost(tmp_path):
    """w = 1 is optimal; 1.2 and the default 1.5 stay within their bound of it and search differently."""
    registry = AlgorithmRegistry(SOLVER_DIR)
    obstacles = np.zeros((8, 8), dtype=bool)
    obstacles[3:5, 1:7] = True  # a wall with a gap at each end: agents crowd through two columns
    free = [tuple(int(v) for v in cell) for cell in np.argwhere(~obstacles)]
    order = np.random.default_rng(2).permutation(len(free))
    pairs = [(free[s], free[g]) for s, g in zip(order[:14], order[14:28])]
    map_path, scen_path = tmp_path / "m.map", tmp_path / "m.scen"
    map_path.write_text(format_map(obstacles))
    scen_path.write_text(format_scen([ScenarioEntry(0, "m.map", 8, 8, s, g, 0.0) for s, g in pairs]))
    runs = {}
    for w in (1.0, 1.2, None):
        command = registry.command(AlgorithmSpec(name="eecbs", time_limit=30.0, suboptimality=w))
        assert command.argv[-2:] == ("--suboptimality", repr(w if w is not None else 1.5))
        runs[w] = run_instance(command, obstacles, map_path, scen_path, len(pairs), 1, 0)
        assert runs[w].status is RunStatus.SOLVED, runs[w].reason
    optimal = runs[1.0].soc
    assert runs[1.0].lower_bound == optimal
    assert optimal < runs[1.2].soc <= 1.2 * optimal
    assert runs[1.2].soc < runs[None].soc <= 1.5 * optimal
    cbs = registry.command(AlgorithmSpec(name="cbs", time_limit=30.0))
    assert cbs.argv[-2:] == ("--suboptimality", "1")
