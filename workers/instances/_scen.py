"""Conversion of generated instances into MovingAI scenario entries."""

import numpy as np

from mapf import ScenarioEntry
from workers.instances._instance import Instance


def instance_to_scen_entries(
    instance: Instance, map_name: str, obstacles: np.ndarray
) -> list[ScenarioEntry]:
    """Scenario rows for an instance, one per agent, in agent order.

    Parameters
    ----------
    instance : Instance
        A generated instance.
    map_name : str
        The `.map` file name the scenario refers to (second column).
    obstacles : np.ndarray
        The instance's map; gives the width and height columns.

    Returns
    -------
    list[ScenarioEntry]
        Bucket and optimal length are the instance's octile bucket and distance, as in
        the benchmark files; write them with ``mapf.write_scen``.
    """
    height, width = np.asarray(obstacles).shape
    return [
        ScenarioEntry(bucket, map_name, width, height, start, goal, length)
        for start, goal, length, bucket in zip(
            instance.starts, instance.goals, instance.distances, instance.buckets
        )
    ]
