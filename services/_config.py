"""Experiment configuration: the pydantic models a YAML config or a POST body becomes."""

from math import prod
from pathlib import Path
from typing import Annotated, Literal, TypeVar

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializerFunctionWrapHandler,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_serializer,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from services.generator import NCAGenerator
from workers import REALIZATIONS, Direction, Metric, Realization
from workers.instances import InstanceMethod
from workers.measures import TileReferenceName


def field_error(location: tuple, message: str, value) -> ValidationError:
    """A validation error located at ``location`` (e.g. ("objective", "target")), for checks across fields.

    Model-level checks raise it so that a 422 names the field, not just the model.
    """
    detail = InitErrorDetails(type=PydanticCustomError("value_error", message), loc=location, input=value)
    return ValidationError.from_exception_data("ExperimentConfig", [detail])


# Server-side limits. Each keeps the paper's full-size runs expressible (64x64 maps, 150
# agents, T = 20 s, 10,000 evaluations, 5 x 20 batches, 80 x 80 archives) and bounds what
# one request can make a 2-core, 24 GiB coordinator or worker hold or do.
MAX_MAP_SIDE = 128  # all-pairs measures hold (free cells)^2 entries: 16,384^2 is 3 GiB per worker
MAX_AGENTS = 2048  # per-agent distance tables of a run: agents x cells
MAX_INSTANCES = 100  # N_e per map (paper 5)
MAX_PAIRS_PER_MAP = 20_000  # instances x agents: the start/goal text stored with every evaluation
MAX_TIME_LIMIT = 600.0  # T in CPU seconds per run (paper 20)
MAX_MAP_CPU_SECONDS = 3600.0  # instances x sum of T: how long one map's task may hold a core
MAX_MAKESPAN = 10_000  # timesteps a path may reach (the solvers take a 32-bit integer; paths grow with it)
MAX_WORK = 10**15  # the 'work' cap stays an exact float
MAX_EVALUATIONS = 100_000  # maps per experiment (paper 10,000): stored evaluations
MAX_EMITTERS = 20
MAX_BATCH = 200
MAX_MAPS_PER_ITERATION = 1000  # emitters x batch: NCA tensors and Ray tasks in flight at once
MAX_HIDDEN_CHANNELS = 64  # NCA width: the solution dimension (5,506 at 64)
MAX_ARCHIVE_CELLS = 65_536  # product of the bins (paper 6,400)
MAX_ARCHIVE_BYTES = 4 * 2**30  # cells x dimension x 8 B x 2 archives (pyribs stores every elite's solution)
MAX_COVARIANCE_BYTES = 2 * 2**30  # full CMA-ES: emitters x dimension^2 x 8 B
MAX_MEASURE_MAGNITUDE = 1e9  # measure ranges and thresholds stay finite when subtracted
MAX_ALGORITHMS = 8
MAX_SUBOPTIMALITY = 100.0  # EECBS's w: beyond it the focal lists hold every node anyway
MAX_UNFINISHED_EXPERIMENTS = 100  # queued or running at once: what submitted but unrun work may store
MAX_UNFINISHED_VALIDATIONS = 20  # queued or running at once (two run, the rest wait)
MAX_NAME_LENGTH = 200
SQLITE_INTEGER_MAX = 2**63 - 1  # ids beyond it cannot be stored, so they name nothing
_Record = TypeVar("_Record", bound=BaseModel)

MapMeasureName = Literal[
    "obstacles", "tile_kl", "tile_entropy", "tile_kl_padded", "betweenness_std", "penultimate_count_std",
    "lambda2", "wl_kl",
]  # fmt: skip
MeasureName = Literal[MapMeasureName, "agents"]


class _Strict(BaseModel):
    """Base for config sections: unknown keys are errors, not silently ignored; NaN and infinities too."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


_Cells = Annotated[int, Field(ge=0, le=MAX_MAP_SIDE**2, strict=True)]
_Agents = Annotated[int, Field(ge=1, le=MAX_AGENTS, strict=True)]
_Float = Annotated[float, Field(strict=True)]  # strict: an int is a float, a string or a bool is not


class MapSpec(_Strict):
    """Size of the generated maps and the obstacle-count bounds the repair enforces."""

    height: int = Field(32, ge=4, le=MAX_MAP_SIDE, strict=True)
    width: int = Field(32, ge=4, le=MAX_MAP_SIDE, strict=True)
    obstacle_bounds: tuple[_Cells, _Cells] = Field((307, 717), description="[O_lb, O_ub] obstacles after repair")

    @model_validator(mode="after")
    def _bounds_fit(self) -> "MapSpec":
        low, high = self.obstacle_bounds
        if not low <= high:
            raise field_error(("obstacle_bounds",), "obstacle_bounds must satisfy low <= high", list(self.obstacle_bounds))
        if high > self.height * self.width - 2:
            message = f"obstacle_bounds upper {high} leaves fewer than 2 free cells on a {self.height}x{self.width} map"
            raise field_error(("obstacle_bounds",), message, list(self.obstacle_bounds))
        return self


class GeneratorSpec(_Strict):
    """The NCA generator."""

    iterations: int = Field(50, ge=1, le=1000, strict=True, description="NCA steps C")
    hidden_channels: int = Field(32, ge=1, le=MAX_HIDDEN_CHANNELS, strict=True)

    @property
    def solution_dim(self) -> int:
        """Length of the NCA parameter vector CMA-MAE searches."""
        return NCAGenerator(self.iterations, self.hidden_channels).num_params


class SearchSpec(_Strict):
    """The quality-diversity search (pyribs).

    ``cma-mae`` is what the paper's text describes: a soft archive (``learning_rate``,
    ``threshold_min``) drives improvement-ranked emitters, with mu selection and a
    restart whenever no solution of a batch improved the archive (the paper is silent
    on restarts; this is the rule of the parent work's CMA-MAE runs). ``cma-me`` is what the authors ran
    (pyribs 0.4's ImprovementEmitter): a plain elitist archive, two-stage improvement
    ranking (new cells first), parents = the solutions that entered the archive
    ("filter"), and a restart from a random elite whenever no solution of a batch
    entered it ("no_improvement"); ``learning_rate`` and ``threshold_min`` do not apply.
    Both use truncation weights log(mu + 1/2) - log(i) and start every emitter at x0 = 0.
    """

    algorithm: Literal["cma-mae", "cma-me"] = "cma-mae"
    evaluations: int = Field(10_000, ge=1, le=MAX_EVALUATIONS, strict=True, description="total maps to evaluate")
    emitters: int = Field(5, ge=1, le=MAX_EMITTERS, strict=True)
    batch_size: int = Field(10, ge=2, le=MAX_BATCH, strict=True)
    sigma0: _Float = Field(0.2, gt=0, le=100)
    es: Literal["sep_cma_es", "lm_ma_es", "cma_es"] = "sep_cma_es"
    learning_rate: _Float = Field(0.01, gt=0, le=1, description="cma-mae only")
    threshold_min: _Float = Field(0.0, ge=-MAX_MEASURE_MAGNITUDE, le=MAX_MEASURE_MAGNITUDE, description="cma-mae only")

    @model_validator(mode="after")
    def _settings_of_the_algorithm(self) -> "SearchSpec":
        if self.algorithm == "cma-me":
            # A stored config carries every default, so only values other than the
            # defaults are refused: a cma-me config survives its own round trip.
            fields = type(self).model_fields
            given = sorted(name for name in ("learning_rate", "threshold_min") if getattr(self, name) != fields[name].default)
            if given:
                message = f"{', '.join(given)} apply to cma-mae only (cma-me keeps a plain elitist archive)"
                raise field_error((given[0],), message, getattr(self, given[0]))
        if self.maps_per_iteration > MAX_MAPS_PER_ITERATION:
            message = f"emitters x batch_size = {self.maps_per_iteration} maps per iteration; at most {MAX_MAPS_PER_ITERATION}"
            raise field_error(("batch_size",), message, self.batch_size)
        return self

    @property
    def maps_per_iteration(self) -> int:
        """Solutions asked per iteration: emitters x batch size."""
        return self.emitters * self.batch_size

    @property
    def iterations(self) -> int:
        """Iterations needed to reach the evaluation budget (the last may overshoot)."""
        return -(-self.evaluations // self.maps_per_iteration)


class InstanceSpec(_Strict):
    """MAPF instances generated on every repaired map.

    ``method``: ``even``, the MAPF benchmark's distance buckets (the paper's text), or
    ``far-bands``, the rule of the code that made the paper's archives: pairs longer than
    a quarter of the map's longest shortest path, agents spread over five row-major bands
    of starts (``workers.instances.generate_far_band_instances``).

    With an ``agents`` measure the search also chooses the number of agents, within
    ``agents_range``; ``agents`` is then refused, as it would have no effect (and left
    out of the dump, so that a stored config reads back).
    """

    count: int = Field(5, ge=1, le=MAX_INSTANCES, strict=True, description="N_e instances per map")
    method: InstanceMethod = Field("even", description="even (the benchmark's buckets) or far-bands (the authors' code)")
    agents: _Agents = 150
    agents_range: tuple[_Agents, _Agents] | None = Field(None, description="[min, max] agents when 'agents' is a measure")

    @model_validator(mode="after")
    def _range(self, info: ValidationInfo) -> "InstanceSpec":
        if self.agents_range is not None and not self.agents_range[0] <= self.agents_range[1]:
            raise field_error(("agents_range",), "agents_range must satisfy min <= max", list(self.agents_range))
        # model_fields_set: only an agents the caller gave is refused, not the default the model fills in.
        if self.agents_range is not None and "agents" in self.model_fields_set and submitted(info):
            message = "give agents or agents_range, not both: with agents_range the search chooses the agents and agents has no effect"
            raise field_error(("agents",), message, self.agents)
        if self.count * self.max_agents > MAX_PAIRS_PER_MAP:
            message = f"count x agents = {self.count * self.max_agents} start/goal pairs per map; at most {MAX_PAIRS_PER_MAP}"
            raise field_error(("count",), message, self.count)
        return self

    @model_serializer(mode="wrap")
    def _without_unused_agents(self, handler: SerializerFunctionWrapHandler) -> dict:
        # A stored config is its dump: with the default agents in it, it would not validate again.
        data = handler(self)
        if self.agents_range is not None:
            data.pop("agents", None)
        return data

    @property
    def max_agents(self) -> int:
        """The most agents any instance can have."""
        return self.agents_range[1] if self.agents_range else self.agents


class AlgorithmSpec(_Strict):
    """One MAPF algorithm run on every instance."""

    name: str = Field(min_length=1, max_length=MAX_NAME_LENGTH, description="a registered algorithm: see GET /algorithms")
    time_limit: _Float = Field(20.0, gt=0, le=MAX_TIME_LIMIT, description="CPU seconds per run (T)")
    makespan_limit: int | None = Field(None, ge=1, le=MAX_MAKESPAN, strict=True,
                                       description="default: the algorithm's (PIBT 1000, LTF 512)")  # fmt: skip
    work_limit: int | None = Field(None, ge=1, le=MAX_WORK, strict=True,
                                   description="cap of the 'work' metric (expansions); needed for it")  # fmt: skip
    suboptimality: _Float | None = Field(None, ge=1.0, le=MAX_SUBOPTIMALITY,
                                         description="EECBS's bound w (default 1.5, the paper's; the authors ran 1.2)")  # fmt: skip


class ObjectiveSpec(_Strict):
    """What the archive optimises.

    - ``single``: one algorithm; hard maps maximise its runtime (or work) or minimise
      its RSR.
    - ``difference``: two algorithms; |v_A - v_B| of their metric (the paper's EECBS vs
      PBS and PIBT vs LTF); the signed difference is stored per map.
    - ``rank``: two or more algorithms; with ``target``, how much harder the map is for
      the target than for the best of the others; without, the spread between the
      algorithm that finds the map hardest and the one that finds it easiest.
    ``direction: easy`` minimises the same quantity instead (maps that are easy for the
    algorithm, or on which the algorithms agree).
    """

    realization: Realization = "single"
    metric: Metric | None = Field(None, description="default: the algorithms' own (runtime or rsr)")
    direction: Direction = "hard"
    target: str | None = Field(None, max_length=MAX_NAME_LENGTH, description="rank realization: the algorithm whose weak maps are sought")


class MeasureSpec(_Strict):
    """One archive dimension.

    Values beyond ``low`` or ``high`` go to the edge cell (as in the paper's archives)
    and keep their true value in the archive; see ``services.clipping_summary``.
    ``reference`` chooses the paper's ``tile_kl`` reference: ``maze`` (the default; the
    60 MovingAI maze maps, as the authors' CBS, EECBS, PBS and EECBS-vs-PBS archives) or
    ``all-mapf`` (the authors' vector of their PIBT, LTF and PIBT-vs-LTF archives).
    """

    name: MeasureName
    low: _Float = Field(ge=-MAX_MEASURE_MAGNITUDE, le=MAX_MEASURE_MAGNITUDE)
    high: _Float = Field(ge=-MAX_MEASURE_MAGNITUDE, le=MAX_MEASURE_MAGNITUDE)
    bins: int = Field(ge=1, le=1000, strict=True)
    reference: TileReferenceName | None = Field(None, description="tile_kl only: maze (default) or all-mapf")

    @model_validator(mode="after")
    def _range(self) -> "MeasureSpec":
        if not self.low < self.high:
            raise field_error(("high",), "low must be below high", self.high)
        if self.reference is not None and self.name != "tile_kl":
            raise field_error(("reference",), f"reference applies to tile_kl only, not {self.name}", self.reference)
        return self


class RepairSpec(_Strict):
    """The map repair."""

    # 1 s: the exact DP proves most NCA maps in milliseconds; what it cannot prove in a
    # second CP-SAT rarely proves in ten (benchmarks/results/repair.md), so the best
    # repair found stands with its gap instead of stalling a worker.
    time_limit: _Float = Field(1.0, gt=0, le=600, description=(
        "work budget per map for the repair in nominal seconds (DP and CP-SAT work limits: reproducible; a wall-clock cap of "
        "5x + 1 s guards an overloaded machine); past it the best found stands, with its gap"))


class ExperimentConfig(_Strict):
    """A whole QD-MAPPER experiment."""

    name: str = Field(min_length=1, max_length=MAX_NAME_LENGTH)
    seed: int = Field(0, ge=0, le=2**31 - 1, strict=True)
    map: MapSpec = MapSpec()
    generator: GeneratorSpec = GeneratorSpec()
    search: SearchSpec = SearchSpec()
    instances: InstanceSpec = InstanceSpec()
    algorithms: list[AlgorithmSpec] = Field(min_length=1, max_length=MAX_ALGORITHMS)
    objective: ObjectiveSpec = ObjectiveSpec()
    measures: list[MeasureSpec] = Field(min_length=1, max_length=4)
    repair: RepairSpec = RepairSpec()

    @field_validator("measures")
    @classmethod
    def _distinct_measures(cls, measures: list[MeasureSpec]) -> list[MeasureSpec]:
        names = [m.name for m in measures]
        if len(set(names)) != len(names):
            raise ValueError(f"measures repeat a name: {names}")
        return measures

    @model_validator(mode="after")
    def _consistent(self, info: ValidationInfo) -> "ExperimentConfig":
        objective, count = self.objective, len(self.algorithms)
        problem = REALIZATIONS[objective.realization].check(count, objective.target)
        if problem:
            raise field_error(("objective", "realization"), problem, objective.realization)
        names = [a.name for a in self.algorithms]
        if len(set(names)) != len(names):
            raise field_error(("algorithms",), f"algorithms repeat a name: {names}", names)
        if objective.target is not None and objective.target not in names:
            raise field_error(("objective", "target"), f"objective.target must name one of the algorithms {names}", objective.target)
        if objective.metric == "work" and any(a.work_limit is None for a in self.algorithms):
            raise field_error(("objective", "metric"), "the 'work' metric needs a work_limit on every algorithm", "work")
        unused = next((index for index, a in enumerate(self.algorithms) if a.work_limit is not None), None)
        if objective.metric != "work" and unused is not None and submitted(info):
            metric = objective.metric or "not set (the algorithms' own, runtime or rsr)"
            message = f"work_limit only applies with objective.metric work; the metric here is {metric}"
            raise field_error(("algorithms", unused, "work_limit"), message, self.algorithms[unused].work_limit)
        free_cells = self.map.height * self.map.width - self.map.obstacle_bounds[1]
        if self.instances.max_agents > free_cells:
            message = f"{self.instances.max_agents} agents do not fit in {free_cells} free cells (map size minus the obstacle upper bound)"
            raise field_error(("instances", "agents"), message, self.instances.max_agents)
        has_agents = any(m.name == "agents" for m in self.measures)
        if has_agents != (self.instances.agents_range is not None):
            raise field_error(("instances", "agents_range"), "an 'agents' measure and instances.agents_range go together",
                              self.instances.agents_range)  # fmt: skip
        if submitted(info):
            self._check_measure_ranges()
        self._check_budgets()
        return self

    def _reachable_values(self) -> dict[str, tuple[str, tuple[int, int]]]:
        """The values a measure can take where the config fixes them: measure name -> (the field that does, [low, high])."""
        instances = self.instances
        if instances.agents_range is not None:
            agents = ("instances.agents_range", instances.agents_range)
        else:
            agents = ("instances.agents", (instances.agents, instances.agents))
        # Only these two: the other measures are properties of the map's layout, which the config does not bound.
        return {"obstacles": ("map.obstacle_bounds", self.map.obstacle_bounds), "agents": agents}

    def _check_measure_ranges(self) -> None:
        """Refuse a measure range that misses every value the config allows (every map would land in an edge cell).

        A partial overlap stands: the paper's ranges equal the obstacle bounds, and
        values beyond a range go to its edge cell by design.
        """
        reachable = self._reachable_values()
        for index, measure in enumerate(self.measures):
            if measure.name not in reachable:
                continue
            field, (low, high) = reachable[measure.name]
            side = "low" if measure.low > high else "high" if measure.high < low else None
            if side is not None:
                message = (f"the {measure.name} range [{measure.low:g}, {measure.high:g}] does not overlap {field} [{low}, {high}]: "
                           "every map would land in an edge cell")  # fmt: skip
                raise field_error(("measures", index, side), message, getattr(measure, side))

    @property
    def cell_count(self) -> int:
        """How many cells the archive has (the product of the measures' bins)."""
        return prod(m.bins for m in self.measures)

    @property
    def stored_bytes(self) -> int:
        """About the most the experiment stores on disk: its maps' rows (maps, instances, runs) and its search checkpoint.

        Measured on configs/quick.yaml (2026-12-24): 37 KB per map in the SQLite file,
        48 bytes per agent of a stored instance; the estimate is above that by design.
        SQLite's journal (a few MB, whatever the experiments) is left to the reserve the
        settings keep free (``Settings.disk_reserve``).
        """
        cells = self.map.height * (self.map.width + 1)
        agents = self.instances.agents_range[1] if self.instances.agents_range else self.instances.agents
        dimension = self.generator.solution_dim
        per_map = (2 * cells + 4 * dimension + self.instances.count * (50 * agents + 64)
                   + self.instances.count * len(self.algorithms) * 400 + 2048)  # fmt: skip
        archives = 2 * self.cell_count * dimension * 8
        return int(1.3 * self.search.evaluations * per_map) + archives

    def _check_budgets(self) -> None:
        """Refuse configs whose per-map CPU time, archives or covariance matrices would not fit the limits."""
        map_seconds = self.instances.count * sum(a.time_limit for a in self.algorithms)
        if map_seconds > MAX_MAP_CPU_SECONDS:
            message = f"instances.count x the algorithms' time limits = {map_seconds:g} CPU s per map; at most {MAX_MAP_CPU_SECONDS:g}"
            raise field_error(("algorithms",), message, map_seconds)
        cells = self.cell_count
        if cells > MAX_ARCHIVE_CELLS:
            raise field_error(("measures",), f"the bins make {cells} archive cells; at most {MAX_ARCHIVE_CELLS}", cells)
        dimension = self.generator.solution_dim
        archive_bytes = 2 * cells * dimension * 8
        if archive_bytes > MAX_ARCHIVE_BYTES:
            message = (f"{cells} cells x {dimension} NCA parameters need {archive_bytes / 2**30:.1f} GiB of archives; "
                       f"at most {MAX_ARCHIVE_BYTES / 2**30:g} (fewer bins or generator.hidden_channels)")  # fmt: skip
            raise field_error(("measures",), message, cells)
        covariance_bytes = self.search.emitters * dimension**2 * 8
        if self.search.es == "cma_es" and covariance_bytes > MAX_COVARIANCE_BYTES:
            message = (f"{self.search.emitters} full CMA-ES emitters at {dimension} parameters need "
                       f"{covariance_bytes / 2**30:.1f} GiB of covariance; at most {MAX_COVARIANCE_BYTES / 2**30:g} "
                       "(sep_cma_es or lm_ma_es, fewer emitters or hidden_channels)")  # fmt: skip
            raise field_error(("search", "es"), message, self.search.es)


class StoredRecordError(ValueError):
    """A stored config or request that does not validate under this version (e.g. made before a limit existed).

    The stored record stays as it was; ``stored`` is it as JSON, ``problems`` the fields
    that fail and why.
    """

    def __init__(self, what: str, stored: dict, error: ValidationError) -> None:
        self.what = what
        self.stored = stored
        self.problems = [f"{'.'.join(str(part) for part in problem['loc'])}: {problem['msg']}" for problem in error.errors()]
        super().__init__(f"the stored {what} does not validate under this version: {'; '.join(self.problems)}")


#: The validation context of a record read back from the store (see :func:`submitted`).
_STORED = {"stored": True}


def submitted(info: ValidationInfo) -> bool:
    """Whether a config or request is being submitted (not read back from the store).

    Checks that refuse values without effect (an ``agents`` beside ``agents_range``, an
    unused ``work_limit``, a measure range no map reaches) apply to what is submitted
    only: records stored before those checks existed ran as they were and stay readable.
    """
    return not (info.context or {}).get("stored", False)


def read_stored(model: type[_Record], stored: dict, what: str) -> _Record:
    """A stored config or request read back as ``model``; StoredRecordError when it no longer validates."""
    try:
        return model.model_validate(stored, context=_STORED)
    except ValidationError as error:
        raise StoredRecordError(what, stored, error) from None


def load_config(path: str | Path) -> ExperimentConfig:
    """Read an experiment config from a YAML file."""
    with open(path) as stream:
        return ExperimentConfig.model_validate(yaml.safe_load(stream))
