"""A fake of J. Li's EECBS and PBS programs (first argument: eecbs or pbs), for tests/test_adapters.py.

Command line and output files as the programs have them: -m MAP -a SCEN -k N -t SECONDS
-o STATS.csv --outputPaths=PATHS, a stdout result line, the stats CSV (with the
program's header), and `Agent i: (row,col)->` paths.
"""

import argparse
import os
import signal
import sys

from reference_fake_common import bfs_path, log, misbehave, mode, read_grid

_EECBS_HEADER = (
    "runtime,#high-level expanded,#high-level generated,#low-level expanded,#low-level generated,"
    "solution cost,min f value,root g value, root f value,#adopt bypasses,cardinal conflicts,"
    "standard conflicts,rectangle conflicts,corridor conflicts,target conflicts,mutex conflicts,"
    "chosen from cleanup,chosen from open,chosen from focal,#solve MVCs,#merge MDDs,#solve 2 agents,"
    "#memoization,cost error,distance error,runtime of building heuristic graph,runtime of solving MVC,"
    "runtime of detecting conflicts,runtime of rectangle conflicts,runtime of corridor conflicts,"
    "runtime of mutex conflicts,runtime of building MDDs,runtime of building constraint tables,"
    "runtime of building CATs,runtime of path finding,runtime of generating child nodes,"
    "preprocessing runtime,solver name,instance name"
)
_PBS_HEADER = (
    "runtime,#high-level expanded,#high-level generated,#low-level expanded,#low-level generated,"
    "solution cost,root g value,runtime of detecting conflicts,runtime of building constraint tables,"
    "runtime of building CATs,runtime of path finding,runtime of generating child nodes,"
    "preprocessing runtime,solver name,instance name"
)
_RUNTIME = 0.012345


def read_agents(path: str, count: int) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """(start, goal) as (row, col) from the first `count` rows of a tab-separated scen."""
    rows = open(path).read().splitlines()[1 : count + 1]
    agents = []
    for row in rows:
        fields = row.split("\t")
        agents.append(((int(fields[5]), int(fields[4])), (int(fields[7]), int(fields[6]))))
    return agents


def main() -> None:
    program = sys.argv[1]
    parser = argparse.ArgumentParser()
    parser.add_argument("-m", "--map", required=True)
    parser.add_argument("-a", "--agents", required=True)
    parser.add_argument("-o", "--output")
    parser.add_argument("--outputPaths")
    parser.add_argument("-k", "--agentNum", type=int, default=0)
    parser.add_argument("-t", "--cutoffTime", type=float, default=7200)
    parser.add_argument("-s", "--screen", type=int, default=1)
    if program == "eecbs":
        parser.add_argument("--suboptimality", type=float, default=1.2)
    args = parser.parse_args(sys.argv[2:])
    log(sys.argv[2:], map=open(args.map).read(), scen=open(args.agents).read())
    current = mode()
    misbehave(current)
    grid = read_grid(args.map)
    agents = read_agents(args.agents, args.agentNum)
    name = "WDG+R+C+T+BP with AStar" if program == "eecbs" else "PBS with SIPP"
    sys.stdout.write(f"{name:<35}: ")
    if current == "disconnected":
        if program == "eecbs":
            sys.stderr.write("The start-goal locations of agent 0are not connected\n")
            sys.exit(255)
        print("No path exists for agent 0")
        open(args.output, "w").write(_PBS_HEADER + "\n")
        sys.stdout.flush()
        os.kill(os.getpid(), signal.SIGSEGV)
    paths = [bfs_path(grid, start, goal) for start, goal in agents]
    lower = sum(len(path) - 1 for path in paths)
    cost = {"solved": lower, "no_csv": lower, "garbage_paths": lower, "timeout": -1, "no_solution": -2}.get(current, lower)
    if cost >= -1:  # a result line on success and timeout only, as in both programs
        word = "Succeed" if cost >= 0 else "Timeout"
        tail = f"{lower},{lower},{lower}," if program == "eecbs" else f"{lower},"
        print(f"{word},{cost},{_RUNTIME:g},7,123,{tail}")
    if cost < 0 and program == "eecbs":
        print("Failed to find solutions in Run 0")
    if current == "garbage":
        open(args.output, "w").write("this is, not, the stats\n1,2\n")
        return
    if args.output and current != "no_csv":
        header = _EECBS_HEADER if program == "eecbs" else _PBS_HEADER
        middle = ",".join(["0"] * (28 if program == "eecbs" else 6))
        bounds = f"{lower},{lower},{lower}" if program == "eecbs" else f"{lower}"
        with open(args.output, "w") as stats:
            stats.write(header + "\n")
            stats.write(f"{_RUNTIME:g},7,9,123,150,{cost},{bounds},{middle},{name},{args.agents}\n")
    if cost >= 0 and args.outputPaths:
        with open(args.outputPaths, "w") as out:
            for index, path in enumerate(paths):
                if current == "garbage_paths":
                    out.write(f"Agent {index}: here be dragons\n")
                    continue
                out.write(f"Agent {index}: " + "".join(f"({row},{col})->" for row, col in path) + "\n")


if __name__ == "__main__":
    main()
