"""Adapter for J. Li's EECBS and PBS programs, which share their command line and output files.

Command line: ``-m MAP -a SCEN -k N -t SECONDS -o stats.csv --outputPaths=paths.txt``.
Outputs, as the programs write them:

- stdout: ``<solver name padded to 35>: Succeed|Timeout|No solutions|Nodesout,<cost>,
  <runtime>,<HL expanded>,<LL expanded>,...``; no result line at all when the search
  space is exhausted (PBS always, EECBS too: both only print on success or timeout).
- the stats CSV (``-o``, appended to, with a header when new): column ``solution cost``
  is >= 0 when solved, -1 on timeout, -2 when there is no solution, -3 at the node
  limit; column ``runtime`` is the program's CPU seconds (``clock()``).
- the paths file (only when solved): ``Agent i: (row,col)->(row,col)->...`` per agent.
- a start and goal that are not connected: EECBS prints "...are not connected" on stderr
  and exits with -1; PBS prints "No path exists for agent i" and then crashes writing
  its stats. Both mean ``no_solution``.
"""

import csv
import io
import re
from dataclasses import dataclass

from mapf import SolverStatus
from workers.adapters._common import (
    ContractArgs,
    Outcome,
    OutputFormatError,
    PreparedInstance,
    ProgramRun,
    error_outcome,
    split_extra,
)

_STATS_FILE = "stats.csv"
_PATHS_FILE = "paths.txt"
_RESERVED = frozenset(
    {"-m", "--map", "-a", "--agents", "-k", "--agentNum", "-t", "--cutoffTime", "-o", "--output",
     "--outputPaths", "-s", "--screen", "--help"}
)  # fmt: skip
_COST_STATUS = {-1: SolverStatus.TIMEOUT, -2: SolverStatus.NO_SOLUTION, -3: SolverStatus.TIMEOUT}
_RESULT_LINE = re.compile(r": (Succeed|Timeout|No solutions|Nodesout),(-?\d+),([^,\s]+),(\d+),(\d+),")
_DISCONNECTED = re.compile(r"are not connected|No path exists for agent \d+")
_PATH_LINE = re.compile(r"Agent (\d+): (.*)")
_LI_CELL = re.compile(r"\((\d+),(\d+)\)->")
# Stats columns read into the contract's counters.
_COUNTER_COLUMNS = {
    "high_level_expanded": "#high-level expanded",
    "high_level_generated": "#high-level generated",
    "low_level_expanded": "#low-level expanded",
    "low_level_generated": "#low-level generated",
}


@dataclass(frozen=True)
class LiProgram:
    """EECBS or PBS (``name`` says which; ``lower_bound_column`` is its proven SoC bound).

    EECBS's ``min f value`` is the admissible bound of its CLEANUP list; PBS's
    ``root g value`` is the sum of the agents' individual shortest paths.
    """

    name: str
    lower_bound_column: str

    def command(self, binary: str, extra: str, instance: PreparedInstance, args: ContractArgs) -> list[str]:
        """The program's argv: the contract's values in its flags, then the registered extras."""
        return [
            binary,
            "-m", str(instance.map_file),
            "-a", str(instance.scen_file),
            "-k", str(args.agents),
            "-t", repr(float(args.time_limit)),
            "-o", _STATS_FILE,
            f"--outputPaths={_PATHS_FILE}",
            *split_extra(extra, _RESERVED),
        ]  # fmt: skip

    def parse(self, run: ProgramRun, instance: PreparedInstance, args: ContractArgs) -> Outcome:
        """Status and runtime from the stats CSV (or the stdout line), paths from the paths file."""
        if run.killed:
            message = f"{self.name} overran its time limit; killed after {run.wall_seconds:.1f} s"
            return Outcome(SolverStatus.TIMEOUT, message)
        stats_path = run.run_dir / _STATS_FILE
        try:
            if stats_path.is_file():
                cost, runtime, counters, lower_bound = self._read_stats(stats_path.read_text(errors="replace"))
            else:
                cost, runtime, counters, lower_bound = self._read_stdout(run)
        except OutputFormatError as error:
            if _DISCONNECTED.search(run.stdout + run.stderr):
                return Outcome(SolverStatus.NO_SOLUTION, "a start and its goal are not connected")
            return error_outcome(f"{self.name} output unreadable ({error}); {run.describe()}")
        if cost >= 0:
            try:
                paths = read_li_paths((run.run_dir / _PATHS_FILE).read_text(errors="replace"), args.agents)
            except (OSError, OutputFormatError) as error:
                return error_outcome(f"{self.name} reported cost {cost} but its paths are unreadable: {error}")
            return Outcome(SolverStatus.SOLVED, "", runtime, None, paths, lower_bound, counters)
        if cost not in _COST_STATUS:
            return error_outcome(f"{self.name} reported an unknown solution cost {cost}")
        reason = {-1: "time limit reached", -2: "no solution (search space exhausted)", -3: "node limit reached"}[cost]
        return Outcome(_COST_STATUS[cost], f"{self.name}: {reason}", runtime, None, None, lower_bound, counters)

    def _read_stats(self, text: str) -> tuple[int, float, dict[str, int], int | None]:
        """cost, runtime, counters and lower bound from the last row of the stats CSV."""
        rows = [row for row in csv.reader(io.StringIO(text)) if row]
        if len(rows) < 2:
            raise OutputFormatError("the stats CSV has no data row")
        header = [name.strip() for name in rows[0]]
        row = rows[-1]

        def column(name: str) -> str:
            if name not in header or header.index(name) >= len(row):
                raise OutputFormatError(f"the stats CSV has no column {name!r}")
            return row[header.index(name)].strip()

        try:
            cost = int(column("solution cost"))
            runtime = float(column("runtime"))
            counters = {key: int(column(name)) for key, name in _COUNTER_COLUMNS.items() if name in header}
            bound = int(column(self.lower_bound_column)) if self.lower_bound_column in header else None
        except ValueError as error:
            raise OutputFormatError(f"a stats CSV value is not a number: {error}") from error
        return cost, runtime, counters, bound if bound is None or bound >= 0 else None

    def _read_stdout(self, run: ProgramRun) -> tuple[int, float, dict[str, int], int | None]:
        """cost, runtime and counters from the stdout result line, when the CSV is missing."""
        match = _RESULT_LINE.search(run.stdout)
        if match is None:
            raise OutputFormatError("no stats CSV and no result line on stdout")
        _, cost, runtime, high, low = match.groups()
        try:
            counters = {"high_level_expanded": int(high), "low_level_expanded": int(low)}
            return int(cost), float(runtime), counters, None
        except ValueError as error:
            raise OutputFormatError(f"result line: {error}") from error


def read_li_paths(text: str, agents: int) -> list[list[tuple[int, int]]]:
    """Parse a paths file of ``Agent i: (row,col)->...`` lines into (row, col) paths.

    Raises
    ------
    OutputFormatError
        A line of another shape, an agent missing or repeated, or an empty path.
    """
    paths: dict[int, list[tuple[int, int]]] = {}
    for number, line in enumerate(text.splitlines(), start=1):
        line = line.rstrip("\r")
        if not line.strip():
            continue
        match = _PATH_LINE.fullmatch(line)
        if match is None:
            raise OutputFormatError(f"paths line {number} is not 'Agent i: (row,col)->...': {line[:80]!r}")
        agent, cells = int(match.group(1)), match.group(2)
        if _LI_CELL.sub("", cells).strip():
            raise OutputFormatError(f"paths line {number} has text that is not '(row,col)->': {line[:80]!r}")
        path = [(int(row), int(col)) for row, col in _LI_CELL.findall(cells)]
        if not path:
            raise OutputFormatError(f"agent {agent} has an empty path")
        if agent in paths or not 0 <= agent < agents:
            raise OutputFormatError(f"paths line {number}: agent {agent} repeated or out of range")
        paths[agent] = path
    if len(paths) != agents:
        raise OutputFormatError(f"the paths file has {len(paths)} agents, not {agents}")
    return [paths[agent] for agent in range(agents)]


EECBS = LiProgram("eecbs", "min f value")
PBS = LiProgram("pbs", "root g value")
