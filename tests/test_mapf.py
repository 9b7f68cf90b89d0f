"""Tests of the shared domain code: MovingAI I/O, connectivity, the path validator."""

import zipfile

import numpy as np
import pytest

from conftest import shared_data
from mapf import (
    MapFormatError,
    PathMoves,
    SolverResult,
    bfs_distances,
    format_map,
    format_scen,
    free_components,
    is_connected,
    parse_map,
    parse_scen,
    read_map,
    sum_of_costs,
    validate_paths,
)


def _benchmark_texts():
    folder = shared_data() / "mapf-benchmark"
    for archive in sorted(folder.glob("*.zip")):
        with zipfile.ZipFile(archive) as bundle:
            names = bundle.namelist()
            map_name = next(n for n in names if n.endswith(".map"))
            scen_name = next(n for n in names if n.endswith("-even-1.scen"))
            yield archive.stem, bundle.read(map_name).decode(), bundle.read(scen_name).decode()


def test_every_benchmark_map_and_scen_round_trips():
    count = 0
    for name, map_text, scen_text in _benchmark_texts():
        obstacles = parse_map(map_text)
        assert parse_map(format_map(obstacles)).tolist() == obstacles.tolist(), name
        entries = parse_scen(scen_text)
        assert parse_scen(format_scen(entries)) == entries, name
        height, width = obstacles.shape
        for entry in entries:
            assert (entry.width, entry.height) == (width, height)
            assert not obstacles[entry.start] and not obstacles[entry.goal], name
        count += 1
    assert count == 33


def test_maze_reference_maps_parse():
    maps = sorted((shared_data() / "movingai-mazes").glob("*.map"))
    assert len(maps) == 60
    obstacles = read_map(maps[0])
    assert obstacles.shape == (512, 512) and 0.2 < obstacles.mean() < 0.8


def test_map_parser_is_lenient_on_crlf_and_strict_on_bad_tiles():
    text = "type octile\r\nheight 2\r\nwidth 3\r\nmap\r\n.@T  \r\nG.O\r\n"
    assert parse_map(text).tolist() == [[False, True, True], [False, False, True]]
    with pytest.raises(MapFormatError, match="unknown tile"):
        parse_map("type octile\nheight 1\nwidth 2\nmap\n.x\n")
    with pytest.raises(MapFormatError, match="rows"):
        parse_map("type octile\nheight 3\nwidth 2\nmap\n..\n")


def test_components_and_distances():
    obstacles = parse_map("type octile\nheight 3\nwidth 4\nmap\n.@..\n.@.@\n.@..\n")
    labels, count = free_components(obstacles)
    assert count == 2 and not is_connected(obstacles)
    assert labels[0, 0] != labels[0, 2]
    obstacles[1, 1] = False
    assert is_connected(obstacles)
    dist = bfs_distances(obstacles, (0, 0))
    assert dist[0, 3] == 5 and dist[1, 3] == -1


EMPTY = np.zeros((3, 3), dtype=bool)


def test_validator_accepts_a_valid_plan_and_recomputes_costs():
    starts, goals = [(0, 0), (2, 2)], [(0, 2), (2, 0)]
    paths = [[(0, 0), (0, 1), (0, 2)], [(2, 2), (2, 1), (2, 0), (2, 0)]]
    report = validate_paths(EMPTY, starts, goals, paths)
    assert report.valid and report.soc == 4 and report.makespan == 2 and report.agents_at_goal == 2


@pytest.mark.parametrize(
    ("paths", "reason"),
    [
        ([[(0, 0), (0, 1)], [(0, 2), (0, 1)]], "collide"),
        ([[(0, 0), (0, 1)], [(0, 1), (0, 0)]], "swaps"),
        ([[(0, 0), (2, 2)], [(1, 1)]], "jumps"),
        ([[(1, 0), (0, 0)], [(1, 1)]], "start"),
        ([[(0, 0), (0, -1)], [(1, 1)]], "leaves"),
        # Cast to int32 these would wrap onto the map: -2**63 -> 0, 2**32 + 1 -> 1.
        ([[(0, 0), (0, -(2**63))], [(1, 1)]], "leaves"),
        ([[(0, 0), (0, 2**32 + 1)], [(1, 1)]], "leaves"),
        ([[(0, 0), (0, 0), (0, 1)], [(0, 2), (0, 1)]], "collide"),
    ],
)
def test_validator_rejects_conflicts(paths, reason):
    starts = [paths[0][0] if reason != "start" else (0, 0), paths[1][0]]
    report = validate_paths(EMPTY, starts, [(0, 1), (0, 1)], paths)
    assert not report.valid and reason in report.reason


def test_sum_of_costs_counts_the_last_arrival_and_needs_the_goal_at_the_end():
    assert sum_of_costs([[(0, 0), (0, 1), (0, 2), (0, 1), (0, 1)]], [(0, 1)]) == 3
    with pytest.raises(ValueError, match="does not end at its goal"):
        sum_of_costs([[(0, 0), (0, 1), (0, 2)]], [(0, 1)])


def test_validator_sees_agents_staying_at_their_last_cell():
    # Agent 0 ends at (0, 1) at t=1 and stays; agent 1 walks into it at t=2.
    paths = [[(0, 0), (0, 1)], [(1, 2), (1, 1), (0, 1)]]
    report = validate_paths(EMPTY, [(0, 0), (1, 2)], [(0, 1), (0, 1)], paths)
    assert not report.valid and "collide" in report.reason


def test_validator_rejects_obstacle_cells_and_counts_partial_plans():
    obstacles = EMPTY.copy()
    obstacles[1, 1] = True
    bad = validate_paths(obstacles, [(1, 0)], [(1, 2)], [[(1, 0), (1, 1)]])
    assert not bad.valid and "obstacle" in bad.reason
    partial = validate_paths(obstacles, [(1, 0), (0, 0)], [(1, 2), (0, 0)], [[(1, 0), (0, 0)], [(0, 0), (0, 1)]])
    assert partial.valid and partial.agents_at_goal == 0 and partial.soc is None


def _reference_conflict(paths: list[list[tuple[int, int]]]) -> str:
    """The first conflict kind by brute force over timesteps and agent pairs ("" if none)."""
    horizon = max(len(path) for path in paths)
    at = [[tuple(path[min(t, len(path) - 1)]) for path in paths] for t in range(horizon)]
    for t in range(horizon):
        if len(set(at[t])) < len(at[t]):
            return "collide"
        if t + 1 < horizon:
            for a in range(len(paths)):
                for b in range(a + 1, len(paths)):
                    if at[t][a] == at[t + 1][b] and at[t][b] == at[t + 1][a] and at[t][a] != at[t][b]:
                        return "swaps"
    return ""


def test_validator_agrees_with_a_brute_force_check_on_random_plans():
    rng = np.random.default_rng(5)
    moves = np.array([(0, 0), (0, 1), (0, -1), (1, 0), (-1, 0)])
    outcomes = set()
    for _ in range(300):
        agents = int(rng.integers(2, 6))
        cells = rng.choice(16, size=agents, replace=False)
        paths = []
        for cell in cells:
            path = [(int(cell // 4), int(cell % 4))]
            for _ in range(int(rng.integers(0, 6))):
                step = moves[rng.integers(len(moves))]
                row, col = np.clip(np.add(path[-1], step), 0, 3)
                path.append((int(row), int(col)))
            paths.append(path)
        report = validate_paths(np.zeros((4, 4), dtype=bool), [p[0] for p in paths], [p[-1] for p in paths], paths)
        expected = _reference_conflict(paths)
        outcomes.add(expected)
        assert report.valid == (expected == ""), (paths, report.reason)
        if expected:
            # Both kinds may occur in one plan; the reported one must be present.
            assert ("collide" in report.reason) or ("swaps" in report.reason)
        else:
            assert report.agents_at_goal == agents and report.soc == sum_of_costs(paths, [p[-1] for p in paths])
    assert outcomes == {"", "collide", "swaps"}


def test_moves_decode_to_the_same_plan_as_readable_paths():
    xy_paths = [[[0, 0], [1, 0], [1, 1], [1, 1]], [[2, 2], [2, 1]]]
    readable = SolverResult(solver="s", status="solved", num_agents=2, cpu_seconds=0, agents_at_goal=2, paths=xy_paths)
    compact = SolverResult(
        solver="s", status="solved", num_agents=2, cpu_seconds=0, agents_at_goal=2,
        path_moves=PathMoves(starts=[(0, 0), (2, 2)], moves=["rdw", "u"]),
    )  # fmt: skip
    assert np.array_equal(readable.positions_row_col(), compact.positions_row_col())
    assert [p.tolist() for p in compact.paths_row_col()] == [[[0, 0], [0, 1], [1, 1], [1, 1]], [[2, 2], [1, 2]]]
    with pytest.raises(ValueError, match="not both"):
        SolverResult(solver="s", status="solved", num_agents=2, cpu_seconds=0, agents_at_goal=2, paths=xy_paths,
                     path_moves=compact.path_moves)  # fmt: skip
