"""Instance generation chosen by name, as a config's ``instances.method`` names it."""

from typing import Literal, get_args

import numpy as np

from workers.instances._even import generate_even_instances
from workers.instances._far_bands import generate_far_band_instances
from workers.instances._instance import Instance

InstanceMethod = Literal["even", "far-bands"]
INSTANCE_METHODS: tuple[str, ...] = get_args(InstanceMethod)


def generate_instances(method: InstanceMethod, obstacles: np.ndarray, num_agents: int, count: int,
                       seed: int | np.random.Generator) -> list[Instance]:  # fmt: skip
    """``count`` instances of ``num_agents`` agents by ``method``: "even" (the MAPF benchmark's
    buckets, :func:`generate_even_instances`) or "far-bands" (the paper's authors' rule,
    :func:`generate_far_band_instances`); ValueError as those raise it."""
    if method == "even":
        return generate_even_instances(obstacles, num_agents, count, seed)
    if method == "far-bands":
        return generate_far_band_instances(obstacles, num_agents, count, seed)
    raise ValueError(f"unknown instance method {method!r}; known: {', '.join(INSTANCE_METHODS)}")
