"""Learn-to-Follow (Follower, Skrynnik et al., AAAI 2024) as a QD-MAPPER solver: torch inference of the official checkpoints."""

from ltf._checkpoint import (
    WEIGHTS_ENV_VAR,
    FollowerConfig,
    FollowerWeights,
    WeightsError,
    find_checkpoint,
    load_weights,
    read_config,
    read_state_dict,
    resolve_weights_dir,
)
from ltf._collisions import MOVES, SoftCollisionRule
from ltf._environment import EpisodeResult, FollowerSolver
from ltf._guide import GuidePaths, GuidePlanner, StaticField, static_costs
from ltf._network import NUM_ACTIONS, ActionSampler, FollowerNetwork, build_network, load_network
from ltf._observation import ObservationBuilder

__all__ = [
    "MOVES",
    "NUM_ACTIONS",
    "WEIGHTS_ENV_VAR",
    "ActionSampler",
    "EpisodeResult",
    "FollowerConfig",
    "FollowerNetwork",
    "FollowerSolver",
    "FollowerWeights",
    "GuidePaths",
    "GuidePlanner",
    "ObservationBuilder",
    "SoftCollisionRule",
    "StaticField",
    "WeightsError",
    "build_network",
    "find_checkpoint",
    "load_network",
    "load_weights",
    "read_config",
    "read_state_dict",
    "resolve_weights_dir",
    "static_costs",
]
