"""Tests of the NCA generator: architecture size, batching, determinism."""

import numpy as np
import torch

from services.generator import NCAGenerator, seed_map


def test_parameter_count_matches_the_parent_architecture():
    generator = NCAGenerator()
    assert generator.num_params == 1730
    module = generator.module(np.zeros(1730))
    assert sum(p.numel() for p in module.parameters()) == 1730


def test_seed_map_is_the_authors_two_obstacles_in_the_middle_row():
    assert np.argwhere(seed_map(32, 32)).tolist() == [[16, 15], [16, 16]]
    assert np.argwhere(seed_map(64, 64)).tolist() == [[32, 31], [32, 32]]
    assert np.argwhere(seed_map(7, 9)).tolist() == [[3, 3], [3, 4]]


def test_batched_generation_equals_each_network_run_alone():
    generator = NCAGenerator(iterations=20)
    params = np.random.default_rng(1).normal(0, 0.3, (6, generator.num_params))
    seed = seed_map(24, 20)
    batch = generator.generate(params, seed)
    assert batch.shape == (6, 24, 20)
    for index in range(6):
        state = torch.from_numpy(np.stack([~seed, seed]).astype(np.float32))[None]
        network = generator.module(params[index])
        with torch.no_grad():
            for _ in range(20):
                state = network(state)
        assert np.array_equal(batch[index], (state[0].argmax(0) == 1).numpy())


def test_generation_is_deterministic_and_parameters_matter():
    generator = NCAGenerator()
    params = np.random.default_rng(2).normal(0, 0.2, (3, generator.num_params))
    seed = seed_map(32, 32)
    first, second = generator.generate(params, seed), generator.generate(params, seed)
    assert np.array_equal(first, second)
    assert not np.array_equal(first[0], first[1])


def test_same_parameters_grow_any_map_size():
    generator = NCAGenerator()
    params = np.random.default_rng(3).normal(0, 0.2, (1, generator.num_params))
    assert generator.generate(params, seed_map(64, 64)).shape == (1, 64, 64)


def test_wrong_parameter_length_is_an_error():
    generator = NCAGenerator()
    try:
        generator.generate(np.zeros((1, 10)), seed_map(8, 8))
    except ValueError as error:
        assert "1730" in str(error)
    else:
        raise AssertionError("expected ValueError")


def test_read_only_parameters_grow_the_same_maps_without_a_warning():
    import warnings

    generator = NCAGenerator(iterations=5, hidden_channels=8)
    params = np.random.default_rng(3).normal(0, 0.5, (4, generator.num_params)).astype(np.float32)
    frozen = params.copy()
    frozen.setflags(write=False)  # as a search may hand its solutions over
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        maps = generator.generate(frozen, seed_map(16, 16))
    assert np.array_equal(maps, generator.generate(params, seed_map(16, 16)))


def test_maps_do_not_depend_on_torchs_thread_count():
    """Threads split the convolutions' float sums differently and the NCA's 50 steps
    amplify the difference (3 of these 50 maps changed between 1 and 2 threads), so the
    generator runs on one thread whatever the process was set to: the same parameters
    grow the same maps on any machine."""
    generator = NCAGenerator()
    params = np.random.default_rng(0).normal(0, 0.5, (50, generator.num_params))
    seed = seed_map(32, 32)
    grown = {}
    for threads in (1, 2, 4):
        torch.set_num_threads(threads)
        grown[threads] = generator.generate(params, seed)
    assert np.array_equal(grown[1], grown[2]) and np.array_equal(grown[1], grown[4])
    assert torch.get_num_threads() == 1
