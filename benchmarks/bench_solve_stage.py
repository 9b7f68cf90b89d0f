"""The worker's solve stage against the solvers' own CPU time: PIBT on hard 32x32 maps, as in quick.yaml.

Each map of the paper's released PIBT maps gets ``--instances`` even instances of
``--agents`` agents; ``run_map_job`` runs PIBT (makespan limit 1000) on them. Per map it
records the solver CPU from the OS (children's rusage), the stage's wall time and the
stage's CPU (this process plus the solver), for each variant:

- ``moves``: the built-in solver asked for the compact path form (``--path-format moves``);
- ``xy``: the readable JSON path form (what users' solvers write);
- ``before``: an older checkout (``--before DIR`` holding its ``mapf`` and ``workers``
  packages, e.g. ``git archive COMMIT mapf workers | tar -x -C DIR``), run in a child
  process on the same instances, interleaved with the others.

The figures are ratios within each variant (stage / solver CPU), so machine load shifts
them less than absolute times; the load is written beside them.
"""

import argparse
import datetime
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))
from workers import cpu_model  # noqa: E402

RESULTS = REPO / "benchmarks" / "results" / "solve_stage.md"


def make_jobs(data: Path, agents: int, instances: int) -> list[dict]:
    """Map text and scen texts of every released PIBT map, with fresh even instances."""
    from mapf import format_map, format_scen
    from workers.instances import generate_even_instances, instance_to_scen_entries

    jobs = []
    for path in sorted((data / "qdmapper-released" / "PIBT").glob("*.json")):
        record = json.loads(path.read_text())
        obstacles = np.array([[c == "@" for c in row] for row in record["layout"]], dtype=bool)
        scens = [
            format_scen(instance_to_scen_entries(instance, "map.map", obstacles))
            for instance in generate_even_instances(obstacles, agents, instances, 0)
        ]
        jobs.append({"name": path.stem, "map": format_map(obstacles), "scens": scens})
    return jobs


def measure(jobs: list[dict], solver: str, agents: int, makespan_limit: int, path_format: str) -> list[dict]:
    """Run the solve stage on every job with this process's packages; per-map figures."""
    from workers import MapJob, SolverCommand, run_map_job

    extra = {} if path_format == "before" else {"path_format": path_format}
    command = SolverCommand("pibt", (solver,), 20.0, makespan_limit, **extra)
    rows = []
    for job in jobs:
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        own, wall = time.process_time(), time.perf_counter()
        runs = run_map_job(MapJob(job["map"], tuple(job["scens"]), agents, 0, (command,)))
        wall, own = time.perf_counter() - wall, time.process_time() - own
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        solver_cpu = (after.ru_utime + after.ru_stime) - (children.ru_utime + children.ru_stime)
        rows.append({
            "map": job["name"], "wall": wall, "worker_cpu": own, "solver_cpu": solver_cpu,
            "statuses": sorted({run.status for run in runs}), "at_goal": [run.agents_at_goal for run in runs],
        })  # fmt: skip
    return rows


def measure_before(before: Path, jobs_file: Path, args: argparse.Namespace) -> list[dict]:
    """The same measurement in a child process that imports the older checkout first."""
    environment = {**os.environ, "PYTHONPATH": str(before)}
    argv = [sys.executable, __file__, "--measure-only", str(jobs_file), "--solver", args.solver,
            "--agents", str(args.agents), "--makespan-limit", str(args.makespan_limit)]  # fmt: skip
    output = subprocess.run(argv, env=environment, capture_output=True, text=True, check=True, cwd=before).stdout
    return json.loads(output.splitlines()[-1])


def summary(rows: list[dict]) -> dict:
    solver = sum(r["solver_cpu"] for r in rows)
    return {
        "maps": len(rows),
        "solver_cpu": solver / len(rows),
        "wall": sum(r["wall"] for r in rows) / len(rows),
        "stage_cpu": (solver + sum(r["worker_cpu"] for r in rows)) / len(rows),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=REPO.parent / "shared" / "data")
    parser.add_argument("--solver", default=str(REPO / "solvers" / "build" / "bin" / "pibt"))
    parser.add_argument("--agents", type=int, default=150)
    parser.add_argument("--instances", type=int, default=3)
    parser.add_argument("--makespan-limit", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--before", type=Path, help="folder with an older checkout's mapf and workers packages")
    parser.add_argument("--before-name", default="an older checkout", help="what --before is (e.g. its commit)")
    parser.add_argument("--measure-only", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure_only:
        jobs = json.loads(args.measure_only.read_text())
        print(json.dumps(measure(jobs, args.solver, args.agents, args.makespan_limit, "before")))
        return
    if not (args.data / "qdmapper-released" / "PIBT").is_dir():
        sys.exit(f"no released PIBT maps under {args.data}")
    jobs = make_jobs(args.data, args.agents, args.instances)
    variants = ["moves", "xy"] + (["before"] if args.before else [])
    results: dict[str, list[dict]] = {variant: [] for variant in variants}
    with tempfile.TemporaryDirectory() as scratch:
        jobs_file = Path(scratch) / "jobs.json"
        jobs_file.write_text(json.dumps(jobs))
        measure(jobs[:1], args.solver, args.agents, args.makespan_limit, "moves")  # warm-up
        for _ in range(args.repeats):
            for variant in variants:
                if variant == "before":
                    results[variant] += measure_before(args.before.resolve(), jobs_file, args)
                else:
                    results[variant] += measure(jobs, args.solver, args.agents, args.makespan_limit, variant)
    for variant in variants[1:]:
        same = [r["at_goal"] for r in results[variant]] == [r["at_goal"] for r in results["moves"]]
        if not same:
            sys.exit(f"variant {variant} validated different outcomes than moves")
    load = os.getloadavg()
    names = {"moves": "now, `--path-format moves`", "xy": "now, JSON `[x, y]` paths", "before": f"before ({args.before_name})"}
    shown = ["DIR" if args.before and word == str(args.before) else word for word in sys.argv[1:]]
    command = "python benchmarks/bench_solve_stage.py " + " ".join(shown)
    lines = [
        "# Solve stage against the solvers' own CPU time",
        "",
        f"Command: `{command}`; machine: {cpu_model()}, {os.cpu_count()} cores; load average "
        f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} (1/5/15 min) at the end; date: {datetime.date.today()}.",
        "",
        f"PIBT, {args.agents} agents, {args.instances} even instances per map, makespan limit {args.makespan_limit}, "
        f"on the {len(jobs)} released PIBT maps (32x32), {args.repeats} repeats; every run ends at the makespan "
        "limit, so each result carries the full plan. Per map: solver CPU from the OS (the solver processes' "
        "rusage), the stage's wall time (`run_map_job`) and its CPU (worker process + solver).",
        "",
        "| variant | solver CPU s/map | stage wall s/map | stage CPU s/map | wall / solver CPU | stage CPU / solver CPU |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for variant in variants:
        row = summary(results[variant])
        lines.append(
            f"| {names[variant]} | {row['solver_cpu']:.3f} | {row['wall']:.3f} | {row['stage_cpu']:.3f} | "
            f"{row['wall'] / row['solver_cpu']:.2f} | {row['stage_cpu'] / row['solver_cpu']:.2f} |"
        )
    lines += [
        "",
        "Every variant validated the same agents-at-goal counts on every run. Wall time on a loaded "
        "machine stretches the solver's own wall time too, so the CPU ratio is the cleaner overhead figure.",
    ]
    RESULTS.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
