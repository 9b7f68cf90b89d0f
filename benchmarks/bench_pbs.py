"""Benchmark of the pbs binary on MAPF benchmark and released maps; writes results/pbs.md."""

import argparse
import csv
import datetime
import json
import os
import resource
import shlex
import statistics
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from _machine import cpu_model  # noqa: E402  (benchmarks/ is on sys.path when run as a script)

from mapf import read_map, read_scen, validate_paths  # noqa: E402

DEFAULT_BINARY = REPO / "solvers" / "build" / "bin" / "pbs"
DEFAULT_DATA = REPO.parent / "shared" / "data"
DEFAULT_OUTPUT = REPO / "benchmarks" / "results" / "pbs.md"

MAPS = ["empty-32-32", "random-32-32-10", "random-32-32-20", "maze-32-32-2", "maze-32-32-4",
        "room-32-32-4"]
# Figures measured with the reference PBS on a 2-core machine (shared/notes/solvers.md).
REFERENCE_FIGURES = [("maze-32-32-2", "random-1", 50, 0.47), ("maze-32-32-2", "random-1", 100, 13.5),
                     ("random-32-32-20", "random-1", 150, 1.5)]
# Slack on top of the time limit before a run is killed by the OS (CPU seconds).
KILL_SLACK = 10


@dataclass(frozen=True)
class Run:
    """One solver run's outcome; cpu is OS-measured child CPU time in seconds."""

    status: str
    cpu: float
    solver_cpu: float | None
    soc: int | None
    expanded: int | None
    valid: bool | None  # solved runs only: did the Python validator accept the paths


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def cpu_capped(seconds: float):
    """preexec_fn limiting the child's CPU time (a safety net, SIGXCPU then SIGKILL)."""
    def apply() -> None:
        limit = int(seconds) + KILL_SLACK
        resource.setrlimit(resource.RLIMIT_CPU, (limit, limit + 5))
    return apply


def validate(map_path: Path, scen_path: Path, agents: int, paths_xy: list) -> bool:
    entries = read_scen(scen_path)[:agents]
    report = validate_paths(read_map(map_path), [e.start for e in entries],
                            [e.goal for e in entries], [[(y, x) for x, y in p] for p in paths_xy])
    return report.valid and report.agents_at_goal == agents


def run_ours(binary: Path, map_path: Path, scen_path: Path, agents: int, time_limit: float,
             out: Path) -> Run:
    """Run the project's pbs once; solved paths are checked with mapf.validate_paths."""
    out.unlink(missing_ok=True)
    before = children_cpu()
    subprocess.run([str(binary), "--map", str(map_path), "--scen", str(scen_path),
                    "--agents", str(agents), "--time-limit", str(time_limit), "--seed", "0",
                    "--output", str(out)],
                   capture_output=True, check=False, preexec_fn=cpu_capped(time_limit))
    cpu = children_cpu() - before
    if not out.exists():
        return Run("killed", cpu, None, None, None, None)
    data = json.loads(out.read_text())
    valid = validate(map_path, scen_path, agents, data["paths"]) if data["status"] == "solved" else None
    return Run(data["status"], cpu, data["cpu_seconds"], data["soc"],
               data["counters"].get("high_level_expanded"), valid)


def run_reference(binary: Path, map_path: Path, scen_path: Path, agents: int, time_limit: float,
                  work: Path) -> Run:
    """Run J. Li's reference PBS (built outside the project) once; status from its CSV."""
    stats = work / "reference.csv"
    stats.unlink(missing_ok=True)
    before = children_cpu()
    subprocess.run([str(binary), "-m", str(map_path), "-a", str(scen_path), "-k", str(agents),
                    "-t", str(time_limit), "-o", str(stats), "-s", "0"],
                   capture_output=True, check=False, preexec_fn=cpu_capped(time_limit))
    cpu = children_cpu() - before
    if not stats.exists():
        return Run("killed", cpu, None, None, None, None)
    with stats.open() as handle:
        row = list(csv.DictReader(handle))[-1]
    cost = int(float(row["solution cost"]))
    status = "solved" if cost >= 0 else {-1: "timeout", -2: "no_solution"}.get(cost, f"code {cost}")
    return Run(status, cpu, float(row["runtime"]), cost if cost >= 0 else None,
               int(row["#high-level expanded"]), None)


def extract(data_dir: Path, work: Path, name: str, scens: list[str]) -> tuple[Path, dict[str, Path]]:
    """Extract <name>.map and the wanted <name>-<scen>.scen files from the benchmark zip."""
    wanted = {f"{name}.map"} | {f"{name}-{s}.scen" for s in scens}
    with zipfile.ZipFile(data_dir / "mapf-benchmark" / f"{name}.zip") as archive:
        for member in archive.namelist():
            base = member.rsplit("/", 1)[-1]
            if base in wanted:
                (work / base).write_bytes(archive.read(member))
    return work / f"{name}.map", {s: work / f"{name}-{s}.scen" for s in scens}


def released_instances(data_dir: Path, work: Path) -> list[tuple[str, int, Path, Path, int]]:
    """Write each released PBS map and its stored instances as .map/.scen files."""
    found = []
    for spec_path in sorted((data_dir / "qdmapper-released" / "PBS").glob("*.json")):
        spec = json.loads(spec_path.read_text())
        name, height, width = spec["name"], spec["n_row"], spec["n_col"]
        map_path = work / f"released-{name}.map"
        map_path.write_text(f"type octile\nheight {height}\nwidth {width}\nmap\n"
                            + "\n".join(spec["layout"]) + "\n")
        for index, (starts, goals) in enumerate(zip(spec["start"], spec["goal"])):
            scen_path = work / f"released-{name}-{index}.scen"
            rows = [f"0\t{map_path.name}\t{width}\t{height}\t{s % width}\t{s // width}"
                    f"\t{g % width}\t{g // width}\t0" for s, g in zip(starts, goals)]
            scen_path.write_text("version 1\n" + "\n".join(rows) + "\n")
            found.append((name, index, map_path, scen_path, len(starts)))
    return found




def git_commit(binary: Path) -> str:
    """The commit of the git work tree holding `binary`, or 'unknown' outside one."""
    proc = subprocess.run(["git", "-C", str(binary.resolve().parent), "rev-parse", "HEAD"],
                          capture_output=True, text=True, check=False)
    return proc.stdout.strip() if proc.returncode == 0 else "unknown"


def fmt(run: Run | None) -> str:
    """status, OS CPU seconds, SoC and high-level expansions of one run as table cells."""
    if run is None:
        return "| - | - | - | - "
    soc = "-" if run.soc is None else str(run.soc)
    expanded = "-" if run.expanded is None else str(run.expanded)
    return f"| {run.status} | {run.cpu:.3f} | {soc} | {expanded} "


def median_cpu(runs: list[Run]) -> str:
    return f"{statistics.median(r.cpu for r in runs):.3f}" if runs else "-"


def solved_count(runs: list[Run]) -> str:
    return f"{sum(r.status == 'solved' for r in runs)}/{len(runs)}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--binary", type=Path, default=DEFAULT_BINARY)
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT)
    parser.add_argument("--reference", type=Path, default=os.environ.get("QDMAPPER_REFERENCE_PBS"),
                        help="reference PBS binary (github.com/Jiaoyang-Li/PBS, built outside the "
                             "project); default: $QDMAPPER_REFERENCE_PBS")
    parser.add_argument("--reference-version", default=None,
                        help="the reference's commit, for the report (default: asked of git in "
                             "the folders above the binary)")
    parser.add_argument("--skip-figures", action="store_true",
                        help="do not rerun the reference figures of shared/notes/solvers.md")
    parser.add_argument("--time-limit", type=float, default=20.0)
    parser.add_argument("--agents", type=int, nargs="+", default=[10, 25, 50, 75, 100])
    parser.add_argument("--scens", nargs="+", default=["even-1", "random-1"])
    parser.add_argument("--maps", nargs="+", default=MAPS)
    parser.add_argument("--skip-released", action="store_true")
    args = parser.parse_args(argv)
    if not args.binary.is_file():
        sys.exit(f"{args.binary} missing; build: cmake -S solvers -B solvers/build && "
                 "cmake --build solvers/build -j2")
    if args.reference is not None:
        args.reference = Path(args.reference)
        args.reference_version = args.reference_version or git_commit(args.reference)
    if not (args.data / "mapf-benchmark").is_dir():
        sys.exit(f"benchmark data not found under {args.data}")

    def both(map_path: Path, scen_path: Path, agents: int, work: Path) -> tuple[Run, Run | None]:
        ours = run_ours(args.binary, map_path, scen_path, agents, args.time_limit, work / "out.json")
        ref = (run_reference(args.reference, map_path, scen_path, agents, args.time_limit, work)
               if args.reference else None)
        print(f"{scen_path.name} k={agents}: ours {ours}; reference {ref}", flush=True)
        return ours, ref

    detail, per_map, figures, released = [], [], [], []
    skipped: list[str] = []
    all_ours: list[Run] = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name in args.maps:
            map_path, scen_paths = extract(args.data, work, name, args.scens)
            ours_runs, ref_runs = [], []
            for scen in args.scens:
                rows_available = len(read_scen(scen_paths[scen]))
                for agents in args.agents:
                    if agents > rows_available:
                        skipped.append(f"{name}-{scen} has {rows_available} rows (< {agents} agents)")
                        continue
                    ours, ref = both(map_path, scen_paths[scen], agents, work)
                    ours_runs.append(ours)
                    if ref:
                        ref_runs.append(ref)
                    detail.append(f"| {name} | {scen} | {agents} {fmt(ours)}{fmt(ref)}|")
            all_ours += ours_runs
            per_map.append(f"| {name} | {solved_count(ours_runs)} | {median_cpu(ours_runs)} "
                           f"| {solved_count(ref_runs) if ref_runs else '-'} | {median_cpu(ref_runs)} |")
        for name, scen, agents, figure in ([] if args.skip_figures else REFERENCE_FIGURES):
            map_path, scen_paths = extract(args.data, work, name, [scen])
            ours, ref = both(map_path, scen_paths[scen], agents, work)
            all_ours.append(ours)
            figures.append(f"| {name} | {scen} | {agents} | {figure} {fmt(ours)}{fmt(ref)}|")
        if not args.skip_released and (args.data / "qdmapper-released" / "PBS").is_dir():
            for name, index, map_path, scen_path, agents in released_instances(args.data, work):
                ours, ref = both(map_path, scen_path, agents, work)
                all_ours.append(ours)
                released.append((name, index, ours, ref))

    solved = [r for r in all_ours if r.status == "solved"]
    timeouts = [r for r in all_ours if r.status == "timeout" and r.solver_cpu is not None]
    command = "python " + " ".join(shlex.quote(a) for a in [
        str(Path(__file__).relative_to(REPO)), *(argv if argv is not None else sys.argv[1:])])
    now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    lines = [
        "# PBS benchmark",
        "",
        f"- command: `{command}` (from the repository root)",
        f"- machine: {len(os.sched_getaffinity(0))} CPUs (nproc), {cpu_model()}, shared with other users",
        f"- date: {now}",
        f"- settings: time limit {args.time_limit:g} CPU s, seed 0, makespan limit 1000 (default);"
        f" scenarios {', '.join(args.scens)}; agents {', '.join(map(str, args.agents))}",
        "- reference: " + (f"J. Li's PBS (github.com/Jiaoyang-Li/PBS, commit {args.reference_version}, "
                           "SIPP low level, its defaults) run in the same process"
                           if args.reference else "not run"),
        f"- load average at the end (1, 5, 15 min): {', '.join(f'{x:.1f}' for x in os.getloadavg())}",
        "",
        "CPU = OS-measured child CPU seconds (process start and file reading included); a",
        "failed run counts with the CPU it used (about the limit for a timeout). HL = high-",
        "level nodes expanded. Every solved run of ours was checked with `mapf.validate_paths`:",
        f"{sum(bool(r.valid) for r in solved)}/{len(solved)} valid. Largest solver-reported CPU over"
        f" our timeouts: {max((r.solver_cpu for r in timeouts), default=0):.3f} s"
        f" (limit {args.time_limit:g} s; the deadline is checked inside the low level too).",
        "",
        "## Per map (success within the limit, median CPU over all runs)",
        "",
        *([f"Not run: {'; '.join(skipped)}.", ""] if skipped else []),
        "| map | ours solved | ours median CPU s | reference solved | reference median CPU s |",
        "| --- | --- | --- | --- | --- |",
        *per_map,
        "",
        "## Against the reference figures of shared/notes/solvers.md",
        "",
        "| map | scen | agents | figure s | ours | CPU s | SoC | HL | reference | CPU s | SoC | HL |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        *figures,
        "",
    ]
    if released:
        counts: dict[str, dict[str, int]] = {"ours": {}, "reference": {}}
        rows = []
        for name, index, ours, ref in released:
            counts["ours"][ours.status] = counts["ours"].get(ours.status, 0) + 1
            if ref:
                counts["reference"][ref.status] = counts["reference"].get(ref.status, 0) + 1
            rows.append(f"| {name} | {index} {fmt(ours)}{fmt(ref)}|")
        summary = "; ".join(f"{who}: " + ", ".join(f"{k} {v}" for k, v in sorted(c.items()))
                            for who, c in counts.items() if c)
        by_map = []
        for name in sorted({r[0] for r in released}, key=lambda n: [int(p) for p in n.split("_")]):
            mine = [r[2].status for r in released if r[0] == name]
            theirs = [r[3].status for r in released if r[0] == name and r[3]]
            by_map.append(f"| {name} | {', '.join(mine)} | {', '.join(theirs) or '-'} |")
        lines += [
            "## The paper's released PBS maps (50 agents, 5 stored instances each)",
            "",
            f"Totals — {summary}.",
            "",
            "| map | ours (instances 0-4) | reference (instances 0-4) |",
            "| --- | --- | --- |",
            *by_map,
            "",
            "| map | instance | ours | CPU s | SoC | HL | reference | CPU s | SoC | HL |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
            *rows,
            "",
        ]
    lines += [
        "## All benchmark runs",
        "",
        "| map | scen | agents | ours | CPU s | SoC | HL | reference | CPU s | SoC | HL |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        *detail,
        "",
    ]
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text("\n".join(lines))
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
