"""An experiment's archive written out as a MAPF benchmark suite: .map, even .scen, index CSV."""

import csv
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mapf import ScenarioEntry, format_map, parse_map, write_scen
from services._figures import ExperimentFigures
from workers.instances import Instance, generate_even_instances, instance_to_scen_entries

if TYPE_CHECKING:
    from services._service import Coordinator

_README = """\
QD-MAPPER benchmark suite: experiment {experiment_id} ({name}), {count} maps.

maps/NAME.map                 one map per filled archive cell (MovingAI .map)
scen-even/NAME-even-K.scen    {scens} scenarios per map, "even" buckets as in the MovingAI
                              MAPF benchmark: {per_bucket} start/goal pairs per octile-distance
                              bucket floor(d / 4), in buckets 0 to B - 1, the ones every
                              scenario of the map fills with distinct starts and distinct goals
                              (a map too small for that holds the most agents it can, spread
                              evenly over all its buckets)
scen-search/NAME-search-I.scen  the instances the search evaluated the map on; the solvers ran
                              instance I with --seed search_seed + I - 1 (index.csv)
index.csv                     one row per map: cell, measures, objective, per-algorithm results, files
"""


@dataclass(frozen=True)
class EvenScenario:
    """One benchmark-style scenario: ``per_bucket`` pairs in each of the buckets it holds.

    ``per_bucket`` is None for a map too small for that: its pairs are spread evenly over
    all buckets by the round-robin deal, the far buckets running out first.
    """

    entries: list[ScenarioEntry]
    per_bucket: int | None

    @property
    def buckets(self) -> int:
        """Number of distinct buckets."""
        return len({entry.bucket for entry in self.entries})


def _by_bucket(instance: Instance, map_name: str, obstacles: np.ndarray) -> dict[int, list[ScenarioEntry]]:
    """An instance's rows grouped by bucket, in the generator's order within each."""
    kept: dict[int, list[ScenarioEntry]] = {}
    for entry in instance_to_scen_entries(instance, map_name, obstacles):
        kept.setdefault(entry.bucket, []).append(entry)
    return kept


def _filled_buckets(kept: dict[int, list[ScenarioEntry]], per_bucket: int) -> int:
    """How many buckets from 0 on hold at least ``per_bucket`` rows (the first short one ends them)."""
    count = 0
    while len(kept.get(count, ())) >= per_bucket:
        count += 1
    return count


def even_scenarios(obstacles: np.ndarray, map_name: str, count: int, per_bucket: int, seed: int) -> list[EvenScenario]:
    """``count`` even scenarios of a map, ``per_bucket`` pairs per bucket, as the benchmark has.

    The instance generator deals pairs round-robin over the buckets, so asking for
    ``per_bucket`` times the number of buckets gives ``per_bucket`` in each bucket that
    has enough pairs with unused starts and goals. Every scenario of the map keeps the
    buckets 0 to B - 1 that all of them fill (the benchmark's buckets run without a gap,
    and its scenarios of a map hold equally many agents). A map too small for that many
    distinct starts and goals gets the most agents it can hold (tried from its free cell
    count down, by tenths), spread evenly over all buckets.
    """
    rng = np.random.default_rng(seed)
    # One agent goes to the highest bucket first: that gives the number of buckets.
    wanted = per_bucket * (generate_even_instances(obstacles, 1, 1, rng)[0].buckets[0] + 1)
    agents = min(wanted, int((~np.asarray(obstacles, dtype=bool)).sum()))
    while True:
        try:
            instances = generate_even_instances(obstacles, agents, count, rng)
            break
        except ValueError:
            if agents == 1:
                raise
            agents = max(1, int(agents * 0.9))
    grouped = [_by_bucket(instance, map_name, obstacles) for instance in instances]
    # A small map, or one where not even bucket 0 is full everywhere: every pair, spread.
    buckets = min(_filled_buckets(kept, per_bucket) for kept in grouped) if agents == wanted else 0
    if buckets == 0:
        return [EvenScenario([entry for bucket in sorted(kept) for entry in kept[bucket]], None) for kept in grouped]
    return [EvenScenario([entry for bucket in range(buckets) for entry in kept[bucket][:per_bucket]], per_bucket)
            for kept in grouped]  # fmt: skip


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower() or "experiment"


class BenchmarkExporter:
    """Writes an experiment's elites as a benchmark suite a MAPF researcher can run at once.

    Parameters
    ----------
    coordinator : Coordinator
        Gives the experiment, its archive and the stored instances.
    scens : int
        Even scenarios per map (the MovingAI benchmark has 25).
    per_bucket : int
        Start/goal pairs per distance bucket (10 in the benchmark).
    seed : int
        Seed of the even scenarios (map k uses seed + its cell index).
    """

    def __init__(self, coordinator: "Coordinator", scens: int = 25, per_bucket: int = 10, seed: int = 0) -> None:
        if scens < 1 or per_bucket < 1:
            raise ValueError(f"need scens >= 1 and per_bucket >= 1, got {scens} and {per_bucket}")
        self.coordinator = coordinator
        self.scens = scens
        self.per_bucket = per_bucket
        self.seed = seed

    def export(self, experiment_id: int, folder: Path) -> Path:
        """Write maps/, scen-even/, scen-search/, index.csv and README.txt; return index.csv."""
        row = self.coordinator.experiment(experiment_id)
        config = self.coordinator.config(row)
        figures = ExperimentFigures(self.coordinator)
        folder = Path(folder)
        for sub in ("maps", "scen-even", "scen-search"):
            (folder / sub).mkdir(parents=True, exist_ok=True)
        stem = _slug(row.name)
        names = [a.name for a in config.algorithms]
        header = [
            "map", "cell", *[f"grid_{i}" for i in range(len(config.measures))], *[m.name for m in config.measures],
            "objective", "shown_value", *[f"{n}_metric" for n in names], *[f"{n}_success_rate" for n in names],
            "search_agents", "search_scens", "search_seed", "even_scens", "even_per_bucket", "even_buckets", "even_agents",
            "evaluation_id",
        ]  # fmt: skip
        pairs = sorted(self.coordinator.archive(experiment_id), key=lambda pair: -pair[0].objective)
        index = folder / "index.csv"
        with open(index, "w", newline="") as stream:
            writer = csv.writer(stream)
            writer.writerow(header)
            for cell, evaluation in pairs:
                map_name = f"{stem}-cell-{cell.cell_index}.map"
                obstacles = parse_map(evaluation.repaired_map)
                (folder / "maps" / map_name).write_text(format_map(obstacles))
                for instance in range(len(evaluation.scens)):
                    text = self.coordinator.scen_text(evaluation, instance, map_name)
                    (folder / "scen-search" / f"{map_name[:-4]}-search-{instance + 1}.scen").write_text(text)
                scenarios = even_scenarios(obstacles, map_name, self.scens, self.per_bucket, self.seed + cell.cell_index)
                for number, scenario in enumerate(scenarios, start=1):
                    write_scen(folder / "scen-even" / f"{map_name[:-4]}-even-{number}.scen", scenario.entries)
                per = evaluation.per_algorithm
                writer.writerow([
                    f"maps/{map_name}", cell.cell_index, *cell.grid_index, *cell.measures, cell.objective,
                    figures.value(config, evaluation), *[per[n]["metric"] for n in names],
                    *[per[n]["success_rate"] for n in names], evaluation.agents, len(evaluation.scens), evaluation.instance_seed,
                    len(scenarios),
                    scenarios[0].per_bucket or "", min(s.buckets for s in scenarios), min(len(s.entries) for s in scenarios), evaluation.id,
                ])  # fmt: skip
        (folder / "README.txt").write_text(
            _README.format(experiment_id=experiment_id, name=row.name, count=len(pairs), scens=self.scens, per_bucket=self.per_bucket)
        )
        return index
