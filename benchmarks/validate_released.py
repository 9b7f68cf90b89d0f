"""The paper's Table 3 on its released maps: fresh even instances, success rate and runtime per map."""

import argparse
import datetime
import os
import platform
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from services import Coordinator, Settings, ValidationRequest, read_map_file, report_csv, report_text  # noqa: E402
from mapf import format_map  # noqa: E402

RELEASED = REPO.parent / "shared" / "data" / "qdmapper-released"
RESULTS = Path(__file__).parent / "results"
# (sets, algorithms, agents) as in the issue: PIBT on the PIBT and PIBT_LTF sets, PBS and EECBS on PBS_EECBS.
STUDIES = {
    "pibt": (("PIBT", "PIBT_LTF"), ("pibt",), 150),
    "pbs-eecbs": (("PBS_EECBS",), ("pbs", "eecbs"), 50),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("study", choices=sorted(STUDIES))
    parser.add_argument("--instances", type=int, default=200)
    parser.add_argument("--time-limit", type=float, default=20.0)
    args = parser.parse_args()
    sets, algorithms, agents = STUDIES[args.study]
    maps = [read_map_file(path) for name in sets for path in sorted((RELEASED / name).glob("*.json"))]
    request = ValidationRequest(
        maps=[{"name": name, "map": format_map(obstacles)} for name, obstacles in maps],
        algorithms=[{"name": name, "time_limit": args.time_limit} for name in algorithms],
        instances=args.instances,
        agents=agents,
    )
    coordinator = Coordinator(Settings.from_env())
    start = time.perf_counter()
    rows = coordinator.validate_in_process(request)
    seconds = time.perf_counter() - start
    command = f"python benchmarks/validate_released.py {args.study} --instances {args.instances} --time-limit {args.time_limit:g}"
    header = (
        f"# Validation on the paper's released maps: {', '.join(sets)} with {', '.join(algorithms)}, {agents} agents\n\n"
        f"Command: `{command}`; machine: {platform.machine()}, {os.cpu_count()} cores, load average "
        f"{os.getloadavg()[0]:.1f} at the end; date: {datetime.date.today()}; {seconds:.0f} s.\n"
        f"K = {args.instances} fresh even instances per map, T = {args.time_limit:g} s CPU; 'solved' is the fraction "
        "of instances solved completely, 'agent SR' the mean fraction of agents at their goals, runtime the mean "
        "CPU seconds with unsolved runs counted as T.\n\n"
    )
    (RESULTS / f"validation-{args.study}.md").write_text(header + "```\n" + report_text(rows) + "\n```\n")
    (RESULTS / f"validation-{args.study}.csv").write_text(report_csv(rows))
    print(header + report_text(rows))


if __name__ == "__main__":
    main()
