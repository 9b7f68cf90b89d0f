"""Tests of the Learn-to-Follow solver package `ltf`: network vs official export, rules, contract."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

import ltf
import ltf.cli
from conftest import REPO, benchmark_files, released_map, released_maps, shared_data
from ltf import (
    FollowerConfig,
    GuidePaths,
    GuidePlanner,
    ObservationBuilder,
    SoftCollisionRule,
    WeightsError,
    build_network,
    load_network,
    load_weights,
    static_costs,
)
from mapf import FreeCellGraph, ScenarioEntry, SolverResult, read_map, read_scen, validate_paths, write_map, write_scen

WAIT, UP, DOWN, LEFT, RIGHT = range(5)


# ----------------------------------------------------------------------------- fixtures


def lite_dir() -> Path:
    path = shared_data() / "ltf" / "follower-lite"
    if not (path / "config.json").is_file():
        pytest.skip(f"FollowerLite checkpoint not found in {path}")
    return path


@pytest.fixture(scope="module")
def lite_network() -> ltf.FollowerNetwork:
    return load_network(load_weights(lite_dir()))


def follower_config() -> FollowerConfig:
    path = shared_data() / "ltf" / "follower" / "config.json"
    if not path.is_file():
        pytest.skip(f"Follower config not found at {path}")
    return FollowerConfig.from_dict(json.loads(path.read_text()))


# Official key names and shapes of the Follower actor-critic (64 filters, 8 blocks, fc 512, GRU 256).
def official_follower_shapes() -> dict[str, tuple[int, ...]]:
    shapes = {"encoder.conv_head.0.weight": (64, 2, 3, 3), "encoder.conv_head.0.bias": (64,)}
    for block in range(1, 9):
        for conv in (1, 3):
            shapes[f"encoder.conv_head.{block}.res_block_core.{conv}.weight"] = (64, 64, 3, 3)
            shapes[f"encoder.conv_head.{block}.res_block_core.{conv}.bias"] = (64,)
    shapes.update({
        "encoder.extra_linear.0.weight": (512, 7744), "encoder.extra_linear.0.bias": (512,),
        "core.core.weight_ih_l0": (768, 512), "core.core.weight_hh_l0": (768, 256),
        "core.core.bias_ih_l0": (768,), "core.core.bias_hh_l0": (768,),
        "critic_linear.weight": (1, 256), "critic_linear.bias": (1,),
        "action_parameterization.distribution_linear.weight": (5, 256),
        "action_parameterization.distribution_linear.bias": (5,),
    })
    return shapes


def random_observations(count: int, side: int, seed: int) -> np.ndarray:
    """Observation-like inputs ({-1, 0, 1} on channel 0, {0, 1} on channel 1) and Gaussian ones."""
    rng = np.random.default_rng(seed)
    obs = np.empty((count, 2, side, side), dtype=np.float32)
    half = count // 2
    obs[:half, 0] = rng.choice([-1.0, 0.0, 1.0], size=(half, side, side))
    obs[:half, 1] = rng.choice([0.0, 1.0], size=(half, side, side))
    obs[half:] = rng.standard_normal((count - half, 2, side, side))
    return obs


# ------------------------------------------------------------------------ network vs reference


def test_follower_lite_logits_equal_official_onnx_export(lite_network: ltf.FollowerNetwork) -> None:
    ort = pytest.importorskip("onnxruntime", reason="onnxruntime not installed (pip install onnxruntime)")
    session = ort.InferenceSession(str(lite_dir() / "follower-lite.onnx"))
    obs = random_observations(200, 7, seed=0)
    with torch.no_grad():
        ours, _ = lite_network(torch.from_numpy(obs))
    reference = np.concatenate([
        session.run(["action_logits"], {"obs": o[None], "rnn_state": np.zeros((1, 1), np.float32)})[0]
        for o in obs
    ])
    np.testing.assert_allclose(ours.numpy(), reference, atol=1e-4, rtol=0)


def _numpy_conv3x3(x: np.ndarray, weight: np.ndarray, bias: np.ndarray) -> np.ndarray:
    padded = np.pad(x, ((0, 0), (0, 0), (1, 1), (1, 1)))
    size = x.shape[2]
    out = np.zeros((x.shape[0], weight.shape[0], size, size))
    for dr in range(3):
        for dc in range(3):
            out += np.einsum("nchw,oc->nohw", padded[:, :, dr:dr + size, dc:dc + size], weight[:, :, dr, dc])
    return out + bias[None, :, None, None]


def test_follower_lite_matches_independent_numpy_forward(lite_network: ltf.FollowerNetwork) -> None:
    state = {k: v.double().numpy() for k, v in load_weights(lite_dir()).state_dict.items()}
    obs = random_observations(64, 7, seed=1).astype(np.float64)
    relu = lambda a: np.maximum(a, 0.0)  # noqa: E731
    x = _numpy_conv3x3(obs, state["encoder.conv_head.0.weight"], state["encoder.conv_head.0.bias"])
    skip = relu(x)  # the official block's in-place first ReLU also changes its skip input
    inner = relu(_numpy_conv3x3(skip, state["encoder.conv_head.1.res_block_core.1.weight"],
                                state["encoder.conv_head.1.res_block_core.1.bias"]))
    x = relu(skip + _numpy_conv3x3(inner, state["encoder.conv_head.1.res_block_core.3.weight"],
                                   state["encoder.conv_head.1.res_block_core.3.bias"]))
    logits = x.reshape(len(obs), -1) @ state["action_parameterization.distribution_linear.weight"].T
    logits += state["action_parameterization.distribution_linear.bias"]
    with torch.no_grad():
        ours, hidden = lite_network(torch.from_numpy(obs.astype(np.float32)))
    np.testing.assert_allclose(ours.numpy(), logits, atol=1e-4, rtol=0)
    assert hidden.shape == (64, 0)


def test_follower_lite_config_is_read_from_checkpoint_dir() -> None:
    weights = load_weights(lite_dir())
    config = weights.config
    assert (config.num_filters, config.num_res_blocks, config.extra_fc, config.use_rnn) == (8, 1, False, False)
    assert (config.network_input_radius, config.obs_radius) == (3, 5)
    assert weights.checkpoint.suffix == ".pth"
    assert sum(v.numel() for v in weights.state_dict.values()) == 3678  # actor and the (unused) critic head


def test_follower_architecture_loads_official_key_names() -> None:
    config = follower_config()
    assert (config.num_filters, config.num_res_blocks, config.hidden_size, config.rnn_size) == (64, 8, 512, 256)
    generator = torch.Generator().manual_seed(0)
    state = {key: torch.randn(shape, generator=generator) * 0.05 for key, shape in official_follower_shapes().items()}
    network = build_network(config, state)
    assert set(network.state_dict()) == set(state)
    obs = torch.from_numpy(random_observations(6, 11, seed=2))
    with torch.no_grad():
        logits, hidden = network(obs, network.initial_hidden(6))
        logits_next, hidden_next = network(obs, hidden)
    assert logits.shape == (6, 5) and hidden.shape == (6, 256)
    assert not torch.allclose(hidden, hidden_next)  # the GRU carries state between steps
    assert not torch.allclose(logits, logits_next)


def test_mismatched_or_missing_weights_raise_weights_error(tmp_path: Path) -> None:
    config = follower_config()
    state = {key: torch.zeros(shape) for key, shape in official_follower_shapes().items()}
    state["core.core.weight_hh_l0"] = torch.zeros(768, 128)
    with pytest.raises(WeightsError, match="weight_hh_l0"):
        build_network(config, state)
    del state["critic_linear.bias"]
    with pytest.raises(WeightsError, match="missing keys"):
        build_network(config, state)
    # Lite weights under the full model's config.
    (tmp_path / "config.json").write_text((shared_data() / "ltf" / "follower" / "config.json").read_text())
    (tmp_path / "weights.pth").write_bytes(next(lite_dir().glob("*.pth")).read_bytes())
    with pytest.raises(WeightsError, match="does not match"):
        load_network(load_weights(tmp_path))
    (tmp_path / "weights.pth").write_bytes(b"not a checkpoint")
    with pytest.raises(WeightsError, match="cannot load"):
        load_weights(tmp_path)
    with pytest.raises(WeightsError, match="no config.json"):
        load_weights(tmp_path / "nowhere")


# ---------------------------------------------------------------------------- collision rule


def resolve(rows: list[str], positions: list[tuple[int, int]], actions: list[int]) -> list[tuple[int, int]]:
    obstacles = np.array([[c == "@" for c in row] for row in rows])
    moved = SoftCollisionRule(obstacles).step(np.array(positions), np.array(actions))
    return [tuple(int(v) for v in cell) for cell in moved]


def test_soft_rule_swaps_and_walls_and_map_edges_block() -> None:
    assert resolve(["...."], [(0, 1), (0, 2)], [RIGHT, LEFT]) == [(0, 1), (0, 2)]
    assert resolve([".@."], [(0, 0)], [RIGHT]) == [(0, 0)]
    assert resolve(["..."], [(0, 0), (0, 2)], [UP, RIGHT]) == [(0, 0), (0, 2)]


def test_soft_rule_contested_cell_goes_to_lower_index() -> None:
    assert resolve(["...", "..."], [(0, 0), (0, 2)], [RIGHT, LEFT]) == [(0, 1), (0, 2)]
    assert resolve(["...", "..."], [(0, 2), (0, 0)], [LEFT, RIGHT]) == [(0, 1), (0, 0)]
    # Three claimants: the highest two are stopped in reverse order, the lowest gets it.
    assert resolve(["...", "...", "..."], [(1, 0), (0, 1), (1, 2)], [RIGHT, DOWN, LEFT]) == [(1, 1), (0, 1), (1, 2)]


def test_soft_rule_following_rotation_and_stopped_chains() -> None:
    assert resolve(["...."], [(0, 0), (0, 1)], [RIGHT, RIGHT]) == [(0, 1), (0, 2)]
    square = ["..", ".."]
    assert resolve(square, [(0, 0), (0, 1), (1, 1), (1, 0)], [RIGHT, DOWN, LEFT, UP]) == [(0, 1), (1, 1), (1, 0), (0, 0)]
    # The leader hits a wall, so the whole queue behind it stays.
    assert resolve(["...@"], [(0, 2), (0, 1), (0, 0)], [RIGHT, RIGHT, RIGHT]) == [(0, 2), (0, 1), (0, 0)]
    # Moving into a waiting agent is blocked; the waiting agent stays.
    assert resolve(["..."], [(0, 0), (0, 1)], [RIGHT, WAIT]) == [(0, 0), (0, 1)]


def test_soft_rule_never_produces_vertex_or_swap_conflicts() -> None:
    rng = np.random.default_rng(5)
    for _ in range(300):
        obstacles = rng.random((6, 6)) < 0.2
        free = np.argwhere(~obstacles)
        count = int(rng.integers(2, len(free) + 1))
        positions = free[rng.choice(len(free), count, replace=False)]
        actions = rng.integers(0, 5, count)
        rule = SoftCollisionRule(obstacles)
        final = rule.resolve(positions, actions)
        moved = positions + ltf.MOVES[final]
        assert ((final == actions) | (final == WAIT)).all()
        assert len({tuple(c) for c in moved.tolist()}) == count
        assert not obstacles[moved[:, 0], moved[:, 1]].any()
        before = {tuple(c): i for i, c in enumerate(positions.tolist())}
        for agent, cell in enumerate(moved.tolist()):
            other = before.get(tuple(cell))
            if other is not None and other != agent:
                assert tuple(moved[other]) != tuple(positions[agent]), "swap"


# ------------------------------------------------------------------------ observation, guide


def test_observation_ring_outside_cells_path_and_agents() -> None:
    obstacles = np.array([[False, True, False], [False, False, False]])
    builder = ObservationBuilder(obstacles, obs_radius=5, input_radius=2)
    positions = np.array([(0, 0), (1, 2)])
    path = np.array([(0, 0), (1, 0), (1, 1), (1, 2)])
    obs = builder.build(positions, np.array([0]), GuidePaths.from_list([path]))
    assert obs.shape == (1, 2, 5, 5) and obs.dtype == np.float32
    expected = np.array([
        [0, 0, 0, 0, 0],
        [0, -1, -1, -1, -1],
        [0, -1, 1, -1, 0],
        [0, -1, 1, 1, 1],
        [0, -1, -1, -1, -1],
    ], dtype=np.float32)
    np.testing.assert_array_equal(obs[0, 0], expected)
    agents = np.zeros((5, 5), dtype=np.float32)
    agents[2, 2] = agents[3, 4] = 1
    np.testing.assert_array_equal(obs[0, 1], agents)
    # No path: nothing is drawn, not even the agent's own cell.
    assert builder.build(positions, np.array([0]), GuidePaths.from_list([None]))[0, 0, 2, 2] == 0


def test_path_drawn_in_the_large_window_reappears_after_cropping() -> None:
    obstacles = np.zeros((12, 12), dtype=bool)
    builder = ObservationBuilder(obstacles, obs_radius=5, input_radius=1)
    # The path leaves the 3x3 input window and comes back into it inside the 11x11 one.
    path = np.array([(5, 5), (5, 6), (5, 7), (4, 7), (3, 7), (3, 6), (3, 5), (4, 5)])
    obs = builder.build(np.array([(5, 5)]), np.array([0]), GuidePaths.from_list([path]))[0, 0]
    np.testing.assert_array_equal(obs, [[0, 1, 0], [0, 1, 1], [0, 0, 0]])  # (4, 5) came back


def test_static_costs_follow_average_distance_ratio() -> None:
    corridor = np.zeros((1, 3), dtype=bool)  # averages: ends (1+2)/2 = 1.5, middle 1
    costs = static_costs(FreeCellGraph(corridor))
    np.testing.assert_allclose(costs, [1.0, 1.5, 1.0])
    assert costs.dtype == np.float32


def test_guide_paths_are_shortest_under_static_plus_dynamic_costs() -> None:
    import networkx as nx

    rng = np.random.default_rng(7)
    obstacles = rng.random((14, 14)) < 0.25
    free = [tuple(c) for c in np.argwhere(~obstacles)]
    picks = rng.choice(len(free), 16, replace=False)
    positions = np.array([free[i] for i in picks[:8]])
    goals = np.array([free[i] for i in picks[8:]])
    planner = GuidePlanner(obstacles, goals, obs_radius=20)  # window covers the map: full paths
    for _ in range(3):
        planner.observe(positions, np.arange(8))
    assert planner.dynamic.sum() > 0
    paths = planner.plan(positions, np.arange(8))
    index = planner.graph.index
    for agent in range(8):
        path = paths.path(agent)
        cost = planner.static.astype(float) + planner.dynamic[agent]
        graph = nx.DiGraph()
        graph.add_nodes_from(free)
        for (r, c) in free:
            for dr, dc in ((0, 1), (1, 0), (-1, 0), (0, -1)):
                if 0 <= r + dr < 14 and 0 <= c + dc < 14 and index[r + dr, c + dc] >= 0:
                    graph.add_edge((r, c), (r + dr, c + dc), weight=cost[index[r + dr, c + dc]])
        start, goal = tuple(positions[agent]), tuple(goals[agent])
        if not nx.has_path(graph, start, goal):
            assert path is None
            continue
        assert tuple(path[0]) == start and tuple(path[-1]) == goal
        assert (np.abs(np.diff(path, axis=0)).sum(axis=1) == 1).all()
        ours = cost[index[path[1:, 0], path[1:, 1]]].sum()
        assert ours == pytest.approx(nx.dijkstra_path_length(graph, start, goal), abs=1e-6)


def scipy_reference_paths(planner: GuidePlanner, positions: np.ndarray, goals: np.ndarray, agents: np.ndarray) -> list:
    """The planner the compiled one replaced, as the reference of its behaviour (ties included).

    One scipy Dijkstra from all goals over a block-diagonal graph with one copy of the map
    per agent; reversed edges (u -> v stands for the move v -> u, costing entry into u);
    each path is read along the predecessors and cut where it first leaves the window.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    graph, n, count = planner.graph, planner.graph.size, len(agents)
    costs = planner.static[None, :].astype(np.float64) + planner.dynamic[agents]
    m = len(graph.indices)
    blocks = np.arange(count)
    matrix = csr_matrix((costs[:, graph.edge_source].ravel(), (graph.indices[None, :] + (blocks * n)[:, None]).ravel(),
                         np.concatenate([(graph.indptr[:-1][None, :] + (blocks * m)[:, None]).ravel(), [count * m]])),
                        shape=(count * n, count * n))
    sources = graph.index[goals[agents, 0], goals[agents, 1]] + blocks * n
    distances, successor = dijkstra(matrix, directed=True, indices=sources, min_only=True, return_predecessors=True)[:2]
    paths = []
    for block, agent in enumerate(agents.tolist()):
        start, offset, centre = graph.index[tuple(positions[agent])], block * n, positions[agent]
        if not np.isfinite(distances[offset + start]):
            paths.append(None)
            continue
        cells = [start]
        while successor[offset + cells[-1]] >= 0:
            following = int(successor[offset + cells[-1]]) - offset
            if np.abs(graph.cells[following] - centre).max() > planner.obs_radius:
                break
            cells.append(following)
        paths.append(graph.cells[cells])
    return paths


def test_compiled_paths_equal_the_scipy_reference_step_after_step() -> None:
    rng = np.random.default_rng(11)
    cached = 0
    for trial in range(6):
        side = 10 if trial < 3 else 20  # small open maps are full of equal-cost detours
        obstacles = rng.random((side, side)) < (0.0 if trial % 3 == 0 else 0.2)
        free = np.argwhere(~obstacles)
        count = min(40, len(free) // 3)
        picks = rng.choice(len(free), 2 * count, replace=False)
        positions, goals = free[picks[:count]], free[picks[count:]]
        planner, rule = GuidePlanner(obstacles, goals), SoftCollisionRule(obstacles)
        for _ in range(25):
            moving = np.flatnonzero((positions != goals).any(axis=1))
            planner.observe(positions, moving)
            reference = scipy_reference_paths(planner, positions, goals, moving)
            ours = planner.plan(positions, moving)
            for slot, expected in enumerate(reference):
                got = ours.path(slot)
                assert (got is None) == (expected is None)
                if expected is not None:
                    np.testing.assert_array_equal(got, expected)
            positions = rule.step(positions, np.where((positions != goals).any(axis=1), rng.integers(0, 5, count), 0))
        cached += planner.cached
    assert cached > 0  # the cache was exercised


def test_dynamic_costs_count_other_agents_in_window_only() -> None:
    obstacles = np.zeros((12, 12), dtype=bool)
    positions = np.array([(0, 0), (5, 5), (11, 11), (0, 6)])
    planner = GuidePlanner(obstacles, positions[::-1], obs_radius=5)
    planner.observe(positions, np.array([0]))
    seen = planner.dynamic[0].reshape(12, 12)
    assert seen[5, 5] == 1 and seen[0, 6] == 0 and seen[11, 11] == 0 and seen[0, 0] == 0
    assert planner.dynamic[1:].sum() == 0


def test_guide_path_is_cut_where_it_leaves_the_window_and_absent_when_unreachable() -> None:
    corridor = np.zeros((1, 10), dtype=bool)
    planner = GuidePlanner(corridor, np.array([(0, 9)]), obs_radius=3)
    path = planner.plan(np.array([(0, 0)]), np.array([0])).path(0)
    np.testing.assert_array_equal(path, [(0, 0), (0, 1), (0, 2), (0, 3)])
    walled = np.array([[False, True, False]])
    assert GuidePlanner(walled, np.array([(0, 2)])).plan(np.array([(0, 0)]), np.array([0])).path(0) is None


# --------------------------------------------------------------------------- episodes, CLI


def write_instance(directory: Path, obstacles: np.ndarray, starts: list, goals: list) -> tuple[Path, Path]:
    height, width = obstacles.shape
    map_path, scen_path = directory / "instance.map", directory / "instance.scen"
    write_map(map_path, obstacles)
    write_scen(scen_path, [ScenarioEntry(0, "instance.map", width, height, s, g, 0.0) for s, g in zip(starts, goals)])
    return map_path, scen_path


def run_cli(*args: str, weights: Path) -> subprocess.CompletedProcess:
    """The solver as the worker runs it: a subprocess (module entry of the console script)."""
    command = [sys.executable, "-m", "ltf.cli", *args, "--weights", str(weights)]
    environment = dict(os.environ)
    environment["PYTHONPATH"] = os.pathsep.join([str(REPO / "solvers"), str(REPO), environment.get("PYTHONPATH", "")])
    return subprocess.run(command, capture_output=True, text=True, timeout=300, check=False, env=environment)


def contract_args(map_path: Path, scen_path: Path, agents: int, out: Path, makespan: int = 512,
                  seed: int = 0, time_limit: float = 60.0) -> list[str]:
    return ["--map", str(map_path), "--scen", str(scen_path), "--agents", str(agents), "--time-limit",
            str(time_limit), "--makespan-limit", str(makespan), "--seed", str(seed), "--output", str(out)]


def checked(out: Path, map_path: Path, scen_path: Path) -> SolverResult:
    result = SolverResult.model_validate_json(out.read_text())
    entries = read_scen(scen_path)[: result.num_agents]
    report = validate_paths(read_map(map_path), [e.start for e in entries], [e.goal for e in entries],
                            result.paths_row_col())
    assert report.valid, report.reason
    assert report.agents_at_goal == result.agents_at_goal
    assert (report.soc, report.makespan) == (result.soc, result.makespan)
    return result


def test_cli_solves_benchmark_instance_deterministically(tmp_path: Path) -> None:
    map_path, scen_path = benchmark_files("empty-16-16", tmp_path, "random-1")
    proc = run_cli(*contract_args(map_path, scen_path, 30, tmp_path / "a.json"), weights=lite_dir())
    assert proc.returncode == 0, proc.stderr
    # The same run in this process must give the same paths.
    assert ltf.cli.main(contract_args(map_path, scen_path, 30, tmp_path / "b.json") + ["--weights", str(lite_dir())]) == 0
    first, second = (checked(tmp_path / name, map_path, scen_path) for name in ("a.json", "b.json"))
    assert first.status == "solved" and first.agents_at_goal == 30 and first.message == ""
    assert first.first_solution_cpu_seconds == first.cpu_seconds
    assert first.counters["steps"] == first.makespan
    assert first.paths == second.paths  # same seed, same output


def test_cli_stops_at_makespan_limit_with_valid_partial_paths(tmp_path: Path) -> None:
    obstacles = np.zeros((1, 8), dtype=bool)
    map_path, scen_path = write_instance(tmp_path, obstacles, [(0, 0), (0, 7)], [(0, 7), (0, 0)])
    out = tmp_path / "out.json"
    assert ltf.cli.main(contract_args(map_path, scen_path, 2, out, makespan=20) + ["--weights", str(lite_dir())]) == 0
    result = checked(out, map_path, scen_path)  # a head-on corridor: nobody can pass
    assert result.status == "makespan_limit" and result.soc is None and result.makespan is None
    assert result.counters["steps"] == 20 and max(len(p) for p in result.paths) <= 21
    assert result.first_solution_cpu_seconds is None and result.agents_at_goal < 2


def test_cli_reports_timeout_on_cpu_limit(tmp_path: Path) -> None:
    map_path, scen_path = benchmark_files("random-32-32-20", tmp_path, "random-1")
    out = tmp_path / "out.json"
    code = ltf.cli.main(contract_args(map_path, scen_path, 150, out, time_limit=1e-3) + ["--weights", str(lite_dir())])
    result = SolverResult.model_validate_json(out.read_text())
    assert code == 0 and result.status == "timeout" and result.paths is None
    assert "CPU time limit" in result.message


def test_cli_usage_and_weight_errors_exit_2_without_output(tmp_path: Path, monkeypatch, capsys) -> None:
    obstacles = np.zeros((3, 3), dtype=bool)
    map_path, scen_path = write_instance(tmp_path, obstacles, [(0, 0)], [(2, 2)])
    out = tmp_path / "out.json"
    base = contract_args(map_path, scen_path, 1, out)
    weights = ["--weights", str(lite_dir())]
    monkeypatch.delenv(ltf.WEIGHTS_ENV_VAR, raising=False)
    assert ltf.cli.main(base) == 2
    assert ltf.WEIGHTS_ENV_VAR in capsys.readouterr().err
    with pytest.raises(SystemExit) as exited:
        ltf.cli.main(base + weights + ["--bogus"])
    assert exited.value.code == 2
    for argv in (contract_args(map_path, scen_path, 2, out) + weights,  # more agents than rows
                 contract_args(tmp_path / "missing.map", scen_path, 1, out) + weights,
                 base + ["--weights", str(tmp_path / "none")],
                 base + weights + ["--threads", "0"]):
        assert ltf.cli.main(argv) == 2
    assert not out.exists()
    # The environment variable is an alternative to --weights.
    monkeypatch.setenv(ltf.WEIGHTS_ENV_VAR, str(lite_dir()))
    assert ltf.cli.main(base) == 0
    assert checked(out, map_path, scen_path).status == "solved"


def test_cli_batch_runs_each_instance_as_a_single_run_would(tmp_path: Path) -> None:
    map_path, scen_path = benchmark_files("random-32-32-20", tmp_path, "random-1")
    _, other_scen = benchmark_files("random-32-32-20", tmp_path, "random-2")
    bad_scen = tmp_path / "bad.scen"
    bad_scen.write_text("version 1\nnot a scen row\n")
    triples = [(scen_path, 3), (bad_scen, 0), (other_scen, 5), (scen_path, 4)]
    common = ["--map", str(map_path), "--agents", "60", "--time-limit", "60", "--makespan-limit", "48"]
    batch = list(common)
    for index, (scen, seed) in enumerate(triples):
        batch += ["--scen", str(scen), "--output", str(tmp_path / f"batch{index}.json"), "--seed", str(seed)]
    proc = run_cli(*batch, weights=lite_dir())
    assert proc.returncode == 0, proc.stderr
    results = [SolverResult.model_validate_json((tmp_path / f"batch{i}.json").read_text()) for i in range(4)]
    assert results[1].status == "error" and "cannot read input" in results[1].message
    startups = {result.startup_cpu_seconds for result in results}
    assert len(startups) == 1 and startups.pop() > 0.5  # torch import and weights, counted once
    for index in (0, 2, 3):
        scen, seed = triples[index]
        single = tmp_path / f"single{index}.json"
        assert run_cli(*common, "--scen", str(scen), "--output", str(single), "--seed", str(seed),
                       weights=lite_dir()).returncode == 0
        alone, in_batch = checked(single, map_path, scen), results[index]
        assert in_batch.paths == alone.paths and in_batch.status == alone.status
        assert 0 < in_batch.cpu_seconds < 30
    assert results[0].paths != results[3].paths  # same scen, other seed


def test_cli_batch_usage_errors_exit_2_without_output(tmp_path: Path) -> None:
    obstacles = np.zeros((3, 3), dtype=bool)
    map_path, scen_path = write_instance(tmp_path, obstacles, [(0, 0)], [(2, 2)])
    first, second = tmp_path / "a.json", tmp_path / "b.json"
    base = contract_args(map_path, scen_path, 1, first) + ["--weights", str(lite_dir())]
    for extra in (["--scen", str(scen_path), "--output", str(second)],  # a triple without its seed
                  ["--scen", str(scen_path), "--output", str(first), "--seed", "1"]):  # one output twice
        assert ltf.cli.main(base + extra) == 2
        assert not first.exists() and not second.exists()


def test_released_ltf_map_stored_instance_gives_valid_paths(tmp_path: Path, lite_network) -> None:
    released = released_maps("LTF")[0]
    obstacles = released.obstacles
    starts, goals = released.instance(0, 150)
    episode = ltf.FollowerSolver(lite_network).solve(obstacles, starts, goals, makespan_limit=48, seed=3)
    report = validate_paths(obstacles, starts, goals, episode.paths())
    assert report.valid, report.reason
    assert report.agents_at_goal == episode.agents_at_goal > 0
    assert episode.status in ("solved", "makespan_limit") and episode.steps <= 48


# ------------------------------------------------------------------------- golden episodes

# Digests of (trajectory, arrival times) of FollowerLite episodes, recorded with the
# scipy-based planner before the planner was compiled: the faster step must act the same.
# (kind, map, agents, seed, makespan limit) -> (status, steps, agents at goal, digest)
GOLDEN_EPISODES = {
    ("benchmark", "empty-16-16", 30, 0, 512): ("solved", 25, 30, "1cb0ec7bbb585281"),
    ("benchmark", "empty-32-32", 100, 0, 40): ("makespan_limit", 40, 89, "453a31467b020a80"),
    ("benchmark", "random-32-32-20", 150, 0, 64): ("makespan_limit", 64, 104, "8a654cc4349d51d3"),
    ("benchmark", "maze-32-32-2", 80, 2, 64): ("makespan_limit", 64, 22, "c7901f8b07fd70c0"),
    ("released", "0_52", 150, 1, 48): ("makespan_limit", 48, 7, "f5b71f6c41585f08"),
}


def golden_instance(kind: str, name: str, agents: int, work: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A golden case's map, starts and goals in (row, col): a benchmark random-1 scen or a released map's first instance."""
    if kind == "benchmark":
        map_path, scen_path = benchmark_files(name, work, "random-1")
        entries = read_scen(scen_path)[:agents]
        return read_map(map_path), np.array([e.start for e in entries]), np.array([e.goal for e in entries])
    released = released_map("LTF", name)
    starts, goals = released.instance(0, agents)
    return released.obstacles, np.array(starts), np.array(goals)


def episode_digest(episode: ltf.EpisodeResult) -> str:
    import hashlib

    digest = hashlib.sha256(episode.trajectory.astype(np.int64).tobytes())
    digest.update(episode.arrival_times.astype(np.int64).tobytes())
    return digest.hexdigest()[:16]


@pytest.mark.parametrize("case", list(GOLDEN_EPISODES), ids=lambda case: f"{case[1]}-{case[2]}-seed{case[3]}")
def test_episodes_equal_recorded_golden_outputs(case, tmp_path: Path, lite_network) -> None:
    kind, name, agents, seed, makespan = case
    obstacles, starts, goals = golden_instance(kind, name, agents, tmp_path)
    episode = ltf.FollowerSolver(lite_network).solve(obstacles, starts, goals, makespan, seed)
    assert (episode.status, episode.steps, episode.agents_at_goal, episode_digest(episode)) == GOLDEN_EPISODES[case]
