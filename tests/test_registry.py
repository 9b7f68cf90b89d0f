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
