"""The coordinator's use cases (submit, inspect, cancel, archive, files, figures) for the API and CLI."""

import csv
import json
import shutil
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import yaml

from mapf import format_scen, parse_map, parse_scen
from services._algorithms import BUILTIN_ALGORITHMS, AlgorithmRegistry, load_solvers_file
from services._config import MAX_UNFINISHED_EXPERIMENTS, MAX_UNFINISHED_VALIDATIONS, ExperimentConfig, StoredRecordError, read_stored
from services._environments import with_lines
from services._experiment_runner import ExperimentRunner, build_objective_rule, evaluation_rate
from services._figures import archive_heatmap_png, render_map_png
from services._memory import freeze_long_lived_objects
from services._queue import ExperimentQueue
from services._settings import Settings
from services._storage import ArchiveCellRow, EvaluationRow, ExperimentRow, JobStatus, RunRow, Store, ValidationJobRow
from services._validation import (
    MapSource,
    ValidationJobs,
    ValidationMap,
    ValidationReport,
    ValidationRequest,
    ValidationRow,
    ValidationRunner,
)
from workers import ObjectiveRule, Shown


class NotFoundError(LookupError):
    """An experiment, cell or instance that does not exist."""


class QueueFull(RuntimeError):
    """As many jobs of a kind are queued or running as the server keeps: one must end (or be cancelled) first."""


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
        self.validations = ValidationJobs(self.store, ValidationRunner(settings, self.registry), self.resolve_map)

    def start(self) -> None:
        """Start the background work: the experiment queue and unfinished validations."""
        freeze_long_lived_objects()  # a serving process: its set-up is done
        self.queue.start()
        self.validations.start()

    def stop(self) -> None:
        """Stop the experiment queue (the running experiment is requeued)."""
        self.queue.stop()

    # -- experiments ---------------------------------------------------------------
    def algorithms(self) -> list[dict]:
        """Every registered algorithm: name, metric, makespan limit, description, and why it cannot run here."""
        entries = []
        for name in self.registry.names():
            info, problem = self.registry.info(name), self.registry.problem(name)
            entries.append({"name": name, "metric": info.metric, "makespan_limit": info.makespan_limit,
                            "description": info.description, "suboptimality": info.suboptimality,
                            "available": problem is None, "problem": problem})  # fmt: skip
        return entries

    def check_algorithms(self, algorithms) -> None:
        """Raise :class:`ConfigProblem` naming the first algorithm (``AlgorithmSpec``) that cannot run here."""
        for index, algorithm in enumerate(algorithms):
            problem = self.registry.problem(algorithm.name)
            if problem:
                raise ConfigProblem(("algorithms", index, "name"), problem)
            if algorithm.suboptimality is not None and self.registry.info(algorithm.name).suboptimality is None:
                takers = ", ".join(self.registry.takes_suboptimality()) or "none here"
                reason = f"{algorithm.name} takes no suboptimality bound (algorithms that do: {takers}; cbs is EECBS with w = 1)"
                raise ConfigProblem(("algorithms", index, "suboptimality"), reason)

    def check(self, config: ExperimentConfig) -> None:
        """Raise :class:`ConfigProblem` when a config cannot run on this coordinator."""
        self.check_algorithms(config.algorithms)
        if config.objective.metric is None:
            metrics = {a.name: self.registry.info(a.name).metric for a in config.algorithms}
            if len(set(metrics.values())) > 1:
                raise ConfigProblem(("objective", "metric"), f"the algorithms' own metrics differ ({metrics}): set one")

    def submit(self, config: ExperimentConfig) -> int:
        """Queue an experiment; return its id (QueueFull past MAX_UNFINISHED_EXPERIMENTS)."""
        self.check(config)
        unfinished = self.store.unfinished_experiments()
        _check_room("experiments", len(unfinished), MAX_UNFINISHED_EXPERIMENTS)
        self._check_disk(config, unfinished)
        total = config.search.iterations * config.search.maps_per_iteration
        experiment_id = self.store.add_experiment(config.name, config.model_dump(mode="json"), total)
        self.queue.notify()
        return experiment_id

    def _check_disk(self, config: ExperimentConfig, unfinished: list[ExperimentRow]) -> None:
        """ConfigProblem at ``search.evaluations`` when the experiment may store more than the data folder's disk has free.

        "Free" is beyond the reserve the settings keep and what the ``unfinished``
        experiments may still store (the part of each not run yet). Checked at
        submission, where refusing loses nothing: an experiment that fills the disk
        fails hours into its run.
        """
        queued = sum(self._bytes_to_come(row) for row in unfinished)
        free = shutil.disk_usage(self.settings.data_dir).free - self.settings.disk_reserve - queued
        need = config.stored_bytes
        if need > free:
            jobs = f"{len(unfinished)} queued or running experiment{'s' if len(unfinished) > 1 else ''}"
            others = f", and {queued / 1e9:.2f} GB the {jobs} may still store" if queued else ""
            reason = (f"{config.search.evaluations} maps may store up to {need / 1e9:.2f} GB (maps, instances, runs and the "
                      f"search checkpoint); the data folder's disk has {max(free, 0) / 1e9:.2f} GB free beyond the "
                      f"{self.settings.disk_reserve / 1e9:.2f} GB it keeps (${Settings.VARIABLES['disk_reserve']}){others}: "
                      "evaluate fewer maps, delete finished experiments or free space")  # fmt: skip
            raise ConfigProblem(("search", "evaluations"), reason)

    def _bytes_to_come(self, row: ExperimentRow) -> int:
        """What a queued or running experiment may still store: the share of its estimate not run yet (0 if unreadable)."""
        try:
            config = self.config(row)
        except StoredRecordError:  # it will not run: it ends failed
            return 0
        left = max(row.evaluations_total - row.evaluations_done, 0) / max(row.evaluations_total, 1)
        return int(config.stored_bytes * left)

    def experiments(self) -> list[ExperimentRow]:
        """All experiments, newest first."""
        return self.store.experiments()

    def run_in_process(self, config: ExperimentConfig, export: bool = True) -> ExperimentRow:
        """Submit a config and run it to its end in this process (no queue thread, no HTTP).

        ``export`` writes the result files (heatmap, CSV, elites) as the queue does.
        """
        experiment_id = self.submit(config)
        self.store.claim_next_queued(experiment_id)
        self.runner.run(experiment_id, finalize=self.export if export else None)
        return self.experiment(experiment_id)

    def experiment(self, experiment_id: int) -> ExperimentRow:
        """An experiment row; NotFoundError when absent."""
        row = self.store.experiment(experiment_id)
        if row is None:
            raise NotFoundError(f"no experiment {experiment_id}")
        return row

    def progress(self, row: ExperimentRow) -> dict:
        """Status, progress, rate and ETA of an experiment, JSON-ready."""
        rate = evaluation_rate(row) if row.status is JobStatus.RUNNING else None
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
            "clipping": row.clipping,
            "repairs": {part: _repairs_view(tally) for part, tally in row.repair_quality.items()} if row.repair_quality else None,
            "evaluations_per_second": rate,
            "eta_seconds": remaining / rate if rate else None,
            "results_dir": str(self.export_dir(row.id).resolve()) if self.export_dir(row.id).is_dir() else None,
        }

    def cancel(self, experiment_id: int) -> ExperimentRow:
        """Cancel an experiment (queued: at once; running: after the current map finishes)."""
        self.experiment(experiment_id)
        self.queue.cancel(experiment_id)
        return self.experiment(experiment_id)

    def delete(self, experiment_id: int) -> dict:
        """Delete a finished (done, failed or cancelled) experiment: its rows, result folder and checkpoint.

        NotFoundError when absent; ``JobInUse`` (nothing deleted) while it is
        queued or running or an unfinished validation uses its maps. Returns what went:
        ``id``, ``name``, ``evaluations``, ``runs``, and ``files_left``, the files that
        could not be removed (normally none). Its id is never given out again.
        """
        deleted = self.store.delete_experiment(experiment_id)
        if deleted is None:
            raise NotFoundError(f"no experiment {experiment_id}")
        left = []
        for path in (self.export_dir(experiment_id), *self.runner.checkpoint_files(experiment_id)):
            try:
                if path.is_dir():
                    shutil.rmtree(path)
                else:
                    path.unlink(missing_ok=True)
            except OSError as error:
                left.append(f"{path}: {error.strerror}")
        return {**asdict(deleted), "files_left": left}

    def config(self, row: ExperimentRow) -> ExperimentConfig:
        """The stored config of an experiment; StoredRecordError when it no longer validates."""
        return read_stored(ExperimentConfig, row.config, f"config of experiment {row.id}")

    # -- archive --------------------------------------------------------------------
    def archive_version(self, experiment_id: int) -> int:
        """How many times the experiment's archive was rewritten (see ``Store.archive_version``); NotFoundError when absent."""
        version = self.store.archive_version(experiment_id)
        if version is None:
            raise NotFoundError(f"no experiment {experiment_id}")
        return version

    def elite_evaluation_id(self, experiment_id: int, cell_index: int) -> int:
        """The id of the evaluation that is the elite of ``cell_index`` now; NotFoundError when absent or empty.

        An elite's map, runs and instances never change, so this id versions the cell's answer.
        """
        exists, evaluation_id = self.store.elite_evaluation_id(experiment_id, cell_index)
        if not exists:
            raise NotFoundError(f"no experiment {experiment_id}")
        if evaluation_id is None:
            raise self._absent_cell(experiment_id, cell_index)
        return evaluation_id

    def archive(self, experiment_id: int, maps: bool = True) -> list[tuple[ArchiveCellRow, EvaluationRow]]:
        """The elites of an experiment with their evaluations (``maps=False``: their summary columns only)."""
        self.experiment(experiment_id)
        return self.store.archive(experiment_id, maps=maps)

    def no_solution_runs(self, experiment_id: int, evaluation_id: int | None = None) -> dict[int, dict[str, int]]:
        """For each elite (by evaluation id; or one), how many of its runs each algorithm reported as ``no_solution``."""
        self.experiment(experiment_id)
        return self.store.no_solution_runs(experiment_id, evaluation_id)

    def elite(self, experiment_id: int, cell_index: int) -> tuple[ArchiveCellRow, EvaluationRow]:
        """One archive cell and its evaluation; NotFoundError when empty."""
        self.experiment(experiment_id)
        found = self.store.archive(experiment_id, cell_index)
        if not found:
            raise self._absent_cell(experiment_id, cell_index)
        return found[0]

    def _absent_cell(self, experiment_id: int, cell_index: int) -> NotFoundError:
        """The error for a cell that holds no elite: past the archive's end, or empty."""
        cells = self.config(self.experiment(experiment_id)).cell_count
        if cell_index >= cells:
            return NotFoundError(f"experiment {experiment_id} has no cell {cell_index}: its archive's cells are 0 to {cells - 1}")
        return NotFoundError(f"cell {cell_index} of experiment {experiment_id} is empty")

    def runs(self, evaluation: EvaluationRow) -> list[RunRow]:
        """The solver runs of an evaluation, in the order they ran."""
        return self.store.runs(evaluation.id)

    def scen_text(self, evaluation: EvaluationRow, instance: int, map_name: str | None = None) -> str:
        """The `.scen` text of one instance of an evaluation, naming ``map_name`` if given."""
        scens = evaluation.scens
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

    def objective_rule(self, config: ExperimentConfig) -> ObjectiveRule:
        """How a config's maps are scored and what its heatmap shows (the realization's view)."""
        return build_objective_rule(config, self.registry)

    def display_value(self, config: ExperimentConfig, evaluation: EvaluationRow) -> Shown:
        """What a heatmap shows for a map (value, label, colour map; yellow = hard)."""
        return self.objective_rule(config).shown(evaluation.details, evaluation.per_algorithm)

    def heatmap_png(self, experiment_id: int) -> bytes:
        """The archive heatmap of an experiment."""
        config = self.config(self.experiment(experiment_id))
        rule = self.objective_rule(config)
        pairs = self.archive(experiment_id, maps=False)
        measures = np.array([cell.measures for cell, _ in pairs]).reshape(len(pairs), len(config.measures))
        shown = [rule.shown(evaluation.details, evaluation.per_algorithm) for _, evaluation in pairs]
        values = np.array([entry.value for entry in shown])
        label, cmap = (shown[0].label, shown[0].cmap) if shown else ("value", "viridis")
        return archive_heatmap_png(config, measures, values, label, cmap)

    # -- validation -------------------------------------------------------------------
    def resolve_map(self, source: MapSource, index: int, request: ValidationRequest) -> ValidationMap:
        """A map to validate (an archive elite or given text): its name, obstacles and instance method.

        An archive cell's fresh instances are drawn by its experiment's ``instances.method``
        unless the request names one.
        """
        if source.map is not None:
            return ValidationMap.resolved(source, source.name or f"map-{index}", parse_map(source.map), request)
        _, evaluation = self.elite(source.experiment_id, source.cell)
        method = self.config(self.experiment(source.experiment_id)).instances.method
        name = source.name or f"experiment-{source.experiment_id}-cell-{source.cell}"
        return ValidationMap.resolved(source, name, parse_map(evaluation.repaired_map), request, method)

    def check_validation(self, request: ValidationRequest) -> None:
        """ConfigProblem unless every algorithm can run and every archive cell named holds a map the agents fit in.

        Maps given as text are checked by the request itself; an archive cell's map is
        known only here.
        """
        self.check_algorithms(request.algorithms)
        for index, source in enumerate(request.maps):
            if source.map is not None:
                continue
            try:
                _, evaluation = self.elite(source.experiment_id, source.cell)
            except NotFoundError as error:
                raise ConfigProblem(("maps", index), str(error)) from error
            free_cells = int((~parse_map(evaluation.repaired_map)).sum())
            if request.agents > free_cells:
                message = f"{request.agents} agents do not fit in the {free_cells} free cells of maps[{index}]"
                raise ConfigProblem(("agents",), message)

    def submit_validation(self, request: ValidationRequest) -> int:
        """Check and start a validation job; return its id (QueueFull past MAX_UNFINISHED_VALIDATIONS)."""
        self.check_validation(request)
        _check_room("validations", len(self.store.unfinished_validations()), MAX_UNFINISHED_VALIDATIONS)
        return self.validations.submit(request)

    def validate_in_process(self, request: ValidationRequest, progress=None) -> ValidationReport:
        """Check and run a validation in this process; its report (``progress(done, total)`` as it goes)."""
        self.check_validation(request)
        maps = [self.resolve_map(source, index, request) for index, source in enumerate(request.maps)]
        return self.validations.validator.run(maps, request, progress)

    def validation(self, job_id: int) -> ValidationJobRow:
        """A validation job; NotFoundError when absent."""
        row = self.store.validation(job_id)
        if row is None:
            raise NotFoundError(f"no validation {job_id}")
        return row

    def cancel_validation(self, job_id: int) -> ValidationJobRow:
        """Cancel a validation job (queued or running); NotFoundError when absent."""
        self.validation(job_id)
        self.validations.cancel(job_id)
        return self.validation(job_id)

    def delete_validation(self, job_id: int) -> ValidationJobRow:
        """Delete a done, failed or cancelled validation job; the deleted row.

        NotFoundError when absent; ``JobInUse`` (nothing deleted) while it is queued or
        running. Its id is never given out again.
        """
        row = self.store.delete_validation(job_id)
        if row is None:
            raise NotFoundError(f"no validation {job_id}")
        return row

    @staticmethod
    def validation_rows(row: ValidationJobRow) -> list[ValidationRow]:
        """The report lines of a finished validation job."""
        return [ValidationRow(**line) for line in row.report]

    def validation_environments(self, row: ValidationJobRow) -> list[dict]:
        """The worker environments of a finished validation job's runs, with their records (see ValidationReport)."""
        records = self.store.environment_records(entry["fingerprint"] for entry in row.environments)
        entries = [{**entry, "role": "worker", "record": records.get(entry["fingerprint"], {})} for entry in row.environments]
        return with_lines(entries, "instances")

    # -- files ------------------------------------------------------------------------
    def export_dir(self, experiment_id: int) -> Path:
        """Where an experiment's result files are written."""
        return self.settings.data_dir / "experiments" / str(experiment_id)

    def environments(self, experiment_id: int) -> list[dict]:
        """What made the experiment's results: the coordinator's sessions', then the workers' environments.

        Each has ``fingerprint``, ``role``, ``maps`` (evaluations made under it),
        ``nodes`` and ``record`` (source digest and commit, library versions, solver
        files' SHA-256, Python, CPU). More than one worker environment means the maps
        were not all evaluated alike (another solver build, library or CPU).
        """
        self.experiment(experiment_id)
        return with_lines(self.store.environments_of(experiment_id), "maps")

    def export(self, experiment_id: int, status: JobStatus | None = None, hardest: int = 5) -> Path:
        """Write heatmap.png, archive.csv, environments.json, config.yaml, summary.json and the hardest elites' files.

        ``config.yaml`` is the config with every default filled in (``qdmapper run`` takes
        it as it is); ``summary.json`` the experiment's final figures as its HTTP view
        gives them (status, maps, QD score, coverage, best objective, clipping), with
        ``status`` as the status (the runner exports before it marks an experiment ended).
        The elites are ``.map``, one ``.scen`` per instance and a ``.png`` render each.
        """
        row = self.experiment(experiment_id)
        config = self.config(row)
        folder = self.export_dir(experiment_id)
        (folder / "elites").mkdir(parents=True, exist_ok=True)
        (folder / "config.yaml").write_text(yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False))
        summary = {key: value for key, value in self.progress(row).items()
                   if key not in ("evaluations_per_second", "eta_seconds", "results_dir")}  # fmt: skip
        summary["status"] = status or row.status
        (folder / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        (folder / "heatmap.png").write_bytes(self.heatmap_png(experiment_id))
        (folder / "environments.json").write_text(json.dumps(self.environments(experiment_id), indent=2) + "\n")
        pairs = sorted(self.archive(experiment_id), key=lambda pair: -pair[0].objective)
        with open(folder / "archive.csv", "w", newline="") as stream:
            writer = csv.writer(stream)
            names = [a.name for a in config.algorithms]
            writer.writerow(
                ["cell", *[m.name for m in config.measures], "objective", "shown_value", *[f"{n}_metric" for n in names],
                 *[f"{n}_success_rate" for n in names], "repair_changed_cells", "repair_lower_bound", "evaluation_id"]
            )  # fmt: skip
            for cell, evaluation in pairs:
                shown = self.display_value(config, evaluation).value
                per = evaluation.per_algorithm
                writer.writerow(
                    [cell.cell_index, *cell.measures, cell.objective, shown,
                     *[per[n]["metric"] for n in names], *[per[n]["success_rate"] for n in names],
                     evaluation.repair.get("hamming"), evaluation.repair.get("lower_bound"), evaluation.id]
                )  # fmt: skip
        for rank, (cell, evaluation) in enumerate(pairs[:hardest]):
            stem = folder / "elites" / f"{rank + 1}-cell-{cell.cell_index}"
            stem.with_suffix(".map").write_text(evaluation.repaired_map)
            for instance in range(len(evaluation.scens)):
                text = self.scen_text(evaluation, instance, stem.with_suffix(".map").name)
                Path(f"{stem}-{instance}.scen").write_text(text)
            stem.with_suffix(".png").write_bytes(self.map_png(evaluation, 0 if evaluation.scens else None))
        return folder

    # -- dashboard, figures and export: read-only views (added with the dashboard) ----
    def evaluations(self, experiment_id: int, columns: tuple[str, ...] | None = None) -> list[EvaluationRow]:
        """Every stored evaluation of an experiment, in the order CMA-MAE was told them (only ``columns``, if given)."""
        self.experiment(experiment_id)
        return self.store.evaluations(experiment_id, columns)

    def validation_jobs(self) -> list[ValidationJobRow]:
        """All validation jobs, newest first."""
        return self.store.validations()


def _check_room(kind: str, unfinished: int, most: int) -> None:
    """QueueFull when ``unfinished`` jobs of a kind (queued or running) are already the most the server keeps."""
    if unfinished >= most:
        raise QueueFull(f"{most} {kind} are queued or running, the most this server keeps: submit again when one has ended, or cancel one")


def _repairs_view(tally: dict) -> dict:
    """A repair tally as the experiment view gives it: the counts, with shares and means instead of sums."""
    maps = tally["maps"]
    return {
        "maps": maps,
        "proved": tally["proved"],
        "within_5_percent": tally["within_5_percent"],
        "proved_share": tally["proved"] / maps if maps else 0.0,
        "mean_gap": tally["gap_total"] / maps if maps else 0.0,
        "max_gap": tally["max_gap"],
        "mean_hamming": tally["hamming_total"] / maps if maps else 0.0,
        "wall_capped": tally["wall_capped"],
    }
