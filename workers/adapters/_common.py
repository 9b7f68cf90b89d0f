"""What every reference-program adapter shares: the contract's inputs, the child run, the JSON."""

import json
import math
import os
import re
import resource
import shlex
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from mapf import MapFormatError, ScenarioEntry, SolverStatus, format_map, format_scen, parse_map, parse_scen, validate_paths
from workers._process import process_cpu_seconds  # the module, not the package face: keeps start-up light

_OUTPUT_TAIL = 400
_MAP_FILE = "map.map"
_SCEN_FILE = "instance.scen"


class InputError(ValueError):
    """The contract's inputs cannot be read or make no sense (the CLI exits with code 2)."""


@dataclass(frozen=True)
class ContractArgs:
    """The contract's command-line values (solvers/README.md)."""

    map_path: Path
    scen_path: Path
    agents: int
    time_limit: float
    makespan_limit: int
    seed: int
    output: Path


@dataclass(frozen=True)
class PreparedInstance:
    """The instance the adapter hands to the reference program.

    Attributes
    ----------
    obstacles : np.ndarray
        Boolean obstacle array (height, width).
    entries : tuple[ScenarioEntry, ...]
        The first N scenario rows.
    map_file, scen_file : Path
        Normalised copies in the run directory: a map of `.` and `@` only, and a
        tab-separated version-1 scen of exactly N rows naming ``map.map`` (each
        reference program reads a slightly different subset of the MovingAI formats).
    """

    obstacles: np.ndarray
    entries: tuple[ScenarioEntry, ...]
    map_file: Path
    scen_file: Path

    @property
    def starts(self) -> list[tuple[int, int]]:
        """(row, col) start per agent."""
        return [entry.start for entry in self.entries]

    @property
    def goals(self) -> list[tuple[int, int]]:
        """(row, col) goal per agent."""
        return [entry.goal for entry in self.entries]


def check_args(args: ContractArgs) -> None:
    """Reject values no reference program can be given; raises InputError."""
    if args.agents < 1:
        raise InputError(f"--agents must be at least 1, not {args.agents}")
    if not math.isfinite(args.time_limit) or args.time_limit <= 0:
        raise InputError(f"--time-limit must be a positive number of seconds, not {args.time_limit}")
    if args.makespan_limit < 1:
        raise InputError(f"--makespan-limit must be at least 1, not {args.makespan_limit}")
    if not args.output.parent.is_dir():
        raise InputError(f"the directory of --output {args.output} does not exist")


def load_instance(args: ContractArgs, run_dir: Path) -> PreparedInstance:
    """Read the contract's map and scen, write normalised copies into ``run_dir``.

    Raises
    ------
    InputError
        A file is missing or malformed, has fewer than N rows, or a start or goal is
        off the map or on an obstacle.
    """
    try:
        obstacles = parse_map(args.map_path.read_text())
        entries = parse_scen(args.scen_path.read_text())
    except (OSError, UnicodeDecodeError, MapFormatError) as error:
        raise InputError(str(error)) from error
    if len(entries) < args.agents:
        raise InputError(f"{args.scen_path} has {len(entries)} rows, fewer than --agents {args.agents}")
    height, width = obstacles.shape
    chosen = []
    for index, entry in enumerate(entries[: args.agents]):
        for what, (row, col) in (("start", entry.start), ("goal", entry.goal)):
            if not (0 <= row < height and 0 <= col < width) or obstacles[row, col]:
                raise InputError(f"agent {index}: {what} (x={col}, y={row}) is not a free cell of the map")
        chosen.append(ScenarioEntry(entry.bucket, _MAP_FILE, width, height, entry.start, entry.goal, entry.optimal_length))
    map_file, scen_file = run_dir / _MAP_FILE, run_dir / _SCEN_FILE
    map_file.write_text(format_map(obstacles))
    scen_file.write_text(format_scen(chosen))
    return PreparedInstance(obstacles, tuple(chosen), map_file, scen_file)


def split_extra(extra: str, reserved: frozenset[str]) -> list[str]:
    """Split the registered extra arguments; refuse flags the adapter sets itself.

    ``--flag=value`` counts as ``--flag``. Raises InputError.
    """
    try:
        words = shlex.split(extra)
    except ValueError as error:
        raise InputError(f"--extra {extra!r}: {error}") from error
    for word in words:
        if word.split("=", 1)[0] in reserved:
            raise InputError(f"--extra may not set {word.split('=', 1)[0]}: the adapter sets it from the contract's flags")
    return words


@dataclass(frozen=True)
class ProgramRun:
    """How the reference program ended, and what it printed.

    Attributes
    ----------
    returncode : int | None
        Exit code (negative for a signal); None when the adapter killed it.
    stdout, stderr : str
        Everything it printed.
    cpu_seconds : float
        OS-measured CPU time of the child, for when the program reports none.
    wall_seconds : float
        Wall-clock time from start to exit (or to the kill).
    run_dir : Path
        Where it ran and wrote its files.
    """

    returncode: int | None
    stdout: str
    stderr: str
    cpu_seconds: float
    wall_seconds: float
    run_dir: Path

    @property
    def killed(self) -> bool:
        """True when the program overran the adapter's deadline."""
        return self.returncode is None

    def describe(self) -> str:
        """Exit code and the tails of both streams, for error messages."""
        code = f"killed after {self.wall_seconds:.1f} s wall" if self.killed else f"exit code {self.returncode}"
        parts = [code]
        for name, text in (("stdout", self.stdout), ("stderr", self.stderr)):
            if text.strip():
                parts.append(f"{name}: {text.strip()[-_OUTPUT_TAIL:]}")
        return "; ".join(parts)


@dataclass(frozen=True)
class Deadline:
    """When the adapter kills a program that ignores its own time limit.

    A program is killed only once it is past both bounds: the wall bound alone would
    kill a CPU-timed program (EECBS, PBS) that is merely starved on a loaded machine,
    the CPU bound alone a multi-threaded wall-timed one (lacam3) that is not late.
    A program that hangs without using CPU is left to the worker's own wall deadline.

    Attributes
    ----------
    wall_seconds, cpu_seconds : float
        The two bounds.
    """

    wall_seconds: float
    cpu_seconds: float

    @classmethod
    def for_time_limit(cls, time_limit: float) -> "Deadline":
        """Past the time limit rounded up (lacam3 takes whole seconds), plus slack."""
        slack = 1.0 + 0.05 * time_limit
        return cls(math.ceil(time_limit) + slack, time_limit + slack)


_POLL_SECONDS = 0.05


def _wait(child: subprocess.Popen, deadline: Deadline) -> int | None:
    """Wait for ``child``; kill it once it is past ``deadline``. None when killed."""
    try:
        return child.wait(timeout=deadline.wall_seconds)
    except subprocess.TimeoutExpired:
        pass
    while child.poll() is None:
        cpu = process_cpu_seconds(child.pid)
        if cpu is None or cpu > deadline.cpu_seconds:
            child.kill()
            child.wait()
            return None
        time.sleep(_POLL_SECONDS)
    return child.returncode


def run_program(argv: list[str], run_dir: Path, deadline: Deadline) -> ProgramRun:
    """Run the reference program in ``run_dir`` with its streams captured to files.

    The child stays in the adapter's process group, so a worker that kills the
    adapter's group kills the program with it. Raises OSError when it cannot start.
    """
    stdout_path, stderr_path = run_dir / "program.stdout", run_dir / "program.stderr"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.monotonic()
    with open(os.devnull, "rb") as stdin, open(stdout_path, "wb") as stdout, open(stderr_path, "wb") as stderr:
        child = subprocess.Popen(argv, stdin=stdin, stdout=stdout, stderr=stderr, cwd=run_dir)
        returncode = _wait(child, deadline)
    wall = time.monotonic() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return ProgramRun(
        returncode=returncode,
        stdout=stdout_path.read_bytes().decode(errors="replace"),
        stderr=stderr_path.read_bytes().decode(errors="replace"),
        cpu_seconds=cpu,
        wall_seconds=wall,
        run_dir=run_dir,
    )


@dataclass(frozen=True)
class Outcome:
    """What an adapter read from the program's output, before the contract's checks.

    ``paths`` are (row, col) per timestep; ``cpu_seconds`` is the program's own figure.
    """

    status: SolverStatus
    message: str = ""
    cpu_seconds: float | None = None
    first_solution_cpu_seconds: float | None = None
    paths: list[list[tuple[int, int]]] | None = None
    lower_bound: int | None = None
    counters: dict[str, int] = field(default_factory=dict)


def error_outcome(message: str) -> Outcome:
    """An ``error`` outcome with a reason."""
    return Outcome(SolverStatus.ERROR, message)


class ReferenceProgram(Protocol):
    """One reference program's command line and output formats."""

    name: str

    def command(self, binary: str, extra: str, instance: PreparedInstance, args: ContractArgs) -> list[str]:
        """The program's argv (writing any input files it needs into the run dir); raises InputError."""
        ...

    def parse(self, run: ProgramRun, instance: PreparedInstance, args: ContractArgs) -> Outcome:
        """Read the program's outputs after it ended."""
        ...


class OutputFormatError(ValueError):
    """A reference program's output file does not have the expected format."""


_KEI_CELL = re.compile(r"\((\d+),(\d+)\),")


def parse_kei_cells(text: str) -> list[tuple[int, int]]:
    """Parse ``(x,y),(x,y),`` (lacam3 / pibt2) into (row, col) cells; OutputFormatError otherwise."""
    cells = _KEI_CELL.findall(text)
    if _KEI_CELL.sub("", text).strip():
        raise OutputFormatError(f"unexpected text in a configuration line: {text[:80]!r}")
    return [(int(y), int(x)) for x, y in cells]


def parse_kei_result(text: str) -> tuple[dict[str, str], list[list[tuple[int, int]]]]:
    """Parse a lacam3 / pibt2 result file: ``key=value`` lines, then ``solution=`` and ``t:cells``.

    Returns
    -------
    values : dict[str, str]
        Every ``key=value`` line before the solution block.
    configurations : list[list[tuple[int, int]]]
        One configuration per timestep, (row, col) per agent; empty when there is none.
    """
    values: dict[str, str] = {}
    configurations: list[list[tuple[int, int]]] = []
    lines = text.splitlines()
    index = 0
    while index < len(lines):
        line = lines[index].rstrip("\r")
        index += 1
        if line == "solution=":
            break
        if not line.strip():
            continue
        key, sep, value = line.partition("=")
        if not sep or not key:
            raise OutputFormatError(f"result line {index} is not key=value: {line[:80]!r}")
        values[key] = value
    for number, line in enumerate(lines[index:]):
        timestep, sep, cells = line.rstrip("\r").partition(":")
        if not sep or timestep != str(number):
            raise OutputFormatError(f"solution line {number} does not start with '{number}:': {line[:80]!r}")
        configurations.append(parse_kei_cells(cells))
    return values, configurations


def transpose(configurations: list[list[tuple[int, int]]], agents: int) -> list[list[tuple[int, int]]]:
    """Per-timestep configurations to per-agent paths; OutputFormatError on a wrong width."""
    for timestep, configuration in enumerate(configurations):
        if len(configuration) != agents:
            raise OutputFormatError(f"timestep {timestep} has {len(configuration)} positions for {agents} agents")
    return [[configuration[agent] for configuration in configurations] for agent in range(agents)]


KEI_RESULT_FILE = "result.txt"


def read_kei_result(program: str, run: ProgramRun, instance: PreparedInstance) -> tuple[dict[str, str], list] | Outcome:
    """The key=value lines and configurations of a lacam3/pibt2 result file.

    Returns the Outcome to report instead when the program was killed, wrote no result
    file, or wrote one that does not parse or describes another instance.
    """
    if run.killed:
        return Outcome(SolverStatus.TIMEOUT, f"{program} overran its time limit; killed after {run.wall_seconds:.1f} s")
    try:
        text = (run.run_dir / KEI_RESULT_FILE).read_text(errors="replace")
    except OSError:
        return error_outcome(f"{program} wrote no result file; {run.describe()}")
    try:
        values, configurations = parse_kei_result(text)
        check_kei_instance(values, instance)
    except OutputFormatError as error:
        return error_outcome(f"{program} result unreadable: {error}")
    return values, configurations


def check_kei_instance(values: dict[str, str], instance: PreparedInstance) -> None:
    """Check that the program's ``starts=``/``goals=`` lines are the instance's (else it read another)."""
    for key, expected in (("starts", instance.starts), ("goals", instance.goals)):
        if key in values and parse_kei_cells(values[key]) != expected:
            raise OutputFormatError(f"the program's {key} differ from the instance's: it read a different instance")


def require_int(values: dict[str, str], key: str) -> int:
    """An integer value of a result file; OutputFormatError when missing or not an integer."""
    try:
        return int(values[key])
    except (KeyError, ValueError) as error:
        raise OutputFormatError(f"result has no integer {key!r}") from error


def require_float(values: dict[str, str], key: str) -> float:
    """A finite number of a result file; OutputFormatError when missing or not a number."""
    try:
        number = float(values[key])
    except (KeyError, ValueError) as error:
        raise OutputFormatError(f"result has no number {key!r}") from error
    if not math.isfinite(number):
        raise OutputFormatError(f"result {key!r} is not finite")
    return number


def contract_result(solver: str, outcome: Outcome, instance: PreparedInstance, args: ContractArgs, fallback_cpu: float) -> dict:
    """The contract's JSON object for an outcome, with SoC and makespan recomputed from the paths.

    A search-based program has no makespan bound of its own: a solution longer than
    ``--makespan-limit`` is cut at the limit and reported as ``makespan_limit`` (with
    the agents at goal at that timestep), the answer of a solver that respected the
    bound. Paths that break the rules make an ``error``; the worker checks them again.
    """
    status, message, paths = outcome.status, outcome.message, outcome.paths
    if status in (SolverStatus.SOLVED, SolverStatus.MAKESPAN_LIMIT) and paths is None:
        status, message = SolverStatus.ERROR, f"{solver} reported {status.value} without readable paths"
    if status not in (SolverStatus.SOLVED, SolverStatus.MAKESPAN_LIMIT):
        paths = None
    agents_at_goal, soc, makespan = 0, None, None
    if paths is not None:
        longest = max(len(path) for path in paths) - 1
        if longest > args.makespan_limit:
            paths = [path[: args.makespan_limit + 1] for path in paths]
            if status is SolverStatus.SOLVED:
                status = SolverStatus.MAKESPAN_LIMIT
                message = f"{solver}'s solution reaches timestep {longest}, past the makespan limit {args.makespan_limit}"
        report = validate_paths(instance.obstacles, instance.starts, instance.goals, paths)
        if not report.valid:
            status, message, paths = SolverStatus.ERROR, f"{solver} returned invalid paths: {report.reason}", None
        elif status is SolverStatus.SOLVED and report.agents_at_goal != len(paths):
            message = f"{solver} reported solved, but not every agent ends at its goal"
            status, paths = SolverStatus.ERROR, None
        else:
            agents_at_goal = report.agents_at_goal
            if status is SolverStatus.SOLVED:
                soc, makespan = report.soc, report.makespan
    cpu = outcome.cpu_seconds if outcome.cpu_seconds is not None else fallback_cpu
    first = outcome.first_solution_cpu_seconds
    if status is SolverStatus.SOLVED and first is None:
        first = cpu
    if status is not SolverStatus.SOLVED:
        first = None
    return {
        "solver": solver,
        "status": status.value,
        "message": message,
        "num_agents": args.agents,
        "cpu_seconds": max(0.0, float(cpu)),
        "first_solution_cpu_seconds": first,
        "soc": soc,
        "makespan": makespan,
        "agents_at_goal": agents_at_goal,
        "lower_bound": outcome.lower_bound,
        "counters": dict(outcome.counters),
        "paths": None if paths is None else [[[col, row] for row, col in path] for path in paths],
    }


def write_json_atomically(path: Path, result: dict) -> None:
    """Write ``result`` to a temp file beside ``path``, then rename it into place."""
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    temporary.write_text(json.dumps(result))
    os.replace(temporary, path)
