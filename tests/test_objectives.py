"""Tests of the paper's objectives: capped runtime and the regularized success rate."""

import pytest

from services import MetricSpec, rsr_value, runtime_value
from workers import RunResult


def run(status="solved", cpu=1.0, at_goal=10, agents=10, soc=50, first=None):
    return RunResult("x", 0, status, "", cpu, cpu, agents, at_goal, soc, 5, first, None, {})


def test_runtime_is_capped_and_unsolved_counts_as_the_limit():
    assert runtime_value(run(cpu=3.0), 20) == 3.0
    assert runtime_value(run(cpu=25.0), 20) == 20.0
    assert runtime_value(run("timeout", cpu=19.0, at_goal=0, soc=None), 20) == 20.0
    assert runtime_value(run("failed", cpu=0.1, at_goal=0, soc=None), 20) == 20.0
    assert runtime_value(run(cpu=5.0, first=0.5), 20) == 0.5


def test_rsr_follows_the_paper():
    # SR < 1: RSR = SR.
    assert rsr_value(run("makespan_limit", at_goal=7, soc=None), 1000) == pytest.approx(0.7)
    # SR = 1: RSR = SR * C - SoC with C = N * M + 1, above every SR < 1 value.
    solved = rsr_value(run(soc=50), 1000)
    assert solved == 10 * 1000 + 1 - 50
    worst_solved = rsr_value(run(soc=10 * 1000), 1000)
    assert worst_solved > 0.99


def test_hardness_objective_grows_with_hardness():
    runtime = MetricSpec("runtime", 20.0, 1000, 10)
    assert runtime.hardness_objective(18.0) > runtime.hardness_objective(2.0)
    rsr = MetricSpec("rsr", 20.0, 1000, 10)
    hard, easy = rsr.mean([run("makespan_limit", at_goal=3, soc=None)]), rsr.mean([run(soc=40)])
    assert rsr.hardness_objective(hard) > rsr.hardness_objective(easy) >= 0
    assert rsr.mean([run(soc=40), run("makespan_limit", at_goal=5, soc=None)]) == pytest.approx((10001 - 40 + 0.5) / 2)
