"""Tests of the solution decoder: NCA parameters and, when searched, the agent count of a CMA-MAE solution."""

import numpy as np
import pytest

from services import ExperimentConfig
from services._experiment_runner import SolutionDecoder
from tiny_config import tiny_config


def _decoder(**instances) -> SolutionDecoder:
    measures = [{"name": "obstacles", "low": 76.8, "high": 179.2, "bins": 6}]
    if "agents_range" in instances:
        measures.append({"name": "agents", "low": 10, "high": 40, "bins": 6})
    fixed = {} if "agents_range" in instances else {"agents": 20}  # the search chooses the agents within a range
    config = ExperimentConfig.model_validate(tiny_config(instances={"count": 2, **fixed, **instances}, measures=measures))
    return SolutionDecoder(config, nca_params=7)


def test_fixed_agents_take_the_whole_solution_as_nca_parameters():
    decoder = _decoder()
    solutions = np.arange(14, dtype=float).reshape(2, 7)
    assert decoder.solution_dim == 7
    assert np.array_equal(decoder.nca(solutions), solutions)
    assert decoder.agents(solutions[1]) == 20


@pytest.mark.parametrize(("last", "agents"), [(-1.0, 10), (0.0, 25), (1.0, 40), (-7.0, 10), (3.0, 40), (0.5, 32)])
def test_a_searched_agent_count_is_the_last_entry_mapped_onto_the_range(last, agents):
    decoder = _decoder(agents_range=[10, 40])
    solution = np.concatenate([np.full(7, 0.3), [last]])
    assert decoder.solution_dim == 8
    assert np.array_equal(decoder.nca(solution[None, :]), np.full((1, 7), 0.3))
    assert decoder.agents(solution) == agents
