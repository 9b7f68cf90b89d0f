"""Tests of workers.measures: each map measure, the references, the measure set."""

import json
import math
import pickle

import networkx as nx
import numpy as np
import pytest

import mapf
from conftest import released_maps, shared_data
from workers.measures import (
    MEASURE_NAMES,
    TILE_REFERENCE_NAMES,
    WL_ITERATIONS,
    MazeReference,
    MeasureSet,
    TileReference,
    betweenness_centrality,
    entropy,
    generate_maze,
    interior_pattern_counts,
    kl_divergence,
    lambda2,
    make_measure,
    maze_reference_distribution,
    normalise,
    paper_kl_divergence,
    penultimate_count_std,
    tile_pattern_counts,
    wl_label_counts,
)


def grid_graph(obstacles: np.ndarray) -> tuple[nx.Graph, list]:
    graph = nx.grid_2d_graph(*obstacles.shape)
    graph.remove_nodes_from([tuple(int(x) for x in cell) for cell in np.argwhere(obstacles)])
    return graph, sorted(graph.nodes())


def random_map(size: int, density: float, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).random((size, size)) < density


@pytest.fixture(scope="module")
def small_reference() -> MazeReference:
    rng = np.random.default_rng(7)
    return MazeReference.from_maps([generate_maze(64, w, rng) for w in (1, 2, 4)], "test mazes")


# --- tile patterns -------------------------------------------------------------------


def test_tile_patterns_of_a_free_3x3_map_counted_by_hand():
    counts = tile_pattern_counts(np.zeros((3, 3), dtype=bool))
    assert counts.sum() == 9
    # Bit 3*dr + dc is window cell (dr, dc); outside the map counts as obstacle.
    top, left, bottom, right = 1 + 2 + 4, 1 + 8 + 64, 64 + 128 + 256, 4 + 32 + 256
    expected = {
        0: 1,  # centre: all free
        top: 1, bottom: 1, left: 1, right: 1,  # edge middles
        top | left: 1, top | right: 1, bottom | left: 1, bottom | right: 1,  # corners
    }
    assert {int(i): int(c) for i, c in enumerate(counts) if c} == expected


def test_tile_pattern_ids_follow_the_bit_order():
    obstacles = np.zeros((3, 3), dtype=bool)
    obstacles[0, 2] = True  # top-right of the centre's window: bit 2
    counts = tile_pattern_counts(obstacles)
    centre_window = 1 << 2
    assert counts[centre_window] == 1
    assert tile_pattern_counts(np.ones((1, 1), dtype=bool))[511] == 1


def test_entropy_of_one_pattern_and_of_two_equal_patterns():
    assert entropy(normalise(tile_pattern_counts(np.ones((6, 5), dtype=bool)))) == 0.0
    # A 1x2 free map: two different patterns, one each.
    assert entropy(normalise(tile_pattern_counts(np.zeros((1, 2), dtype=bool)))) == pytest.approx(math.log(2))


def test_paper_entropy_is_base_512_of_the_raw_interior_counts():
    assert make_measure("tile_entropy")(np.ones((6, 5), dtype=bool)) == 0.0
    # A 3x4 map has two interior windows; make them differ: 2 patterns, 1 each.
    obstacles = np.zeros((3, 4), dtype=bool)
    obstacles[0, 0] = True
    assert make_measure("tile_entropy")(obstacles) == pytest.approx(math.log(2) / math.log(512))


# --- the paper's tile patterns and KL ----------------------------------------------------


def test_interior_patterns_read_row_by_row_with_the_top_left_most_significant():
    counts = interior_pattern_counts(np.zeros((32, 32), dtype=bool))
    assert counts.sum() == 900 and counts[0] == 900  # (H - 2) x (W - 2) windows, no padding
    assert interior_pattern_counts(np.ones((3, 3), dtype=bool))[511] == 1
    for (row, col), bit in (((0, 0), 8), ((0, 2), 6), ((1, 1), 4), ((2, 0), 2), ((2, 2), 0)):
        window = np.zeros((3, 3), dtype=bool)
        window[row, col] = True
        assert interior_pattern_counts(window)[1 << bit] == 1
    with pytest.raises(ValueError, match="no 3x3 window"):
        interior_pattern_counts(np.zeros((2, 5), dtype=bool))


def test_paper_kl_by_hand_and_against_a_reference_of_the_map_itself():
    # A map with patterns 0 and 256 (top-left only) once each; q puts 0.9 on 0 and the
    # rest evenly: KL = sum p log(p / q) / ln 512 with p floored at 1e-12 elsewhere.
    obstacles = np.zeros((3, 4), dtype=bool)
    obstacles[0, 0] = True
    q = np.full(512, 0.1 / 511)
    q[0] = 0.9
    p = np.full(512, 1e-12)
    p[[0, 256]] += 0.5
    p /= p.sum()
    expected = float(np.sum(p * np.log(p / q)) / math.log(512))
    counts = interior_pattern_counts(obstacles)
    assert paper_kl_divergence(counts, q) == pytest.approx(expected, rel=1e-12)
    own = maze_reference_distribution([obstacles])
    assert paper_kl_divergence(counts, own) == pytest.approx(0, abs=1e-9)
    assert make_measure("tile_kl", tile_reference=TileReference("own", own, "test"))(obstacles) == pytest.approx(0, abs=1e-9)


def test_shipped_references_are_the_authors_vectors():
    data = shared_data() / "qdmapper-reference"
    for name in TILE_REFERENCE_NAMES:
        authors = np.asarray(json.loads((data / f"tile-reference-{name}.json").read_text())["distribution"])
        shipped = TileReference.load(name)
        assert shipped.name == name and shipped.provenance
        assert np.allclose(shipped.distribution, authors, rtol=1e-12, atol=0)
    with pytest.raises(ValueError, match="unknown tile reference"):
        TileReference.load("nope")


def test_maze_reference_is_derived_from_the_60_movingai_mazes():
    """The committed recipe on the 60 maze maps gives the shipped vector (and the authors')."""
    paths = sorted((shared_data() / "movingai-mazes").glob("maze512-*.map"))
    assert len(paths) == 60
    derived = maze_reference_distribution([mapf.read_map(path) for path in paths])
    assert np.allclose(derived, TileReference.load("maze").distribution, rtol=1e-12, atol=0)
    # Unseen patterns carry exactly the one 1e-12 floor, as in the authors' vector.
    assert np.isclose(derived.min(), 1e-12, rtol=1e-9)


# --- the padded tile KL -------------------------------------------------------------------


def test_kl_is_nonnegative_zero_on_itself_and_finite_on_disjoint_supports():
    rng = np.random.default_rng(0)
    for _ in range(20):
        p, q = normalise(rng.random(512) ** 4), normalise(rng.random(512) ** 4)
        assert kl_divergence(p, q) >= 0
        assert kl_divergence(p, p) == pytest.approx(0, abs=1e-12)
    a, b = np.zeros(512), np.zeros(512)
    a[0], b[1] = 1, 1
    value = kl_divergence(a, b)
    assert math.isfinite(value) and value > 5
    # Without smoothing it is the textbook sum p log(p / q).
    p, q = np.array([0.5, 0.5]), np.array([0.25, 0.75])
    expected = 0.5 * math.log(2) + 0.5 * math.log(0.5 / 0.75)
    assert kl_divergence(p, q, epsilon=0.0) == pytest.approx(expected)


def test_padded_tile_kl_against_a_reference_of_the_map_itself_is_zero():
    obstacles = random_map(16, 0.3, 1)
    reference = MazeReference.from_maps([obstacles])
    assert make_measure("tile_kl_padded", reference)(obstacles) == pytest.approx(0, abs=1e-12)
    assert make_measure("wl_kl", reference)(obstacles) == pytest.approx(0, abs=1e-12)
    assert make_measure("tile_kl_padded", reference)(random_map(16, 0.3, 2)) > 0


def test_kl_is_map_against_reference():
    # KL(map || reference): the map's own patterns weigh the sum.
    obstacles = np.zeros((8, 8), dtype=bool)
    reference = MazeReference.from_maps([random_map(32, 0.4, 3)])
    p = normalise(tile_pattern_counts(obstacles))
    assert make_measure("tile_kl_padded", reference)(obstacles) == pytest.approx(
        kl_divergence(p, reference.tile_distribution)
    )
    assert make_measure("tile_kl_padded", reference)(obstacles) != pytest.approx(
        kl_divergence(reference.tile_distribution, p)
    )


# --- betweenness and lambda_2 ----------------------------------------------------------


@pytest.mark.parametrize("size,density,seed", [(5, 0.0, 0), (8, 0.2, 1), (12, 0.3, 2), (16, 0.25, 3)])
def test_betweenness_matches_networkx(size, density, seed):
    obstacles = random_map(size, density, seed)
    graph, nodes = grid_graph(obstacles)
    expected = nx.betweenness_centrality(graph)
    ours = betweenness_centrality(obstacles)
    assert ours == pytest.approx([expected[v] for v in nodes], abs=1e-12)
    assert make_measure("betweenness_std")(obstacles) == pytest.approx(
        np.std([expected[v] for v in nodes]), abs=1e-12
    )


def test_betweenness_of_a_corridor_by_hand():
    # Path of 5 cells: middle cell lies on 2*2 of the 6 pairs not involving it ... in
    # networkx terms: bc(v_i) = 2 * i * (n-1-i) / ((n-1)(n-2)) counting ordered pairs.
    obstacles = np.zeros((1, 5), dtype=bool)
    expected = [2 * i * (4 - i) / (4 * 3) for i in range(5)]
    assert betweenness_centrality(obstacles) == pytest.approx(expected)


def test_betweenness_on_a_maze_with_long_paths_matches_networkx():
    obstacles = generate_maze(21, 1, np.random.default_rng(4))
    graph, nodes = grid_graph(obstacles)
    expected = nx.betweenness_centrality(graph)
    assert betweenness_centrality(obstacles) == pytest.approx([expected[v] for v in nodes], abs=1e-12)


def test_betweenness_of_a_disconnected_map_matches_networkx():
    # Pairs in different components contribute nothing; n in the normalisation is all cells.
    obstacles = random_map(14, 0.45, 6)
    graph, nodes = grid_graph(obstacles)
    assert not nx.is_connected(graph)
    expected = nx.betweenness_centrality(graph)
    assert betweenness_centrality(obstacles) == pytest.approx([expected[v] for v in nodes], abs=1e-12)


@pytest.mark.parametrize("size,density,seed", [(6, 0.1, 0), (12, 0.15, 1), (20, 0.2, 2), (24, 0.45, 3)])
def test_lambda2_matches_dense_eigenvalues(size, density, seed):
    # Small maps go through the dense solver, larger ones through sparse shift-invert.
    obstacles = random_map(size, density, seed)
    graph, nodes = grid_graph(obstacles)
    laplacian = nx.normalized_laplacian_matrix(graph, nodelist=nodes).toarray()
    expected = np.linalg.eigvalsh(laplacian)[1]
    assert lambda2(obstacles) == pytest.approx(max(expected, 0.0), abs=1e-9)


def test_lambda2_of_a_corridor_and_of_a_split_map():
    n = 100  # path graph P_n: normalised-Laplacian eigenvalues 1 - cos(pi k / (n - 1))
    assert lambda2(np.zeros((1, n), dtype=bool)) == pytest.approx(1 - math.cos(math.pi / (n - 1)), rel=1e-8)
    split = np.zeros((10, 10), dtype=bool)
    split[:, 5] = True
    assert lambda2(split) == pytest.approx(0.0, abs=1e-9)
    assert make_measure("lambda2")(np.zeros((1, n), dtype=bool)) > 0


def test_penultimate_count_std_reproduces_the_released_std_bc():
    """The authors' "std of BC" stored in the released maps that carry one (28 of 48)."""
    carrying = [released for released in released_maps() if "std_bc" in released.record]
    assert len(carrying) == 28
    for released in carrying:
        std_bc = released.record["std_bc"]
        assert penultimate_count_std(released.obstacles) == pytest.approx(std_bc, rel=1e-9), released.path
        assert make_measure("betweenness_std")(released.obstacles) != pytest.approx(std_bc, rel=1e-3)


def test_penultimate_count_std_by_hand_on_a_corridor():
    # Path of 3 cells a-b-c: pairs (a,b),(b,a),(b,c),(c,b) end after their source, (a,c)
    # and (c,a) after b: counts a 1, b 4, c 1 over 6.
    expected = np.std(np.array([1, 4, 1]) / 6)
    assert penultimate_count_std(np.zeros((1, 3), dtype=bool)) == pytest.approx(expected)
    assert penultimate_count_std(np.ones((2, 2), dtype=bool)) == 0.0


def test_lambda2_matches_networkx_spectrum_on_released_maps():
    for released in released_maps()[::12]:
        graph, _ = grid_graph(released.obstacles)
        expected = sorted(nx.normalized_laplacian_spectrum(graph))[1]
        assert lambda2(released.obstacles) == pytest.approx(expected, rel=1e-6, abs=1e-12), released.path


# --- Weisfeiler-Lehman -----------------------------------------------------------------


def test_wl_first_iteration_is_the_degree():
    corridor = np.zeros((1, 3), dtype=bool)  # degrees 1, 2, 1
    labels, counts = wl_label_counts(corridor, iterations=1)
    assert sorted(counts.tolist()) == [1, 2]
    labels3, counts3 = wl_label_counts(corridor)
    assert counts3.sum() == 3 * WL_ITERATIONS


def test_wl_histogram_is_invariant_under_rotation_and_shift():
    obstacles = random_map(14, 0.3, 5)
    base = wl_label_counts(obstacles)
    for variant in (np.rot90(obstacles), np.fliplr(obstacles), np.pad(obstacles, 2, constant_values=True)):
        labels, counts = wl_label_counts(variant)
        assert np.array_equal(labels, base[0]) and np.array_equal(counts, base[1])
    other = wl_label_counts(random_map(14, 0.3, 6))
    assert not (np.array_equal(other[0], base[0]) and np.array_equal(other[1], base[1]))


# --- mazes and the reference ----------------------------------------------------------


@pytest.mark.parametrize("width", [1, 2, 4, 8])
def test_generated_mazes_have_the_movingai_layout(width):
    maze = generate_maze(64, width, np.random.default_rng(width))
    period = width + 1
    assert maze.shape == (64, 64)
    assert maze[0].all() and maze[:, 0].all()  # wall on top and left only
    if 63 % period:  # the map is cut inside a corridor, not on a wall line
        assert not maze[-1].all() and not maze[:, -1].all()
    assert maze[::period, ::period].all()  # wall lines cross on the period
    assert not maze[1::period, 1::period].any()  # corridor cells are free
    assert mapf.is_connected(maze)
    if width == 1:  # a perfect maze: the free cells form a tree
        graph, _ = grid_graph(maze)
        assert nx.is_tree(graph)


def test_reference_from_folder_and_disk_cache(tmp_path):
    rng = np.random.default_rng(0)
    maps = [generate_maze(32, w, rng) for w in (1, 2)]
    for i, m in enumerate(maps):
        mapf.write_map(tmp_path / f"m{i}.map", m)
    from_files = MazeReference.from_folder(tmp_path)
    in_memory = MazeReference.from_maps(maps)
    assert np.array_equal(from_files.tile_counts, in_memory.tile_counts)
    assert np.array_equal(from_files.wl_counts, in_memory.wl_counts)
    with pytest.raises(ValueError, match="no files"):
        MazeReference.from_folder(tmp_path / "empty")
    cache = tmp_path / "cache"
    built = MazeReference.generated(seed=3, size=48, mazes_per_width=1, widths=(1, 2), cache_dir=cache)
    files = list(cache.glob("maze-reference-*.npz"))
    assert len(files) == 1
    stored = np.load(files[0])
    assert np.array_equal(stored["tiles"], built.tile_counts)
    assert np.array_equal(stored["labels"], built.wl_labels)
    again = MazeReference.generated(seed=3, size=48, mazes_per_width=1, widths=(1, 2), cache_dir=cache)
    assert again is built  # the per-process cache
    other = MazeReference.generated(seed=4, size=48, mazes_per_width=1, widths=(1, 2))
    assert not np.array_equal(other.tile_counts, built.tile_counts)


def total_variation(p: np.ndarray, q: np.ndarray) -> float:
    return 0.5 * float(np.abs(p - q).sum())


def test_generated_reference_matches_the_movingai_mazes():
    """The key test: the built-in reference stands in for the MovingAI maze512 set.

    Metric: total variation (TV) and smoothed KL between pooled 3x3 tile-pattern
    distributions. Thresholds: TV < 0.03 and KL < 0.005 (measured on all 60: TV 0.0126,
    KL 0.0011; two halves of the real set differ by TV 0.0013). A random 30 % map is
    far: TV > 0.5, KL > 1; a generated maze of one width is far from the pooled set.
    """
    mazes = shared_data() / "movingai-mazes"
    # Maps 0-2 of each width (18 of 60) keep the test fast; the pooled distribution of
    # any 30 of them differs from the rest by TV 0.0013 only.
    real = MazeReference.from_folder(mazes, "maze512-*-[0-2].map")
    generated = MazeReference.generated()
    tv = total_variation(generated.tile_distribution, real.tile_distribution)
    kl = kl_divergence(generated.tile_distribution, real.tile_distribution)
    assert tv < 0.03 and kl < 0.005
    noise = random_map(512, 0.3, 0)
    noise_p = normalise(tile_pattern_counts(noise))
    assert total_variation(noise_p, real.tile_distribution) > 0.5
    assert kl_divergence(noise_p, real.tile_distribution) > 1
    # The WL histograms agree too.
    p, q = real.wl_distributions(generated.wl_labels, generated.wl_counts)
    assert kl_divergence(p, q) < 0.005
    # And the measure gives nearly the same value on a map under either reference.
    obstacles = generate_maze(32, 2, np.random.default_rng(1))
    a = make_measure("tile_kl_padded", real)(obstacles)
    b = make_measure("tile_kl_padded", generated)(obstacles)
    assert abs(a - b) < 0.05 * a


# --- the measure set -------------------------------------------------------------------


def test_measure_set_computes_in_order_and_pickles(small_reference):
    names = list(MEASURE_NAMES)
    measures = MeasureSet(names, small_reference)
    obstacles = random_map(16, 0.25, 9)
    values = measures.compute(obstacles)
    assert values.shape == (len(names),) and values.dtype == np.float64
    assert values[names.index("obstacles")] == obstacles.sum()
    for name, value in zip(names, values):
        assert value == pytest.approx(make_measure(name, small_reference)(obstacles))
    clone = pickle.loads(pickle.dumps(measures))
    assert np.array_equal(clone.compute(obstacles), values)
    assert MeasureSet(["lambda2", "obstacles"]).compute(obstacles)[1] == obstacles.sum()


def test_unknown_measure_is_a_value_error():
    with pytest.raises(ValueError, match="unknown measure 'nope'"):
        MeasureSet(["obstacles", "nope"])
