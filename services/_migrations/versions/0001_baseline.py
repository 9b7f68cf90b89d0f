"""Baseline: the schema as it was before it was versioned (databases made by create_all)."""

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision = None


def upgrade() -> None:
    """Create the five tables as the first released coordinator made them."""
    op.create_table(
        "experiments",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("config_json", sa.Text, nullable=False),
        sa.Column("status", sa.String(20), nullable=False),
        sa.Column("error", sa.Text, nullable=False),
        sa.Column("cancel_requested", sa.Boolean, nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("started_at", sa.DateTime(timezone=True)),
        sa.Column("finished_at", sa.DateTime(timezone=True)),
        sa.Column("heartbeat_at", sa.DateTime(timezone=True)),
        sa.Column("evaluations_total", sa.Integer, nullable=False),
        sa.Column("evaluations_done", sa.Integer, nullable=False),
        sa.Column("iterations_done", sa.Integer, nullable=False),
        sa.Column("session_started_at", sa.DateTime(timezone=True)),
        sa.Column("session_start_evaluations", sa.Integer, nullable=False),
        sa.Column("qd_score", sa.Float, nullable=False),
        sa.Column("coverage", sa.Float, nullable=False),
        sa.Column("best_objective", sa.Float),
        sa.Column("best_metric", sa.Float),
    )
    op.create_index("ix_experiments_status", "experiments", ["status"])
    op.create_table(
        "evaluations",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("experiment_id", sa.Integer, sa.ForeignKey("experiments.id", ondelete="CASCADE"), nullable=False),
        sa.Column("iteration", sa.Integer, nullable=False),
        sa.Column("batch_index", sa.Integer, nullable=False),
        sa.Column("params", sa.LargeBinary, nullable=False),
        sa.Column("success", sa.Boolean, nullable=False),
        sa.Column("failure_reason", sa.Text, nullable=False),
        sa.Column("raw_map", sa.Text, nullable=False),
        sa.Column("repaired_map", sa.Text),
        sa.Column("repair_json", sa.Text, nullable=False),
        sa.Column("instance_seed", sa.Integer, nullable=False),
        sa.Column("scen_json", sa.Text, nullable=False),
        sa.Column("objective", sa.Float),
        sa.Column("metric", sa.Float),
        sa.Column("measures_json", sa.Text, nullable=False),
        sa.Column("per_algorithm_json", sa.Text, nullable=False),
        sa.Column("details_json", sa.Text, nullable=False),
        sa.Column("agents", sa.Integer, nullable=False),
        sa.Column("timings_json", sa.Text, nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.UniqueConstraint("experiment_id", "iteration", "batch_index"),
    )
    op.create_index("ix_evaluations_experiment_id", "evaluations", ["experiment_id"])
    op.create_table(
        "runs",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("evaluation_id", sa.Integer, sa.ForeignKey("evaluations.id", ondelete="CASCADE"), nullable=False),
        sa.Column("algorithm", sa.String(100), nullable=False),
        sa.Column("instance", sa.Integer, nullable=False),
        sa.Column("status", sa.String(20), nullable=False),
        sa.Column("reason", sa.Text, nullable=False),
        sa.Column("cpu_seconds", sa.Float, nullable=False),
        sa.Column("wall_seconds", sa.Float, nullable=False),
        sa.Column("num_agents", sa.Integer, nullable=False),
        sa.Column("agents_at_goal", sa.Integer, nullable=False),
        sa.Column("soc", sa.Integer),
        sa.Column("makespan", sa.Integer),
        sa.Column("first_solution_cpu_seconds", sa.Float),
        sa.Column("lower_bound", sa.Integer),
        sa.Column("counters_json", sa.Text, nullable=False),
    )
    op.create_index("ix_runs_evaluation_id", "runs", ["evaluation_id"])
    op.create_table(
        "archive_cells",
        sa.Column("experiment_id", sa.Integer, sa.ForeignKey("experiments.id", ondelete="CASCADE"), primary_key=True),
        sa.Column("cell_index", sa.Integer, primary_key=True),
        sa.Column("grid_index_json", sa.Text, nullable=False),
        sa.Column("measures_json", sa.Text, nullable=False),
        sa.Column("objective", sa.Float, nullable=False),
        sa.Column("evaluation_id", sa.Integer, sa.ForeignKey("evaluations.id"), nullable=False),
    )
    op.create_table(
        "validations",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("request_json", sa.Text, nullable=False),
        sa.Column("status", sa.String(20), nullable=False),
        sa.Column("error", sa.Text, nullable=False),
        sa.Column("runs_total", sa.Integer, nullable=False),
        sa.Column("runs_done", sa.Integer, nullable=False),
        sa.Column("report_json", sa.Text, nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
    )


def downgrade() -> None:
    """Drop every table."""
    for table in ("validations", "archive_cells", "runs", "evaluations", "experiments"):
        op.drop_table(table)
