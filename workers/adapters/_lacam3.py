"""Adapter for K. Okumura's lacam3 program.

Command line: ``-m MAP -i SCEN -N N -t SECONDS -s SEED -o result.txt -v 2``; lacam3 reads
``-t`` with ``stoi``, so the time limit is rounded up to whole seconds (at least 1).
``-v 2`` makes it say on stdout whether an unsolved run ended by "timeout" or with
"no solution" (the result file has only ``solved=0`` for both).
Result file: ``key=value`` lines (``solved``, ``soc``, ``soc_lb``, ``makespan``,
``comp_time`` in ms, ``comp_time_initial_solution`` in ms, ``search_iteration``,
``num_high_level_node``, ``num_low_level_node``, ``starts=``/``goals=`` as ``(x,y),``
lists, ...) then ``solution=`` and one ``t:(x,y),(x,y),...`` line per timestep.
Its times are wall-clock milliseconds from a steady clock (lacam3 has no CPU timer).
"""

import math
import re
from dataclasses import dataclass

from mapf import SolverStatus
from workers.adapters._common import (
    KEI_RESULT_FILE,
    ContractArgs,
    Outcome,
    OutputFormatError,
    PreparedInstance,
    ProgramRun,
    error_outcome,
    read_kei_result,
    require_float,
    require_int,
    split_extra,
    transpose,
)

_RESERVED = frozenset(
    {"-m", "--map", "-i", "--scen", "-N", "--num", "-s", "--seed", "-t", "--time_limit_sec", "-o", "--output",
     "-v", "--verbose", "-l", "--log_short", "-h", "--help"}
)  # fmt: skip
_SEED_MODULUS = 2**31  # lacam3 reads the seed with stoi into an int
_NO_SOLUTION = re.compile(r"ms  no solution\b")
_TIMEOUT = re.compile(r"ms  timeout\b")
_COUNTERS = {
    "high_level_expanded": "search_iteration",
    "high_level_generated": "num_high_level_node",
    "low_level_generated": "num_low_level_node",
}


def whole_seconds(time_limit: float) -> int:
    """The time limit as lacam3 can take it: whole seconds, rounded up, at least 1."""
    return max(1, math.ceil(time_limit))


@dataclass(frozen=True)
class Lacam3Program:
    """lacam3 (LaCAM*); anytime: its runtime for hardness is the time to the first solution."""

    name: str = "lacam3"

    def command(self, binary: str, extra: str, instance: PreparedInstance, args: ContractArgs) -> list[str]:
        """The program's argv: the contract's values in its flags, then the registered extras."""
        return [
            binary,
            "-m", str(instance.map_file),
            "-i", str(instance.scen_file),
            "-N", str(args.agents),
            "-t", str(whole_seconds(args.time_limit)),
            "-s", str(args.seed % _SEED_MODULUS),
            "-o", KEI_RESULT_FILE,
            "-v", "2",
            *split_extra(extra, _RESERVED),
        ]  # fmt: skip

    def parse(self, run: ProgramRun, instance: PreparedInstance, args: ContractArgs) -> Outcome:
        """Status, times and counters from the result file; the status of a failure from stdout."""
        loaded = read_kei_result("lacam3", run, instance)
        if isinstance(loaded, Outcome):
            return loaded
        values, configurations = loaded
        try:
            solved = require_int(values, "solved")
            seconds = require_float(values, "comp_time") / 1000.0
            counters = {key: require_int(values, name) for key, name in _COUNTERS.items() if name in values}
            lower_bound = require_int(values, "soc_lb") if "soc_lb" in values else None
            has_first = "comp_time_initial_solution" in values  # -1 (ms) when none was found
            first = require_float(values, "comp_time_initial_solution") / 1000.0 if has_first else -1.0
            paths = transpose(configurations, args.agents) if solved == 1 else None
        except OutputFormatError as error:
            return error_outcome(f"lacam3 result unreadable: {error}")

        def ended(status: SolverStatus, message: str) -> Outcome:
            return Outcome(status, message, seconds, None, None, lower_bound, counters)

        if solved != 1:
            if _NO_SOLUTION.search(run.stdout):
                return ended(SolverStatus.NO_SOLUTION, "lacam3: no solution (search space exhausted)")
            if _TIMEOUT.search(run.stdout):
                return ended(SolverStatus.TIMEOUT, "lacam3: time limit reached")
            return ended(SolverStatus.TIMEOUT, "lacam3: not solved (no reason on stdout; taken as a timeout)")
        if not paths or not paths[0]:
            return error_outcome("lacam3 reported solved=1 with an empty solution")
        if first > args.time_limit:
            # Rounding -t up lets lacam3 run past a fractional limit; a late first solution is a timeout.
            return ended(SolverStatus.TIMEOUT, f"lacam3's first solution came at {first:.3f} s, after the time limit")
        return Outcome(SolverStatus.SOLVED, "", seconds, first if first >= 0 else None, paths, lower_bound, counters)


LACAM3 = Lacam3Program()
