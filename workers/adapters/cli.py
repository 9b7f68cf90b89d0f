"""Command line of the adapters: `python -m workers.adapters.cli --kind K --binary PATH [--extra ARGS] <contract flags>`."""

import argparse
import sys
from pathlib import Path

from workers.adapters._common import ContractArgs, InputError
from workers.adapters._run import ADAPTER_KINDS, run_adapter


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m workers.adapters.cli",
        description="Run a reference MAPF program (EECBS, PBS, lacam3, pibt2) behind the project's solver contract.",
        allow_abbrev=False,
    )
    parser.add_argument("--kind", required=True, choices=ADAPTER_KINDS, help="which reference program --binary is")
    parser.add_argument("--binary", required=True, help="path of the reference program")
    parser.add_argument("--extra", default="", help="further arguments for the program, shell-quoted (use --extra=...)")
    parser.add_argument("--map", required=True, type=Path)
    parser.add_argument("--scen", required=True, type=Path)
    parser.add_argument("--agents", required=True, type=int)
    parser.add_argument("--time-limit", required=True, type=float)
    parser.add_argument("--makespan-limit", required=True, type=int)
    parser.add_argument("--seed", required=True, type=int)
    parser.add_argument("--output", required=True, type=Path)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse the flags, run the adapter; 0 when the JSON was written, 2 for bad input."""
    options = _parser().parse_args(argv)  # exits with 2 on unknown flags or bad values
    args = ContractArgs(
        map_path=options.map,
        scen_path=options.scen,
        agents=options.agents,
        time_limit=options.time_limit,
        makespan_limit=options.makespan_limit,
        seed=options.seed,
        output=options.output,
    )
    try:
        run_adapter(options.kind, options.binary, options.extra, args)
    except InputError as error:
        print(f"workers.adapters: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
