"""Adapter for K. Okumura's pibt2 program (its `mapf` binary, solver PIBT by default).

pibt2 takes the instance as a file of ``key=value`` lines (``map_file``, ``agents``,
``seed``, ``random_problem``, ``max_timestep``, ``max_comp_time`` in ms) followed by
``sx,sy,gx,gy`` lines, and runs ``-i instance.txt -s PIBT -o result.txt``; ``-s`` may be
overridden by the registered extras (e.g. ``-s PIBT_PLUS``). Its result file has the
lacam3 layout (``solved``, ``soc``, ``lb_soc``, ``makespan``, ``comp_time`` in wall-clock
ms, ``starts=``/``goals=``, ``solution=`` and ``t:(x,y),...`` lines), partial plans
included when unsolved.

pibt2 opens ``map_file`` as ``_MAPDIR_ + map_file``, ``_MAPDIR_`` being its source
tree's ``map/`` directory compiled in; an absolute path is therefore written as a
relative one that climbs to ``/`` first (``..`` at the root stays at the root), which
reaches the file both with and without that prefix.
"""

import math
from dataclasses import dataclass
from pathlib import Path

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

_INSTANCE_FILE = "instance.txt"
_RESERVED = frozenset(
    {"-i", "--instance", "-o", "--output", "-T", "--time-limit", "-P", "--make-scen", "-L", "--log-short", "-h", "--help"}
)
_SOLVER_FLAGS = ("-s", "--solver")
_CLIMB = "../" * 64
_SEED_MODULUS = 2**31  # pibt2 reads the seed with a non-negative \d+ pattern and stoi


def map_file_reference(map_file: Path) -> str:
    """``map_file`` as pibt2 can open it whatever map directory it was compiled with."""
    return _CLIMB + str(map_file.resolve()).lstrip("/")


def format_instance(instance: PreparedInstance, args: ContractArgs) -> str:
    """The text of a pibt2 instance file for the contract's values."""
    milliseconds = max(1, math.ceil(args.time_limit * 1000))
    lines = [
        f"map_file={map_file_reference(instance.map_file)}",
        f"agents={args.agents}",
        f"seed={args.seed % _SEED_MODULUS}",
        "random_problem=0",
        f"max_timestep={args.makespan_limit}",
        f"max_comp_time={milliseconds}",
    ]
    lines += [f"{e.start[1]},{e.start[0]},{e.goal[1]},{e.goal[0]}" for e in instance.entries]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class Pibt2Program:
    """pibt2's ``mapf`` binary: rule-based, stops at ``max_timestep`` with a partial plan."""

    name: str = "pibt2"

    def command(self, binary: str, extra: str, instance: PreparedInstance, args: ContractArgs) -> list[str]:
        """Write the instance file; the argv is ``-i instance.txt -s PIBT -o result.txt`` and the extras."""
        words = split_extra(extra, _RESERVED)
        instance_file = instance.map_file.parent / _INSTANCE_FILE
        instance_file.write_text(format_instance(instance, args))
        solver = [] if any(word.split("=", 1)[0] in _SOLVER_FLAGS for word in words) else ["-s", "PIBT"]
        return [binary, "-i", str(instance_file), *solver, "-o", KEI_RESULT_FILE, *words]

    def parse(self, run: ProgramRun, instance: PreparedInstance, args: ContractArgs) -> Outcome:
        """Status from ``solved`` and how the run ended (step limit or time), paths from the plan."""
        loaded = read_kei_result("pibt2", run, instance)
        if isinstance(loaded, Outcome):
            return loaded
        values, configurations = loaded
        try:
            solved = require_int(values, "solved")
            seconds = require_float(values, "comp_time") / 1000.0
            lower_bound = require_int(values, "lb_soc") if "lb_soc" in values else None
            paths = transpose(configurations, args.agents) if configurations else None
        except OutputFormatError as error:
            return error_outcome(f"pibt2 result unreadable: {error}")
        counters = {"steps": len(configurations) - 1} if configurations else {}

        def ended(status: SolverStatus, message: str, partial: list | None = None) -> Outcome:
            return Outcome(status, message, seconds, None, partial, lower_bound, counters)

        if solved == 1:
            return ended(SolverStatus.SOLVED, "", paths)
        if paths is not None and len(configurations) - 1 >= args.makespan_limit:
            return ended(SolverStatus.MAKESPAN_LIMIT, f"pibt2 stopped at the makespan limit {args.makespan_limit}", paths)
        if seconds * 1000.0 >= math.ceil(args.time_limit * 1000) - 1:
            return ended(SolverStatus.TIMEOUT, "pibt2: time limit reached")
        return ended(SolverStatus.NO_SOLUTION, "pibt2: the solver gave up before its limits")


PIBT2 = Pibt2Program()
