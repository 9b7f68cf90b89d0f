"""The coordinator's use cases (submit, inspect, cancel, archive, files, figures) for the API and CLI."""

import csv
import json
from dataclasses import replace
from pathlib import Path
import numpy as np

from mapf import format_scen, parse_map, parse_scen
from services._algorithms import BUILTIN_ALGORITHMS, AlgorithmRegistry, load_solvers_file
from services._config import ExperimentConfig
from services._figures import archive_heatmap_png, render_map_png
from services._queue import ExperimentQueue
from services._runner import ExperimentRunner, evaluation_rate
from services._settings import Settings
from services._storage import ArchiveCellRow, EvaluationRow, ExperimentRow, Store, ValidationJobRow
from services._validation import MapSource, ValidationJobs, ValidationRequest, ValidationRow, Validator


class NotFoundError(LookupError):
    """An experiment, cell or instance that does not exist."""


class ConfigProblem(ValueError):
    """A config that is well-formed but cannot run here (e.g. a solver not built)."""

    def __init__(self, location: tuple, reason: str) -> None:
        super().__init__(f"{'.'.join(str(part) for part in location)}: {reason}")
        self.location = location
        self.reason = reason


class Coordinator:
    """Everything the HTTP API and the CLI do, over one database and one job queue.

    Parameters
    ----------
    settings : Settings
        Data directory, solver directory, Ray address.
    """

    def __init__(self, settings: Settings) -> None:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        self.settings = settings
        self.store = Store(settings.database_url)
        extra = load_solvers_file(settings.solvers_file) if settings.solvers_file else ()
        self.registry = AlgorithmRegistry(settings.solver_dir, BUILTIN_ALGORITHMS + extra, settings.ltf_weights)
        self.runner = ExperimentRunner(self.store, settings, self.registry)
        self.queue = ExperimentQueue(self.store, self.runner, on_finished=self.export)
        self.validations = ValidationJobs(self.store, Validator(settings, self.registry), self.resolve_map)

    def start(self) -> None:
        """Start the background work: the experiment queue and unfinished validations."""
        self.queue.start()
        self.validations.resume_unfinished()

    def stop(self) -> None:
        """Stop the experiment queue (the running experiment is requeued)."""
        self.queue.stop()

    # -- experiments ---------------------------------------------------------------
    def check(self, config: ExperimentConfig) -> None:
        """Raise :class:`ConfigProblem` when a config cannot run on this coordinator."""
        for index, algorithm in enumerate(config.algorithms):
            problem = self.registry.problem(algorithm.name)
            if problem:
                raise ConfigProblem(("algorithms", index, "name"), problem)
        if config.objective.metric is None:
            metrics = {a.name: self.registry.info(a.name).metric for a in config.algorithms}
            if len(set(metrics.values())) > 1:
                raise ConfigProblem(("objective", "metric"), f"the algorithms' own metrics differ ({metrics}): set one")

    def submit(self, config: ExperimentConfig) -> int:
        """Queue an experiment; return its id."""
        self.check(config)
        total = config.search.iterations * config.search.maps_per_iteration
        experiment_id = self.store.add_experiment(config.name, config.model_dump_json(), total)
        self.queue.notify()
        return experiment_id

    def experiment(self, experiment_id: int) -> ExperimentRow:
        """An experiment row; NotFoundError when absent."""
        row = self.store.experiment(experiment_id)
        if row is None:
            raise NotFoundError(f"no experiment {experiment_id}")
        return row

    def progress(self, row: ExperimentRow) -> dict:
        """Status, progress, rate and ETA of an experiment, JSON-ready."""
        rate = evaluation_rate(row) if row.status == "running" else None
        remaining = max(row.evaluations_total - row.evaluations_done, 0)
        return {
            "id": row.id,
            "name": row.name,
            "status": row.status,
            "error": row.error,
            "created_at": row.created_at.isoformat(),
            "evaluations_done": row.evaluations_done,
            "evaluations_total": row.evaluations_total,
            "progress": row.evaluations_done / row.evaluations_total if row.evaluations_total else 0.0,
            "iterations_done": row.iterations_done,
            "qd_score": row.qd_score,
            "coverage": row.coverage,
            "best_objective": row.best_objective,
            "evaluations_per_second": rate,
            "eta_seconds": remaining / rate if rate else None,
            "results_dir": str(self.export_dir(row.id).resolve()) if self.export_dir(row.id).is_dir() else None,
        }

    def cancel(self, experiment_id: int) -> ExperimentRow:
        """Cancel an experiment (queued: at once; running: after the current map finishes)."""
        self.experiment(experiment_id)
        self.queue.cancel(experiment_id)
        return self.experiment(experiment_id)

    def config(self, row: ExperimentRow) -> ExperimentConfig:
        """The stored config of an experiment."""
        return ExperimentConfig.model_validate_json(row.config_json)

    # -- archive --------------------------------------------------------------------
    def archive(self, experiment_id: int) -> list[tuple[ArchiveCellRow, EvaluationRow]]:
        """The elites of an experiment with their evaluations."""
        self.experiment(experiment_id)
        return [(cell, self.store.evaluation(cell.evaluation_id)) for cell in self.store.archive_cells(experiment_id)]

    def elite(self, experiment_id: int, cell_index: int) -> tuple[ArchiveCellRow, EvaluationRow]:
        """One archive cell and its evaluation; NotFoundError when empty."""
        self.experiment(experiment_id)
        cell = self.store.archive_cell(experiment_id, cell_index)
        if cell is None:
            raise NotFoundError(f"cell {cell_index} of experiment {experiment_id} is empty")
        return cell, self.store.evaluation(cell.evaluation_id)

    def scen_text(self, evaluation: EvaluationRow, instance: int, map_name: str | None = None) -> str:
        """The `.scen` text of one instance of an evaluation, naming ``map_name`` if given."""
        scens = json.loads(evaluation.scen_json)
        if not 0 <= instance < len(scens):
            raise NotFoundError(f"instance {instance} does not exist (the map has {len(scens)})")
        if map_name is None:
            return scens[instance]
        # The .scen's map column names the map file it goes with, as benchmark files do.
        return format_scen([replace(entry, map_name=map_name) for entry in parse_scen(scens[instance])])

    def map_png(self, evaluation: EvaluationRow, instance: int | None = None) -> bytes:
        """A render of the repaired map, with one instance's starts and goals if asked."""
        obstacles = parse_map(evaluation.repaired_map)
        starts = goals = None
        if instance is not None:
            row = self.config(self.experiment(evaluation.experiment_id))
            entries = parse_scen(self.scen_text(evaluation, instance))[: evaluation.agents or row.instances.agents]
            starts, goals = [e.start for e in entries], [e.goal for e in entries]
        return render_map_png(obstacles, starts, goals, title=f"evaluation {evaluation.id}")

    def display_value(self, config: ExperimentConfig, evaluation: EvaluationRow) -> tuple[float, str, str]:
        """What a heatmap shows for a map: (value, label, colour map), yellow = hard.

        One algorithm: its mean CPU seconds (or work), or its mean success rate for RSR.
        Two: the signed difference of their metric. Rank: the target's margin or the spread.
        """
        names = [a.name for a in config.algorithms]
        metric = config.objective.metric or self.registry.info(names[0]).metric
        details = json.loads(evaluation.details_json)
        realization = config.objective.realization
        if realization == "difference":
            return details["signed_difference"], f"{metric}: {names[0]} - {names[1]}", "coolwarm"
        if realization == "rank":
            key = "margin" if config.objective.target else "spread"
            return details[key], f"{metric} hardness {key}", "viridis"
        values = json.loads(evaluation.per_algorithm_json)[names[0]]
        if metric == "rsr":
            return values["success_rate"], f"{names[0]} mean success rate", "viridis_r"
        unit = "CPU seconds (capped)" if metric == "runtime" else "work (capped)"
        return values["metric"], f"{names[0]} mean {unit}", "viridis"

    def heatmap_png(self, experiment_id: int) -> bytes:
        """The archive heatmap of an experiment."""
        row = self.experiment(experiment_id)
        config = self.config(row)
        pairs = self.archive(experiment_id)
        measures = np.array([json.loads(cell.measures_json) for cell, _ in pairs]).reshape(len(pairs), len(config.measures))
        shown = [self.display_value(config, evaluation) for _, evaluation in pairs]
        values = np.array([value for value, _, _ in shown])
        label, cmap = (shown[0][1], shown[0][2]) if shown else ("value", "viridis")
        return archive_heatmap_png(config, measures, values, label, cmap)

    # -- validation -------------------------------------------------------------------
    def resolve_map(self, source: MapSource, index: int) -> tuple[str, np.ndarray]:
        """The name and obstacles of a map to validate (an archive elite or given text)."""
        if source.map is not None:
            return source.name or f"map-{index}", parse_map(source.map)
        _, evaluation = self.elite(source.experiment_id, source.cell)
        return source.name or f"experiment-{source.experiment_id}-cell-{source.cell}", parse_map(evaluation.repaired_map)

    def submit_validation(self, request: ValidationRequest) -> int:
        """Check and start a validation job; return its id."""
        for index, algorithm in enumerate(request.algorithms):
            problem = self.registry.problem(algorithm.name)
            if problem:
                raise ConfigProblem(("algorithms", index, "name"), problem)
        for index, source in enumerate(request.maps):
            if source.map is None:
                try:
                    self.elite(source.experiment_id, source.cell)
                except NotFoundError as error:
                    raise ConfigProblem(("maps", index), str(error)) from error
        return self.validations.submit(request)

    def validation(self, job_id: int) -> ValidationJobRow:
        """A validation job; NotFoundError when absent."""
        row = self.store.validation(job_id)
        if row is None:
            raise NotFoundError(f"no validation {job_id}")
        return row

    @staticmethod
    def validation_rows(row: ValidationJobRow) -> list[ValidationRow]:
        """The report lines of a finished validation job."""
        return [ValidationRow(**line) for line in json.loads(row.report_json)]

    # -- files ------------------------------------------------------------------------
    def export_dir(self, experiment_id: int) -> Path:
        """Where an experiment's result files are written."""
        return self.settings.data_dir / "experiments" / str(experiment_id)

    def export(self, experiment_id: int, hardest: int = 5) -> Path:
        """Write heatmap.png, archive.csv and the hardest elites' .map/.scen/.png files."""
        row = self.experiment(experiment_id)
        config = self.config(row)
        folder = self.export_dir(experiment_id)
        (folder / "elites").mkdir(parents=True, exist_ok=True)
        (folder / "heatmap.png").write_bytes(self.heatmap_png(experiment_id))
        pairs = sorted(self.archive(experiment_id), key=lambda pair: -pair[0].objective)
        with open(folder / "archive.csv", "w", newline="") as stream:
            writer = csv.writer(stream)
            names = [a.name for a in config.algorithms]
            writer.writerow(
                ["cell", *[m.name for m in config.measures], "objective", "shown_value", *[f"{n}_metric" for n in names],
                 *[f"{n}_success_rate" for n in names], "evaluation_id"]
            )  # fmt: skip
            for cell, evaluation in pairs:
                shown, _, _ = self.display_value(config, evaluation)
                per = json.loads(evaluation.per_algorithm_json)
                writer.writerow(
                    [cell.cell_index, *json.loads(cell.measures_json), cell.objective, shown,
                     *[per[n]["metric"] for n in names], *[per[n]["success_rate"] for n in names], evaluation.id]
                )  # fmt: skip
        for rank, (cell, evaluation) in enumerate(pairs[:hardest]):
            stem = folder / "elites" / f"{rank + 1}-cell-{cell.cell_index}"
            stem.with_suffix(".map").write_text(evaluation.repaired_map)
            for instance in range(len(json.loads(evaluation.scen_json))):
                text = self.scen_text(evaluation, instance, stem.with_suffix(".map").name)
                Path(f"{stem}-{instance}.scen").write_text(text)
            stem.with_suffix(".png").write_bytes(self.map_png(evaluation, 0 if evaluation.scen_json != "[]" else None))
        return folder
