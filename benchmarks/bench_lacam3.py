"""Benchmark of the lacam3 binary: first-solution time and SoC; writes benchmarks/results/lacam3.md.

Three parts:
1. the MAPF benchmark's maximum agent counts on the dense 32x32 maps (random-1 scenario),
   several seeds, optionally beside the reference lacam3 binary run in the same process;
2. option settings on the same cases (Monte-Carlo PIBT, SUO, bounded improvement,
   refiners), to choose the defaults for QD search;
3. 100 agents on every map the paper released (stored starts/goals where a map has at
   least 100, else seeded "even-ish" instances made here).
"""

import argparse
import datetime
import json
import os
import platform
import resource
import shlex
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mapf import (  # noqa: E402
    ScenarioEntry,
    bfs_distances,
    free_components,
    read_map,
    read_scen,
    validate_paths,
    write_map,
    write_scen,
)

DEFAULT_BINARY = REPO / "solvers" / "build" / "bin" / "lacam3"
DEFAULT_DATA = REPO.parent / "shared" / "data"
DEFAULT_OUTPUT = REPO / "benchmarks" / "results" / "lacam3.md"
NO_MAKESPAN_LIMIT = 1_000_000
HARDNESS_CAP = 20.0  # T of the paper: time to first solution is capped here

MAX_AGENT_CASES = [("maze-32-32-4", 395, 145.0), ("random-32-32-20", 409, 29.0),
                   ("maze-32-32-2", 333, 34.0)]
# Our settings, and the reference flags doing the same thing.
OPTION_SETS: list[tuple[str, list[str]]] = [
    ("default (first solution)", []),
    ("default, contract makespan limit 1000", ["--makespan-limit", "1000"]),
    ("--pibt-runs 10", ["--pibt-runs", "10"]),
    ("--scatter", ["--scatter"]),
    ("--improve-time 2", ["--improve-time", "2"]),
    ("--improve-time 2 --refiners 2", ["--improve-time", "2", "--refiners", "2"]),
]
REFERENCE_FLAGS = ["--no-multi-thread", "--no-star", "--pibt-num", "1", "--no-scatter"]


@dataclass(frozen=True)
class Run:
    """One run's outcome; CPU figures in seconds."""

    status: str
    first: float | None
    final: float
    os_cpu: float
    soc: int | None
    makespan: int | None
    valid: bool
    loss: tuple[int, int] | None = None  # sum of loss of the first and the returned solution


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_with_wall_guard(args: list[str], time_limit: float) -> bool:
    """Run a solver; False if it outlives a generous wall-clock guard (the time limit is
    CPU time, and on a loaded shared machine wall time can be many times longer)."""
    try:
        subprocess.run(args, capture_output=True, text=True, check=False, timeout=time_limit * 20 + 120)
    except subprocess.TimeoutExpired:
        return False
    return True


def extract(data_dir: Path, work: Path, name: str, scen: str) -> tuple[Path, Path]:
    """Extract <name>.map and <name>-<scen>.scen from the benchmark zip into `work`."""
    wanted = {f"{name}.map", f"{name}-{scen}.scen"}
    with zipfile.ZipFile(data_dir / "mapf-benchmark" / f"{name}.zip") as archive:
        for member in archive.namelist():
            if member.rsplit("/", 1)[-1] in wanted:
                (work / member.rsplit("/", 1)[-1]).write_bytes(archive.read(member))
    return work / f"{name}.map", work / f"{name}-{scen}.scen"


def validate(map_path: Path, scen_path: Path, agents: int, paths_xy: list | None) -> bool:
    if paths_xy is None:
        return False
    entries = read_scen(scen_path)[:agents]
    paths = [[(y, x) for x, y in path] for path in paths_xy]
    report = validate_paths(read_map(map_path), [e.start for e in entries], [e.goal for e in entries], paths)
    return report.valid and report.agents_at_goal == agents


def run_ours(binary: Path, map_path: Path, scen_path: Path, agents: int, seed: int,
             time_limit: float, extra: list[str], work: Path) -> Run:
    out = work / "out.json"
    out.unlink(missing_ok=True)
    args = [str(binary), "--map", str(map_path), "--scen", str(scen_path), "--agents", str(agents),
            "--time-limit", str(time_limit), "--seed", str(seed), "--output", str(out)]
    if "--makespan-limit" not in extra:
        args += ["--makespan-limit", str(NO_MAKESPAN_LIMIT)]
    before = children_cpu()
    if not run_with_wall_guard(args + extra, time_limit) or not out.exists():
        return Run("no output", None, time_limit, children_cpu() - before, None, None, False)
    os_cpu = children_cpu() - before
    data = json.loads(out.read_text())
    solved = data["status"] == "solved"
    counters = data["counters"]
    return Run(data["status"], data["first_solution_cpu_seconds"], data["cpu_seconds"], os_cpu,
               data["soc"], data["makespan"],
               solved and validate(map_path, scen_path, agents, data["paths"]),
               (counters["initial_loss"], counters["final_loss"]) if solved else None)


def run_reference(binary: Path, map_path: Path, scen_path: Path, agents: int, seed: int,
                  time_limit: float, work: Path) -> Run:
    """The reference lacam3 (wall-clock ms in its log; OS CPU measured here)."""
    out = work / "ref.txt"
    out.unlink(missing_ok=True)
    args = [str(binary), "-m", str(map_path), "-i", str(scen_path), "-N", str(agents),
            "-t", str(int(time_limit)), "-s", str(seed), "-v", "0", "-l", "-o", str(out), *REFERENCE_FLAGS]
    before = children_cpu()
    if not run_with_wall_guard(args, time_limit) or not out.exists():
        return Run("no output", None, time_limit, children_cpu() - before, None, None, False)
    os_cpu = children_cpu() - before
    fields = dict(line.split("=", 1) for line in out.read_text().splitlines() if "=" in line)
    solved = fields.get("solved") == "1"
    first = float(fields["comp_time_initial_solution"]) / 1000 if solved else None
    return Run("solved" if solved else "unsolved", first, float(fields["comp_time"]) / 1000, os_cpu,
               int(fields["soc"]) if solved else None, int(fields["makespan"]) if solved else None, solved)


def released_instances(path: Path, agents: int, rng: np.random.Generator) -> tuple[np.ndarray, list]:
    """A released map and five instances of `agents` agents as (starts, goals) in (row, col)."""
    record = json.loads(path.read_text())
    obstacles = np.array([[c == "@" for c in row] for row in record["layout"]], dtype=bool)
    width = record["n_col"]
    instances = []
    for starts, goals in zip(record["start"], record["goal"]):
        if len(starts) >= agents:
            instances.append(([divmod(s, width) for s in starts[:agents]],
                              [divmod(g, width) for g in goals[:agents]]))
        else:
            instances.append(even_ish_instance(obstacles, agents, rng))
    return obstacles, instances


def even_ish_instance(obstacles: np.ndarray, agents: int, rng: np.random.Generator) -> tuple[list, list]:
    """Distinct starts and goals in the largest free component, the start-goal distances
    cycling over buckets of width 4 (as MovingAI "even" scenarios do)."""
    labels, count = free_components(obstacles)
    largest = 1 + int(np.argmax([(labels == k).sum() for k in range(1, count + 1)]))
    cells = [tuple(c) for c in np.argwhere(labels == largest)]
    used_starts: set = set()
    used_goals: set = set()
    starts, goals = [], []
    bucket = 0
    while len(starts) < agents:
        start = cells[rng.integers(len(cells))]
        if start in used_starts:
            continue
        dist = bfs_distances(obstacles, start)
        free = [c for c in cells if c not in used_goals and c != start]
        in_bucket = [c for c in free if dist[c] // 4 == bucket]
        pool = in_bucket or free
        goal = pool[rng.integers(len(pool))]
        starts.append(start)
        goals.append(goal)
        used_starts.add(start)
        used_goals.add(goal)
        bucket = 0 if not in_bucket else bucket + 1
    return starts, goals


def write_instance(work: Path, obstacles: np.ndarray, starts: list, goals: list) -> tuple[Path, Path]:
    height, width = obstacles.shape
    map_path = work / "released.map"
    scen_path = work / "released.scen"
    write_map(map_path, obstacles)
    write_scen(scen_path, [ScenarioEntry(0, "released.map", width, height, s, g, 0.0)
                           for s, g in zip(starts, goals)])
    return map_path, scen_path


def median(values: list[float]) -> float:
    return float(np.median(values)) if values else float("nan")


def whole(value: float) -> str:
    return "-" if np.isnan(value) else f"{value:.0f}"


def ms(value: float | None) -> str:
    return "-" if value is None else f"{value * 1000:.0f}"


def machine() -> str:
    cpu = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{platform.node()}, {cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def part_max_agents(args: argparse.Namespace, work: Path) -> list[str]:
    lines = ["## 1. Benchmark maximum agent counts (random-1 scenario)", "",
             f"Seeds 0..{args.seeds - 1}, time limit {args.time_limit:g} s, single thread, stop at the "
             "first solution, no makespan limit. Times in ms; 'first' is the solver's own CPU time "
             "to the first solution, 'OS' the child CPU time measured here (includes loading). "
             "Reference: Kei18/lacam3 built outside the project, flags "
             f"`{' '.join(REFERENCE_FLAGS)}` (its 'first' is wall-clock).", "",
             "| map | agents | bar (ms) | ours first median | ours OS median | ours SoC median | valid | "
             "ref first median | ref OS median | ref SoC median |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name, agents, bar in MAX_AGENT_CASES:
        map_path, scen_path = extract(args.data, work, name, "random-1")
        ours = [run_ours(args.binary, map_path, scen_path, agents, s, args.time_limit, [], work)
                for s in range(args.seeds)]
        refs = [run_reference(args.reference, map_path, scen_path, agents, s, args.time_limit, work)
                for s in range(args.seeds)] if args.reference else []
        solved = [r for r in ours if r.status == "solved"]
        row = [name, str(agents), f"{bar:.0f}",
               ms(median([r.first for r in solved])), ms(median([r.os_cpu for r in ours])),
               whole(median([r.soc for r in solved])),
               f"{sum(r.valid for r in ours)}/{len(ours)}"]
        if refs:
            ok = [r for r in refs if r.first is not None]
            row += [ms(median([r.first for r in ok])), ms(median([r.os_cpu for r in refs])),
                    whole(median([r.soc for r in ok]))]
        else:
            row += ["-", "-", "-"]
        lines.append("| " + " | ".join(row) + " |")
        print(lines[-1], flush=True)
    return lines + [""]


def part_options(args: argparse.Namespace, work: Path) -> list[str]:
    lines = [f"## 2. Options (seed 0; same cases; time limit {HARDNESS_CAP:g} s)", "",
             "'first'/'final': the solver's CPU ms to the first and to the returned solution; "
             "loss = sum of loss (LaCAM*'s objective) of the first -> returned solution; SoC and "
             "makespan of the returned one.", "",
             "| map | options | status | first (ms) | final (ms) | loss | SoC | makespan | valid |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name, agents, _ in MAX_AGENT_CASES:
        map_path, scen_path = extract(args.data, work, name, "random-1")
        for label, extra in OPTION_SETS:
            r = run_ours(args.binary, map_path, scen_path, agents, 0, HARDNESS_CAP, extra, work)
            loss = f"{r.loss[0]} -> {r.loss[1]}" if r.loss else "-"
            lines.append(f"| {name} ({agents}) | {label} | {r.status} | {ms(r.first)} | {ms(r.final)} | "
                         f"{loss} | {r.soc if r.soc is not None else '-'} | {r.makespan if r.makespan is not None else '-'} | "
                         f"{'yes' if r.valid else 'no'} |")
            print(lines[-1], flush=True)
    return lines + [""]


def part_released(args: argparse.Namespace, work: Path) -> list[str]:
    lines = ["## 3. The paper's released maps, 100 agents", "",
             f"Five instances per map (stored starts/goals truncated to 100 where the map has 150; "
             f"seeded even-ish instances, generator seed {args.instance_seed}, where it has 50), "
             f"solver seed 0, time limit {HARDNESS_CAP:g} s, default options. Hardness objective: "
             f"first-solution CPU time capped at T = {HARDNESS_CAP:g} s (unsolved counts as T).", "",
             "| set | map | instances | solved | first median (ms) | first max (ms) | capped mean (s) | SoC median |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    rng = np.random.default_rng(args.instance_seed)
    for path in sorted((args.data / "qdmapper-released").glob("*/*.json")):
        obstacles, instances = released_instances(path, 100, rng)
        runs = []
        for starts, goals in instances:
            map_path, scen_path = write_instance(work, obstacles, starts, goals)
            runs.append(run_ours(args.binary, map_path, scen_path, 100, 0, HARDNESS_CAP, [], work))
        solved = [r for r in runs if r.status == "solved" and r.valid]
        capped = [min(r.first, HARDNESS_CAP) if r.first is not None else HARDNESS_CAP for r in runs]
        firsts = [r.first for r in solved]
        lines.append(f"| {path.parent.name} | {path.stem} | {len(runs)} | {len(solved)} | "
                     f"{ms(median(firsts)) if firsts else '-'} | {ms(max(firsts)) if firsts else '-'} | "
                     f"{np.mean(capped):.3f} | {whole(median([r.soc for r in solved]))} |")
        print(lines[-1], flush=True)
    return lines + [""]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--binary", type=Path, default=DEFAULT_BINARY)
    parser.add_argument("--reference", type=Path, default=None,
                        help="reference lacam3 binary (Kei18/lacam3 'main') built outside the project")
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--time-limit", type=float, default=30.0)
    parser.add_argument("--instance-seed", type=int, default=2024)
    parser.add_argument("--parts", default="123", help="which parts to run, e.g. 13")
    args = parser.parse_args()
    if not args.binary.is_file():
        sys.exit(f"{args.binary} missing: cmake -S solvers -B solvers/build && cmake --build solvers/build -j2")

    command = "python " + " ".join(shlex.quote(a) for a in [str(Path(__file__).relative_to(REPO)), *sys.argv[1:]])
    lines = ["# lacam3 benchmark", "",
             f"- command: `{command}`",
             f"- machine: {machine()} (shared; other jobs were running)",
             f"- date: {datetime.datetime.now().astimezone().isoformat(timespec='seconds')}",
             f"- binary: `{args.binary.relative_to(REPO) if args.binary.is_relative_to(REPO) else args.binary}`",
             ""]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        if "1" in args.parts:
            lines += part_max_agents(args, work)
        if "2" in args.parts:
            lines += part_options(args, work)
        if "3" in args.parts:
            lines += part_released(args, work)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
