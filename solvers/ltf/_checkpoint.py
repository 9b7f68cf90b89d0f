"""Finding, reading and checking official Learn-to-Follow checkpoints (config.json + .pth)."""

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

WEIGHTS_ENV_VAR = "QDMAPPER_LTF_WEIGHTS"

# The action order the policy was trained with: (d_row, d_col) of wait, up, down, left, right.
TRAINED_MOVES = ((0, 0), (-1, 0), (1, 0), (0, -1), (0, 1))

# Globals the official checkpoints pickle besides tensors (best_performance is a numpy
# scalar); allow-listed so that torch.load can stay in its safe weights_only mode.
_NUMPY_SAFE_GLOBALS = [
    (np._core.multiarray.scalar, "numpy.core.multiarray.scalar"),
    np._core.multiarray.scalar,
    np.dtype,
    type(np.dtype(np.float64)),
    type(np.dtype(np.float32)),
    type(np.dtype(np.int64)),
    type(np.dtype(np.int32)),
]


class WeightsError(RuntimeError):
    """Weights that are missing, unreadable, or do not fit the network of their config."""


@dataclass(frozen=True)
class FollowerConfig:
    """The hyper-parameters of a Follower policy that inference needs, from config.json.

    Attributes
    ----------
    num_filters : int
        Channels of every convolution (Follower 64, FollowerLite 8).
    num_res_blocks : int
        Residual blocks after the stem convolution (Follower 8, FollowerLite 1).
    extra_fc : bool
        Whether a linear layer + activation follows the convolutions (Follower).
    hidden_size : int
        Width of that linear layer (Follower 512).
    use_rnn : bool
        Whether a GRU core follows the encoder (Follower).
    rnn_size : int
        GRU hidden size (Follower 256).
    activation : str
        "ReLU", "ELU" or "Mish".
    network_input_radius : int
        Radius r of the (2r+1)^2 window the network sees (Follower 5, FollowerLite 3).
    obs_radius : int
        Radius of the environment's observation window, used for the guide path and
        the dynamic costs (5 for both released models).
    use_static_cost, use_dynamic_cost, reset_dynamic_cost : bool
        Guide-path planner switches.
    """

    num_filters: int
    num_res_blocks: int
    extra_fc: bool
    hidden_size: int
    use_rnn: bool
    rnn_size: int
    activation: str
    network_input_radius: int
    obs_radius: int
    use_static_cost: bool
    use_dynamic_cost: bool
    reset_dynamic_cost: bool

    @property
    def architecture(self) -> str:
        """A short human-readable summary, e.g. "64 filters, 8 blocks, fc 512, GRU 256"."""
        parts = [f"{self.num_filters} filters", f"{self.num_res_blocks} blocks"]
        if self.extra_fc:
            parts.append(f"fc {self.hidden_size}")
        if self.use_rnn:
            parts.append(f"GRU {self.rnn_size}")
        return ", ".join(parts) + f", input radius {self.network_input_radius}"

    @classmethod
    def from_dict(cls, raw: dict) -> "FollowerConfig":
        """Read the fields inference needs from a parsed config.json.

        Raises
        ------
        WeightsError
            When a field is missing or names an architecture this package does not build.
        """
        try:
            encoder = raw["encoder"]
            preprocessing = raw["preprocessing"]
            grid_config = raw["environment"]["grid_config"]
            config = cls(
                num_filters=int(encoder["num_filters"]),
                num_res_blocks=int(encoder["num_res_blocks"]),
                extra_fc=bool(encoder.get("extra_fc_layers", 0)),
                hidden_size=int(encoder.get("hidden_size", 0)),
                use_rnn=bool(raw.get("use_rnn", False)),
                rnn_size=int(raw.get("rnn_size", 0)),
                activation=str(encoder.get("activation_func", "ReLU")),
                network_input_radius=int(preprocessing["network_input_radius"]),
                obs_radius=int(grid_config.get("obs_radius", 5)),
                use_static_cost=bool(preprocessing.get("use_static_cost", True)),
                use_dynamic_cost=bool(preprocessing.get("use_dynamic_cost", True)),
                reset_dynamic_cost=bool(preprocessing.get("reset_dynamic_cost", True)),
            )
        except (KeyError, TypeError, ValueError) as error:
            raise WeightsError(f"config.json lacks a field Follower needs: {error!r}") from error
        _check_supported(raw, config)
        return config


def _check_supported(raw: dict, config: FollowerConfig) -> None:
    """Refuse configs whose network or environment differ from what this package builds."""
    problems = []
    if config.activation not in ("ReLU", "ELU", "Mish"):
        problems.append(f"activation {config.activation!r}")
    if config.use_rnn and str(raw.get("rnn_type", "gru")).lower() != "gru":
        problems.append(f"rnn_type {raw.get('rnn_type')!r} (only gru)")
    if config.use_rnn and int(raw.get("rnn_num_layers", 1)) != 1:
        problems.append(f"rnn_num_layers {raw.get('rnn_num_layers')} (only 1)")
    if raw.get("decoder_mlp_layers"):
        problems.append(f"decoder_mlp_layers {raw.get('decoder_mlp_layers')} (only [])")
    if not raw.get("actor_critic_share_weights", True):
        problems.append("separate actor and critic weights")
    moves = raw.get("environment", {}).get("grid_config", {}).get("MOVES")
    if moves is not None and tuple(tuple(move) for move in moves) != TRAINED_MOVES:
        problems.append(f"action set {moves}")
    if not 0 < config.network_input_radius <= config.obs_radius:
        problems.append(f"network_input_radius {config.network_input_radius} > obs_radius")
    if problems:
        raise WeightsError("unsupported Follower configuration: " + "; ".join(problems))


@dataclass(frozen=True)
class FollowerWeights:
    """A checkpoint read from disk: its config and its model state_dict (CPU tensors)."""

    directory: Path
    checkpoint: Path
    config: FollowerConfig
    state_dict: dict[str, torch.Tensor]


def resolve_weights_dir(flag_value: str | None) -> Path:
    """The weights directory from the --weights flag, else from $QDMAPPER_LTF_WEIGHTS.

    Raises
    ------
    WeightsError
        When neither names a directory.
    """
    value = flag_value or os.environ.get(WEIGHTS_ENV_VAR)
    if not value:
        raise WeightsError(
            f"no Follower weights: pass --weights DIR or set {WEIGHTS_ENV_VAR} to a directory "
            "holding config.json and a checkpoint .pth (official Learn-to-Follow release)"
        )
    directory = Path(value)
    if not directory.is_dir():
        raise WeightsError(f"Follower weights directory {directory} does not exist")
    return directory


def find_checkpoint(directory: Path) -> Path:
    """The checkpoint file of a weights directory.

    Looks for ``*.pth`` beside config.json, then in ``checkpoint_p0/`` (the layout of the
    official repository); of several, the last by name is the latest (names carry the
    zero-padded training step).
    """
    for folder in (directory, directory / "checkpoint_p0"):
        candidates = sorted(folder.glob("*.pth"))
        if candidates:
            return candidates[-1]
    raise WeightsError(f"no checkpoint .pth in {directory} or {directory / 'checkpoint_p0'}")


def read_config(directory: Path) -> FollowerConfig:
    """Parse ``directory/config.json`` into a FollowerConfig."""
    path = directory / "config.json"
    try:
        raw = json.loads(path.read_text())
    except FileNotFoundError as error:
        raise WeightsError(f"no config.json in {directory}") from error
    except (OSError, ValueError) as error:
        raise WeightsError(f"cannot read {path}: {error}") from error
    if not isinstance(raw, dict):
        raise WeightsError(f"{path} is not a JSON object")
    return FollowerConfig.from_dict(raw)


def read_state_dict(checkpoint: Path) -> dict[str, torch.Tensor]:
    """The "model" state_dict of a sample-factory checkpoint, loaded onto the CPU.

    Uses torch's safe weights-only unpickler with the numpy globals the official files
    need; accepts a bare state_dict too.
    """
    try:
        with torch.serialization.safe_globals(_NUMPY_SAFE_GLOBALS):
            loaded = torch.load(checkpoint, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises many types for corrupt or foreign files
        raise WeightsError(f"cannot load checkpoint {checkpoint}: {error}") from error
    state = loaded.get("model", loaded) if isinstance(loaded, dict) else None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise WeightsError(f"{checkpoint} holds no model state_dict")
    return {key: value.float() for key, value in state.items()}


def load_weights(directory: Path) -> FollowerWeights:
    """Read config.json and the checkpoint of a weights directory."""
    config = read_config(directory)
    checkpoint = find_checkpoint(directory)
    return FollowerWeights(directory, checkpoint, config, read_state_dict(checkpoint))
