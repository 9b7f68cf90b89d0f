"""A misbehaving solver for tests: follows the contract's command line, then fails as told."""

import argparse
import json
import os
import signal
import sys
import time


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("mode")
    for flag in ("--map", "--scen", "--output"):
        parser.add_argument(flag)
    for flag in ("--agents", "--makespan-limit", "--seed"):
        parser.add_argument(flag, type=int)
    parser.add_argument("--time-limit", type=float)
    args = parser.parse_args()
    if args.mode == "crash":
        sys.stderr.write("fake solver: something broke\n")
        sys.exit(3)
    if args.mode == "segfault":
        os.kill(os.getpid(), signal.SIGSEGV)
    if args.mode == "hang":
        time.sleep(3600)
    while args.mode == "spin":
        pass
    if args.mode == "chatty":
        for _ in range(20000):
            sys.stderr.write("noise " * 20 + "\n")
    if args.mode == "garbage":
        with open(args.output, "w") as stream:
            stream.write("this is not json {")
        return
    if args.mode == "busy":
        end = time.process_time() + 0.4
        while time.process_time() < end:
            pass
    # Everyone jumps straight to the goal: invalid unless start == goal.
    lines = [line.split("\t") for line in open(args.scen).read().splitlines()[1:]][: args.agents]
    paths = [[[int(f[4]), int(f[5])], [int(f[6]), int(f[7])]] for f in lines]
    status = "timeout" if args.mode in ("busy", "chatty") else "solved"
    result = {
        "solver": "fake", "status": status, "message": "", "num_agents": args.agents, "cpu_seconds": 0.0,
        "first_solution_cpu_seconds": None, "soc": args.agents, "makespan": 1, "agents_at_goal": args.agents,
        "lower_bound": None, "counters": {}, "paths": paths if status == "solved" else None,
    }  # fmt: skip
    with open(args.output, "w") as stream:
        json.dump(result, stream)


if __name__ == "__main__":
    main()
