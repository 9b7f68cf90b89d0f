"""Running one solver on the instances of a map and checking every answer."""

import tempfile
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from enum import Enum
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from mapf import SolverResult, SolverStatus, parse_map, parse_scen, validate_positions
from workers._environment import Environment, current_environment
from workers._process import JobStopped, ProcessOutcome, lower_priority, run_process

PATH_FORMATS = ("xy", "moves")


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
    path_format : str
        "xy": the solver is not told how to write paths (the readable default of the
        contract); "moves": it is passed ``--path-format moves`` and writes the compact
        form (the built-in solvers accept it). Either form is read whatever was asked.
    batch : bool
        True for a batch-capable solver: one process runs all instances of a map (the
        ``--scen --output --seed`` triples repeated), so start-up is paid once per map.
    anytime : bool
        True for an anytime solver (it may improve after its first solution): its own
        first-solution CPU report is its runtime, when not above the OS figure.
    """

    algorithm: str
    argv: tuple[str, ...]
    time_limit: float
    makespan_limit: int
    grace_seconds: float = 5.0
    wall_factor: float = 4.0
    path_format: str = "xy"
    batch: bool = False
    anytime: bool = False

    def __post_init__(self) -> None:
        if self.path_format not in PATH_FORMATS:
            raise ValueError(f"path_format must be one of {PATH_FORMATS}, not {self.path_format!r}")

    @property
    def cpu_deadline(self) -> float:
        """CPU seconds after which a one-instance run is killed."""
        return self.time_limit + self.grace_seconds

    @property
    def wall_deadline(self) -> float:
        """Wall seconds after which a one-instance run is killed."""
        return self.wall_factor * self.cpu_deadline


@dataclass(frozen=True)
class MapJob:
    """Everything a worker needs to evaluate one map with one or more solvers.

    ``stop``, when given, is asked while each solver runs (it must answer at once, as a
    :class:`~workers.StopSignal` does); a yes kills the run and raises JobStopped.
    """

    map_text: str
    scen_texts: tuple[str, ...]
    agents: int
    seed: int
    commands: tuple[SolverCommand, ...]
    stop: Callable[[], bool] | None = None


class RunStatus(str, Enum):
    """A run's outcome as the worker records it: the solver's own status once its answer
    was read and its paths checked, or FAILED (crash, hang, garbage, invalid paths, a
    solver-reported error, or a system failure) with the reason beside it."""

    SOLVED = SolverStatus.SOLVED.value
    TIMEOUT = SolverStatus.TIMEOUT.value
    NO_SOLUTION = SolverStatus.NO_SOLUTION.value
    MAKESPAN_LIMIT = SolverStatus.MAKESPAN_LIMIT.value
    FAILED = "failed"


@dataclass(frozen=True)
class RunResult:
    """One solver run on one instance, as the worker saw it.

    ``status`` is the solver's status when its output was well-formed and its paths
    valid, else FAILED with ``reason``. ``cpu_seconds`` is measured by the OS (in a
    batch: the instance's own report, bounded by the OS figure of the whole process);
    ``startup_cpu_seconds`` is the batch process's CPU outside every instance's report
    (0 for one-instance runs). ``system_failure`` marks a failed run that says nothing
    about the solver on this map: its program could not start, or it exited with the
    contract's usage-error code 2 (a crash, a hang or garbage output is the solver's
    own failure and stays an ordinary failed run).
    """

    algorithm: str
    instance: int
    status: RunStatus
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
    startup_cpu_seconds: float = 0.0
    system_failure: bool = False

    def __post_init__(self) -> None:
        # Accept the status's value too ("solved"): the field always holds the enum.
        object.__setattr__(self, "status", RunStatus(self.status))

    @classmethod
    def failed(cls, algorithm: str, instance: int, agents: int, reason: str, cpu: float = 0.0, wall: float = 0.0,
               system: bool = False) -> "RunResult":
        """A failed run with its reason; ``system`` when it says nothing about the solver (see above)."""
        return cls(algorithm, instance, RunStatus.FAILED, reason, cpu, wall, agents, 0, None, None, None, None, {},
                   system_failure=system)  # fmt: skip

    @property
    def solved(self) -> bool:
        """True when every agent reached its goal in a validated solution."""
        return self.status is RunStatus.SOLVED

    @property
    def success_rate(self) -> float:
        """Fraction of agents at their goals when the run ended (0 for failed runs)."""
        return self.agents_at_goal / self.num_agents if self.num_agents else 0.0



@dataclass(frozen=True)
class _Instance:
    """One instance of a run: its number, files, seed, and the agents' starts and goals."""

    index: int
    scen_path: Path
    output: Path
    seed: int
    starts: np.ndarray
    goals: np.ndarray


def run_instance(
    command: SolverCommand,
    obstacles: np.ndarray,
    map_path: Path,
    scen_path: Path,
    agents: int,
    seed: int,
    instance: int,
    should_stop: Callable[[], bool] | None = None,
) -> RunResult:
    """Run a solver on one instance and validate its answer independently.

    A crash, a hang past the deadline, unreadable output or invalid paths give a
    ``failed`` run with the reason; nothing here raises for a misbehaving solver.
    """
    task = _prepare(command, scen_path, agents, seed, instance)
    outcome = _launch(command, map_path, agents, [task], should_stop)
    if isinstance(outcome, str):
        return _failed(command, instance, agents, outcome, 0.0, 0.0, system=True)
    cpu, wall = outcome.cpu_seconds, outcome.wall_seconds
    problem = _process_problem(command, outcome, 1)
    if problem:
        return _failed(command, instance, agents, problem, cpu, wall, system=_usage_error(outcome))
    result = _read_output(task.output, command, agents)
    if isinstance(result, str):
        return _failed(command, instance, agents, result, cpu, wall)
    return _checked(command, task, agents, result, obstacles, cpu, wall)


def run_batch(
    command: SolverCommand,
    obstacles: np.ndarray,
    map_path: Path,
    scen_paths: list[Path],
    agents: int,
    seeds: list[int],
    should_stop: Callable[[], bool] | None = None,
) -> list[RunResult]:
    """Run a batch-capable solver once on every instance of a map (solvers/README.md).

    The process is killed past k x (limit + grace) CPU seconds (and the wall factor of
    that). Each instance's run is judged from its own output file; one without a
    readable output is a failed run with the reason. CPU seconds per instance are the
    solver's reports, scaled down if together they exceed what the OS measured; the OS
    figure minus their sum is the start-up, recorded in every run of the batch.
    """
    tasks = [_prepare(command, path, agents, seed, index) for index, (path, seed) in enumerate(zip(scen_paths, seeds))]
    outcome = _launch(command, map_path, agents, tasks, should_stop)
    if isinstance(outcome, str):
        return [_failed(command, task.index, agents, outcome, 0.0, 0.0, system=True) for task in tasks]
    problem = _process_problem(command, outcome, len(tasks))
    results = {task.index: _read_output(task.output, command, agents) for task in tasks}
    # No instance used more than the whole process: a wilder report, left as it is, would
    # scale the others' shares down to nothing.
    reports = {index: min(result.cpu_seconds, outcome.cpu_seconds) for index, result in results.items() if not isinstance(result, str)}
    reported = sum(reports.values())
    scale = min(1.0, outcome.cpu_seconds / reported) if reported > 0 else 1.0
    # Scaled reports sum to the OS figure: no start-up (not the rounding of the product).
    startup = 0.0 if scale < 1.0 else max(0.0, outcome.cpu_seconds - reported)
    missing = len(tasks) - len(reports)
    # CPU the outputs do not account for, beyond the solver's own start-up figure, is
    # what the instances without an output used.
    told_startup = next((r.startup_cpu_seconds for r in results.values() if not isinstance(r, str)), None) or 0.0
    missing_cpu = max(0.0, startup - told_startup) / missing if missing else 0.0
    runs = []
    for task in tasks:
        result = results[task.index]
        cpu = scale * reports[task.index] if task.index in reports else missing_cpu
        wall = outcome.wall_seconds * cpu / outcome.cpu_seconds if outcome.cpu_seconds > 0 else 0.0
        if isinstance(result, str):
            reason = f"{problem}; {result}" if problem else result
            run = _failed(command, task.index, agents, reason, cpu, wall, system=_usage_error(outcome))
        else:
            run = _checked(command, task, agents, result, obstacles, cpu, wall)
        runs.append(_with_startup(run, startup))
    return runs


def _prepare(command: SolverCommand, scen_path: Path, agents: int, seed: int, index: int) -> _Instance:
    """Read the instance's starts and goals and clear its output file."""
    entries = parse_scen(scen_path.read_text())[:agents]
    output = scen_path.with_suffix(f".{command.algorithm}.json")
    output.unlink(missing_ok=True)
    starts = np.array([entry.start for entry in entries], dtype=np.int64).reshape(-1, 2)
    goals = np.array([entry.goal for entry in entries], dtype=np.int64).reshape(-1, 2)
    return _Instance(index, scen_path, output, seed, starts, goals)


def _launch(command: SolverCommand, map_path: Path, agents: int, tasks: list[_Instance],
            should_stop: Callable[[], bool] | None) -> ProcessOutcome | str:  # fmt: skip
    """Run the command on the tasks (one triple each); the outcome, or why it did not start."""
    argv = [
        *command.argv,
        "--map", str(map_path),
        "--agents", str(agents),
        "--time-limit", repr(float(command.time_limit)),
        "--makespan-limit", str(command.makespan_limit),
    ]  # fmt: skip
    if command.path_format != "xy":
        argv += ["--path-format", command.path_format]
    for task in tasks:
        argv += ["--scen", str(task.scen_path), "--output", str(task.output), "--seed", str(task.seed)]
    count = len(tasks)
    try:
        return run_process(argv, count * command.cpu_deadline, count * command.wall_deadline, cwd=str(map_path.parent),
                           should_stop=should_stop)  # fmt: skip
    except OSError as error:
        return f"could not start solver: {error}"


def _process_problem(command: SolverCommand, outcome: ProcessOutcome, count: int) -> str:
    """Why the process's end makes its output untrustworthy, or "" when it exited cleanly."""
    cpu, wall = outcome.cpu_seconds, outcome.wall_seconds
    if outcome.killed:
        limit = f"{count} x {command.time_limit} s" if count > 1 else f"{command.time_limit} s"
        return f"killed after {cpu:.1f} s CPU, {wall:.1f} s wall: ran past its {limit} limit"
    if outcome.returncode != 0:
        return f"exit code {outcome.returncode}: {outcome.stderr.strip()[-300:]}"
    return ""


def _usage_error(outcome: ProcessOutcome) -> bool:
    """True when the solver refused its command line (exit code 2 in the contract)."""
    return not outcome.killed and outcome.returncode == 2


#: Bytes an output file may take: a fixed part plus, per agent and timestep up to the
#: makespan limit, more than a readable [x, y] cell needs ("[1234, 5678], " is 14), so
#: that a runaway solver's file is refused before it is read, not parsed into memory.
_OUTPUT_BASE_BYTES = 1 << 20
_OUTPUT_BYTES_PER_CELL = 32


def _read_output(output: Path, command: SolverCommand, agents: int) -> SolverResult | str:
    """The parsed output file, or why it cannot be read."""
    limit = _OUTPUT_BASE_BYTES + _OUTPUT_BYTES_PER_CELL * agents * (command.makespan_limit + 1)
    try:
        size = output.stat().st_size
        if size > limit:
            return f"output of {size} bytes, more than paths of {agents} agents to the makespan limit can take ({limit})"
        return SolverResult.from_output(output.read_bytes())
    except FileNotFoundError:
        return "no output file"
    except (OSError, ValidationError) as error:
        return f"unreadable output: {str(error)[:300]}"


def _checked(command, task: _Instance, agents, result: SolverResult, obstacles, cpu, wall) -> RunResult:
    """Turn a parsed solver result into a RunResult after the independent checks."""
    instance = task.index
    if result.num_agents != agents:
        return _failed(command, instance, agents, f"solver reports {result.num_agents} agents, not {agents}", cpu, wall)
    status = result.status
    agents_at_goal, soc, makespan = 0, None, None
    if status in (SolverStatus.SOLVED, SolverStatus.MAKESPAN_LIMIT):
        if not result.has_paths():
            return _failed(command, instance, agents, f"status {status.value} without paths", cpu, wall)
        if result.last_timestep() > command.makespan_limit:
            reason = f"paths reach timestep {result.last_timestep()}, past the makespan limit {command.makespan_limit}"
            return _failed(command, instance, agents, reason, cpu, wall)
        try:
            positions = result.positions_row_col()
        except ValueError as error:
            return _failed(command, instance, agents, f"malformed paths: {error}", cpu, wall)
        report = validate_positions(obstacles, task.starts, task.goals, positions)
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
        status=RunStatus(status.value),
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


def _failed(command: SolverCommand, instance: int, agents: int, reason: str, cpu: float, wall: float,
            system: bool = False) -> RunResult:
    return RunResult.failed(command.algorithm, instance, agents, reason, cpu, wall, system)


def _with_startup(run: RunResult, startup: float) -> RunResult:
    return RunResult(**{**asdict(run), "startup_cpu_seconds": startup})


def run_map_job(job: MapJob) -> list[RunResult]:
    """Run every solver of ``job`` on every instance of its map, in a private temp dir.

    Runs come in instance order, and within an instance in command order; a batch
    command runs once for all instances.
    """
    obstacles = parse_map(job.map_text)
    runs: dict[tuple[int, int], RunResult] = {}
    with tempfile.TemporaryDirectory(prefix="qdm-") as workdir:
        map_path = Path(workdir) / "map.map"
        map_path.write_text(job.map_text)
        scen_paths = []
        for index, scen_text in enumerate(job.scen_texts):
            scen_paths.append(Path(workdir) / f"instance-{index}.scen")
            scen_paths[-1].write_text(scen_text)
        seeds = [job.seed + index for index in range(len(scen_paths))]
        for number, command in enumerate(job.commands):
            if command.batch and scen_paths:
                for run in run_batch(command, obstacles, map_path, scen_paths, job.agents, seeds, job.stop):
                    runs[run.instance, number] = run
                continue
            for index, (scen_path, seed) in enumerate(zip(scen_paths, seeds)):
                runs[index, number] = run_instance(command, obstacles, map_path, scen_path, job.agents, seed, index, job.stop)
    return [runs[key] for key in sorted(runs)]


@dataclass(frozen=True)
class NodeRuns:
    """The runs of one map job as a Ray task returns them, with the node and the environment that made them."""

    runs: list[RunResult]
    node: str
    environment: Environment


def run_map_job_on_node(job: MapJob) -> NodeRuns:
    """:func:`run_map_job` as a Ray task runs it: at the worker's lowered priority (see ``lower_priority``)."""
    import ray  # only a Ray worker calls this; run_map_job itself runs anywhere

    lower_priority()
    try:
        runs = run_map_job(job)
    except JobStopped:
        runs = []  # its validation was stopped: nobody reads these runs (see evaluate_map_on_node)
    node = ray.get_runtime_context().get_node_id()
    return NodeRuns(runs, node, current_environment(command.argv for command in job.commands))
