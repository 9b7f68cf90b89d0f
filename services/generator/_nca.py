"""The NCA generator of the parent work, batched over a whole CMA-MAE batch."""

import numpy as np
import torch
from torch.nn import functional


def seed_map(height: int, width: int) -> np.ndarray:
    """The authors' seed map: all free except two side-by-side obstacles in the middle row.

    On 32 x 32 they sit at (row 16, col 15) and (row 16, col 16), where the authors put
    them. Other sizes keep the same place relative to the centre: row height // 2,
    columns width // 2 - 1 and width // 2 (e.g. (32, 31) and (32, 32) on 64 x 64; a map
    one column wide gets one obstacle).
    """
    obstacles = np.zeros((height, width), dtype=bool)
    obstacles[height // 2, max(width // 2 - 1, 0) : width // 2 + 1] = True
    return obstacles


class NCAGenerator:
    """A three-layer convolutional NCA that grows maps from a seed map.

    Layers: Conv 3x3 (T -> H) + ReLU, Conv 1x1 (H -> H) + ReLU, Conv 1x1 (H -> T) +
    Sigmoid, with biases, iterated on its own continuous output; the tile of each cell is
    the argmax over channels at the end. Channel 0 is free space, channel 1 obstacles.

    Parameters
    ----------
    iterations : int
        Number of NCA steps C.
    hidden_channels : int
        Width H of the hidden layers (32 in the parent work).
    tile_types : int
        Number of tile types T (2: free and obstacle).
    """

    def __init__(self, iterations: int = 50, hidden_channels: int = 32, tile_types: int = 2) -> None:
        self.iterations = iterations
        self.hidden_channels = hidden_channels
        self.tile_types = tile_types
        hidden, tiles = hidden_channels, tile_types
        # Shapes in state_dict order: the parameter vector is sliced in this order.
        self._shapes = [
            (hidden, tiles, 3, 3),
            (hidden,),
            (hidden, hidden, 1, 1),
            (hidden,),
            (tiles, hidden, 1, 1),
            (tiles,),
        ]

    @property
    def num_params(self) -> int:
        """Length of the parameter vector (1,730 for 2 tile types and 32 channels)."""
        return int(sum(np.prod(shape) for shape in self._shapes))

    def _batched_weights(self, params: torch.Tensor) -> list[torch.Tensor]:
        """Slice a (B, D) parameter batch into grouped-convolution weights and biases."""
        batch = params.shape[0]
        tensors, offset = [], 0
        for shape in self._shapes:
            size = int(np.prod(shape))
            chunk = params[:, offset : offset + size].reshape(batch, *shape)
            tensors.append(chunk.reshape(batch * shape[0], *shape[1:]))
            offset += size
        return tensors

    @torch.no_grad()
    def generate(self, params: np.ndarray, seed: np.ndarray) -> np.ndarray:
        """Grow one map per parameter vector.

        Parameters
        ----------
        params : np.ndarray
            Array of shape (B, num_params).
        seed : np.ndarray
            Boolean seed map of shape (height, width).

        Returns
        -------
        np.ndarray
            Boolean obstacle maps of shape (B, height, width).
        """
        params = np.atleast_2d(np.asarray(params, dtype=np.float32))
        if params.shape[1] != self.num_params:
            raise ValueError(f"expected {self.num_params} parameters, got {params.shape[1]}")
        batch = params.shape[0]
        # One torch thread, on any machine: threads split the convolutions' float sums
        # differently, so the maps would change with the core count (3 of 50 differ
        # between 1 and 2 threads), and on batches of small maps more threads only spin
        # on cores a coordinator shares with its workers (10 maps of 32x32: 2.9 CPU s
        # with 2 threads on a loaded 2-core machine, 0.29 s with 1). The process's
        # setting: the generator is the coordinator's only torch user.
        torch.set_num_threads(1)
        # A copy: the search may hand over a read-only view, which torch would share and warn about.
        w1, b1, w2, b2, w3, b3 = self._batched_weights(torch.tensor(params))
        one_hot = np.stack([~seed, seed]).astype(np.float32)
        state = torch.from_numpy(np.tile(one_hot, (batch, 1, 1)))[None]
        for _ in range(self.iterations):
            hidden = torch.relu(functional.conv2d(state, w1, b1, padding=1, groups=batch))
            hidden = torch.relu(functional.conv2d(hidden, w2, b2, groups=batch))
            state = torch.sigmoid(functional.conv2d(hidden, w3, b3, groups=batch))
        tiles = state.reshape(batch, self.tile_types, *seed.shape).argmax(dim=1)
        return (tiles == 1).numpy()

    def module(self, params: np.ndarray) -> torch.nn.Sequential:
        """One generator as a plain torch module (for inspection and tests)."""
        hidden, tiles = self.hidden_channels, self.tile_types
        network = torch.nn.Sequential(
            torch.nn.Conv2d(tiles, hidden, 3, padding=1),
            torch.nn.ReLU(),
            torch.nn.Conv2d(hidden, hidden, 1),
            torch.nn.ReLU(),
            torch.nn.Conv2d(hidden, tiles, 1),
            torch.nn.Sigmoid(),
        )
        torch.nn.utils.vector_to_parameters(torch.as_tensor(params, dtype=torch.float32), network.parameters())
        return network
