"""MAPF instances on a map: the benchmark's "even" distance-bucket method, the paper's authors' far pairs in bands, or given pairs."""

from workers.instances._even import generate_even_instances
from workers.instances._far_bands import band_of_agent, generate_far_band_instances
from workers.instances._given import instance_from_pairs
from workers.instances._instance import Instance
from workers.instances._methods import INSTANCE_METHODS, InstanceMethod, generate_instances
from workers.instances._scen import instance_to_scen_entries

__all__ = [
    "Instance",
    "band_of_agent",
    "generate_even_instances",
    "generate_far_band_instances",
    "generate_instances",
    "INSTANCE_METHODS",
    "InstanceMethod",
    "instance_from_pairs",
    "instance_to_scen_entries",
]
