"""HTTP response schemas and path-parameter types (requests are services.ExperimentConfig and ValidationRequest)."""

from typing import Annotated

from fastapi import Path, Query
from pydantic import AfterValidator, BaseModel, Field

from services import SQLITE_INTEGER_MAX, RunStatus, ValidationRow

# Path ids: an integer SQLite cannot store names nothing, so it is a 404 (see api.app), not a 500.
ExperimentId = Annotated[int, Path(ge=1, le=SQLITE_INTEGER_MAX, description="an experiment's id")]
ValidationId = Annotated[int, Path(ge=1, le=SQLITE_INTEGER_MAX, description="a validation job's id")]
CellIndex = Annotated[int, Path(ge=0, le=SQLITE_INTEGER_MAX, description="an archive cell's flat index")]
InstanceIndex = Annotated[int, Path(ge=0, le=SQLITE_INTEGER_MAX, description="an instance's number, from 0")]
# The same bounds on optional query numbers; out of range there is a 422 naming the parameter.
CellQuery = Annotated[int | None, Query(ge=0, le=SQLITE_INTEGER_MAX, description="an archive cell's flat index")]
InstanceQuery = Annotated[int | None, Query(ge=0, le=SQLITE_INTEGER_MAX, description="an instance's number, from 0")]


def _distinct_cells(cells: list[int]) -> list[int]:
    """The cells as given; ValueError when one repeats (a figure would draw its map twice)."""
    repeated = sorted({cell for cell in cells if cells.count(cell) > 1})
    if repeated:
        raise ValueError(f"cells repeat {repeated}: give each cell once")
    return cells


CellsQuery = Annotated[
    list[Annotated[int, Field(ge=0, le=SQLITE_INTEGER_MAX)]],
    Query(max_length=4, description="up to four distinct archive cells' flat indices"),
    AfterValidator(_distinct_cells),
]


class SubmitResponse(BaseModel):
    """The answer to POST /experiments."""

    id: int
    status: str
    url: str


class ClippedMapsOut(BaseModel):
    """Maps whose measures lay beyond an edge of the archive's ranges: stored in the edge cell with their true values."""

    maps: int = Field(description="maps counted")
    clipped: int = Field(description="maps with at least one measure outside its [low, high]")
    share: float = Field(description="clipped / maps")
    per_measure: dict[str, float] = Field(description="per measure, the share of maps outside its range")


class ClippingOut(BaseModel):
    """How much of an archive lies beyond its measure ranges, as of its last rewrite."""

    elites: ClippedMapsOut = Field(description="the archive's elites")
    evaluated: ClippedMapsOut = Field(description="every map evaluated successfully so far")


class RepairTallyOut(BaseModel):
    """How close a set of repairs came to the fewest cell changes (each repair's own record is in its cell's view)."""

    maps: int = Field(description="maps repaired")
    proved: int = Field(description="repairs proved to change the fewest cells")
    within_5_percent: int = Field(description="repairs at most 5 % above their proven lower bound on the fewest changes")
    proved_share: float = Field(description="proved / maps")
    mean_gap: float = Field(description="mean of the cells changed above the proven lower bound")
    max_gap: int = Field(description="the most cells changed above the proven lower bound")
    mean_hamming: float = Field(description="mean cells changed")
    wall_capped: int = Field(description="repairs the wall-clock safety cap stopped (a rerun may give another map)")


class RepairsOut(BaseModel):
    """How close an experiment's repairs came to the fewest changes: a repair not proved within its budget is the best
    found."""

    elites: RepairTallyOut | None = Field(default=None, description="the archive's elites, as of its last rewrite "
                                                                    "(null before the first)")
    evaluated: RepairTallyOut | None = Field(default=None, description="every map repaired so far")


class ExperimentOut(BaseModel):
    """Status and progress of one experiment."""

    id: int
    name: str
    status: str
    error: str
    created_at: str
    evaluations_done: int
    evaluations_total: int
    progress: float
    iterations_done: int
    qd_score: float
    coverage: float
    best_objective: float | None
    clipping: ClippingOut | None = Field(description="maps beyond the measure ranges, in edge cells (null before the "
                                                     "first archive, and for experiments stored before it was counted)")
    repairs: RepairsOut | None = Field(default=None, description="how close the repairs came to the fewest changes (null "
                                                                 "before the first map, and for experiments stored before "
                                                                 "it was counted)")
    evaluations_per_second: float | None
    eta_seconds: float | None
    results_dir: str | None


class DeletedExperimentOut(BaseModel):
    """What deleting an experiment removed."""

    id: int
    name: str
    evaluations: int = Field(description="stored maps deleted")
    runs: int = Field(description="solver runs deleted")
    files_left: list[str] = Field(description="result files that could not be removed, with the reason (normally none)")


class DeletedValidationOut(BaseModel):
    """The validation job a delete removed, as it ended."""

    id: int
    status: str = Field(description="done, failed or cancelled")
    runs_done: int
    runs_total: int


class _EnvironmentFields(BaseModel):
    fingerprint: str = Field(description="first 16 hex digits of the record's SHA-256")
    role: str = Field(description="coordinator (the search and the NCA) or worker (repair, instances, solvers)")
    nodes: list[str] = Field(description="the Ray nodes that ran under it")
    record: dict = Field(description="qdmapper source digest and git commit, library versions, SHA-256 of the "
                                     "files and folders the solver commands name, Python, platform and CPU model")
    line: str = Field(description="the record in one line, as the command line prints it")
    warning: str | None = Field(description="for a worker set-up that differs from the first: in what, as printed")


class EnvironmentOut(_EnvironmentFields):
    """One environment that made an experiment's results (the coordinator's or the workers')."""

    maps: int = Field(description="evaluations stored from workers under this environment (0 for the coordinator)")


class ValidationEnvironmentOut(_EnvironmentFields):
    """One worker environment that made a validation's runs."""

    instances: int = Field(description="map instances run under it (every algorithm on each)")


class CellOut(BaseModel):
    """One archive cell: its index, measures, objective and links to its map."""

    index: int
    grid_index: list[int]
    measures: list[float]
    objective: float
    per_algorithm: dict[str, dict[str, float]]
    evaluation_id: int
    node: str = Field(description="the Ray node that evaluated the map")
    no_solution_runs: dict[str, int] = Field(default_factory=dict,
                                             description="per algorithm, runs that proved no solution (PBS)")
    map_url: str


class RunOut(BaseModel):
    """One solver run of an elite map."""

    algorithm: str
    instance: int
    seed: int = Field(description="the --seed the solver ran with (the map's instance seed + the instance number)")
    status: RunStatus
    reason: str
    cpu_seconds: float = Field(description="CPU seconds of this instance (OS-measured; in a batch, its share)")
    startup_cpu_seconds: float = Field(description="a batch process's start-up CPU, reported apart (0 for one-instance runs)")
    system_failure: bool = Field(description="failed for the system's reasons, not the solver's")
    agents_at_goal: int
    num_agents: int
    soc: int | None
    makespan: int | None


class EliteOut(CellOut):
    """An archive cell with everything about its map."""

    map: str
    raw_map: str
    repair: dict
    instances: int
    scen_urls: list[str]
    png_url: str
    runs: list[RunOut]


class AlgorithmOut(BaseModel):
    """A registered algorithm and whether it can run here."""

    name: str
    metric: str
    makespan_limit: int
    description: str
    suboptimality: float | None = Field(description="the default bound w a config's 'suboptimality' replaces; null: takes none")
    available: bool
    problem: str | None


class ValidationOut(BaseModel):
    """A validation job: status, progress and (when done) its report."""

    id: int
    status: str
    error: str
    runs_done: int
    runs_total: int
    progress: float
    report: list[ValidationRow]
    csv_url: str
