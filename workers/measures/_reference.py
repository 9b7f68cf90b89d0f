"""The maze reference distributions the KL measures compare a map against."""

import functools
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mapf import read_map
from workers.measures._mazes import HORIZONTAL_BIAS, NEWEST_BIAS, generate_maze
from workers.measures._tiles import PATTERN_COUNT, tile_pattern_counts
from workers.measures._wl import WL_ITERATIONS, wl_label_counts

MAZE_WIDTHS = (1, 2, 4, 8, 16, 32)
_CACHE_VERSION = 1


@dataclass(frozen=True)
class MazeReference:
    """Pooled 3x3 tile-pattern counts and WL label counts of a set of maze maps.

    Attributes
    ----------
    tile_counts : np.ndarray
        int64 counts of the 512 tile patterns over all maps.
    wl_labels, wl_counts : np.ndarray
        Sorted uint64 WL labels seen in the maps and their pooled counts.
    description : str
        Where the maps came from (for logs and results).
    """

    tile_counts: np.ndarray
    wl_labels: np.ndarray
    wl_counts: np.ndarray
    description: str

    @classmethod
    def from_maps(cls, maps: list[np.ndarray], description: str = "maps") -> "MazeReference":
        """Pool the distributions of the given obstacle arrays."""
        if not maps:
            raise ValueError("a maze reference needs at least one map")
        tiles = np.zeros(PATTERN_COUNT, dtype=np.int64)
        labels, counts = [], []
        for obstacles in maps:
            tiles += tile_pattern_counts(obstacles)
            lab, cnt = wl_label_counts(obstacles)
            labels.append(lab)
            counts.append(cnt)
        all_labels = np.concatenate(labels)
        unique, inverse = np.unique(all_labels, return_inverse=True)
        pooled = np.bincount(inverse, weights=np.concatenate(counts), minlength=unique.size)
        return cls(tiles, unique, pooled.astype(np.int64), description)

    @classmethod
    def from_folder(cls, folder: str | Path, pattern: str = "*.map") -> "MazeReference":
        """Read every MovingAI ``.map`` file matching ``pattern`` in ``folder``."""
        paths = sorted(Path(folder).glob(pattern))
        if not paths:
            raise ValueError(f"no files matching {pattern!r} in {folder}")
        return cls.from_maps([read_map(p) for p in paths], f"{len(paths)} maps from {folder}")

    @classmethod
    def generated(
        cls,
        seed: int = 0,
        size: int = 512,
        mazes_per_width: int = 2,
        widths: tuple[int, ...] = MAZE_WIDTHS,
        cache_dir: str | Path | None = None,
    ) -> "MazeReference":
        """Perfect mazes built here in the layout of MovingAI's maze512 set.

        Default: 2 mazes per corridor width (12 maps; the MovingAI set has 10 per
        width). More change the pooled tile distribution little (total variation to
        the MovingAI set 0.0126 with 2 per width, 0.0127 with 3) and cost build time.
        Built once per process for a given argument set; with ``cache_dir`` also stored
        as an ``.npz`` file there and read back by later processes.
        """
        return _generated(int(seed), int(size), int(mazes_per_width), tuple(widths), cache_dir and str(cache_dir))

    @property
    def tile_distribution(self) -> np.ndarray:
        """The pooled tile-pattern probabilities (unsmoothed)."""
        return self.tile_counts / self.tile_counts.sum()

    def wl_distributions(self, labels: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Align a map's WL histogram with the reference's: (map, reference) probabilities.

        The vocabulary is the reference's labels plus one bin for every label the
        reference never saw, so both vectors have the same fixed length.
        """
        p = np.zeros(self.wl_labels.size + 1)
        if labels.size:
            pos = np.searchsorted(self.wl_labels, labels).clip(max=max(self.wl_labels.size - 1, 0))
            known = self.wl_labels[pos] == labels if self.wl_labels.size else np.zeros(labels.size, bool)
            np.add.at(p, pos[known], counts[known])
            p[-1] = counts[~known].sum()
        q = np.append(self.wl_counts, 0).astype(np.float64)
        return p / max(p.sum(), 1), q / q.sum()


@functools.lru_cache(maxsize=8)
def _generated(
    seed: int, size: int, mazes_per_width: int, widths: tuple[int, ...], cache_dir: str | None
) -> MazeReference:
    key = json.dumps(
        [_CACHE_VERSION, seed, size, mazes_per_width, widths, NEWEST_BIAS, HORIZONTAL_BIAS, WL_ITERATIONS]
    )
    path = None
    if cache_dir is not None:
        digest = hashlib.sha256(key.encode()).hexdigest()[:16]
        path = Path(cache_dir) / f"maze-reference-{digest}.npz"
        if path.exists():
            data = np.load(path)
            return MazeReference(data["tiles"], data["labels"], data["counts"], str(data["description"]))
    rng = np.random.default_rng(seed)
    mazes = [generate_maze(size, w, rng) for w in widths for _ in range(mazes_per_width)]
    description = f"{len(mazes)} generated {size}x{size} perfect mazes, widths {list(widths)}, seed {seed}"
    reference = MazeReference.from_maps(mazes, description)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, tiles=reference.tile_counts, labels=reference.wl_labels,
                 counts=reference.wl_counts, description=np.array(description))
        tmp.replace(path)  # atomic: concurrent workers never read a half-written file
    return reference
