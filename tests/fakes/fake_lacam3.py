"""A fake of K. Okumura's lacam3 program, for tests/test_adapters.py.

Command line as lacam3's (-m -i -N -s -t -o -v; -t read as whole seconds; unknown flags
ignored), its scen reading (tab-separated rows naming a .map), its stdout status words
and its result file (key=value lines, starts/goals, `solution=` with `t:(x,y),` lines).
"""

import argparse
import re
import sys

from reference_fake_common import bfs_path, kei_cells, kei_solution, log, misbehave, mode, read_grid

_ROW = re.compile(r"\d+\t.+\.map\t\d+\t\d+\t(\d+)\t(\d+)\t(\d+)\t(\d+)\t.+")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("-m", "--map", required=True)
    parser.add_argument("-i", "--scen", default="")
    parser.add_argument("-N", "--num", required=True)
    parser.add_argument("-s", "--seed", default="0")
    parser.add_argument("-v", "--verbose", default="0")
    parser.add_argument("-t", "--time_limit_sec", default="3")
    parser.add_argument("-o", "--output", default="./build/result.txt")
    args, _ = parser.parse_known_args(sys.argv[1:])
    log(sys.argv[1:], map=open(args.map).read(), scen=open(args.scen).read())
    current = mode()
    misbehave(current)
    limit_ms = int(args.time_limit_sec) * 1000  # stoi
    count = int(args.num)
    grid = read_grid(args.map)
    starts, goals = [], []
    for line in open(args.scen).read().splitlines():
        match = _ROW.fullmatch(line)
        if match and len(starts) < count:
            xs, ys, xg, yg = (int(v) for v in match.groups())
            starts.append((ys, xs))
            goals.append((yg, xg))
    if len(starts) != count:
        print("invalid N, check instance")
        sys.exit(1)
    verbose = int(args.verbose)
    paths = [bfs_path(grid, s, g) for s, g in zip(starts, goals)] if current in ("solved", "late") else []
    lower = sum(len(bfs_path(grid, s, g)) - 1 for s, g in zip(starts, goals))
    comp_time = {"timeout": limit_ms, "late": limit_ms}.get(current, 12)
    initial = {"late": limit_ms - 200}.get(current, 5 if paths else -1)
    if verbose >= 2:
        print("elapsed:     0ms  pre-processing")
        print("elapsed:     0ms  start search")
        word = {"timeout": "timeout", "no_solution": "no solution"}.get(current, "solved optimally, cost:4")
        if current != "quiet":
            print(f"elapsed:{comp_time:>6}ms  {word}")
    soc = sum(len(p) - 1 for p in paths)
    makespan = max((len(p) - 1 for p in paths), default=0)
    lines = [
        f"agents={count}", f"map_file={args.map.rsplit('/', 1)[-1]}", "solver=planner", f"solved={int(bool(paths))}",
        f"soc={soc}", f"soc_lb={lower}", f"makespan={makespan}", "makespan_lb=2", f"sum_of_loss={soc}",
        f"sum_of_loss_lb={lower}", f"comp_time={comp_time}", f"seed={args.seed}", "checkpoints=-1,",
        f"comp_time_initial_solution={initial}", f"cost_initial_solution={soc if paths else -1}",
        "search_iteration=42", "num_high_level_node=17", "num_low_level_node=99",
        "starts=" + kei_cells(starts), "goals=" + kei_cells(goals),
    ]  # fmt: skip
    text = "\n".join(lines) + "\n" + kei_solution(paths)
    if current == "garbage":
        text = "solved=1\nsolution=\n0:(0,0),(1,\n"
    with open(args.output, "w") as out:
        out.write(text)


if __name__ == "__main__":
    main()
