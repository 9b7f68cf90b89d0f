"""Tests of the paper's objectives: capped runtime and the regularized success rate."""

import pytest

from workers import MetricSpec, ObjectiveRule, RunResult, rsr_value, runtime_value, work_value


def run(status="solved", cpu=1.0, at_goal=10, agents=10, soc=50, first=None):
    return RunResult("x", 0, status, "", cpu, cpu, agents, at_goal, soc, 5, first, None, {})


def test_runtime_is_capped_and_unsolved_counts_as_the_limit():
    assert runtime_value(run(cpu=3.0), 20) == 3.0
    assert runtime_value(run(cpu=25.0), 20) == 20.0
    assert runtime_value(run("timeout", cpu=19.0, at_goal=0, soc=None), 20) == 20.0
    assert runtime_value(run("failed", cpu=0.1, at_goal=0, soc=None), 20) == 20.0
    # "No solution" is an answer: its CPU time counts, as the authors recorded PBS's.
    assert runtime_value(run("no_solution", cpu=0.3, at_goal=0, soc=None), 20) == 0.3
    assert runtime_value(run("no_solution", cpu=25.0, at_goal=0, soc=None), 20) == 20.0
    assert runtime_value(run(cpu=5.0, first=0.5), 20, anytime=True) == 0.5
    assert runtime_value(run(cpu=1.0, first=3.0), 20, anytime=True) == 1.0  # a report cannot exceed the OS figure
    # Any other solver is timed by the OS alone: a claim of 0.0001 s does not lower 1.5 s.
    assert runtime_value(run(cpu=1.5, first=0.0001), 20) == 1.5
    assert MetricSpec("runtime", 20.0, 1000).mean([run(cpu=1.5, first=0.0001)]) == 1.5
    assert MetricSpec("runtime", 20.0, 1000, anytime=True).mean([run(cpu=1.5, first=0.25)]) == 0.25


def test_rsr_follows_the_paper():
    # SR < 1: RSR = SR.
    assert rsr_value(run("makespan_limit", at_goal=7, soc=None), 1000) == pytest.approx(0.7)
    # SR = 1: RSR = SR * C - SoC with C = N * M + 1, above every SR < 1 value.
    solved = rsr_value(run(soc=50), 1000)
    assert solved == 10 * 1000 + 1 - 50
    worst_solved = rsr_value(run(soc=10 * 1000), 1000)
    assert worst_solved > 0.99


def test_the_rsr_constant_comes_from_the_most_agents_when_maps_differ_in_agents():
    # Two maps in one cell of an 'agents' measure: 15 agents with SR 0.2 is harder than
    # 19 agents with SR 0.95; with each map's own C the second outranked the first.
    rsr = MetricSpec("rsr", 20.0, 300, constant_agents=20)
    harder = rsr.hardness(rsr.mean([run("makespan_limit", at_goal=3, agents=15, soc=None)]), 15)
    easier = rsr.hardness(rsr.mean([run("makespan_limit", at_goal=18, agents=19, soc=None)]), 19)
    assert harder > easier
    solved = rsr.mean([run(agents=15, at_goal=15, soc=100)])
    assert solved == 20 * 300 + 1 - 100 and rsr.hardness(solved, 15) == 100  # SoC, as with a fixed count


def test_hardness_grows_with_hardness():
    runtime = MetricSpec("runtime", 20.0, 1000)
    assert runtime.hardness(18.0, 10) > runtime.hardness(2.0, 10)
    rsr = MetricSpec("rsr", 20.0, 1000)
    hard, easy = rsr.mean([run("makespan_limit", at_goal=3, soc=None)]), rsr.mean([run(soc=40)])
    assert rsr.hardness(hard, 10) > rsr.hardness(easy, 10) >= 0
    assert rsr.mean([run(soc=40), run("makespan_limit", at_goal=5, soc=None)]) == pytest.approx((10001 - 40 + 0.5) / 2)


def test_work_metric_uses_expansion_counters_and_caps_unsolved_runs():
    solved = RunResult("x", 0, "solved", "", 1.0, 1.0, 2, 2, 4, 2, None, None,
                       {"high_level_expanded": 30, "low_level_expanded": 70, "generated": 999})  # fmt: skip
    assert work_value(solved, 1000) == 100
    assert work_value(solved, 50) == 50
    assert work_value(run("timeout", at_goal=0, soc=None), 1000) == 1000


def _rule(realization, names, metric="runtime", direction="hard", target=None):
    return ObjectiveRule(realization, direction, target, tuple(names), tuple(MetricSpec(metric, 20.0, 1000) for _ in names))


def test_single_objective_hard_and_easy():
    assert _rule("single", ["a"]).score([12.0], 10).objective == 12.0
    assert _rule("single", ["a"], direction="easy").score([12.0], 10).objective == 8.0
    rsr = _rule("single", ["a"], metric="rsr")
    assert rsr.score([0.4], 10).objective == pytest.approx(10001 - 0.4)


def test_difference_is_the_absolute_gap_with_the_signed_one_kept():
    score = _rule("difference", ["eecbs", "pbs"]).score([4.3, 12.5], 50)
    assert score.objective == pytest.approx(8.2) and score.details["signed_difference"] == pytest.approx(-8.2)
    assert _rule("difference", ["a", "b"], direction="easy").score([4.3, 12.5], 50).objective == pytest.approx(20 - 8.2)
    rsr = _rule("difference", ["pibt", "ltf"], metric="rsr").score([0.7, 0.56], 150)
    assert rsr.objective == pytest.approx(0.14)


def test_rank_spread_and_target_margin():
    rule = _rule("rank", ["a", "b", "c"])
    score = rule.score([3.0, 15.0, 9.0], 10)
    assert score.objective == pytest.approx(12.0) and score.details["ranking"] == ["b", "c", "a"]
    target = _rule("rank", ["a", "b", "c"], target="c").score([3.0, 15.0, 9.0], 10)
    # c is 6 s harder than the easiest other (a): margin 6, shifted by T = 20 to stay >= 0.
    assert target.details["margin"] == pytest.approx(6.0) and target.objective == pytest.approx(26.0)
    loses = _rule("rank", ["a", "b"], target="a").score([3.0, 15.0], 10)
    assert loses.objective == pytest.approx(20.0 - 12.0)


def test_every_realization_says_what_its_heatmap_shows():
    single = _rule("single", ["pibt"], metric="rsr").shown({}, {"pibt": {"success_rate": 0.4, "metric": 0.4}})
    assert (single.value, single.cmap) == (0.4, "viridis_r") and "success rate" in single.label
    runtime = _rule("single", ["cbs"]).shown({}, {"cbs": {"success_rate": 1.0, "metric": 7.5}})
    assert runtime.value == 7.5 and "CPU seconds" in runtime.label
    difference = _rule("difference", ["eecbs", "pbs"]).shown({"signed_difference": -2.0}, {})
    assert (difference.value, difference.cmap) == (-2.0, "coolwarm") and "eecbs - pbs" in difference.label
    # RSR differences show the success rates' difference, not the RSR's (C - SoC against an SR).
    per = {"pibt": {"success_rate": 1.0, "metric": 149_000.0}, "ltf": {"success_rate": 0.75, "metric": 0.75}}
    rsr = _rule("difference", ["pibt", "ltf"], metric="rsr").shown({"signed_difference": 148_999.25}, per)
    assert rsr.value == pytest.approx(0.25) and "success rate: pibt - ltf" in rsr.label
    assert _rule("rank", ["a", "b"], target="a").shown({"margin": 3.0}, {}).value == 3.0


def test_realizations_check_their_algorithm_counts():
    from workers import REALIZATIONS

    assert REALIZATIONS["single"].check(2, None) and REALIZATIONS["difference"].check(3, None)
    assert REALIZATIONS["rank"].check(1, None) and REALIZATIONS["single"].check(1, "a")
    assert REALIZATIONS["rank"].check(3, "a") is None and REALIZATIONS["difference"].check(2, None) is None
