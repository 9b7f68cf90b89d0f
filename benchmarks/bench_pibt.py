"""Benchmark of the pibt binary on MAPF benchmark maps; writes benchmarks/results/pibt.md."""

import argparse
import datetime
import json
import os
import resource
import shlex
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from workers import cpu_model  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DEFAULT_BINARY = REPO / "solvers" / "build" / "bin" / "pibt"
DEFAULT_DATA = REPO.parent / "shared" / "data" / "mapf-benchmark"
DEFAULT_OUTPUT = REPO / "benchmarks" / "results" / "pibt.md"

# (map, scenario, agent counts): open maps, random obstacles, dense mazes, a large maze.
CASES: list[tuple[str, str, list[int]]] = [
    ("empty-32-32", "random-1", [200, 400]),
    ("random-32-32-10", "random-1", [100, 150, 300]),
    ("random-32-32-20", "random-1", [50, 100]),
    ("maze-32-32-2", "random-1", [50, 100, 300]),
    ("maze-32-32-4", "random-1", [100, 395]),
    ("room-64-64-8", "random-1", [200, 500]),
    ("maze-128-128-10", "random-1", [500, 1000]),
]


@dataclass(frozen=True)
class Run:
    """One solver run's outcome."""

    status: str
    soc: int | None
    agents_at_goal: int
    steps: int
    cpu_seconds: float
    os_cpu_seconds: float


def extract(data_dir: Path, work: Path, name: str, scen: str) -> tuple[Path, Path]:
    """Extract <name>.map and <name>-<scen>.scen from the benchmark zip into `work`."""
    wanted = {f"{name}.map", f"{name}-{scen}.scen"}
    with zipfile.ZipFile(data_dir / f"{name}.zip") as archive:
        for member in archive.namelist():
            base = member.rsplit("/", 1)[-1]
            if base in wanted:
                (work / base).write_bytes(archive.read(member))
    return work / f"{name}.map", work / f"{name}-{scen}.scen"


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_once(binary: Path, map_path: Path, scen_path: Path, agents: int, seed: int,
             time_limit: float, out: Path) -> Run:
    """Run pibt once and return its result, with the OS-measured CPU time of the child."""
    before = children_cpu()
    subprocess.run(
        [str(binary), "--map", str(map_path), "--scen", str(scen_path), "--agents", str(agents),
         "--time-limit", str(time_limit), "--makespan-limit", "1000", "--seed", str(seed),
         "--output", str(out)],
        check=True, capture_output=True,
    )
    os_cpu = children_cpu() - before
    data = json.loads(out.read_text())
    return Run(data["status"], data["soc"], data["agents_at_goal"], data["counters"]["steps"],
               data["cpu_seconds"], os_cpu)


def run_pibt2(binary: Path, map_dir: Path, map_path: Path, scen_path: Path, agents: int,
              seed: int, time_limit: float, work: Path) -> Run:
    """Run Kei18's reference pibt2 (`mapf -s PIBT`, built outside the project) once.

    pibt2 reads maps from the directory compiled into it, so the map is copied there.
    """
    (map_dir / map_path.name).write_bytes(map_path.read_bytes())
    rows = [line.split("\t") for line in scen_path.read_text().splitlines()[1:] if line.strip()]
    instance = work / "pibt2.txt"
    instance.write_text("\n".join([
        f"map_file={map_path.name}", f"agents={agents}", f"seed={seed}", "random_problem=0",
        "max_timestep=1000", f"max_comp_time={int(time_limit * 1000)}",
        *(f"{r[4]},{r[5]},{r[6]},{r[7]}" for r in rows[:agents]),
    ]) + "\n")
    result = work / "pibt2-result.txt"
    before = children_cpu()
    subprocess.run([str(binary), "-i", str(instance), "-s", "PIBT", "-o", str(result)],
                   check=True, capture_output=True)
    os_cpu = children_cpu() - before
    values = dict(line.split("=", 1) for line in result.read_text().splitlines() if "=" in line)
    solved = values.get("solved") == "1"
    return Run("solved" if solved else "makespan_limit",
               int(values["soc"]) if solved else None, -1, int(values.get("makespan", -1)),
               float(values.get("comp_time", "nan")) / 1000, os_cpu)


def summarise_reference(name: str, agents: int, ours: list[Run], reference: list[Run]) -> str:
    """One row comparing success and OS-measured CPU time with the reference pibt2."""
    ours_cpu = sum(r.os_cpu_seconds for r in ours) / len(ours)
    ref_cpu = sum(r.os_cpu_seconds for r in reference) / len(reference)
    ours_solved = sum(r.status == "solved" for r in ours)
    ref_solved = sum(r.status == "solved" for r in reference)
    ref_socs = [r.soc for r in reference if r.soc is not None]
    ref_soc = f"{sum(ref_socs) / len(ref_socs):.0f}" if ref_socs else "-"
    return (f"| {name} | {agents} | {ours_solved}/{len(ours)} | {ref_solved}/{len(reference)} "
            f"| {ref_soc} | {ours_cpu * 1000:.1f} | {ref_cpu * 1000:.1f} "
            f"| {ours_cpu / ref_cpu:.2f} |")




def summarise(name: str, agents: int, runs: list[Run]) -> str:
    """One markdown table row over the seeds of a case."""
    solved = [r for r in runs if r.status == "solved"]
    socs = [r.soc for r in solved]
    soc_text = f"{sum(socs) / len(socs):.0f}" if socs else "-"
    at_goal = sum(r.agents_at_goal for r in runs) / len(runs) / agents
    cpu = sum(r.cpu_seconds for r in runs) / len(runs)
    os_cpu = sum(r.os_cpu_seconds for r in runs) / len(runs)
    statuses = ", ".join(sorted({r.status for r in runs}))
    return (f"| {name} | {agents} | {len(solved)}/{len(runs)} | {statuses} | {soc_text} "
            f"| {at_goal:.3f} | {cpu * 1000:.1f} | {os_cpu * 1000:.1f} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--binary", type=Path, default=DEFAULT_BINARY)
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--time-limit", type=float, default=30.0)
    parser.add_argument("--pibt2", type=Path, default=None,
                        help="reference pibt2 `mapf` binary (built outside the project)")
    parser.add_argument("--pibt2-map-dir", type=Path, default=None,
                        help="the map directory compiled into that binary")
    args = parser.parse_args(argv)
    if not args.binary.is_file():
        sys.exit(f"{args.binary} missing; build: cmake -S solvers -B solvers/build && "
                 "cmake --build solvers/build -j2")
    if not args.data.is_dir():
        sys.exit(f"benchmark data not found at {args.data}")

    rows = []
    reference_rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name, scen, counts in CASES:
            map_path, scen_path = extract(args.data, work, name, scen)
            for agents in counts:
                runs = [run_once(args.binary, map_path, scen_path, agents, seed,
                                 args.time_limit, work / "out.json")
                        for seed in range(args.seeds)]
                rows.append(summarise(f"{name} ({scen})", agents, runs))
                print(rows[-1], flush=True)
                if args.pibt2 is not None:
                    reference = [run_pibt2(args.pibt2, args.pibt2_map_dir, map_path, scen_path,
                                           agents, seed, args.time_limit, work)
                                 for seed in range(args.seeds)]
                    reference_rows.append(
                        summarise_reference(f"{name} ({scen})", agents, runs, reference))
                    print(reference_rows[-1], flush=True)

    command = "python " + " ".join(shlex.quote(a) for a in [
        str(Path(__file__).relative_to(REPO)), *(argv if argv is not None else sys.argv[1:])])
    now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    text = "\n".join([
        "# PIBT benchmark",
        "",
        f"- command: `{command}` (from the repository root)",
        f"- machine: {len(os.sched_getaffinity(0))} CPUs (nproc), {cpu_model()}, shared with other users",
        f"- date: {now}",
        f"- settings: makespan limit 1000, time limit {args.time_limit:g} s, seeds 0..{args.seeds - 1}",
        "",
        "solved = runs that got all agents to their goals at once; SoC is the mean over solved",
        "runs; at goal = mean fraction of agents on their goals at the last step; CPU is the",
        "solver's own figure and the OS-measured child CPU time (includes process start and",
        "file reading), both in milliseconds, means over seeds.",
        "",
        "| instance | agents | solved | statuses | SoC | at goal | CPU ms (solver) | CPU ms (OS) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
        *rows,
        "",
    ])
    if reference_rows:
        text += "\n".join([
            "",
            "## Against the reference pibt2 (Kei18/pibt2 `mapf -s PIBT`, same instances)",
            "",
            "Both run in this process, one after the other; CPU is the OS-measured child CPU",
            "time in ms (mean over seeds; the seeds drive different random streams, so",
            "individual outcomes differ where success depends on the seed). Ratio = ours / ref.",
            "",
            "| instance | agents | solved (ours) | solved (ref) | SoC (ref) | CPU ms (ours) "
            "| CPU ms (ref) | ratio |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |",
            *reference_rows,
            "",
        ])
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(text)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
