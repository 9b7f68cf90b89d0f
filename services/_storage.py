"""SQLite storage (SQLAlchemy 2): experiments, evaluations, solver runs, archive cells."""

import json
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from enum import Enum

from sqlalchemy import (
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    LargeBinary,
    String,
    Text,
    UniqueConstraint,
    create_engine,
    event,
    func,
    select,
    update,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column, sessionmaker


def utcnow() -> datetime:
    """The current time, timezone-aware UTC."""
    return datetime.now(UTC)


class ExperimentStatus(str, Enum):
    """Life cycle of an experiment in the queue."""

    QUEUED = "queued"
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"
    CANCELLED = "cancelled"


class Base(DeclarativeBase):
    """Declarative base of the project's tables."""


class ExperimentRow(Base):
    """One submitted experiment, its status and progress."""

    __tablename__ = "experiments"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    config_json: Mapped[str] = mapped_column(Text)
    status: Mapped[str] = mapped_column(String(20), default=ExperimentStatus.QUEUED.value, index=True)
    error: Mapped[str] = mapped_column(Text, default="")
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    heartbeat_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    evaluations_total: Mapped[int] = mapped_column(Integer, default=0)
    evaluations_done: Mapped[int] = mapped_column(Integer, default=0)
    iterations_done: Mapped[int] = mapped_column(Integer, default=0)
    session_started_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    session_start_evaluations: Mapped[int] = mapped_column(Integer, default=0)
    qd_score: Mapped[float] = mapped_column(Float, default=0.0)
    coverage: Mapped[float] = mapped_column(Float, default=0.0)
    best_objective: Mapped[float | None] = mapped_column(Float, nullable=True)
    best_metric: Mapped[float | None] = mapped_column(Float, nullable=True)


class EvaluationRow(Base):
    """One generated map: raw and repaired, its instances, objective and measures."""

    __tablename__ = "evaluations"
    __table_args__ = (UniqueConstraint("experiment_id", "iteration", "batch_index"),)
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    experiment_id: Mapped[int] = mapped_column(ForeignKey("experiments.id", ondelete="CASCADE"), index=True)
    iteration: Mapped[int] = mapped_column(Integer)
    batch_index: Mapped[int] = mapped_column(Integer)
    params: Mapped[bytes] = mapped_column(LargeBinary)
    success: Mapped[bool] = mapped_column(Boolean)
    failure_reason: Mapped[str] = mapped_column(Text, default="")
    raw_map: Mapped[str] = mapped_column(Text)
    repaired_map: Mapped[str | None] = mapped_column(Text, nullable=True)
    repair_json: Mapped[str] = mapped_column(Text, default="{}")
    instance_seed: Mapped[int] = mapped_column(Integer)
    scen_json: Mapped[str] = mapped_column(Text, default="[]")
    objective: Mapped[float | None] = mapped_column(Float, nullable=True)
    metric: Mapped[float | None] = mapped_column(Float, nullable=True)
    measures_json: Mapped[str] = mapped_column(Text, default="[]")
    per_algorithm_json: Mapped[str] = mapped_column(Text, default="{}")
    details_json: Mapped[str] = mapped_column(Text, default="{}")
    agents: Mapped[int] = mapped_column(Integer, default=0)
    timings_json: Mapped[str] = mapped_column(Text, default="{}")
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class RunRow(Base):
    """One solver run on one instance of an evaluated map."""

    __tablename__ = "runs"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    evaluation_id: Mapped[int] = mapped_column(ForeignKey("evaluations.id", ondelete="CASCADE"), index=True)
    algorithm: Mapped[str] = mapped_column(String(100))
    instance: Mapped[int] = mapped_column(Integer)
    status: Mapped[str] = mapped_column(String(20))
    reason: Mapped[str] = mapped_column(Text, default="")
    cpu_seconds: Mapped[float] = mapped_column(Float)
    wall_seconds: Mapped[float] = mapped_column(Float)
    num_agents: Mapped[int] = mapped_column(Integer)
    agents_at_goal: Mapped[int] = mapped_column(Integer)
    soc: Mapped[int | None] = mapped_column(Integer, nullable=True)
    makespan: Mapped[int | None] = mapped_column(Integer, nullable=True)
    first_solution_cpu_seconds: Mapped[float | None] = mapped_column(Float, nullable=True)
    lower_bound: Mapped[int | None] = mapped_column(Integer, nullable=True)
    counters_json: Mapped[str] = mapped_column(Text, default="{}")


class ArchiveCellRow(Base):
    """An elite of the result archive, rewritten after every iteration."""

    __tablename__ = "archive_cells"
    experiment_id: Mapped[int] = mapped_column(ForeignKey("experiments.id", ondelete="CASCADE"), primary_key=True)
    cell_index: Mapped[int] = mapped_column(Integer, primary_key=True)
    grid_index_json: Mapped[str] = mapped_column(Text)
    measures_json: Mapped[str] = mapped_column(Text)
    objective: Mapped[float] = mapped_column(Float)
    evaluation_id: Mapped[int] = mapped_column(ForeignKey("evaluations.id"))


class ValidationJobRow(Base):
    """A validation run: algorithms on K fresh instances of chosen maps."""

    __tablename__ = "validations"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    request_json: Mapped[str] = mapped_column(Text)
    status: Mapped[str] = mapped_column(String(20), default="queued")
    error: Mapped[str] = mapped_column(Text, default="")
    runs_total: Mapped[int] = mapped_column(Integer)
    runs_done: Mapped[int] = mapped_column(Integer, default=0)
    report_json: Mapped[str] = mapped_column(Text, default="[]")
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class Store:
    """Access to one SQLite database, with the pragmas and locking it needs.

    Parameters
    ----------
    url : str
        SQLAlchemy URL, e.g. ``sqlite:///qdmapper-data/qdmapper.db``.
    """

    def __init__(self, url: str) -> None:
        self.engine = create_engine(url, connect_args={"timeout": 30, "check_same_thread": False})

        @event.listens_for(self.engine, "connect")
        def _on_connect(connection, _record) -> None:
            # Let SQLAlchemy's begin event (below) open transactions, as BEGIN IMMEDIATE.
            connection.isolation_level = None
            cursor = connection.cursor()
            for pragma in ("journal_mode=WAL", "synchronous=NORMAL", "busy_timeout=30000", "foreign_keys=ON"):
                cursor.execute(f"PRAGMA {pragma}")
            cursor.close()

        @event.listens_for(self.engine, "begin")
        def _on_begin(connection) -> None:
            # Writers take the lock up front: no "database is locked" from read-then-write.
            connection.exec_driver_sql("BEGIN IMMEDIATE")

        Base.metadata.create_all(self.engine)
        self._sessions = sessionmaker(self.engine, expire_on_commit=False)

    @contextmanager
    def session(self) -> Iterator[Session]:
        """A short transaction, committed on success and rolled back on error."""
        with self._sessions() as session, session.begin():
            yield session

    def add_experiment(self, name: str, config_json: str, evaluations_total: int) -> int:
        """Queue a new experiment and return its id."""
        with self.session() as session:
            row = ExperimentRow(name=name, config_json=config_json, evaluations_total=evaluations_total)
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
        with self.session() as session:
            session.execute(update(ExperimentRow).where(ExperimentRow.id == experiment_id).values(**values))

    def claim_next_queued(self, experiment_id: int | None = None) -> ExperimentRow | None:
        """Mark the oldest queued experiment (or the given one, if queued) running; return it."""
        with self.session() as session:
            query = select(ExperimentRow).where(ExperimentRow.status == ExperimentStatus.QUEUED.value)
            if experiment_id is not None:
                query = query.where(ExperimentRow.id == experiment_id)
            row = session.scalars(query.order_by(ExperimentRow.id)).first()
            if row is None:
                return None
            now = utcnow()
            row.status = ExperimentStatus.RUNNING.value
            row.started_at = row.started_at or now
            row.heartbeat_at = now
            row.session_started_at = now
            row.session_start_evaluations = row.evaluations_done
            return row

    def requeue_interrupted(self) -> list[int]:
        """At start-up: experiments left 'running' by a dead coordinator go back to 'queued'."""
        with self.session() as session:
            rows = list(session.scalars(select(ExperimentRow).where(ExperimentRow.status == ExperimentStatus.RUNNING.value)))
            for row in rows:
                row.status = ExperimentStatus.QUEUED.value
            return [row.id for row in rows]

    def add_evaluation(self, evaluation: EvaluationRow, runs: list[RunRow]) -> int:
        """Store a finished evaluation and its runs in one transaction; return its id."""
        with self.session() as session:
            session.add(evaluation)
            session.flush()
            for run in runs:
                run.evaluation_id = evaluation.id
            session.add_all(runs)
            session.execute(
                update(ExperimentRow)
                .where(ExperimentRow.id == evaluation.experiment_id)
                .values(evaluations_done=ExperimentRow.evaluations_done + 1, heartbeat_at=utcnow())
            )
            return evaluation.id

    def evaluations_of_iteration(self, experiment_id: int, iteration: int) -> dict[int, EvaluationRow]:
        """Evaluations already stored for one iteration, by batch index (used on resume)."""
        with self.session() as session:
            rows = session.scalars(
                select(EvaluationRow).where(EvaluationRow.experiment_id == experiment_id, EvaluationRow.iteration == iteration)
            )
            return {row.batch_index: row for row in rows}

    def evaluation(self, evaluation_id: int) -> EvaluationRow | None:
        """One evaluation row, or None."""
        with self.session() as session:
            return session.get(EvaluationRow, evaluation_id)

    def runs(self, evaluation_id: int) -> list[RunRow]:
        """The solver runs of one evaluation."""
        with self.session() as session:
            return list(session.scalars(select(RunRow).where(RunRow.evaluation_id == evaluation_id).order_by(RunRow.id)))

    def count_evaluations(self, experiment_id: int) -> int:
        """Number of evaluations stored for an experiment."""
        with self.session() as session:
            return session.scalar(select(func.count()).where(EvaluationRow.experiment_id == experiment_id))

    def replace_archive(self, experiment_id: int, cells: list[ArchiveCellRow], **experiment_values) -> None:
        """Replace an experiment's archive cells and progress fields in one transaction."""
        with self.session() as session:
            session.query(ArchiveCellRow).filter(ArchiveCellRow.experiment_id == experiment_id).delete()
            session.add_all(cells)
            session.execute(update(ExperimentRow).where(ExperimentRow.id == experiment_id).values(**experiment_values))

    def archive_cells(self, experiment_id: int) -> list[ArchiveCellRow]:
        """An experiment's archive cells, by cell index."""
        with self.session() as session:
            return list(
                session.scalars(
                    select(ArchiveCellRow).where(ArchiveCellRow.experiment_id == experiment_id).order_by(ArchiveCellRow.cell_index)
                )
            )

    def archive_cell(self, experiment_id: int, cell_index: int) -> ArchiveCellRow | None:
        """One archive cell, or None."""
        with self.session() as session:
            return session.get(ArchiveCellRow, (experiment_id, cell_index))


    def add_validation(self, request_json: str, runs_total: int) -> int:
        """Store a new validation job; return its id."""
        with self.session() as session:
            row = ValidationJobRow(request_json=request_json, runs_total=runs_total)
            session.add(row)
            session.flush()
            return row.id

    def validation(self, job_id: int) -> ValidationJobRow | None:
        """One validation job, or None."""
        with self.session() as session:
            return session.get(ValidationJobRow, job_id)

    def update_validation(self, job_id: int, **values) -> None:
        """Set columns of one validation job."""
        with self.session() as session:
            session.execute(update(ValidationJobRow).where(ValidationJobRow.id == job_id).values(**values))

    def unfinished_validations(self) -> list[int]:
        """Validation jobs that are queued or were running when a coordinator stopped."""
        with self.session() as session:
            query = select(ValidationJobRow.id).where(ValidationJobRow.status.in_(("queued", "running")))
            return list(session.scalars(query))


def dumps(value) -> str:
    """Compact JSON for storage columns."""
    return json.dumps(value, separators=(",", ":"))
