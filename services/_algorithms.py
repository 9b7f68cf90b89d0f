"""The algorithms a coordinator can run, and how each becomes a solver command."""

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from services._config import AlgorithmSpec
from workers import Metric, SolverCommand
from workers.adapters import ADAPTER_KINDS, AdapterSpec


@dataclass(frozen=True)
class AlgorithmInfo:
    """A registered algorithm.

    Attributes
    ----------
    name : str
        Name used in configs.
    program : tuple[str, ...]
        Executable (a binary name in the solver directory, or an absolute command) and
        the fixed arguments that select this algorithm.
    metric : Metric
        The paper's objective for it: "runtime" (search-based) or "rsr" (rule/learning).
    makespan_limit : int
        Default makespan limit M.
    description : str
        One line for listings.
    adapter : AdapterSpec | None
        For a reference program run through its adapter (``program`` is then unused).
    needs_weights : bool
        True for learned policies: the registry appends ``--weights DIR`` (server-side).
    path_format : str
        How the solver is asked to write paths ("xy", the contract's readable default,
        or the compact "moves" the built-in binaries write).
    batch : bool
        One process runs all instances of a map (solvers/README.md, batch runs).
    anytime : bool
        An anytime solver: its first-solution CPU report is its runtime (when not above
        the OS-measured figure).
    suboptimality : float | None
        For a bounded-suboptimal solver, its default bound w, passed as
        ``--suboptimality w`` (a config's ``suboptimality`` replaces it); None for one that
        takes no bound.
    """

    name: str
    program: tuple[str, ...]
    metric: Metric
    makespan_limit: int
    description: str
    adapter: AdapterSpec | None = None
    needs_weights: bool = False
    path_format: str = "xy"
    batch: bool = False
    anytime: bool = False
    suboptimality: float | None = None


BUILTIN_ALGORITHMS = (
    AlgorithmInfo("pibt", ("pibt",), "rsr", 1000, "PIBT (Okumura et al.), rule-based", path_format="moves"),
    AlgorithmInfo("cbs", ("eecbs", "--suboptimality", "1"), "runtime", 1000, "CBS: EECBS with w = 1, optimal",
                  path_format="moves"),
    AlgorithmInfo("eecbs", ("eecbs",), "runtime", 1000, "EECBS, bounded-suboptimal: w = 1.5 (the paper's) unless a config "
                  "sets suboptimality", path_format="moves", suboptimality=1.5),
    AlgorithmInfo("pbs", ("pbs",), "runtime", 1000, "Priority-Based Search, incomplete", path_format="moves"),
    # LaCAM's first solutions on dense mazes run past 1,000 steps; the reference has no limit.
    AlgorithmInfo("lacam3", ("lacam3",), "runtime", 1_000_000, "LaCAM3 (LaCAM*), time to first solution",
                  path_format="moves", anytime=True),
    AlgorithmInfo("ltf", ("@python", "-m", "ltf.cli"), "rsr", 512, "Learn-to-Follow (Follower policy)", needs_weights=True,
                  batch=True),
)


class AlgorithmRegistry:
    """Resolves algorithm names to solver commands on this coordinator's machine.

    Parameters
    ----------
    solver_dir : Path
        Where compiled solver binaries are.
    algorithms : tuple[AlgorithmInfo, ...]
        The registered algorithms.
    """

    def __init__(
        self, solver_dir: Path, algorithms: tuple[AlgorithmInfo, ...] = BUILTIN_ALGORITHMS, weights_dir: Path | None = None
    ) -> None:
        self.solver_dir = Path(solver_dir)
        self.weights_dir = None if weights_dir is None else Path(weights_dir)
        self._algorithms = {info.name: info for info in algorithms}

    def names(self) -> list[str]:
        """Registered algorithm names."""
        return sorted(self._algorithms)

    def info(self, name: str) -> AlgorithmInfo:
        """The registration of ``name``; KeyError when unknown."""
        return self._algorithms[name]

    def executable(self, name: str) -> list[str]:
        """The argv prefix of an algorithm, with the binary's absolute path."""
        info = self.info(name)
        if info.adapter is not None:
            return info.adapter.argv()
        program = info.program
        weights = ["--weights", str(self.weights_dir)] if info.needs_weights and self.weights_dir else []
        if program[0] == "@python":
            return [sys.executable, *program[1:], *weights]
        path = Path(program[0]) if Path(program[0]).is_absolute() else self.solver_dir / program[0]
        return [str(path), *program[1:], *weights]

    def takes_suboptimality(self) -> list[str]:
        """The algorithms a config may give a ``suboptimality`` bound."""
        return [name for name in self.names() if self.info(name).suboptimality is not None]

    def problem(self, name: str) -> str | None:
        """Why ``name`` cannot run here, or None when it can."""
        if name not in self._algorithms:
            return f"unknown algorithm {name!r}; registered: {', '.join(self.names())}"
        if self.info(name).adapter is not None:
            return self.info(name).adapter.problem()
        if self.info(name).needs_weights and (self.weights_dir is None or not self.weights_dir.is_dir()):
            return f"{name} needs trained weights: set QDMAPPER_LTF_WEIGHTS to a checkpoint folder (see README)"
        argv = self.executable(name)
        if argv[0] != sys.executable and not Path(argv[0]).is_file():
            return f"solver binary {argv[0]} is not built (run `make solvers`)"
        return None

    def command(self, spec: AlgorithmSpec) -> SolverCommand:
        """The solver command for one algorithm of a config."""
        info = self.info(spec.name)
        bound = spec.suboptimality if spec.suboptimality is not None else info.suboptimality
        suboptimality = () if bound is None else ("--suboptimality", repr(float(bound)))
        return SolverCommand(
            algorithm=spec.name,
            argv=(*self.executable(spec.name), *suboptimality),
            time_limit=spec.time_limit,
            makespan_limit=spec.makespan_limit or info.makespan_limit,
            path_format=info.path_format,
            batch=info.batch,
            anytime=info.anytime,
        )


class _AdapterEntry(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: Literal[ADAPTER_KINDS]  # type: ignore[valid-type]
    binary: str
    extra: str = ""


class SolverEntry(BaseModel):
    """One user solver in the server-side solvers file.

    Exactly one of ``program`` (a binary that follows the project's contract, absolute
    path first, then fixed arguments) or ``adapter`` (a reference EECBS, PBS, lacam3 or
    pibt2 build, run through its adapter).
    """

    model_config = ConfigDict(extra="forbid")
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]{1,64}$")
    program: list[str] | None = None
    adapter: _AdapterEntry | None = None
    metric: Metric
    makespan_limit: int = Field(1000, ge=1)
    description: str = ""
    anytime: bool = Field(False, description="its first-solution CPU report is its runtime (never above the OS figure)")

    @model_validator(mode="after")
    def _one_way_to_run(self) -> "SolverEntry":
        if (self.program is None) == (self.adapter is None):
            raise ValueError("give exactly one of 'program' or 'adapter'")
        binary = self.program[0] if self.program else self.adapter.binary
        if not Path(binary).is_absolute():
            raise ValueError(f"solver paths must be absolute, not {binary!r}")
        return self

    def info(self) -> AlgorithmInfo:
        """The registration this entry makes."""
        adapter = AdapterSpec(self.adapter.kind, self.adapter.binary, self.adapter.extra) if self.adapter else None
        return AlgorithmInfo(
            self.name, tuple(self.program or ()), self.metric, self.makespan_limit, self.description or self.name, adapter,
            anytime=self.anytime,
        )


class SolversFileError(ValueError):
    """A server-side solvers file that cannot be read or names a solver wrongly."""


def load_solvers_file(path: Path) -> tuple[AlgorithmInfo, ...]:
    """Read a server-side solvers file (YAML: ``solvers: [entries]``); SolversFileError on problems."""
    try:
        data = yaml.safe_load(Path(path).read_text()) or {}
        entries = [SolverEntry.model_validate(entry) for entry in data.get("solvers", [])]
    except ValidationError as error:
        problems = "; ".join(": ".join(filter(None, (".".join(map(str, problem["loc"])), problem["msg"]))) for problem in error.errors())
        raise SolversFileError(f"solvers file {path}: {problems}") from error
    except (OSError, yaml.YAMLError, AttributeError) as error:
        raise SolversFileError(f"solvers file {path}: {' '.join(str(error).split())}") from error
    builtin = {info.name for info in BUILTIN_ALGORITHMS}
    names = [entry.name for entry in entries]
    clashes = sorted(builtin & set(names)) + sorted({n for n in names if names.count(n) > 1})
    if clashes:
        raise SolversFileError(f"solvers file {path}: names already taken: {', '.join(clashes)}")
    return tuple(entry.info() for entry in entries)
