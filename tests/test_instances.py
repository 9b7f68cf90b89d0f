"""Tests of workers.instances: even-bucket and far-band MAPF instance generation and .scen export."""

import collections
import heapq
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.csgraph

import mapf
from conftest import benchmark_files, released_maps
from workers.instances import Instance, band_of_agent, generate_even_instances, generate_instances, instance_to_scen_entries


def random_connected_map(size: int, density: float, seed: int) -> np.ndarray:
    """A random map whose free cells are one 4-connected component (small pockets filled)."""
    rng = np.random.default_rng(seed)
    obstacles = rng.random((size, size)) < density
    labels, count = mapf.free_components(obstacles)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return obstacles | (labels != int(np.argmax(sizes)))


def dijkstra(obstacles: np.ndarray, source: tuple[int, int], octile: bool) -> dict:
    """Independent heap Dijkstra: 4-connected, or octile with no corner cutting."""
    height, width = obstacles.shape
    steps = [(-1, 0, 1.0), (1, 0, 1.0), (0, -1, 1.0), (0, 1, 1.0)]
    if octile:
        steps += [(dr, dc, math.sqrt(2)) for dr in (-1, 1) for dc in (-1, 1)]
    dist = {source: 0.0}
    heap = [(0.0, source)]
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if d > dist[(r, c)]:
            continue
        for dr, dc, w in steps:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < height and 0 <= nc < width) or obstacles[nr, nc]:
                continue
            if dr and dc and (obstacles[r + dr, c] or obstacles[r, c + dc]):
                continue
            if d + w < dist.get((nr, nc), math.inf) - 1e-12:
                dist[(nr, nc)] = d + w
                heapq.heappush(heap, (d + w, (nr, nc)))
    return dist


@pytest.fixture(scope="module")
def map32() -> np.ndarray:
    return random_connected_map(32, 0.25, seed=3)


@pytest.fixture(scope="module")
def instances32(map32: np.ndarray) -> list[Instance]:
    return generate_even_instances(map32, num_agents=150, count=5, seed=11)


def test_starts_and_goals_are_distinct_free_and_connected(map32, instances32):
    labels, _ = mapf.free_components(map32)
    assert len(instances32) == 5
    for inst in instances32:
        assert inst.num_agents == 150
        assert len(set(inst.starts)) == 150 and len(set(inst.goals)) == 150
        cells = inst.starts + inst.goals
        assert not any(map32[r, c] for r, c in cells)
        assert len({labels[r, c] for r, c in cells}) == 1
        assert all(s != g for s, g in zip(inst.starts, inst.goals))


def test_buckets_are_balanced_and_match_distances(instances32):
    for inst in instances32:
        assert inst.buckets == tuple(int(d // 4) for d in inst.distances)
        counts = collections.Counter(inst.buckets)
        assert max(counts.values()) - min(counts.values()) <= 1 or _only_top_short(counts)
        assert min(counts) == 0 and sorted(counts) == list(range(max(counts) + 1))


def _only_top_short(counts: collections.Counter) -> bool:
    # A bucket that ran out of pairs may hold fewer; all others stay within one.
    full = [v for b, v in counts.items() if v >= max(counts.values()) - 1]
    short = [b for b, v in counts.items() if v < max(counts.values()) - 1]
    return max(full) - min(full) <= 1 and all(b >= max(counts) - 2 for b in short)


def test_balance_over_buckets_still_in_play_is_within_one():
    # An open 16x16 map: every bucket can hold far more than 30 agents' share.
    obstacles = np.zeros((16, 16), dtype=bool)
    obstacles[5:8, 5:8] = True
    inst = generate_even_instances(obstacles, num_agents=30, count=1, seed=0)[0]
    counts = collections.Counter(inst.buckets)
    top = max(counts)
    assert sorted(counts) == list(range(top + 1))
    assert max(counts.values()) - min(counts.values()) <= 1


def test_distances_match_an_independent_dijkstra(map32, instances32):
    inst = instances32[0]
    for start, goal, octile, grid in list(
        zip(inst.starts, inst.goals, inst.distances, inst.grid_distances)
    )[:25]:
        assert octile == pytest.approx(dijkstra(map32, start, octile=True)[goal], abs=1e-9)
        assert grid == dijkstra(map32, start, octile=False)[goal]
        assert grid == mapf.bfs_distances(map32, start)[goal]


def test_same_seed_same_instances_other_seed_differs(map32):
    a = generate_even_instances(map32, 50, 2, seed=5)
    b = generate_even_instances(map32, 50, 2, seed=5)
    c = generate_even_instances(map32, 50, 2, seed=6)
    assert a == b
    assert a != c
    assert a[0] != a[1]


def test_rows_are_shuffled(instances32):
    # Round-robin fills buckets top-down; after the shuffle the order is not monotone.
    buckets = instances32[0].buckets
    assert list(buckets) != sorted(buckets) and list(buckets) != sorted(buckets, reverse=True)


def test_too_few_free_cells_is_a_value_error():
    obstacles = np.ones((8, 8), dtype=bool)
    obstacles[0, :6] = False
    with pytest.raises(ValueError, match="fewer than 7 agents"):
        generate_even_instances(obstacles, num_agents=7, count=1, seed=0)


def test_only_the_largest_component_is_used():
    obstacles = np.zeros((10, 10), dtype=bool)
    obstacles[:, 3] = True  # columns 0-2 (30 cells) cut off from columns 4-9 (60 cells)
    for inst in generate_even_instances(obstacles, num_agents=20, count=3, seed=1):
        assert all(c >= 4 for _, c in inst.starts + inst.goals)


def test_scen_entries_round_trip(tmp_path, map32, instances32):
    inst = instances32[0]
    entries = instance_to_scen_entries(inst, "m.map", map32)
    path = tmp_path / "m.scen"
    mapf.write_scen(path, entries)
    back = mapf.read_scen(path)
    assert [e.start for e in back] == list(inst.starts)
    assert [e.goal for e in back] == list(inst.goals)
    assert [e.bucket for e in back] == list(inst.buckets)
    assert all(e.width == 32 and e.height == 32 and e.map_name == "m.map" for e in back)
    assert [e.optimal_length for e in back] == pytest.approx(list(inst.distances), abs=1e-7)


def _benchmark(name: str, tmp_path: Path) -> tuple[np.ndarray, list[list]]:
    files = [benchmark_files(name, tmp_path, f"even-{i}") for i in (1, 2, 3)]
    return mapf.read_map(files[0][0]), [mapf.read_scen(scen_path) for _, scen_path in files]


@pytest.mark.parametrize("name", ["random-32-32-20", "maze-32-32-2", "room-32-32-4"])
def test_octile_distance_and_buckets_agree_with_benchmark_even_scens(name, tmp_path):
    obstacles, scens = _benchmark(name, tmp_path)
    # The benchmark's optimal-length column is our octile distance, exactly.
    for entry in scens[0][:40]:
        expected = dijkstra(obstacles, entry.start, octile=True)[entry.goal]
        assert entry.optimal_length == pytest.approx(expected, abs=1e-6)
    bench_top = max(e.bucket for e in scens[0])
    agents = len(scens[0])
    ours = generate_even_instances(obstacles, num_agents=agents, count=3, seed=0)
    reachable = max(
        int(d // 4) for d in dijkstra(obstacles, scens[0][0].start, octile=True).values()
    )
    for inst in ours:
        counts = collections.Counter(inst.buckets)
        # Every bucket the benchmark fills (10 pairs each) we fill too, about evenly.
        # The benchmark stops at the first bucket its random sampling could not fill
        # (9-10 of 13 on random-32-32-20, 18-27 of 33 on maze-32-32-2); we go on to
        # the map's last reachable bucket, so there are more, smaller buckets.
        assert set(range(bench_top + 1)) <= set(counts)
        assert reachable <= max(counts)
        share = agents / len(counts)
        assert all(abs(counts[b] - share) <= 1.5 for b in range(bench_top + 1))


def test_bucket_table_matches_an_independent_dijkstra_on_every_pair():
    # The sampler draws from this table, so every pair's bucket must be exact.
    from workers.instances._graph import build_instance_graph, octile_bucket_matrix

    obstacles = random_connected_map(12, 0.3, seed=8)
    graph = build_instance_graph(obstacles)
    table = octile_bucket_matrix(graph, 4)
    cells = [tuple(int(x) for x in c) for c in graph.cells]
    for i, start in enumerate(cells):
        dist = dijkstra(obstacles, start, octile=True)
        expected = [-1 if j == i else int(math.floor(dist[g] / 4 + 1e-9)) for j, g in enumerate(cells)]
        assert table[i].tolist() == expected


def _far_pairs_by_band(obstacles: np.ndarray, divisor: int) -> tuple[list[list[tuple]], dict]:
    """The pairs longer than the longest shortest path / divisor, row-major, in the generator's five bands."""
    cells = [tuple(int(v) for v in cell) for cell in np.argwhere(~obstacles)]  # row-major
    grid = {cell: dijkstra(obstacles, cell, octile=False) for cell in cells}
    longest = max(max(row.values()) for row in grid.values())
    far = [(s, g) for s in cells for g in cells if grid[s][g] > longest / divisor]
    return [list(band) for band in np.array_split(np.array(far, dtype=object), 5)], grid


def test_far_band_pairs_are_far_distinct_and_dealt_band_by_band(map32):
    bands, grid = _far_pairs_by_band(map32, 4)
    band_of = {(tuple(s), tuple(g)): index for index, band in enumerate(bands) for s, g in band}
    for instance in generate_instances("far-bands", map32, 10, 3, seed=5):
        pairs = list(zip(instance.starts, instance.goals))
        assert len(set(instance.starts)) == len(set(instance.goals)) == 10
        assert all(pair in band_of for pair in pairs)  # every pair is far: no draw was refused 15 times
        # Two refusals would send a draw to the next band; few agents on a large map see none.
        assert [band_of[pair] for pair in pairs] == [0, 0, 0, 1, 1, 2, 2, 3, 3, 4]
        assert list(instance.grid_distances) == [grid[s][g] for s, g in pairs]
        assert list(instance.buckets) == [int(d // 4 + 1e-9) for d in instance.distances]


def test_band_shares_are_the_authors():
    assert [band_of_agent(agent, 50) for agent in range(50)] == [0] * 11 + [1] * 10 + [2] * 10 + [3] * 10 + [4] * 9
    assert [band_of_agent(agent, 3) for agent in range(3)] == [0, 0, 1]


def _grid_distances(obstacles: np.ndarray) -> tuple[dict[tuple[int, int], int], np.ndarray]:
    """The row-major number of each free (row, col) cell and the cells' 4-connected distances by those
    numbers, by scipy's BFS (-1: unreachable)."""
    cells = [tuple(int(v) for v in cell) for cell in np.argwhere(~obstacles)]
    number = {cell: index for index, cell in enumerate(cells)}
    edges = [(number[r, c], number[r + dr, c + dc]) for r, c in cells for dr, dc in ((0, 1), (1, 0))
             if (r + dr, c + dc) in number]  # fmt: skip
    rows, cols = np.array(edges).T
    adjacency = scipy.sparse.coo_matrix((np.ones(rows.size), (rows, cols)), shape=(len(cells), len(cells)))
    distances = scipy.sparse.csgraph.shortest_path(adjacency, directed=False, unweighted=True)
    return number, np.where(np.isinf(distances), -1, distances).astype(int)


def _released_maps():
    """Each released map, the number of each of its free (row, col) cells and the cells' 4-connected
    distances (as _grid_distances), and each stored instance's (start, goal) pairs as those numbers."""
    for released in released_maps():
        number, grid = _grid_distances(released.obstacles)
        pairs = [[(number[start], number[goal]) for start, goal in zip(*released.instance(instance))]
                 for instance in range(len(released.record["start"]))]  # fmt: skip
        yield released, number, grid, pairs


def test_the_released_maps_stored_instances_follow_the_far_band_rule():
    """The authors' 240 stored instances: far pairs band by band (or the next band) until the fallback, whose
    pairs are all above an eighth; distinct starts and goals; the commonest band count the one of band_of_agent."""
    counts = collections.Counter()
    placed = [0, 0]  # agents in their band or the next, agents looked at
    for released, cell_number, grid, instances in _released_maps():
        longest = grid.max()
        far = np.flatnonzero(grid > longest / 4)  # row-major (start, goal) numbers
        band_ends = np.cumsum([part.size for part in np.array_split(far, 5)])
        for pairs in instances:
            agents = len(pairs)
            assert len({s for s, _ in pairs}) == len({g for _, g in pairs}) == agents, released.path.name
            assert all(grid[s, g] > longest / 8 for s, g in pairs), released.path.name
            positions = np.searchsorted(far, [s * len(cell_number) + g for s, g in pairs])
            bands = [int(np.searchsorted(band_ends, p, "right")) if grid[s, g] > longest / 4 else None
                     for p, (s, g) in zip(positions, pairs)]  # fmt: skip
            homes = [band_of_agent(agent, agents) for agent in range(agents)]
            shares = tuple(bands.count(index) for index in range(5))
            counts[agents, shares] += 1
            if shares == tuple(homes.count(index) for index in range(5)):
                assert bands == homes, released.path.name  # drawn band by band, in order
            # Until the first pair below a quarter (the fallback's, which may also be far), each
            # agent's pair is in its band or, after refusals, the next.
            before = bands[: bands.index(None)] if None in bands else bands
            placed[0] += sum(band in (home, (home + 1) % 5) for band, home in zip(before, homes))
            placed[1] += len(before)
    assert sum(counts.values()) == 240
    assert counts.most_common(1)[0][0] == (50, (11, 10, 10, 10, 9))
    assert placed[0] >= 0.95 * placed[1]  # 98.6 %: the rest are fallback draws above a quarter


def test_far_band_instances_of_the_released_maps_are_as_long_as_the_stored_ones():
    """Fresh far-band instances on the released maps against the authors' stored ones: the same mean pair
    length and share of pairs above a quarter (even instances are longer and fewer are far)."""
    lengths = collections.defaultdict(list)  # source -> [(length, longest)]
    for number, (released, cell_number, grid, instances) in enumerate(_released_maps()):
        longest = grid.max()
        for pairs in instances:
            lengths["stored"] += [(grid[s, g], longest) for s, g in pairs]
        agents = len(released.record["start"][0])
        for method in ("far-bands", "even"):
            for instance in generate_instances(method, released.obstacles, agents, 5, seed=number):
                lengths[method] += [(grid[cell_number[s], cell_number[g]], longest) for s, g in zip(instance.starts, instance.goals)]
    mean = {source: np.mean([length for length, _ in pairs]) for source, pairs in lengths.items()}
    far = {source: np.mean([length > longest / 4 for length, longest in pairs]) for source, pairs in lengths.items()}
    assert abs(mean["far-bands"] - mean["stored"]) < 0.02 * mean["stored"]  # measured 61.7 against 61.5
    assert abs(far["far-bands"] - far["stored"]) < 0.02  # 0.902 against 0.905
    assert mean["even"] > 1.08 * mean["stored"] and far["even"] < far["stored"] - 0.08  # 68.9, 0.776


def test_far_bands_draw_shorter_pairs_once_a_crowded_instance_has_refused_draws(map32):
    bands, grid = _far_pairs_by_band(map32, 4)
    far = {(tuple(s), tuple(g)) for band in bands for s, g in band}
    longest = max(max(row.values()) for row in grid.values())
    (instance,) = generate_instances("far-bands", map32, 300, 1, seed=5)
    pairs = list(zip(instance.starts, instance.goals))
    assert len(set(instance.starts)) == len(set(instance.goals)) == 300
    assert all(grid[s][g] > longest / 8 for s, g in pairs)
    assert 0 < sum(pair not in far for pair in pairs) < 300  # the later agents' pairs are the eighth's
    assert pairs[0] in far


def test_far_bands_give_every_free_cell_an_agent_when_asked(map32):
    """With as many agents as cells, random draws stall: the open pairs left are counted and one is chosen."""
    cells = {tuple(int(v) for v in cell) for cell in np.argwhere(~map32)}
    (instance,) = generate_instances("far-bands", map32, len(cells), 1, seed=5)
    assert set(instance.starts) == set(instance.goals) == cells
    assert all(s != g for s, g in zip(instance.starts, instance.goals))


def test_far_bands_repeat_for_a_seed_and_refuse_maps_too_small():
    obstacles = random_connected_map(16, 0.3, seed=1)
    assert generate_instances("far-bands", obstacles, 20, 2, seed=4) == generate_instances("far-bands", obstacles, 20, 2, seed=4)
    assert generate_instances("far-bands", obstacles, 20, 2, seed=4) != generate_instances("far-bands", obstacles, 20, 2, seed=5)
    with pytest.raises(ValueError, match="fewer than 300 agents"):
        generate_instances("far-bands", obstacles, 300, 1, seed=0)
    with pytest.raises(ValueError, match="unknown instance method"):
        generate_instances("uneven", obstacles, 2, 1, seed=0)
