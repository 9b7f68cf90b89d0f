"""A batch-capable fake solver for tests: --scen/--output/--seed repeated, behaving as told."""

import argparse
import json
import os
import sys
import time


def burn(seconds: float) -> None:
    end = time.process_time() + seconds
    while time.process_time() < end:
        pass


def result(scen: str, agents: int, cpu: float, startup: float, reported: float) -> dict:
    """Agents whose start is their goal stay put (solved); otherwise a timeout."""
    rows = [line.split("\t") for line in open(scen).read().splitlines()[1:]][:agents]
    starts = [[int(row[4]), int(row[5])] for row in rows]
    solved = all(row[4:6] == row[6:8] for row in rows)
    return {
        "solver": "fake-batch", "status": "solved" if solved else "timeout", "message": "", "num_agents": agents,
        "cpu_seconds": reported if reported >= 0 else cpu, "first_solution_cpu_seconds": None,
        "soc": 0 if solved else None, "makespan": 0 if solved else None, "agents_at_goal": agents if solved else 0,
        "lower_bound": None, "counters": {}, "paths": [[start] for start in starts] if solved else None,
        "startup_cpu_seconds": startup,
    }  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("mode", choices=("ok", "crash-after-first", "hang-after-first", "overreport", "wild-first", "record"))
    parser.add_argument("--map")
    parser.add_argument("--agents", type=int)
    parser.add_argument("--time-limit", type=float)
    parser.add_argument("--makespan-limit", type=int)
    for flag in ("--scen", "--output", "--seed"):
        parser.add_argument(flag, action="append", default=[])
    args = parser.parse_args()
    if not (len(args.scen) == len(args.output) == len(args.seed)):
        sys.exit(2)
    burn(0.3)  # start-up, e.g. loading a network
    startup = time.process_time()
    for index, (scen, output, seed) in enumerate(zip(args.scen, args.output, args.seed)):
        if index == 1 and args.mode == "crash-after-first":
            sys.stderr.write("fake batch solver: broke on the second instance\n")
            sys.exit(3)
        if index == 1 and args.mode == "hang-after-first":
            time.sleep(3600)
        begin = time.process_time()
        burn(0.1)
        reported = 100.0 if args.mode == "overreport" or (args.mode == "wild-first" and index == 0) else -1
        data = result(scen, args.agents, time.process_time() - begin, startup, reported)
        if args.mode == "record":
            data["message"] = f"seed {seed} scen {os.path.basename(scen)}"
        with open(output + ".tmp", "w") as stream:
            json.dump(data, stream)
        os.replace(output + ".tmp", output)


if __name__ == "__main__":
    main()
