"""Command line of the Learn-to-Follow solver (qdmapper-ltf), following solvers/README.md.

Batch-capable: ``--scen S --output O --seed K`` may be given k times (k triples, in that
order; the other flags once). One process then loads the network once and runs the k
instances on the same map one after the other; each gets the full --time-limit of CPU
from its own start, reports the CPU it took alone as cpu_seconds, and every output
carries startup_cpu_seconds, the process CPU spent before the first instance (imports,
weights, the compiled kernels' load). A single triple is the one-instance contract.
"""

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from ltf._checkpoint import WEIGHTS_ENV_VAR, WeightsError, load_weights, resolve_weights_dir
from ltf._environment import EpisodeResult, FollowerSolver
from ltf._network import load_network
from mapf import MapFormatError, SolverResult, SolverStatus, read_map, read_scen

SOLVER_NAME = "ltf"


class UsageError(ValueError):
    """A bad flag value or input file: reported on stderr with exit code 2."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="qdmapper-ltf",
        description="Learn-to-Follow (Follower / FollowerLite) as a classical MAPF solver.",
    )
    parser.add_argument("--map", required=True, type=Path, help="MovingAI .map file")
    parser.add_argument("--scen", required=True, type=Path, action="append", help="MovingAI .scen file (repeatable)")
    parser.add_argument("--agents", required=True, type=int, help="number of agents (first rows)")
    parser.add_argument("--time-limit", required=True, type=float, help="CPU seconds")
    parser.add_argument("--makespan-limit", required=True, type=int, help="steps (paper: 512)")
    parser.add_argument("--seed", required=True, type=int, action="append", help="seed of the action sampling (repeatable)")
    parser.add_argument("--output", required=True, type=Path, action="append", help="result JSON (repeatable)")
    parser.add_argument(
        "--weights",
        default=None,
        help=f"directory with config.json and a checkpoint .pth (default: ${WEIGHTS_ENV_VAR})",
    )
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")
    return parser


def _check_values(args: argparse.Namespace) -> None:
    if args.agents < 1:
        raise UsageError(f"--agents must be positive, got {args.agents}")
    if not args.time_limit > 0:
        raise UsageError(f"--time-limit must be positive, got {args.time_limit}")
    if args.makespan_limit < 0:
        raise UsageError(f"--makespan-limit must be >= 0, got {args.makespan_limit}")
    if args.threads < 1:
        raise UsageError(f"--threads must be >= 1, got {args.threads}")
    if not len(args.scen) == len(args.output) == len(args.seed):
        raise UsageError(
            f"--scen, --output and --seed come in triples; got {len(args.scen)}, {len(args.output)}, {len(args.seed)}"
        )
    if len(set(args.output)) < len(args.output):
        raise UsageError("two instances name the same --output")
    for output in args.output:
        if not output.parent.is_dir():
            raise UsageError(f"output directory {output.parent} does not exist")


def _read_obstacles(path: Path) -> np.ndarray:
    try:
        return read_map(path)
    except (OSError, MapFormatError, ValueError) as error:
        raise UsageError(f"cannot read input: {error}") from error


def _read_agents(scen: Path, agents: int, obstacles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The first N start/goal pairs of a scen, checked: on the map, free, starts distinct."""
    try:
        entries = read_scen(scen)
    except (OSError, MapFormatError, ValueError) as error:
        raise UsageError(f"cannot read input: {error}") from error
    if agents > len(entries):
        raise UsageError(f"--agents {agents} but {scen} has {len(entries)} rows")
    entries = entries[:agents]
    starts = np.array([entry.start for entry in entries], dtype=np.int64)
    goals = np.array([entry.goal for entry in entries], dtype=np.int64)
    height, width = obstacles.shape
    for name, cells in (("start", starts), ("goal", goals)):
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < height) & (cells[:, 1] >= 0) & (cells[:, 1] < width)
        if not inside.all():
            raise UsageError(f"agent {int(np.argmin(inside))}: {name} outside the {height}x{width} map")
        blocked = obstacles[cells[:, 0], cells[:, 1]]
        if blocked.any():
            raise UsageError(f"agent {int(np.argmax(blocked))}: {name} on an obstacle")
    if len({tuple(cell) for cell in starts.tolist()}) < len(starts):
        raise UsageError("two agents share a start cell")
    return starts, goals


def _message(episode: EpisodeResult, time_limit: float) -> str:
    if episode.status == "solved":
        return ""
    at_goal = f"{episode.agents_at_goal} of {len(episode.arrival_times)} agents at goal"
    if episode.status == "timeout":
        return f"CPU time limit of {time_limit:g} s reached after {episode.steps} steps; {at_goal}"
    return f"makespan limit of {episode.steps} steps reached; {at_goal}"


def _result(episode: EpisodeResult, cpu_seconds: float, time_limit: float, startup: float) -> SolverResult:
    status = SolverStatus(episode.status)
    paths = None
    if status in (SolverStatus.SOLVED, SolverStatus.MAKESPAN_LIMIT):
        paths = [[(col, row) for row, col in path] for path in episode.paths()]
    return SolverResult(
        solver=SOLVER_NAME,
        status=status,
        message=_message(episode, time_limit),
        num_agents=len(episode.arrival_times),
        cpu_seconds=cpu_seconds,
        first_solution_cpu_seconds=cpu_seconds if status == SolverStatus.SOLVED else None,
        soc=episode.soc,
        makespan=episode.makespan,
        agents_at_goal=episode.agents_at_goal,
        lower_bound=None,
        counters={"steps": episode.steps, "guide_paths": episode.planned_paths},
        paths=paths,
        startup_cpu_seconds=startup,
    )


def _error_result(num_agents: int, message: str, cpu_seconds: float, startup: float) -> SolverResult:
    return SolverResult(
        solver=SOLVER_NAME,
        status=SolverStatus.ERROR,
        message=message,
        num_agents=num_agents,
        cpu_seconds=cpu_seconds,
        agents_at_goal=0,
        startup_cpu_seconds=startup,
    )


def write_result(path: Path, result: SolverResult) -> None:
    """Write the JSON atomically: a temporary file in the same directory, then rename."""
    descriptor, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(descriptor, "w") as handle:
            json.dump(result.model_dump(mode="json"), handle)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def _set_threads(threads: int) -> None:
    torch.set_num_threads(threads)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:  # already fixed once parallel work has run in this process
        pass


def _run_instance(solver: FollowerSolver, args: argparse.Namespace, obstacles: np.ndarray, scen: Path, seed: int,
                  startup: float) -> SolverResult:
    """One instance; its CPU time and deadline count from its own start."""
    started = time.process_time()
    try:
        starts, goals = _read_agents(scen, args.agents, obstacles)
        episode = solver.solve(
            obstacles, starts, goals, args.makespan_limit, seed, cpu_deadline=started + args.time_limit
        )
        return _result(episode, time.process_time() - started, args.time_limit, startup)
    except UsageError as error:
        return _error_result(args.agents, str(error), time.process_time() - started, startup)
    except Exception as error:  # the contract's "error" status: report, do not crash
        return _error_result(args.agents, f"{type(error).__name__}: {error}", time.process_time() - started, startup)


def main(argv: list[str] | None = None) -> int:
    """Run the solver; exit code 2 on bad usage or weights, else 0 with every output written.

    With one instance its scen is checked before anything runs (a bad one is exit 2, as
    for any usage error); in a batch a bad scen makes that instance's output an "error".
    """
    args = _parser().parse_args(argv)
    try:
        _check_values(args)
        obstacles = _read_obstacles(args.map)
        if len(args.scen) == 1:
            _read_agents(args.scen[0], args.agents, obstacles)
        weights = load_weights(resolve_weights_dir(args.weights))
        network = load_network(weights)
    except (UsageError, WeightsError) as error:
        print(f"qdmapper-ltf: error: {error}", file=sys.stderr)
        return 2
    _set_threads(args.threads)
    solver = FollowerSolver(network)
    solver.warm_up()
    startup = time.process_time()
    for scen, output, seed in zip(args.scen, args.output, args.seed):
        write_result(output, _run_instance(solver, args, obstacles, scen, seed, startup))
    return 0


if __name__ == "__main__":
    code = main()
    # Every output is written and closed: skip the interpreter's teardown of torch and
    # numba, CPU that no instance and no start-up would account for.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
