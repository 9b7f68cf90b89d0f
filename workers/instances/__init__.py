"""MAPF instances on a map: the benchmark's "even" distance-bucket method, or given pairs."""

from workers.instances._even import Instance, generate_even_instances
from workers.instances._given import instance_from_pairs
from workers.instances._scen import instance_to_scen_entries

__all__ = ["Instance", "generate_even_instances", "instance_from_pairs", "instance_to_scen_entries"]
