"""Tests of services._search: CMA-MAE and CMA-ME ask/tell, checkpoints, edge cells, clipping, kernel cache."""

import textwrap

import numpy as np
import pytest

from conftest import run_python
from services import ExperimentConfig, MapSearch, archive_cells, clipping_summary

DIM = 12


def config(algorithm: str, **search) -> ExperimentConfig:
    return ExperimentConfig(
        name="search-test",
        seed=3,
        algorithms=[{"name": "pibt"}],
        search={"algorithm": algorithm, "emitters": 2, "batch_size": 4, "es": "sep_cma_es", **search},
        measures=[{"name": "obstacles", "low": 307, "high": 717, "bins": 80},
                  {"name": "tile_kl", "low": 0.0, "high": 1.0, "bins": 80}],
    )


def evaluate(solutions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A deterministic stand-in for the map pipeline: objective and measures of a vector."""
    objectives = 1.0 + np.tanh(solutions[:, 0])
    measures = np.stack([512 + 300 * np.tanh(solutions[:, 1]), 0.5 + np.tanh(solutions[:, 2])], axis=1)
    return objectives, measures


def step(search: MapSearch, succeeded: np.ndarray | None = None) -> np.ndarray:
    solutions = search.ask()
    objectives, measures = evaluate(solutions)
    ok = np.ones(len(solutions), bool) if succeeded is None else succeeded
    search.tell(solutions, np.where(ok, objectives, np.nan), np.where(ok[:, None], measures, np.nan), ok,
                np.arange(len(solutions)) + 100 * search.iteration)
    return solutions


@pytest.mark.parametrize("algorithm", ["cma-mae", "cma-me"])
def test_ask_tell_checkpoint_round_trip_continues_identically(algorithm, tmp_path):
    search = MapSearch(config(algorithm), DIM)
    first = search.ask()
    assert first.shape == (8, DIM) and np.all(first[:, :] != 0)
    with pytest.raises(RuntimeError, match="twice"):
        search.ask()
    # A checkpoint may hold asked batches (the runner saves between rounds, asks pending).
    search.save(tmp_path / "mid.pkl")
    assert np.array_equal(MapSearch.load(tmp_path / "mid.pkl").pending(0), search.pending(0))
    objectives, measures = evaluate(first)
    search.tell(first, objectives, measures, np.ones(8, bool), np.arange(8))
    for _ in range(3):
        step(search)
    path = tmp_path / "search.pkl"
    search.save(path)
    restored = MapSearch.load(path)
    assert restored.iteration == search.iteration == 4
    for _ in range(3):
        a, b = step(search), step(restored)
        assert np.array_equal(a, b)
    assert np.array_equal(search.elites()["evaluation_id"], restored.elites()["evaluation_id"])
    assert restored.stats() == search.stats()
    with pytest.raises(RuntimeError, match="without ask"):
        restored.tell(a, *evaluate(a), np.ones(8, bool), np.arange(8))


@pytest.mark.filterwarnings("error::RuntimeWarning")  # the emitters' own arithmetic stays finite
def test_failed_evaluations_never_enter_either_archive():
    for algorithm in ("cma-mae", "cma-me"):
        search = MapSearch(config(algorithm), DIM)
        step(search, succeeded=np.zeros(8, bool))
        assert search.stats().filled == 0 and len(search.archive) == 0
        step(search, succeeded=np.arange(8) < 3)
        assert 1 <= search.stats().filled <= 3


def test_cma_me_archive_is_elitist_and_restarts_without_improvement():
    search = MapSearch(config("cma-me"), DIM)
    assert search.archive.learning_rate == 1.0 and search.archive.threshold_min == -np.inf
    # A first batch that all fails teaches nothing and restarts nothing (no elite yet).
    step(search, succeeded=np.zeros(8, bool))
    assert [e.restarts for e in search.emitters] == [0, 0]
    step(search)
    # A batch that adds nothing: every emitter restarts from an elite.
    step(search, succeeded=np.zeros(8, bool))
    assert [e.restarts for e in search.emitters] == [1, 1]


def test_cma_mae_restarts_an_emitter_whose_batch_improves_nothing():
    search = MapSearch(config("cma-mae"), DIM)
    step(search)
    solutions = search.ask()
    _, measures = evaluate(solutions)
    # Below threshold_min (0): nothing enters, though the ranking is not flat (the CMA-ES
    # itself would go on): the parent work's rule restarts on no improvement.
    search.tell(solutions, -np.arange(1.0, 9.0), measures, np.ones(8, bool), np.arange(8))
    assert [e.restarts for e in search.emitters] == [1, 1]


def test_cma_me_refuses_the_cma_mae_settings():
    with pytest.raises(ValueError, match="learning_rate apply to cma-mae only"):
        config("cma-me", learning_rate=0.05)


def test_values_beyond_an_edge_go_to_the_edge_cell_and_keep_their_value():
    cfg = config("cma-me")
    assert archive_cells(cfg, np.array([[300.0, 2.9], [717.0, -0.1], [404.0, 0.6255]])).tolist() == [
        [0, 79], [79, 0], [18, 50]]
    search = MapSearch(cfg, DIM)
    solutions = search.ask()
    measures = np.tile([404.0, 0.3], (8, 1))
    measures[0] = [404.0, 2.9]  # KL above the top: cell (18, 79), stored as 2.9
    search.tell(solutions, np.arange(8.0) + 1, measures, np.ones(8, bool), np.arange(8))
    elites = search.elites()
    top = elites["measures"][:, 1].argmax()
    assert elites["measures"][top, 1] == pytest.approx(2.9)
    assert search.result_archive.int_to_grid_index([elites["index"][top]])[0].tolist() == [18, 79]
    stats = search.stats()
    assert stats.clipped.maps == 2 and stats.clipped.clipped == 1 and stats.clipped.share == 0.5
    assert stats.evaluated_clipped.maps == 8 and stats.evaluated_clipped.share == pytest.approx(1 / 8)
    assert stats.evaluated_clipped.per_measure == {"obstacles": 0.0, "tile_kl": pytest.approx(1 / 8)}


def test_clipping_summary_counts_maps_outside_any_range():
    cfg = config("cma-mae")
    summary = clipping_summary(cfg.measures, np.array([[307, 0.5], [800, 0.5], [500, 1.2], [900, -1]]))
    assert (summary.maps, summary.clipped, summary.share) == (4, 3, 0.75)
    assert summary.per_measure == {"obstacles": 0.5, "tile_kl": 0.5}
    assert clipping_summary(cfg.measures, np.zeros((0, 2))).share == 0.0


def test_a_new_process_loads_the_evolution_strategies_kernels_from_numbas_cache():
    """pyribs compiles its evolution strategies' kernels without numba's disk cache; MapSearch
    turns it on, so that a new coordinator process loads what an earlier one (or `make
    install`) compiled instead of compiling for seconds before it sends out its first
    maps. The first process fills the cache where it is empty; the second must only load."""
    script = textwrap.dedent("""
        from services._es_kernels import es_kernels
        from services._precompile import precompile_es_kernels
        precompile_es_kernels()
        stats = [kernel.stats for kernel in es_kernels()]
        uncached = sum(entry.cache_path is None for entry in stats)
        hits = sum(sum(entry.cache_hits.values()) for entry in stats)
        misses = sum(sum(entry.cache_misses.values()) for entry in stats)
        print(len(stats), uncached, hits, misses)
    """)
    for _ in range(2):
        done = run_python(script, timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
    kernels, uncached, hits, misses = map(int, done.stdout.split()[-4:])
    assert kernels >= 6  # CMA-ES, sep-CMA-ES and LM-MA-ES each have some
    assert (uncached, misses) == (0, 0)
    assert hits >= kernels


def test_the_kernel_precompilation_runs_a_search_of_every_strategy_and_algorithm():
    # `make install` runs it on a fresh machine (its configs must pass today's checks).
    from services._precompile import precompile_es_kernels

    assert precompile_es_kernels() == 6
