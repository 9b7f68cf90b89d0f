"""Neural Cellular Automaton map generators."""

from services.generator._nca import NCAGenerator, seed_map

__all__ = ["NCAGenerator", "seed_map"]
