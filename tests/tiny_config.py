"""A tiny PIBT experiment config for end-to-end tests (seconds, not minutes)."""


def tiny_config(name: str = "tiny-pibt", evaluations: int = 16, **overrides) -> dict:
    """16x16 maps, 2 emitters x 4 maps, 2 instances of 20 agents, a 6x6 archive."""
    config = {
        "name": name,
        "seed": 3,
        "map": {"height": 16, "width": 16, "obstacle_bounds": [77, 179]},
        "generator": {"iterations": 20},
        "search": {"evaluations": evaluations, "emitters": 2, "batch_size": 4},
        "instances": {"count": 2, "agents": 20},
        "algorithms": [{"name": "pibt", "time_limit": 5, "makespan_limit": 300}],
        "measures": [
            {"name": "obstacles", "low": 76.8, "high": 179.2, "bins": 6},
            {"name": "tile_kl", "low": 0.0, "high": 6.0, "bins": 6},
        ],
        "repair": {"time_limit": 5},
    }
    config.update(overrides)
    return config
