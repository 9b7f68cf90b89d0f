"""Measures and archive cells of given map files under an experiment config (`qdmapper measure`)."""

import csv
import io
from dataclasses import dataclass
from pathlib import Path

from services._config import MAX_MAP_SIDE, ExperimentConfig
from services._experiment_runner import build_measure_set
from services._search import archive_cells
from services._settings import Settings
from services._validation import read_map_file

# The measures whose cost grows much faster than the free cells: Brandes' betweenness runs a BFS from every free cell,
# the path-end count holds Floyd-Warshall's dense (free cells)^2 matrices, lambda2 factorises the sparse Laplacian.
# They take maps of at most MAX_MAP_SIDE a side, as experiments and validations do; the tile and WL measures are linear
# in the cells and measure any size (the 512x512 MovingAI mazes among them).
ALL_PAIRS_MEASURES = frozenset({"betweenness_std", "penultimate_count_std", "lambda2"})


@dataclass(frozen=True)
class MapMeasurement:
    """One map's measures (in the config's order) and its archive cell (grid indices)."""

    map: str
    values: tuple[float, ...]
    cell: tuple[int, ...]

    @property
    def cell_name(self) -> str:
        """Grid indices joined by ``_``, as the paper's released files are named (e.g. ``18_50``)."""
        return "_".join(str(i) for i in self.cell)


class MapMeasurer:
    """Computes a config's measures and archive cells for map files.

    Parameters
    ----------
    config : ExperimentConfig
        Its ``measures`` section (names, ranges, bins, tile reference); an ``agents``
        measure is not a property of a map and is refused.
    settings : Settings
        Where the padded tile KL and WL KL find their reference maps.
    """

    def __init__(self, config: ExperimentConfig, settings: Settings) -> None:
        if any(m.name == "agents" for m in config.measures):
            raise ValueError("the 'agents' measure belongs to instances, not to a map: this config cannot measure map files")
        self.config = config
        self.names = tuple(m.name for m in config.measures)
        self._size_limited = tuple(name for name in self.names if name in ALL_PAIRS_MEASURES)
        self._measures = build_measure_set(config, settings)

    def measure(self, path: str | Path) -> MapMeasurement:
        """Measure one MovingAI ``.map`` or released ``.json`` map.

        Raises
        ------
        ValueError
            If it cannot be read, is under 3x3, or is over MAX_MAP_SIDE a side for an
            all-pairs measure of the config.
        """
        try:
            _, obstacles = read_map_file(Path(path))
        except (OSError, KeyError, TypeError, ValueError) as error:
            raise ValueError(f"cannot read map {path}: {error}") from error
        height, width = obstacles.shape
        if height < 3 or width < 3:
            raise ValueError(f"map {path} is {height}x{width}; the measures need at least 3x3")
        if self._size_limited and max(height, width) > MAX_MAP_SIDE:
            message = f"map {path} is {height}x{width}; {', '.join(self._size_limited)} take at most {MAX_MAP_SIDE} a side"
            raise ValueError(f"{message} (their cost grows much faster than the free cells)")
        values = self._measures.compute(obstacles)
        cell = archive_cells(self.config, values[None])[0]
        return MapMeasurement(str(path), tuple(float(v) for v in values), tuple(int(i) for i in cell))

    def csv(self, measurements: list[MapMeasurement]) -> str:
        """CSV with columns ``map``, one per measure, and ``cell``."""
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(["map", *self.names, "cell"])
        for m in measurements:
            writer.writerow([m.map, *(repr(v) for v in m.values), m.cell_name])
        return buffer.getvalue()


def measure_maps(config: ExperimentConfig, paths: list[str | Path], settings: Settings) -> str:
    """The CSV of ``qdmapper measure``: every map's measures and cell under ``config``."""
    measurer = MapMeasurer(config, settings)
    return measurer.csv([measurer.measure(path) for path in paths])
