"""The Follower / FollowerLite actor network in torch, with the official state_dict names."""

import torch
from torch import nn

from ltf._checkpoint import FollowerConfig, FollowerWeights, WeightsError

NUM_ACTIONS = 5
INPUT_CHANNELS = 2


def _activation(name: str) -> nn.Module:
    return {"ReLU": nn.ReLU, "ELU": nn.ELU, "Mish": nn.Mish}[name]()


class ResidualBlock(nn.Module):
    """act -> conv3x3 -> act -> conv3x3, plus a skip from the activated input.

    The official block applies its first activation in place, so the tensor its skip
    adds is the activated input, not the raw one: y = a(x) + conv2(a(conv1(a(x)))).
    Reproducing this matters (logits differ by up to 1.8 otherwise).
    """

    def __init__(self, channels: int, activation: str) -> None:
        super().__init__()
        # Indices 1 and 3 carry the weights, as in the official key names.
        self.res_block_core = nn.Sequential(
            _activation(activation),
            nn.Conv2d(channels, channels, kernel_size=3, stride=1, padding=1),
            _activation(activation),
            nn.Conv2d(channels, channels, kernel_size=3, stride=1, padding=1),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        activated = self.res_block_core[0](x)
        inner = self.res_block_core[3](self.res_block_core[2](self.res_block_core[1](activated)))
        return activated + inner


class ResnetEncoder(nn.Module):
    """Stem convolution, residual blocks, activation, flatten, optional linear layer."""

    def __init__(self, config: FollowerConfig) -> None:
        super().__init__()
        channels = config.num_filters
        side = 2 * config.network_input_radius + 1
        layers: list[nn.Module] = [nn.Conv2d(INPUT_CHANNELS, channels, kernel_size=3, stride=1, padding=1)]
        layers += [ResidualBlock(channels, config.activation) for _ in range(config.num_res_blocks)]
        layers.append(_activation(config.activation))
        self.conv_head = nn.Sequential(*layers)
        self.conv_out_size = channels * side * side
        self.out_size = self.conv_out_size
        self.extra_linear: nn.Sequential | None = None
        if config.extra_fc:
            self.extra_linear = nn.Sequential(
                nn.Linear(self.conv_out_size, config.hidden_size), _activation(config.activation)
            )
            self.out_size = config.hidden_size

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        features = self.conv_head(obs).reshape(obs.shape[0], self.conv_out_size)
        if self.extra_linear is not None:
            features = self.extra_linear(features)
        return features


class GruCore(nn.Module):
    """One GRU step per environment step; the attribute name gives the key core.core.*."""

    def __init__(self, input_size: int, hidden_size: int) -> None:
        super().__init__()
        self.core = nn.GRU(input_size, hidden_size, num_layers=1)

    def forward(self, features: torch.Tensor, hidden: torch.Tensor) -> torch.Tensor:
        output, _ = self.core(features.unsqueeze(0), hidden.unsqueeze(0))
        return output.squeeze(0)


class ActionHead(nn.Module):
    """Linear map to the 5 action logits (key action_parameterization.distribution_linear)."""

    def __init__(self, input_size: int) -> None:
        super().__init__()
        self.distribution_linear = nn.Linear(input_size, NUM_ACTIONS)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.distribution_linear(features)


class FollowerNetwork(nn.Module):
    """The shared-weights actor-critic of Learn-to-Follow, used as an actor.

    ``forward(obs, hidden)`` maps a batch of observations (N, 2, d, d) and, for the
    recurrent Follower, hidden states (N, rnn_size) to action logits (N, 5) and the new
    hidden states (an empty (N, 0) tensor for FollowerLite). The critic head is built so
    that official state_dicts load strictly; inference does not use it.
    """

    def __init__(self, config: FollowerConfig) -> None:
        super().__init__()
        self.config = config
        self.encoder = ResnetEncoder(config)
        features = self.encoder.out_size
        self.core: GruCore | None = None
        if config.use_rnn:
            self.core = GruCore(features, config.rnn_size)
            features = config.rnn_size
        self.critic_linear = nn.Linear(features, 1)
        self.action_parameterization = ActionHead(features)

    @property
    def memory_format(self) -> torch.memory_format:
        """Layout of the convolutions' tensors on the CPU.

        Channels-last reaches oneDNN's blocked kernels: Follower's 64-channel convolutions
        run 1.3x faster, FollowerLite's 8-channel ones 1.35x slower (bench_ltf.py's
        machine, one thread), so the layout follows the width.
        """
        return torch.channels_last if self.config.num_filters >= 32 else torch.contiguous_format

    @property
    def hidden_size(self) -> int:
        """Width of the per-agent recurrent state (0 without a GRU)."""
        return self.config.rnn_size if self.core is not None else 0

    def initial_hidden(self, num_agents: int) -> torch.Tensor:
        """Zero recurrent states for a fresh episode."""
        return torch.zeros(num_agents, self.hidden_size)

    def forward(self, obs: torch.Tensor, hidden: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        features = self.encoder(obs.contiguous(memory_format=self.memory_format))
        if self.core is not None:
            if hidden is None:
                hidden = self.initial_hidden(obs.shape[0])
            features = self.core(features, hidden)
            new_hidden = features
        else:
            new_hidden = features.new_zeros(obs.shape[0], 0)
        return self.action_parameterization(features), new_hidden


def _describe_mismatch(network: nn.Module, state_dict: dict[str, torch.Tensor]) -> str:
    expected = {key: tuple(value.shape) for key, value in network.state_dict().items()}
    given = {key: tuple(value.shape) for key, value in state_dict.items()}
    lines = []
    missing = sorted(set(expected) - set(given))
    unexpected = sorted(set(given) - set(expected))
    if missing:
        lines.append(f"missing keys {missing[:6]}{' ...' if len(missing) > 6 else ''}")
    if unexpected:
        lines.append(f"unexpected keys {unexpected[:6]}{' ...' if len(unexpected) > 6 else ''}")
    for key in sorted(set(expected) & set(given)):
        if expected[key] != given[key]:
            lines.append(f"{key}: checkpoint {given[key]}, config wants {expected[key]}")
    return "; ".join(lines[:8])


def build_network(config: FollowerConfig, state_dict: dict[str, torch.Tensor]) -> FollowerNetwork:
    """A network for ``config`` with ``state_dict`` loaded strictly, in eval mode.

    Raises
    ------
    WeightsError
        When keys or shapes differ from what the config describes.
    """
    network = FollowerNetwork(config)
    mismatch = _describe_mismatch(network, state_dict)
    if mismatch:
        raise WeightsError(f"checkpoint does not match its config ({config.architecture}): {mismatch}")
    network.load_state_dict(state_dict, strict=True)
    return network.to(memory_format=network.memory_format).eval()


def load_network(weights: FollowerWeights) -> FollowerNetwork:
    """The network of a loaded checkpoint directory."""
    try:
        return build_network(weights.config, weights.state_dict)
    except WeightsError as error:
        raise WeightsError(f"{weights.checkpoint}: {error}") from error


class ActionSampler:
    """Seeded sampling of actions from softmax(logits), as the trained policy acts."""

    def __init__(self, seed: int) -> None:
        self._generator = torch.Generator().manual_seed(seed)

    def sample(self, logits: torch.Tensor) -> torch.Tensor:
        """One action index per row of ``logits`` (N, 5) -> (N,) int64."""
        probabilities = torch.softmax(logits, dim=-1)
        return torch.multinomial(probabilities, 1, generator=self._generator).squeeze(1)
