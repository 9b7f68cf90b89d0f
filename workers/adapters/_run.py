"""Running one reference program on the contract's inputs and writing the contract's JSON."""

import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from workers.adapters._common import (
    ContractArgs,
    Deadline,
    ReferenceProgram,
    check_args,
    contract_result,
    error_outcome,
    load_instance,
    run_program,
    write_json_atomically,
)
from workers.adapters._eecbs_pbs import EECBS, PBS
from workers.adapters._lacam3 import LACAM3
from workers.adapters._pibt2 import PIBT2

_PROGRAMS: dict[str, ReferenceProgram] = {"eecbs": EECBS, "pbs": PBS, "lacam3": LACAM3, "pibt2": PIBT2}
ADAPTER_KINDS: tuple[str, ...] = tuple(_PROGRAMS)
_CLI_MODULE = "workers.adapters.cli"


@dataclass(frozen=True)
class AdapterSpec:
    """A reference program registered on the server: which kind, where, with which extras.

    Attributes
    ----------
    kind : str
        One of ``ADAPTER_KINDS``.
    binary : str
        Absolute path of the user's build of that program.
    extra : str
        Further arguments for the program, shell-quoted (e.g. ``"--suboptimality 1.2"``);
        flags the adapter sets itself from the contract are refused.
    """

    kind: str
    binary: str
    extra: str = ""

    def __post_init__(self) -> None:
        if self.kind not in _PROGRAMS:
            raise ValueError(f"unknown adapter kind {self.kind!r}; known: {', '.join(ADAPTER_KINDS)}")
        if not Path(self.binary).is_absolute():
            raise ValueError(f"adapter binary must be an absolute path, not {self.binary!r}")

    def argv(self) -> list[str]:
        """The solver argv prefix that follows the contract (the worker appends the contract's flags)."""
        return [sys.executable, "-m", _CLI_MODULE, "--kind", self.kind, "--binary", self.binary, f"--extra={self.extra}"]

    def problem(self) -> str | None:
        """Why this program cannot run here, or None when it can."""
        path = Path(self.binary)
        if not path.is_file():
            return f"{self.kind} binary {self.binary} does not exist"
        if not path.stat().st_mode & 0o111:
            return f"{self.kind} binary {self.binary} is not executable"
        return None


def run_adapter(kind: str, binary: str, extra: str, args: ContractArgs) -> dict:
    """Run a reference program on the contract's inputs; write and return the contract's JSON.

    Parameters
    ----------
    kind : str
        One of ``ADAPTER_KINDS``.
    binary : str
        The program to run.
    extra : str
        Shell-quoted further arguments for the program.
    args : ContractArgs
        The contract's values.

    Returns
    -------
    dict
        The JSON object written to ``args.output``.

    Raises
    ------
    InputError
        The inputs are unreadable or a value is bad; nothing is written.
    """
    program = _PROGRAMS[kind]
    check_args(args)
    with tempfile.TemporaryDirectory(prefix=f".{kind}-run-", dir=args.output.parent) as directory:
        # Beside the output, inside the worker's own temp dir: a killed adapter leaves nothing elsewhere.
        run_dir = Path(directory).resolve()
        instance = load_instance(args, run_dir)
        argv = program.command(binary, extra, instance, args)
        try:
            run = run_program(argv, run_dir, Deadline.for_time_limit(args.time_limit))
        except OSError as error:
            outcome, fallback_cpu = error_outcome(f"cannot run {kind} binary {binary}: {error}"), 0.0
        else:
            outcome, fallback_cpu = program.parse(run, instance, args), run.cpu_seconds
        result = contract_result(program.name, outcome, instance, args, fallback_cpu)
    write_json_atomically(args.output, result)
    return result
