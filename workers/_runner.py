"""Running one solver on the instances of a map and checking every answer."""

import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from mapf import SolverResult, SolverStatus, parse_map, parse_scen, validate_paths
from workers._process import run_process


@dataclass(frozen=True)
class SolverCommand:
    """How to call one solver that follows the project's contract (solvers/README.md).

    Attributes
    ----------
    algorithm : str
        The algorithm's registered name (e.g. "pibt", "cbs").
    argv : tuple[str, ...]
        Executable and fixed arguments, e.g. ("/path/eecbs", "--suboptimality", "1").
    time_limit : float
        CPU seconds the solver may use (passed as --time-limit).
    makespan_limit : int
        Passed as --makespan-limit.
    grace_seconds : float
        CPU-time slack past the time limit before the process group is killed.
    wall_factor : float
        A run is also killed after ``wall_factor`` x (limit + grace) wall seconds, which
        catches solvers that hang without using CPU even on a loaded machine.
    """

    algorithm: str
    argv: tuple[str, ...]
    time_limit: float
    makespan_limit: int
    grace_seconds: float = 5.0
    wall_factor: float = 4.0

    @property
    def cpu_deadline(self) -> float:
        """CPU seconds after which the solver is killed."""
        return self.time_limit + self.grace_seconds

    @property
    def wall_deadline(self) -> float:
        """Wall seconds after which the solver is killed."""
        return self.wall_factor * self.cpu_deadline


@dataclass(frozen=True)
class MapJob:
    """Everything a worker needs to evaluate one map with one or more solvers."""

    map_text: str
    scen_texts: tuple[str, ...]
    agents: int
    seed: int
    commands: tuple[SolverCommand, ...]


@dataclass(frozen=True)
class RunResult:
    """One solver run on one instance, as the worker saw it.

    ``status`` is the solver's status when its output was well-formed and its paths
    valid, else "failed" with ``reason``. ``cpu_seconds`` is measured by the OS.
    """

    algorithm: str
    instance: int
    status: str
    reason: str
    cpu_seconds: float
    wall_seconds: float
    num_agents: int
    agents_at_goal: int
    soc: int | None
    makespan: int | None
    first_solution_cpu_seconds: float | None
    lower_bound: int | None
    counters: dict[str, int] = field(default_factory=dict)

    @property
    def solved(self) -> bool:
        """True when every agent reached its goal in a validated solution."""
        return self.status == SolverStatus.SOLVED.value

    @property
    def success_rate(self) -> float:
        """Fraction of agents at their goals when the run ended (0 for failed runs)."""
        return self.agents_at_goal / self.num_agents if self.num_agents else 0.0

    def to_dict(self) -> dict:
        """A JSON-ready dict."""
        return asdict(self)


def run_instance(
    command: SolverCommand,
    obstacles: np.ndarray,
    map_path: Path,
    scen_path: Path,
    agents: int,
    seed: int,
    instance: int,
) -> RunResult:
    """Run a solver on one instance and validate its answer independently.

    A crash, a hang past the deadline, unreadable output or invalid paths give a
    ``failed`` run with the reason; nothing here raises for a misbehaving solver.
    """
    entries = parse_scen(scen_path.read_text())[:agents]
    starts = [e.start for e in entries]
    goals = [e.goal for e in entries]
    output = scen_path.with_suffix(f".{command.algorithm}.json")
    output.unlink(missing_ok=True)
    argv = [
        *command.argv,
        "--map", str(map_path),
        "--scen", str(scen_path),
        "--agents", str(agents),
        "--time-limit", repr(float(command.time_limit)),
        "--makespan-limit", str(command.makespan_limit),
        "--seed", str(seed),
        "--output", str(output),
    ]  # fmt: skip
    try:
        outcome = run_process(argv, command.cpu_deadline, command.wall_deadline, cwd=str(scen_path.parent))
    except OSError as error:
        return _failed(command, instance, agents, f"could not start solver: {error}", 0.0, 0.0)
    cpu, wall = outcome.cpu_seconds, outcome.wall_seconds
    if outcome.killed:
        reason = f"killed after {cpu:.1f} s CPU, {wall:.1f} s wall: ran past its {command.time_limit} s limit"
        return _failed(command, instance, agents, reason, cpu, wall)
    if outcome.returncode != 0:
        return _failed(command, instance, agents, f"exit code {outcome.returncode}: {outcome.stderr.strip()[-300:]}", cpu, wall)
    try:
        result = SolverResult.model_validate_json(output.read_bytes())
    except (OSError, ValidationError) as error:
        return _failed(command, instance, agents, f"unreadable output: {str(error)[:300]}", cpu, wall)
    return _checked(command, instance, agents, result, obstacles, starts, goals, cpu, wall)


def _checked(command, instance, agents, result, obstacles, starts, goals, cpu, wall) -> RunResult:
    """Turn a parsed solver result into a RunResult after the independent checks."""
    if result.num_agents != agents:
        return _failed(command, instance, agents, f"solver reports {result.num_agents} agents, not {agents}", cpu, wall)
    status = result.status
    agents_at_goal, soc, makespan = 0, None, None
    if status in (SolverStatus.SOLVED, SolverStatus.MAKESPAN_LIMIT):
        paths = result.paths_row_col()
        if paths is None:
            return _failed(command, instance, agents, f"status {status.value} without paths", cpu, wall)
        report = validate_paths(obstacles, starts, goals, paths)
        if not report.valid:
            return _failed(command, instance, agents, f"invalid paths: {report.reason}", cpu, wall)
        if status is SolverStatus.SOLVED:
            if report.agents_at_goal != agents:
                return _failed(command, instance, agents, "solved, but not every agent ends at its goal", cpu, wall)
            if result.soc != report.soc or result.makespan != report.makespan:
                reason = f"reported soc/makespan {result.soc}/{result.makespan} != validated {report.soc}/{report.makespan}"
                return _failed(command, instance, agents, reason, cpu, wall)
            soc, makespan = report.soc, report.makespan
        agents_at_goal = report.agents_at_goal
    elif status is SolverStatus.ERROR:
        return _failed(command, instance, agents, f"solver error: {result.message[:300]}", cpu, wall)
    return RunResult(
        algorithm=command.algorithm,
        instance=instance,
        status=status.value,
        reason=result.message,
        cpu_seconds=cpu,
        wall_seconds=wall,
        num_agents=agents,
        agents_at_goal=agents_at_goal,
        soc=soc,
        makespan=makespan,
        first_solution_cpu_seconds=result.first_solution_cpu_seconds,
        lower_bound=result.lower_bound,
        counters=dict(result.counters),
    )


def _failed(command: SolverCommand, instance: int, agents: int, reason: str, cpu: float, wall: float) -> RunResult:
    return RunResult(command.algorithm, instance, "failed", reason, cpu, wall, agents, 0, None, None, None, None, {})


def run_map_job(job: MapJob) -> list[RunResult]:
    """Run every solver of ``job`` on every instance of its map, in a private temp dir."""
    obstacles = parse_map(job.map_text)
    results = []
    with tempfile.TemporaryDirectory(prefix="qdm-") as workdir:
        map_path = Path(workdir) / "map.map"
        map_path.write_text(job.map_text)
        for index, scen_text in enumerate(job.scen_texts):
            scen_path = Path(workdir) / f"instance-{index}.scen"
            scen_path.write_text(scen_text)
            for command in job.commands:
                seed = job.seed + index
                results.append(run_instance(command, obstacles, map_path, scen_path, job.agents, seed, index))
    return results
