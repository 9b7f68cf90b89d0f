"""The algorithms a coordinator can run, and how each becomes a solver command."""

import sys
from dataclasses import dataclass
from pathlib import Path

from services._config import AlgorithmSpec, Metric
from workers import SolverCommand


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
    """

    name: str
    program: tuple[str, ...]
    metric: Metric
    makespan_limit: int
    description: str


BUILTIN_ALGORITHMS = (
    AlgorithmInfo("pibt", ("pibt",), "rsr", 1000, "PIBT (Okumura et al.), rule-based"),
    AlgorithmInfo("cbs", ("eecbs", "--suboptimality", "1"), "runtime", 1000, "CBS: EECBS with w = 1, optimal"),
    AlgorithmInfo("eecbs", ("eecbs", "--suboptimality", "1.5"), "runtime", 1000, "EECBS with w = 1.5"),
    AlgorithmInfo("pbs", ("pbs",), "runtime", 1000, "Priority-Based Search, incomplete"),
    AlgorithmInfo("lacam3", ("lacam3",), "runtime", 1000, "LaCAM3 (LaCAM*), time to first solution"),
    AlgorithmInfo("ltf", ("@python", "-m", "ltf.cli"), "rsr", 512, "Learn-to-Follow (Follower policy)"),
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

    def __init__(self, solver_dir: Path, algorithms: tuple[AlgorithmInfo, ...] = BUILTIN_ALGORITHMS) -> None:
        self.solver_dir = Path(solver_dir)
        self._algorithms = {info.name: info for info in algorithms}

    def names(self) -> list[str]:
        """Registered algorithm names."""
        return sorted(self._algorithms)

    def info(self, name: str) -> AlgorithmInfo:
        """The registration of ``name``; KeyError when unknown."""
        return self._algorithms[name]

    def executable(self, name: str) -> list[str]:
        """The argv prefix of an algorithm, with the binary's absolute path."""
        program = self.info(name).program
        if program[0] == "@python":
            return [sys.executable, *program[1:]]
        path = Path(program[0]) if Path(program[0]).is_absolute() else self.solver_dir / program[0]
        return [str(path), *program[1:]]

    def problem(self, name: str) -> str | None:
        """Why ``name`` cannot run here, or None when it can."""
        if name not in self._algorithms:
            return f"unknown algorithm {name!r}; registered: {', '.join(self.names())}"
        argv = self.executable(name)
        if argv[0] != sys.executable and not Path(argv[0]).is_file():
            return f"solver binary {argv[0]} is not built (run `make solvers`)"
        return None

    def command(self, spec: AlgorithmSpec) -> SolverCommand:
        """The solver command for one algorithm of a config."""
        info = self.info(spec.name)
        return SolverCommand(
            algorithm=spec.name,
            argv=tuple(self.executable(spec.name)),
            time_limit=spec.time_limit,
            makespan_limit=spec.makespan_limit or info.makespan_limit,
        )
