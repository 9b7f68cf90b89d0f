"""Experiment configuration: the pydantic models a YAML config or a POST body becomes."""

from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from workers import REALIZATIONS, Direction, Metric, Realization


def field_error(location: tuple, message: str, value) -> ValidationError:
    """A validation error located at ``location`` (e.g. ("objective", "target")), for checks across fields.

    Model-level checks raise it so that a 422 names the field, not just the model.
    """
    detail = InitErrorDetails(type=PydanticCustomError("value_error", message), loc=location, input=value)
    return ValidationError.from_exception_data("ExperimentConfig", [detail])
from workers.measures import TileReferenceName

MapMeasureName = Literal[
    "obstacles", "tile_kl", "tile_entropy", "tile_kl_padded", "betweenness_std", "penultimate_count_std",
    "lambda2", "wl_kl",
]  # fmt: skip
MeasureName = Literal[MapMeasureName, "agents"]


class _Strict(BaseModel):
    """Base for config sections: unknown keys are errors, not silently ignored."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class MapSpec(_Strict):
    """Size of the generated maps and the obstacle-count bounds the repair enforces."""

    height: int = Field(32, ge=4, le=256)
    width: int = Field(32, ge=4, le=256)
    obstacle_bounds: tuple[int, int] = Field((307, 717), description="[O_lb, O_ub] obstacles after repair")

    @model_validator(mode="after")
    def _bounds_fit(self) -> "MapSpec":
        low, high = self.obstacle_bounds
        if not 0 <= low <= high:
            raise ValueError("obstacle_bounds must satisfy 0 <= low <= high")
        if high > self.height * self.width - 2:
            raise ValueError(f"obstacle_bounds upper {high} leaves fewer than 2 free cells on a {self.height}x{self.width} map")
        return self


class GeneratorSpec(_Strict):
    """The NCA generator."""

    iterations: int = Field(50, ge=1, le=1000, description="NCA steps C")
    hidden_channels: int = Field(32, ge=1, le=256)


class SearchSpec(_Strict):
    """The quality-diversity search (pyribs).

    ``cma-mae`` is what the paper's text describes: a soft archive (``learning_rate``,
    ``threshold_min``) drives improvement-ranked emitters, with mu selection and
    restarts only on CMA-ES's own convergence rules. ``cma-me`` is what the authors ran
    (pyribs 0.4's ImprovementEmitter): a plain elitist archive, two-stage improvement
    ranking (new cells first), parents = the solutions that entered the archive
    ("filter"), and a restart from a random elite whenever no solution of a batch
    entered it ("no_improvement"); ``learning_rate`` and ``threshold_min`` do not apply.
    Both use truncation weights log(mu + 1/2) - log(i) and start every emitter at x0 = 0.
    """

    algorithm: Literal["cma-mae", "cma-me"] = "cma-mae"
    evaluations: int = Field(10_000, ge=1, description="total maps to evaluate")
    emitters: int = Field(5, ge=1, le=100)
    batch_size: int = Field(10, ge=2, le=1000)
    sigma0: float = Field(0.2, gt=0)
    es: Literal["sep_cma_es", "lm_ma_es", "cma_es"] = "sep_cma_es"
    learning_rate: float = Field(0.01, gt=0, le=1, description="cma-mae only")
    threshold_min: float = Field(0.0, description="cma-mae only")

    @model_validator(mode="after")
    def _settings_of_the_algorithm(self) -> "SearchSpec":
        if self.algorithm == "cma-me":
            given = sorted({"learning_rate", "threshold_min"} & self.model_fields_set)
            if given:
                raise ValueError(f"{', '.join(given)} apply to cma-mae only (cma-me keeps a plain elitist archive)")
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
    """MAPF instances generated on every repaired map (even-bucket method).

    With an ``agents`` measure the search also chooses the number of agents, within
    ``agents_range``; ``agents`` is then ignored.
    """

    count: int = Field(5, ge=1, le=1000, description="N_e instances per map")
    agents: int = Field(150, ge=1, le=10_000)
    agents_range: tuple[int, int] | None = Field(None, description="[min, max] agents when 'agents' is a measure")

    @model_validator(mode="after")
    def _range(self) -> "InstanceSpec":
        if self.agents_range is not None and not 1 <= self.agents_range[0] <= self.agents_range[1]:
            raise ValueError("agents_range must satisfy 1 <= min <= max")
        return self

    @property
    def max_agents(self) -> int:
        """The most agents any instance can have."""
        return self.agents_range[1] if self.agents_range else self.agents


class AlgorithmSpec(_Strict):
    """One MAPF algorithm run on every instance."""

    name: str = Field(description="a registered algorithm: see GET /algorithms")
    time_limit: float = Field(20.0, gt=0, le=3600, description="CPU seconds per run (T)")
    makespan_limit: int | None = Field(None, ge=1, description="default: the algorithm's (PIBT 1000, LTF 512)")
    work_limit: int | None = Field(None, ge=1, description="cap of the 'work' metric (expansions); needed for it")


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
    target: str | None = Field(None, description="rank realization: the algorithm whose weak maps are sought")


class MeasureSpec(_Strict):
    """One archive dimension.

    Values beyond ``low`` or ``high`` go to the edge cell (as in the paper's archives)
    and keep their true value in the archive; see ``services.clipping_summary``.
    ``reference`` chooses the paper's ``tile_kl`` reference: ``maze`` (the default; the
    60 MovingAI maze maps, as the authors' CBS, EECBS, PBS and EECBS-vs-PBS archives) or
    ``all-mapf`` (the authors' vector of their PIBT, LTF and PIBT-vs-LTF archives).
    """

    name: MeasureName
    low: float
    high: float
    bins: int = Field(ge=1, le=1000)
    reference: TileReferenceName | None = Field(None, description="tile_kl only: maze (default) or all-mapf")

    @model_validator(mode="after")
    def _range(self) -> "MeasureSpec":
        if not self.low < self.high:
            raise ValueError("low must be below high")
        if self.reference is not None and self.name != "tile_kl":
            raise ValueError(f"reference applies to tile_kl only, not {self.name}")
        return self


class RepairSpec(_Strict):
    """The map repair."""

    time_limit: float = Field(10.0, gt=0, le=600, description="CP-SAT seconds per map")


class ExperimentConfig(_Strict):
    """A whole QD-MAPPER experiment."""

    name: str = Field(min_length=1, max_length=200)
    seed: int = Field(0, ge=0, le=2**31 - 1)
    map: MapSpec = MapSpec()
    generator: GeneratorSpec = GeneratorSpec()
    search: SearchSpec = SearchSpec()
    instances: InstanceSpec = InstanceSpec()
    algorithms: list[AlgorithmSpec] = Field(min_length=1)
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
    def _consistent(self) -> "ExperimentConfig":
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
        free_cells = self.map.height * self.map.width - self.map.obstacle_bounds[1]
        if self.instances.max_agents > free_cells:
            message = f"{self.instances.max_agents} agents do not fit in {free_cells} free cells (map size minus the obstacle upper bound)"
            raise field_error(("instances", "agents"), message, self.instances.max_agents)
        has_agents = any(m.name == "agents" for m in self.measures)
        if has_agents != (self.instances.agents_range is not None):
            raise field_error(("instances", "agents_range"), "an 'agents' measure and instances.agents_range go together",
                              self.instances.agents_range)  # fmt: skip
        return self


def load_config(path: str | Path) -> ExperimentConfig:
    """Read an experiment config from a YAML file."""
    with open(path) as stream:
        return ExperimentConfig.model_validate(yaml.safe_load(stream))
