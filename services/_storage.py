"""Storage (SQLAlchemy 2; SQLite by default): experiments, evaluations, solver runs, archive cells, validations, environments.

JSON-valued columns are SQLAlchemy ``JSON`` columns, so rows come back decoded; the
column names keep their ``_json`` suffix, which is what older databases hold. The
schema is versioned with alembic (``services/_migrations``): opening a store upgrades
its database to the current schema.
"""

from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from enum import Enum
from pathlib import Path

from alembic import command
from alembic.config import Config
from sqlalchemy import (
    JSON,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    LargeBinary,
    String,
    Text,
    UniqueConstraint,
    case,
    create_engine,
    delete,
    event,
    func,
    inspect,
    select,
    update,
)
from sqlalchemy import Enum as EnumType
from sqlalchemy.engine import Connection, Engine
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, load_only, mapped_column, sessionmaker

from workers import Environment, RunResult, RunStatus

_MIGRATIONS = Path(__file__).resolve().parent / "_migrations"
_BASELINE_REVISION = "0001"


class JobInUse(RuntimeError):
    """A job that cannot be deleted now: queued or running, or an experiment holding the maps of an unfinished validation."""


@dataclass(frozen=True)
class DeletedExperiment:
    """What deleting an experiment removed from the database."""

    id: int
    name: str
    evaluations: int
    runs: int


def utcnow() -> datetime:
    """The current time, timezone-aware UTC."""
    return datetime.now(UTC)


class JobStatus(str, Enum):
    """Life cycle of a job (an experiment or a validation) in the queue."""

    QUEUED = "queued"
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"
    CANCELLED = "cancelled"


#: The statuses of a job not ended yet.
_UNFINISHED = (JobStatus.QUEUED, JobStatus.RUNNING)


def _status_column(enum_type: type[Enum] = JobStatus, **options):
    """A status column stored as its value ("queued", "solved", ...), as older databases hold it."""
    kind = EnumType(enum_type, native_enum=False, length=20, values_callable=lambda e: [m.value for m in e])
    if enum_type is JobStatus:
        options.setdefault("default", JobStatus.QUEUED)
    return mapped_column(kind, **options)


class Base(DeclarativeBase):
    """Declarative base of the project's tables."""


class ExperimentRow(Base):
    """One submitted experiment, its status and progress."""

    __tablename__ = "experiments"
    __table_args__ = {"sqlite_autoincrement": True}  # a deleted experiment's id is never given out again
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    config: Mapped[dict] = mapped_column("config_json", JSON)
    status: Mapped[JobStatus] = _status_column(index=True)
    error: Mapped[str] = mapped_column(Text, default="")
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    evaluations_total: Mapped[int] = mapped_column(Integer, default=0)
    evaluations_done: Mapped[int] = mapped_column(Integer, default=0)
    iterations_done: Mapped[int] = mapped_column(Integer, default=0)
    #: Incremented with every rewrite of the archive cells: an unchanged version is an unchanged archive.
    archive_version: Mapped[int] = mapped_column(Integer, default=0, server_default="0")
    session_started_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    session_start_evaluations: Mapped[int] = mapped_column(Integer, default=0)
    qd_score: Mapped[float] = mapped_column(Float, default=0.0)
    coverage: Mapped[float] = mapped_column(Float, default=0.0)
    best_objective: Mapped[float | None] = mapped_column(Float, nullable=True)
    #: Maps beyond an edge of the measure ranges, as of the last archive rewrite: {"elites": ..., "evaluated": ...},
    #: each a ``services.ClippingSummary`` as a dict; None for experiments stored before they were counted.
    clipping: Mapped[dict | None] = mapped_column("clipping_json", JSON, nullable=True)
    #: How close the repairs came to the fewest changes: {"elites": ..., "evaluated": ...}, each a tally of
    #: ``_REPAIR_TALLY_KEYS``, the elites' as of the last archive rewrite, every map's as it is stored; None for
    #: experiments stored before it was counted.
    repair_quality: Mapped[dict | None] = mapped_column("repair_quality_json", JSON, nullable=True)
    #: Fingerprints of the coordinator's environment, one per session that ran it (a resume may differ).
    coordinator_environments: Mapped[list] = mapped_column("coordinator_environments_json", JSON, default=list,
                                                           server_default="[]")  # fmt: skip


class EnvironmentRow(Base):
    """What made results (source, library versions, solver files, machine): one row per distinct record."""

    __tablename__ = "environments"
    fingerprint: Mapped[str] = mapped_column(String(16), primary_key=True)
    record: Mapped[dict] = mapped_column("record_json", JSON)


class EvaluationRow(Base):
    """One generated map: raw and repaired, its instances, objective and measures."""

    __tablename__ = "evaluations"
    __table_args__ = (UniqueConstraint("experiment_id", "iteration", "batch_index"), {"sqlite_autoincrement": True})
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    experiment_id: Mapped[int] = mapped_column(ForeignKey("experiments.id", ondelete="CASCADE"), index=True)
    iteration: Mapped[int] = mapped_column(Integer)
    batch_index: Mapped[int] = mapped_column(Integer)
    params: Mapped[bytes] = mapped_column(LargeBinary)
    success: Mapped[bool] = mapped_column(Boolean)
    failure_reason: Mapped[str] = mapped_column(Text, default="")
    raw_map: Mapped[str] = mapped_column(Text)
    repaired_map: Mapped[str | None] = mapped_column(Text, nullable=True)
    repair: Mapped[dict] = mapped_column("repair_json", JSON, default=dict)
    instance_seed: Mapped[int] = mapped_column(Integer)
    scens: Mapped[list] = mapped_column("scen_json", JSON, default=list)
    objective: Mapped[float | None] = mapped_column(Float, nullable=True)
    metric: Mapped[float | None] = mapped_column(Float, nullable=True)
    measures: Mapped[list] = mapped_column("measures_json", JSON, default=list)
    per_algorithm: Mapped[dict] = mapped_column("per_algorithm_json", JSON, default=dict)
    details: Mapped[dict] = mapped_column("details_json", JSON, default=dict)
    agents: Mapped[int] = mapped_column(Integer, default=0)
    timings: Mapped[dict] = mapped_column("timings_json", JSON, default=dict)
    node: Mapped[str] = mapped_column(String(200), default="")
    #: The worker's environment (None: stored before environments were recorded).
    environment: Mapped[str | None] = mapped_column(ForeignKey("environments.fingerprint"), nullable=True)
    system_failure: Mapped[bool] = mapped_column(Boolean, default=False)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class RunRow(Base):
    """One solver run on one instance of an evaluated map."""

    __tablename__ = "runs"
    __table_args__ = {"sqlite_autoincrement": True}
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    evaluation_id: Mapped[int] = mapped_column(ForeignKey("evaluations.id", ondelete="CASCADE"), index=True)
    algorithm: Mapped[str] = mapped_column(String(100))
    instance: Mapped[int] = mapped_column(Integer)
    status: Mapped[RunStatus] = _status_column(RunStatus)
    reason: Mapped[str] = mapped_column(Text, default="")
    cpu_seconds: Mapped[float] = mapped_column(Float)
    wall_seconds: Mapped[float] = mapped_column(Float)
    num_agents: Mapped[int] = mapped_column(Integer)
    agents_at_goal: Mapped[int] = mapped_column(Integer)
    soc: Mapped[int | None] = mapped_column(Integer, nullable=True)
    makespan: Mapped[int | None] = mapped_column(Integer, nullable=True)
    first_solution_cpu_seconds: Mapped[float | None] = mapped_column(Float, nullable=True)
    lower_bound: Mapped[int | None] = mapped_column(Integer, nullable=True)
    counters: Mapped[dict] = mapped_column("counters_json", JSON, default=dict)
    startup_cpu_seconds: Mapped[float] = mapped_column(Float, default=0.0)
    system_failure: Mapped[bool] = mapped_column(Boolean, default=False)

    @classmethod
    def from_result(cls, run: RunResult) -> "RunRow":
        """The row of a worker's run (its reason cut to 2,000 characters)."""
        return cls(**{**asdict(run), "reason": run.reason[:2000]})


class ArchiveCellRow(Base):
    """An elite of the result archive, rewritten after every iteration."""

    __tablename__ = "archive_cells"
    experiment_id: Mapped[int] = mapped_column(ForeignKey("experiments.id", ondelete="CASCADE"), primary_key=True)
    cell_index: Mapped[int] = mapped_column(Integer, primary_key=True)
    grid_index: Mapped[list] = mapped_column("grid_index_json", JSON)
    measures: Mapped[list] = mapped_column("measures_json", JSON)
    objective: Mapped[float] = mapped_column(Float)
    evaluation_id: Mapped[int] = mapped_column(ForeignKey("evaluations.id"))


class ValidationJobRow(Base):
    """A validation run: algorithms on K fresh instances of chosen maps."""

    __tablename__ = "validations"
    __table_args__ = {"sqlite_autoincrement": True}
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    request: Mapped[dict] = mapped_column("request_json", JSON)
    status: Mapped[JobStatus] = _status_column()
    error: Mapped[str] = mapped_column(Text, default="")
    runs_total: Mapped[int] = mapped_column(Integer)
    runs_done: Mapped[int] = mapped_column(Integer, default=0)
    report: Mapped[list] = mapped_column("report_json", JSON, default=list)
    #: The worker environments of its runs: {"fingerprint", "instances", "nodes"} each (records in ``environments``).
    environments: Mapped[list] = mapped_column("environments_json", JSON, default=list, server_default="[]")
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class Store:
    """Access to one database: short transactions, write locks only for writers.

    Parameters
    ----------
    url : str
        SQLAlchemy URL, e.g. ``sqlite:///qdmapper-data/qdmapper.db``. The database is
        created or upgraded to the current schema when the store opens.
    """

    def __init__(self, url: str) -> None:
        options = {"connect_args": {"timeout": 30, "check_same_thread": False}} if url.startswith("sqlite") else {}
        self.engine = create_engine(url, **options)
        if url.startswith("sqlite"):
            _configure_sqlite(self.engine)
        upgrade_schema(self.engine)
        self._readers = sessionmaker(self.engine, expire_on_commit=False)
        self._writers = sessionmaker(self.engine.execution_options(qdmapper_write=True), expire_on_commit=False)

    @contextmanager
    def session(self) -> Iterator[Session]:
        """A read transaction (no write lock): readers never wait for the writer."""
        with self._readers() as session, session.begin():
            yield session

    @contextmanager
    def writing(self) -> Iterator[Session]:
        """A short write transaction, committed on success and rolled back on error."""
        with self._writers() as session, session.begin():
            yield session

    def add_experiment(self, name: str, config: dict, evaluations_total: int) -> int:
        """Queue a new experiment and return its id."""
        with self.writing() as session:
            row = ExperimentRow(name=name, config=config, evaluations_total=evaluations_total)
            session.add(row)
            session.flush()
            return row.id

    def experiment(self, experiment_id: int) -> ExperimentRow | None:
        """One experiment row, or None."""
        with self.session() as session:
            return session.get(ExperimentRow, experiment_id)

    def experiments(self) -> list[ExperimentRow]:
        """All experiments, newest first."""
        with self.session() as session:
            return list(session.scalars(select(ExperimentRow).order_by(ExperimentRow.id.desc())))

    def update_experiment(self, experiment_id: int, **values) -> None:
        """Set columns of one experiment."""
        with self.writing() as session:
            session.execute(update(ExperimentRow).where(ExperimentRow.id == experiment_id).values(**values))

    def cancel_experiment(self, experiment_id: int) -> None:
        """Cancel a queued experiment, or ask a running one to stop; a finished one stays as it is.

        One transaction: read apart from the write, a queue claiming the experiment in
        between would run it marked cancelled.
        """
        with self.writing() as session:
            row = session.get(ExperimentRow, experiment_id)
            if row is not None and row.status in _UNFINISHED:
                row.cancel_requested = True
                if row.status is JobStatus.QUEUED:
                    row.status = JobStatus.CANCELLED

    def delete_experiment(self, experiment_id: int) -> DeletedExperiment | None:
        """Delete a finished experiment with its evaluations, runs and archive; None when there is none.

        Raises :class:`JobInUse` (and deletes nothing) while it is queued or
        running, or while an unfinished validation names one of its cells: the check and
        the delete are one transaction, so no job can claim it in between.
        """
        with self.writing() as session:
            row = _ended_job(session, ExperimentRow, experiment_id, "experiment")
            if row is None:
                return None
            unfinished = select(ValidationJobRow).where(ValidationJobRow.status.in_(_UNFINISHED))
            for job in session.scalars(unfinished):
                if any(source.get("experiment_id") == experiment_id for source in job.request.get("maps", ())):
                    raise JobInUse(f"validation {job.id} ({job.status.value}) runs maps of experiment {experiment_id}: "
                                          "delete the experiment once it has ended, or cancel it")  # fmt: skip
            of_experiment = EvaluationRow.experiment_id == experiment_id
            evaluations = select(EvaluationRow.id).where(of_experiment)
            used = {*row.coordinator_environments,
                    *session.scalars(select(EvaluationRow.environment).where(of_experiment).distinct())}  # fmt: skip
            deleted = DeletedExperiment(experiment_id, row.name, evaluations=session.scalar(select(func.count()).where(of_experiment)),
                                        runs=session.scalar(select(func.count()).where(RunRow.evaluation_id.in_(evaluations))))  # fmt: skip
            session.execute(delete(ArchiveCellRow).where(ArchiveCellRow.experiment_id == experiment_id))
            session.execute(delete(RunRow).where(RunRow.evaluation_id.in_(evaluations)))
            session.execute(delete(EvaluationRow).where(of_experiment))
            session.execute(delete(ExperimentRow).where(ExperimentRow.id == experiment_id))
            _drop_unused_environments(session, used)
            return deleted

    def claim_next_queued(self, experiment_id: int | None = None) -> ExperimentRow | None:
        """Mark the oldest queued experiment (or the given one, if queued) running; return it."""
        with self.writing() as session:
            query = select(ExperimentRow).where(ExperimentRow.status == JobStatus.QUEUED)
            if experiment_id is not None:
                query = query.where(ExperimentRow.id == experiment_id)
            row = session.scalars(query.order_by(ExperimentRow.id)).first()
            if row is None:
                return None
            now = utcnow()
            row.status = JobStatus.RUNNING
            row.started_at = row.started_at or now
            row.session_started_at = now
            row.session_start_evaluations = row.evaluations_done
            return row

    def requeue_interrupted(self) -> list[int]:
        """At start-up: experiments left 'running' by a dead coordinator go back to 'queued'."""
        with self.writing() as session:
            rows = list(session.scalars(select(ExperimentRow).where(ExperimentRow.status == JobStatus.RUNNING)))
            for row in rows:
                row.status = JobStatus.QUEUED
            return [row.id for row in rows]

    def add_coordinator_environment(self, experiment_id: int, environment: Environment) -> None:
        """Record that a session of the experiment runs under ``environment``."""
        with self.writing() as session:
            _keep_environment(session, environment)
            row = session.get(ExperimentRow, experiment_id)
            if row is not None and environment.fingerprint not in row.coordinator_environments:
                row.coordinator_environments = [*row.coordinator_environments, environment.fingerprint]

    def environment_records(self, fingerprints: Iterable[str]) -> dict[str, dict]:
        """The stored records of the given fingerprints (absent ones are left out)."""
        with self.session() as session:
            rows = session.scalars(select(EnvironmentRow).where(EnvironmentRow.fingerprint.in_(set(fingerprints))))
            return {row.fingerprint: row.record for row in rows}

    def environments_of(self, experiment_id: int) -> list[dict]:
        """The environments that made an experiment: the coordinator's sessions', then the workers'.

        Each entry has ``fingerprint``, ``role`` ("coordinator" or "worker"), ``maps``
        (evaluations stored from it; 0 for the coordinator), ``nodes`` (the Ray nodes
        that ran under it) and ``record``. Evaluations stored before environments were
        recorded are not counted.
        """
        with self.session() as session:
            experiment = session.get(ExperimentRow, experiment_id)
            if experiment is None:
                return []
            counts = session.execute(
                select(EvaluationRow.environment, EvaluationRow.node, func.count())
                .where(EvaluationRow.experiment_id == experiment_id, EvaluationRow.environment.is_not(None))
                .group_by(EvaluationRow.environment, EvaluationRow.node)
            ).all()
            workers: dict[str, dict] = {}
            for fingerprint, node, count in counts:
                entry = workers.setdefault(fingerprint, {"maps": 0, "nodes": []})
                entry["maps"] += count
                entry["nodes"].append(node)
            roles = [(fp, "coordinator") for fp in experiment.coordinator_environments] + [(fp, "worker") for fp in sorted(workers)]
        records = self.environment_records(fp for fp, _ in roles)
        return [
            {"fingerprint": fp, "role": role, "maps": workers.get(fp, {}).get("maps", 0) if role == "worker" else 0,
             "nodes": sorted(workers[fp]["nodes"]) if role == "worker" else [], "record": records.get(fp, {})}
            for fp, role in roles
        ]  # fmt: skip

    def add_evaluation(self, evaluation: EvaluationRow, runs: list[RunRow], environment: Environment | None = None) -> int:
        """Store a finished evaluation, its runs and its worker's environment in one transaction; return its id."""
        with self.writing() as session:
            if environment is not None:
                _keep_environment(session, environment)
                evaluation.environment = environment.fingerprint
            session.add(evaluation)
            session.flush()
            for run in runs:
                run.evaluation_id = evaluation.id
            session.add_all(runs)
            values = {"evaluations_done": ExperimentRow.evaluations_done + 1}
            if evaluation.repair:
                # Tallied map by map, not recounted at each archive rewrite (that read grows with the maps); counted
                # once in full where no tally is kept yet (an experiment stored before they were).
                quality = session.get(ExperimentRow, evaluation.experiment_id).repair_quality or {}
                tally = _tallied(quality["evaluated"], evaluation.repair) if "evaluated" in quality \
                    else _repair_tally(session, evaluation.experiment_id, elites=False)
                values["repair_quality"] = {**quality, "evaluated": tally}
            session.execute(update(ExperimentRow).where(ExperimentRow.id == evaluation.experiment_id).values(**values))
            return evaluation.id

    def evaluations_of_iteration(self, experiment_id: int, iteration: int) -> dict[int, EvaluationRow]:
        """Evaluations already stored for one iteration, by batch index (used on resume)."""
        with self.session() as session:
            rows = session.scalars(
                select(EvaluationRow).where(EvaluationRow.experiment_id == experiment_id, EvaluationRow.iteration == iteration)
            )
            return {row.batch_index: row for row in rows}

    def no_solution_runs(self, experiment_id: int, evaluation_id: int | None = None) -> dict[int, dict[str, int]]:
        """Per elite evaluation of an experiment's archive (or just ``evaluation_id``), the count of
        ``no_solution`` runs per algorithm (one query)."""
        query = (
            select(RunRow.evaluation_id, RunRow.algorithm, func.count())
            .join(ArchiveCellRow, ArchiveCellRow.evaluation_id == RunRow.evaluation_id)
            .where(ArchiveCellRow.experiment_id == experiment_id, RunRow.status == RunStatus.NO_SOLUTION)
            .group_by(RunRow.evaluation_id, RunRow.algorithm)
        )
        if evaluation_id is not None:
            query = query.where(RunRow.evaluation_id == evaluation_id)
        counts: dict[int, dict[str, int]] = {}
        with self.session() as session:
            for evaluation_id, algorithm, count in session.execute(query):
                counts.setdefault(evaluation_id, {})[algorithm] = count
        return counts

    def evaluations(self, experiment_id: int, columns: tuple[str, ...] | None = None) -> list[EvaluationRow]:
        """Every evaluation of an experiment, in the order CMA-MAE was told them.

        With ``columns``, only those attributes are loaded (an experiment's maps, scens and
        parameters can take gigabytes; a history needs a few numbers of each).
        """
        query = (
            select(EvaluationRow)
            .where(EvaluationRow.experiment_id == experiment_id)
            .order_by(EvaluationRow.iteration, EvaluationRow.batch_index)
        )
        if columns is not None:
            query = query.options(load_only(*(getattr(EvaluationRow, name) for name in columns), raiseload=True))
        with self.session() as session:
            return list(session.scalars(query))

    def evaluation(self, evaluation_id: int) -> EvaluationRow | None:
        """One evaluation row, or None."""
        with self.session() as session:
            return session.get(EvaluationRow, evaluation_id)

    def runs(self, evaluation_id: int) -> list[RunRow]:
        """The solver runs of one evaluation."""
        with self.session() as session:
            return list(session.scalars(select(RunRow).where(RunRow.evaluation_id == evaluation_id).order_by(RunRow.id)))

    def replace_archive(self, experiment_id: int, cells: list[ArchiveCellRow], **experiment_values) -> None:
        """Replace an experiment's archive cells and progress fields in one transaction, and tally its elites'
        repairs (``repair_quality["elites"]``)."""
        with self.writing() as session:
            session.query(ArchiveCellRow).filter(ArchiveCellRow.experiment_id == experiment_id).delete()
            session.add_all(cells)
            session.flush()
            experiment = session.get(ExperimentRow, experiment_id)
            quality = {**(experiment.repair_quality or {}), "elites": _repair_tally(session, experiment_id, elites=True)}
            values = {**experiment_values, "repair_quality": quality, "archive_version": ExperimentRow.archive_version + 1}
            session.execute(update(ExperimentRow).where(ExperimentRow.id == experiment_id).values(**values))

    def archive_version(self, experiment_id: int) -> int | None:
        """The experiment's archive version (bumped by every ``replace_archive``), or None when there is no such experiment."""
        row = self._read_row("SELECT archive_version FROM experiments WHERE id = ?", (experiment_id,))
        return None if row is None else row[0]

    def elite_evaluation_id(self, experiment_id: int, cell_index: int) -> tuple[bool, int | None]:
        """Whether the experiment exists, and the evaluation id of its elite in ``cell_index`` (None: empty cell)."""
        row = self._read_row(
            "SELECT archive_cells.evaluation_id FROM experiments LEFT JOIN archive_cells"
            " ON archive_cells.experiment_id = experiments.id AND archive_cells.cell_index = ?"
            " WHERE experiments.id = ?",
            (cell_index, experiment_id),
        )
        return (False, None) if row is None else (True, row[0])

    def _read_row(self, sql: str, parameters: tuple) -> tuple | None:
        """One row of a single-statement read on a pooled DB-API connection.

        The archive endpoints read a version on every request; through a session this
        costs about 1 ms of the server's CPU (ORM, statement cache, transaction events),
        this about 50 us. One statement is its own read transaction: no write lock. The
        SQL is SQLite's (``?`` parameters), the coordinator's database.
        """
        connection = self.engine.raw_connection()
        try:
            cursor = connection.cursor()
            try:
                return cursor.execute(sql, parameters).fetchone()
            finally:
                cursor.close()
        finally:
            connection.close()

    def archive(self, experiment_id: int, cell_index: int | None = None,
                maps: bool = True) -> list[tuple[ArchiveCellRow, EvaluationRow]]:  # fmt: skip
        """An experiment's archive cells (or one cell) with their elites' evaluations, in one query.

        ``maps=False`` loads only the evaluations' summary columns (id, objective, measures,
        per-algorithm figures, details, node): not their parameters, maps, instances,
        repair records or timings, which are most of a row's bytes.
        """
        query = (
            select(ArchiveCellRow, EvaluationRow)
            .join(EvaluationRow, ArchiveCellRow.evaluation_id == EvaluationRow.id)
            .where(ArchiveCellRow.experiment_id == experiment_id)
            .order_by(ArchiveCellRow.cell_index)
        )
        if not maps:
            summary = (EvaluationRow.id, EvaluationRow.experiment_id, EvaluationRow.objective, EvaluationRow.metric,
                       EvaluationRow.measures, EvaluationRow.per_algorithm, EvaluationRow.details, EvaluationRow.node)  # fmt: skip
            query = query.options(load_only(*summary, raiseload=True))
        if cell_index is not None:
            query = query.where(ArchiveCellRow.cell_index == cell_index)
        with self.session() as session:
            return [(cell, evaluation) for cell, evaluation in session.execute(query)]


    def add_validation(self, request: dict, runs_total: int) -> int:
        """Store a new validation job; return its id."""
        with self.writing() as session:
            row = ValidationJobRow(request=request, runs_total=runs_total)
            session.add(row)
            session.flush()
            return row.id

    def validation(self, job_id: int) -> ValidationJobRow | None:
        """One validation job, or None."""
        with self.session() as session:
            return session.get(ValidationJobRow, job_id)

    def update_validation(self, job_id: int, records: Iterable[Environment] = (), **values) -> None:
        """Set columns of one validation job; store the ``records`` of the environments it names, in the same transaction."""
        with self.writing() as session:
            for environment in records:
                _keep_environment(session, environment)
            session.execute(update(ValidationJobRow).where(ValidationJobRow.id == job_id).values(**values))

    def validations(self) -> list[ValidationJobRow]:
        """All validation jobs, newest first."""
        with self.session() as session:
            return list(session.scalars(select(ValidationJobRow).order_by(ValidationJobRow.id.desc())))

    def delete_validation(self, job_id: int) -> ValidationJobRow | None:
        """Delete a finished validation job (its report is in its row); the deleted row, or None when there is none.

        Raises :class:`JobInUse` (and deletes nothing) while it is queued or running; the
        check and the delete are one transaction.
        """
        with self.writing() as session:
            row = _ended_job(session, ValidationJobRow, job_id, "validation")
            if row is None:
                return None
            session.delete(row)
            session.flush()
            _drop_unused_environments(session, {entry["fingerprint"] for entry in row.environments})
            return row

    def unfinished_experiments(self) -> list[ExperimentRow]:
        """The experiments queued or running, oldest first."""
        with self.session() as session:
            query = select(ExperimentRow).where(ExperimentRow.status.in_(_UNFINISHED))
            return list(session.scalars(query.order_by(ExperimentRow.id)))

    def unfinished_validations(self) -> list[int]:
        """Validation jobs that are queued or were running when a coordinator stopped."""
        with self.session() as session:
            query = select(ValidationJobRow.id).where(ValidationJobRow.status.in_(_UNFINISHED))
            return list(session.scalars(query))


#: The counts a repair tally keeps (stored as the experiments' ``repair_quality``): maps repaired, repairs proved to
#: change the fewest cells, repairs at most 5 % above their proven lower bound, the sum and the largest of the cells
#: above that bound, the sum of the cells changed, and repairs the wall-clock safety cap stopped (a rerun may differ).
_REPAIR_TALLY_KEYS = ("maps", "proved", "within_5_percent", "gap_total", "max_gap", "hamming_total", "wall_capped")


def _tallied(tally: dict, repair: dict) -> dict:
    """``tally`` with one more repair record (as ``workers.evaluate_map`` stores it) counted."""
    counts = dict(tally)
    hamming, bound = int(repair["hamming"]), int(repair["lower_bound"])
    counts["maps"] += 1
    counts["proved"] += int(bool(repair["optimal"]))
    counts["within_5_percent"] += int(hamming - bound <= 0.05 * bound)
    counts["gap_total"] += hamming - bound
    counts["max_gap"] = max(counts["max_gap"], hamming - bound)
    counts["hamming_total"] += hamming
    counts["wall_capped"] += int(bool(repair.get("wall_capped")))
    return counts


def _repair_tally(session: Session, experiment_id: int, elites: bool) -> dict:
    """The repair tally (``_REPAIR_TALLY_KEYS``) of an experiment's stored maps (``elites``: of its archive's elites), in
    one query; records without a repair (a failed one) are left out."""
    record = EvaluationRow.repair
    hamming, bound = record["hamming"].as_integer(), record["lower_bound"].as_integer()
    query = select(
        func.count(),
        func.sum(case((record["optimal"].as_boolean(), 1), else_=0)),
        func.sum(case((hamming - bound <= 0.05 * bound, 1), else_=0)),
        func.sum(hamming - bound),
        func.max(hamming - bound),
        func.sum(hamming),
        func.sum(case((record["wall_capped"].as_boolean(), 1), else_=0)),
    ).where(EvaluationRow.experiment_id == experiment_id, hamming.is_not(None))
    if elites:
        query = query.join(ArchiveCellRow, ArchiveCellRow.evaluation_id == EvaluationRow.id).where(
            ArchiveCellRow.experiment_id == experiment_id
        )
    return {key: value or 0 for key, value in zip(_REPAIR_TALLY_KEYS, session.execute(query).one())}


def _ended_job(session: Session, model: type[ExperimentRow | ValidationJobRow], job_id: int, kind: str):
    """A job's row for deleting it: None when absent; :class:`JobInUse` while it is queued or running."""
    row = session.get(model, job_id)
    if row is not None and row.status in _UNFINISHED:
        raise JobInUse(f"{kind} {job_id} is {row.status.value}: cancel it first, then delete it")
    return row


def _drop_unused_environments(session: Session, fingerprints: set[str | None]) -> None:
    """Delete the records of these environments that no evaluation, experiment or validation names any more."""
    fingerprints.discard(None)  # evaluations stored before environments were recorded
    fingerprints -= set(session.scalars(select(EvaluationRow.environment).where(EvaluationRow.environment.in_(fingerprints)).distinct()))
    for names in session.scalars(select(ExperimentRow.coordinator_environments)):
        fingerprints.difference_update(names)
    for entries in session.scalars(select(ValidationJobRow.environments)):
        fingerprints.difference_update(entry["fingerprint"] for entry in entries)
    if fingerprints:
        session.execute(delete(EnvironmentRow).where(EnvironmentRow.fingerprint.in_(fingerprints)))


def _keep_environment(session: Session, environment: Environment) -> None:
    """Add an environment's row unless it is stored already (a fingerprint's record never changes)."""
    if session.get(EnvironmentRow, environment.fingerprint) is None:
        session.add(EnvironmentRow(fingerprint=environment.fingerprint, record=environment.record))
        session.flush()


def _configure_sqlite(engine: Engine) -> None:
    """WAL, busy timeout and foreign keys on every connection; BEGIN IMMEDIATE for writers only."""

    @event.listens_for(engine, "connect")
    def _on_connect(connection, _record) -> None:
        # SQLAlchemy's begin event (below) opens the transactions itself.
        connection.isolation_level = None
        cursor = connection.cursor()
        for pragma in ("journal_mode=WAL", "synchronous=NORMAL", "busy_timeout=30000", "foreign_keys=ON"):
            cursor.execute(f"PRAGMA {pragma}")
        cursor.close()

    @event.listens_for(engine, "begin")
    def _on_begin(connection) -> None:
        # Writers take the lock up front (no "database is locked" from read-then-write);
        # readers take none, so in WAL mode they never wait for a writer.
        write = connection.get_execution_options().get("qdmapper_write", False)
        connection.exec_driver_sql("BEGIN IMMEDIATE" if write else "BEGIN")


def upgrade_schema(engine: Engine) -> None:
    """Create the database or bring it to the current schema with the alembic migrations.

    A database made before the schema was versioned (tables, no ``alembic_version``) is
    first stamped with the baseline revision, which is the schema it has.
    """
    config = Config()
    config.set_main_option("script_location", str(_MIGRATIONS))
    with engine.connect() as connection, _foreign_keys_off(connection):
        with connection.begin():
            config.attributes["connection"] = connection
            tables = set(inspect(connection).get_table_names())
            if "experiments" in tables and "alembic_version" not in tables:
                command.stamp(config, _BASELINE_REVISION)
            command.upgrade(config, "head")
            if connection.dialect.name == "sqlite":
                broken = connection.exec_driver_sql("PRAGMA foreign_key_check").fetchall()
                if broken:
                    raise RuntimeError(f"the schema upgrade would break {len(broken)} foreign keys, e.g. {broken[0]}; nothing was changed")


@contextmanager
def _foreign_keys_off(connection: Connection) -> Iterator[None]:
    """SQLite's foreign keys off while the block runs, outside any transaction (SQLite ignores the pragma inside one).

    Batch migrations rebuild a table (copy, drop, rename); with the keys on, dropping a
    table others point at is refused, or would cascade into them.
    """
    if connection.dialect.name != "sqlite":
        yield
        return
    sqlite = connection.connection.driver_connection
    sqlite.execute("PRAGMA foreign_keys=OFF")
    try:
        yield
    finally:
        sqlite.execute("PRAGMA foreign_keys=ON")
