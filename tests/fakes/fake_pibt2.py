"""A fake of K. Okumura's pibt2 `mapf` program, for tests/test_adapters.py.

Command line as pibt2's (-i INSTANCE -s SOLVER -o RESULT; unknown flags ignored), its
instance file (key=value lines, then sx,sy,gx,gy), its map lookup (the map directory it
was compiled with, prepended to map_file; here this fakes directory), its stdout line
and its result file (lacam3's layout; partial plans when unsolved).
"""

import getopt
import re
import sys
from pathlib import Path

from reference_fake_common import bfs_path, kei_cells, kei_solution, log, misbehave, mode, read_grid

_MAPDIR = str(Path(__file__).resolve().parent) + "/"
_KEYS = ("map_file", "agents", "seed", "random_problem", "max_timestep", "max_comp_time")


def main() -> None:
    long_options = ["instance=", "output=", "solver=", "verbose", "help", "time-limit=", "log-short", "make-scen"]
    options, _ = getopt.getopt(sys.argv[1:], "i:o:s:vhPT:L", long_options)
    values = dict(options)
    instance_file, output = values.get("-i", ""), values.get("-o", "./result.txt")
    text = open(instance_file).read()
    log(sys.argv[1:], instance=text)
    current = mode()
    misbehave(current)
    params: dict[str, str] = {}
    starts, goals = [], []
    for line in text.splitlines():
        key, sep, value = line.partition("=")
        if sep and key in _KEYS:
            params[key] = value
        elif re.fullmatch(r"(\d+),(\d+),(\d+),(\d+)", line):
            xs, ys, xg, yg = (int(v) for v in line.split(","))
            starts.append((ys, xs))
            goals.append((yg, xg))
    grid = read_grid(_MAPDIR + params["map_file"])  # as pibt2 does with its _MAPDIR_
    max_timestep, max_comp_time = int(params["max_timestep"]), int(params["max_comp_time"])
    if current == "solved":
        paths, comp_time, solved = [bfs_path(grid, s, g) for s, g in zip(starts, goals)], 3, 1
    elif current == "stuck":  # nobody moves until the step limit
        paths, comp_time, solved = [[s] * (max_timestep + 1) for s in starts], 4, 0
    else:  # timeout: a few steps, then the time is up
        paths, comp_time, solved = [[s] * 3 for s in starts], max_comp_time, 0
    lower = sum(len(bfs_path(grid, s, g)) - 1 for s, g in zip(starts, goals))
    makespan = max(len(p) for p in paths) - 1
    print(
        f"solved={solved}, solver={'PIBT':>8}, comp_time(ms)={comp_time:>8}, soc={lower:>6} (LB={lower:>6}), "
        f"makespan={makespan:>4} (LB={2:>6})"
    )
    lines = [
        f"instance={instance_file}", f"agents={len(starts)}", f"map_file={params['map_file']}", "solver=PIBT",
        f"solved={solved}", f"soc={lower}", f"lb_soc={lower}", f"makespan={makespan}", "lb_makespan=2",
        f"comp_time={comp_time}", "preprocessing_comp_time=0", "starts=" + kei_cells(starts), "goals=" + kei_cells(goals),
    ]  # fmt: skip
    result = "\n".join(lines) + "\n" + kei_solution(paths)
    if current == "garbage":
        result = "solved=1\ncomp_time=abc\n"
    with open(output, "w") as out:
        out.write(result)


if __name__ == "__main__":
    main()
