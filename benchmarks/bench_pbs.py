"""Benchmark of the pbs binary against the reference PBS on MAPF benchmark maps; writes results/pbs.md."""

import argparse
import csv
import datetime
import json
import math
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import threading
import zipfile
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, replace
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mapf import read_map, read_scen, validate_paths  # noqa: E402
from workers import cpu_model  # noqa: E402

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
OURS, REFERENCE = "ours", "reference"


@dataclass(frozen=True)
class Run:
    """One solver run's outcome; cpu is OS-measured child CPU time in seconds."""

    status: str
    cpu: float
    solver_cpu: float | None
    soc: int | None
    expanded: int | None
    valid: bool | None  # solved runs of ours only: did the Python validator accept the paths
    low_expanded: int | None = None  # low-level (SIPP) nodes expanded, as the solver counts


@dataclass(frozen=True)
class Case:
    """One benchmark run to make: a solver on an instance with a seed (and a node limit)."""

    solver: str
    map_name: str
    scen: str
    agents: int
    seed: int
    node_limit: int | None = None


@dataclass(frozen=True)
class MapSpec:
    """A benchmark map and the agent counts to run on it."""

    name: str
    agents: tuple[int, ...]


class RunCache:
    """Finished runs in a JSON file (key -> Run fields), written after every new run.

    Parameters
    ----------
    path : Path or None
        The file; None keeps nothing.
    """

    def __init__(self, path: Path | None) -> None:
        self.path = path
        self.lock = threading.Lock()
        self.runs: dict[str, dict] = json.loads(path.read_text()) if path and path.exists() else {}

    def get(self, key: str) -> Run | None:
        with self.lock:
            fields = self.runs.get(key)
        return Run(**fields) if fields is not None else None

    def put(self, key: str, run: Run) -> None:
        if self.path is None:
            return
        with self.lock:
            self.runs[key] = asdict(run)
            self.path.write_text(json.dumps(self.runs, indent=0))


def run_capped(command: list[str], cpu_limit: float) -> float:
    """Run `command` under an OS CPU cap (limit + KILL_SLACK) and return its CPU seconds.

    Parameters
    ----------
    command : list of str
        The program and its arguments; its output is discarded.
    cpu_limit : float
        The solver's own limit; the OS kills the process KILL_SLACK seconds later.

    Returns
    -------
    float
        User plus system CPU seconds of that process alone (safe with parallel runs).
    """
    cap = int(cpu_limit) + KILL_SLACK
    proc = subprocess.Popen(["prlimit", f"--cpu={cap}:{cap + 5}", *command],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return usage.ru_utime + usage.ru_stime


def validate(map_path: Path, scen_path: Path, agents: int, paths_xy: list) -> bool:
    """Whether mapf.validate_paths accepts the paths and every agent ends at its goal."""
    entries = read_scen(scen_path)[:agents]
    report = validate_paths(read_map(map_path), [e.start for e in entries],
                            [e.goal for e in entries], [[(y, x) for x, y in p] for p in paths_xy])
    return report.valid and report.agents_at_goal == agents


def run_ours(binary: Path, map_path: Path, scen_path: Path, agents: int, time_limit: float,
             out: Path, seed: int = 0) -> Run:
    """Run the project's pbs once; solved paths are checked with mapf.validate_paths."""
    out.unlink(missing_ok=True)
    cpu = run_capped([str(binary), "--map", str(map_path), "--scen", str(scen_path),
                      "--agents", str(agents), "--time-limit", str(time_limit), "--seed", str(seed),
                      "--output", str(out)], time_limit)
    if not out.exists():
        return Run("killed", cpu, None, None, None, None)
    data = json.loads(out.read_text())
    valid = validate(map_path, scen_path, agents, data["paths"]) if data["status"] == "solved" else None
    return Run(data["status"], cpu, data["cpu_seconds"], data["soc"],
               data["counters"].get("high_level_expanded"), valid,
               data["counters"].get("low_level_expanded"))


def run_reference(binary: Path, map_path: Path, scen_path: Path, agents: int, time_limit: float,
                  stats: Path, seed: int | None = None, node_limit: int | None = None) -> Run:
    """Run J. Li's reference PBS (built outside the project) once; status from its CSV.

    `seed` and `node_limit` need a local copy patched to take `--seed` (its srand seed,
    0 in the original) and `--nodeLimit` (its PBS::setNodeLimit); None leaves them out.
    """
    stats.unlink(missing_ok=True)
    command = [str(binary), "-m", str(map_path), "-a", str(scen_path), "-k", str(agents),
               "-t", str(time_limit), "-o", str(stats), "-s", "0"]
    if seed is not None:
        command += ["--seed", str(seed)]
    if node_limit is not None:
        command += ["--nodeLimit", str(node_limit)]
    cpu = run_capped(command, time_limit)
    if not stats.exists():
        return Run("killed", cpu, None, None, None, None)
    with stats.open() as handle:
        row = list(csv.DictReader(handle))[-1]
    cost = int(float(row["solution cost"]))
    expanded = int(row["#high-level expanded"])
    if cost >= 0:
        status = "solved"
    elif cost == -1:  # the reference reports a node-limit stop as a timeout too
        status = "node_limit" if node_limit is not None and expanded > node_limit else "timeout"
    else:
        status = {-2: "no_solution"}.get(cost, f"code {cost}")
    return Run(status, cpu, float(row["runtime"]), cost if cost >= 0 else None, expanded, None,
               int(row["#low-level expanded"]))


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


def portable_arguments(argv: list[str]) -> list[str]:
    """The command line as the report shows it, free of this machine's paths: paths in
    the repository relative to it, the reference binary as the variable the script
    reads by default, other paths outside the repository as a placeholder."""
    out = []
    for before, arg in zip([None, *argv], argv):
        path = Path(arg)
        if not path.is_absolute():
            out.append(shlex.quote(arg))
        elif path.resolve().is_relative_to(REPO):
            out.append(shlex.quote(str(path.resolve().relative_to(REPO))))
        elif before == "--reference":
            out.append('"$QDMAPPER_REFERENCE_PBS"')
        else:
            out.append(f"<{path.name} outside the repository>")
    return out


def parse_map_spec(text: str, default_agents: list[int]) -> MapSpec:
    """'room-32-32-4' (the --agents counts) or 'room-32-32-4:100,120' (its own counts)."""
    name, _, counts = text.partition(":")
    agents = tuple(int(k) for k in counts.split(",")) if counts else tuple(default_agents)
    return MapSpec(name, agents)


def fmt(run: Run | None) -> str:
    """status, OS CPU seconds, SoC and high-level expansions of one run as table cells."""
    if run is None:
        return "| - | - | - | - "
    soc = "-" if run.soc is None else str(run.soc)
    expanded = "-" if run.expanded is None else str(run.expanded)
    return f"| {run.status} | {run.cpu:.3f} | {soc} | {expanded} "


def percent(count: int, total: int) -> str:
    """'count/total (p %)'."""
    return f"{count}/{total} ({100 * count / total:.0f} %)" if total else "-"


def ratio_summary(values: list[float]) -> str:
    """'median (min-max, geometric mean g, n runs)' of positive ratios."""
    if not values:
        return "-"
    geo = math.exp(statistics.fmean(math.log(v) for v in values))
    return (f"{statistics.median(values):.2f} ({min(values):.2f}-{max(values):.2f}, "
            f"geo. mean {geo:.2f}, n {len(values)})")


class Comparison:
    """The runs of both solvers keyed by Case, and the summaries the report shows.

    Parameters
    ----------
    runs : dict
        Case (with solver OURS or REFERENCE, node_limit None) -> Run at the time limit.
    """

    def __init__(self, runs: dict[Case, Run]) -> None:
        self.runs = runs

    def pairs(self, keep: Callable[[Case], bool] = lambda case: True) -> list[tuple[Case, Run, Run]]:
        """(our case, our run, reference run) for every instance and seed both ran."""
        out = []
        for case, ours in self.runs.items():
            if case.solver != OURS or not keep(case):
                continue
            ref = self.runs.get(replace(case, solver=REFERENCE))
            if ref is not None:
                out.append((case, ours, ref))
        return out

    def summary_row(self, label: str, keep: Callable[[Case], bool]) -> str:
        """One table row: runs, success of both, and per co-solved run the HL and CPU/HL
        ratios, low-level expansions per HL node (ours/reference) and CPU per low-level
        expansion (reference/ours)."""
        pairs = self.pairs(keep)
        n = len(pairs)
        ours_ok = sum(o.status == "solved" for _, o, _ in pairs)
        ref_ok = sum(r.status == "solved" for _, _, r in pairs)
        both = [(o, r) for _, o, r in pairs if o.status == r.status == "solved" and o.expanded and r.expanded]
        hl = [o.expanded / r.expanded for o, r in both]
        per_node = [(r.cpu / r.expanded) / (o.cpu / o.expanded) for o, r in both]
        low = [(o, r) for o, r in both if o.low_expanded and r.low_expanded]
        low_per_node = [(o.low_expanded / o.expanded) / (r.low_expanded / r.expanded)
                        for o, r in low]
        per_low = [(r.cpu / r.low_expanded) / (o.cpu / o.low_expanded) for o, r in low]
        diff = f"{100 * (ours_ok - ref_ok) / n:+.0f}" if n else "-"
        return (f"| {label} | {n} | {percent(ours_ok, n)} | {percent(ref_ok, n)} | {diff} "
                f"| {ratio_summary(hl)} | {ratio_summary(per_node)} "
                f"| {ratio_summary(low_per_node)} | {ratio_summary(per_low)} |")

    def instance_rows(self) -> list[str]:
        """Per instance (map, scen, agents): solved seeds of each and median HL of solved runs."""
        groups: dict[tuple[str, str, int], list[tuple[Run, Run]]] = {}
        for case, ours, ref in self.pairs():
            groups.setdefault((case.map_name, case.scen, case.agents), []).append((ours, ref))
        rows = []
        for (name, scen, agents), pairs in groups.items():
            cells = []
            for side in (0, 1):
                solved = [p[side] for p in pairs if p[side].status == "solved"]
                hl = statistics.median(r.expanded for r in solved) if solved else None
                cells.append(f"{len(solved)}/{len(pairs)} | {'-' if hl is None else f'{hl:g}'}")
            rows.append(f"| {name} | {scen} | {agents} | {cells[0]} | {cells[1]} |")
        return rows

    def paired_difference(self) -> str:
        """Mean over instances of (our success rate - the reference's), with its standard error."""
        groups: dict[tuple[str, str, int], list[float]] = {}
        for case, ours, ref in self.pairs():
            groups.setdefault((case.map_name, case.scen, case.agents), []).append(
                float(ours.status == "solved") - float(ref.status == "solved"))
        diffs = [statistics.fmean(d) for d in groups.values()]
        if len(diffs) < 2:
            return "-"
        se = statistics.stdev(diffs) / math.sqrt(len(diffs))
        return f"{100 * statistics.fmean(diffs):+.1f} points (standard error {100 * se:.1f}, {len(diffs)} instances)"


def node_budgets(runs: dict[Case, Run], most: int) -> dict[tuple[str, str, int], int]:
    """The equal high-level node budget B of each instance (map, scen, agents).

    B is the fewest HL nodes any of our runs (over the seeds) had expanded on that instance
    when it hit the time limit, at most `most`; `most` where none of ours timed out. So each
    of our runs is decided at B by its timed run alone, and B never depends on how many
    nodes a successful run needed (a budget taken from the solved runs of one solver would
    favour that solver).
    """
    budgets: dict[tuple[str, str, int], int] = {}
    for case, run in runs.items():
        if case.solver != OURS or case.node_limit is not None:
            continue
        key = (case.map_name, case.scen, case.agents)
        budgets.setdefault(key, most)
        if run.status == "timeout" and run.expanded:
            budgets[key] = min(budgets[key], run.expanded)
    return budgets


def within_budget(run: Run, budget: int) -> bool | None:
    """Solved within `budget` HL nodes: True/False, or None when the run cannot tell."""
    if run.status == "solved":
        return run.expanded is not None and run.expanded <= budget
    if run.status in ("no_solution", "node_limit"):
        return False
    if run.expanded is not None and run.expanded >= budget:
        return False
    return None  # stopped by time (or killed) before reaching the budget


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
    parser.add_argument("--reference-patched", action="store_true",
                        help="the reference is a local copy whose driver takes --seed N (srand(N) "
                             "where the original calls srand(0)) and --nodeLimit N "
                             "(PBS::setNodeLimit): run it with each --seeds value and allow "
                             "--node-budget; without it the reference runs once per instance")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0],
                        help="seeds of ours (--seed) and of a patched reference (srand)")
    parser.add_argument("--node-budget", action="store_true",
                        help="also compare success within an equal high-level node budget per "
                             "(map, agents); reruns the undecided reference runs with --nodeLimit")
    parser.add_argument("--budget-cpu-factor", type=float, default=6.0,
                        help="CPU cap of a node-budget rerun, in multiples of --time-limit")
    parser.add_argument("--budget-max", type=int, default=1000,
                        help="upper bound on the node budget B of an instance (the budget where "
                             "none of our runs timed out)")
    parser.add_argument("--runs-cache", type=Path, default=None,
                        help="JSON file of finished runs: runs found there are not run again, "
                             "new ones are added (resume an interrupted benchmark, redo a report); "
                             "keyed by solver role, instance, seed, node and time limit, not by "
                             "binary: one file per pair of binaries")
    parser.add_argument("--jobs", type=int, default=1,
                        help="runs at a time (each run's CPU is measured on its own process)")
    parser.add_argument("--skip-figures", action="store_true",
                        help="do not rerun the reference figures of shared/notes/solvers.md")
    parser.add_argument("--time-limit", type=float, default=20.0)
    parser.add_argument("--agents", type=int, nargs="+", default=[10, 25, 50, 75, 100])
    parser.add_argument("--scens", nargs="+", default=["even-1", "random-1"])
    parser.add_argument("--maps", nargs="+", default=MAPS,
                        help="map names, each optionally with its own agent counts: name:100,150")
    parser.add_argument("--skip-released", action="store_true")
    args = parser.parse_args(argv)
    if not args.binary.is_file():
        sys.exit(f"{args.binary} missing; build: cmake -S solvers -B solvers/build && "
                 "cmake --build solvers/build -j2")
    if args.reference is not None:
        args.reference = Path(args.reference)
        args.reference_version = args.reference_version or git_commit(args.reference)
    if args.node_budget and not (args.reference and args.reference_patched):
        sys.exit("--node-budget needs a --reference built with the --nodeLimit patch (--reference-patched)")
    if not (args.data / "mapf-benchmark").is_dir():
        sys.exit(f"benchmark data not found under {args.data}")
    specs = [parse_map_spec(text, args.agents) for text in args.maps]
    load_start = os.getloadavg()

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        counter = iter(range(10**9))
        counter_lock = threading.Lock()

        def scratch(suffix: str) -> Path:
            with counter_lock:
                return work / f"run-{next(counter)}{suffix}"

        instances: dict[tuple[str, str], tuple[Path, Path]] = {}
        skipped: list[str] = []
        cases: list[Case] = []
        for spec in specs:
            map_path, scen_paths = extract(args.data, work, spec.name, args.scens)
            for scen in args.scens:
                instances[(spec.name, scen)] = (map_path, scen_paths[scen])
                rows_available = len(read_scen(scen_paths[scen]))
                for agents in spec.agents:
                    if agents > rows_available:
                        skipped.append(f"{spec.name}-{scen} has {rows_available} rows (< {agents} agents)")
                        continue
                    for seed in args.seeds:
                        cases.append(Case(OURS, spec.name, scen, agents, seed))
                        if args.reference and (args.reference_patched or seed == args.seeds[0]):
                            cases.append(Case(REFERENCE, spec.name, scen, agents, seed))

        cache = RunCache(args.runs_cache)

        def execute(case: Case, time_limit: float) -> Run:
            key = json.dumps([*asdict(case).values(), time_limit])
            if (known := cache.get(key)) is not None:
                return known
            map_path, scen_path = instances[(case.map_name, case.scen)]
            if case.solver == OURS:
                run = run_ours(args.binary, map_path, scen_path, case.agents, time_limit,
                               scratch(".json"), case.seed)
            else:
                run = run_reference(args.reference, map_path, scen_path, case.agents, time_limit,
                                    scratch(".csv"), case.seed if args.reference_patched else None,
                                    case.node_limit)
            print(f"{case}: {run}", flush=True)
            cache.put(key, run)
            return run

        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            timed = dict(zip(cases, pool.map(lambda c: execute(c, args.time_limit), cases)))

        budget_rows: list[str] = []
        budget_note = ""
        if args.node_budget:
            budgets = node_budgets(timed, args.budget_max)
            def budget_of(case: Case) -> int | None:
                return budgets.get((case.map_name, case.scen, case.agents))

            reruns = [replace(c, node_limit=budget_of(c)) for c, r in timed.items()
                      if c.solver == REFERENCE and budget_of(c) is not None
                      and within_budget(r, budget_of(c)) is None]
            cap = args.time_limit * args.budget_cpu_factor
            with ThreadPoolExecutor(max_workers=args.jobs) as pool:
                rerun = dict(zip(reruns, pool.map(lambda c: execute(c, cap), reruns)))
            budget_rows, budget_note = budget_report(timed, rerun, budgets, cap, args.budget_max)

        figures: list[str] = []
        for name, scen, agents, figure in ([] if args.skip_figures else REFERENCE_FIGURES):
            map_path, scen_paths = extract(args.data, work, name, [scen])
            ours = run_ours(args.binary, map_path, scen_paths[scen], agents, args.time_limit,
                            scratch(".json"))
            ref = (run_reference(args.reference, map_path, scen_paths[scen], agents, args.time_limit,
                                 scratch(".csv")) if args.reference else None)
            timed[Case("figure-" + OURS, name, scen, agents, 0)] = ours
            figures.append(f"| {name} | {scen} | {agents} | {figure} {fmt(ours)}{fmt(ref)}|")
        released: list[tuple[str, int, Run, Run | None]] = []
        if not args.skip_released and (args.data / "qdmapper-released" / "PBS").is_dir():
            for name, index, map_path, scen_path, agents in released_instances(args.data, work):
                ours = run_ours(args.binary, map_path, scen_path, agents, args.time_limit,
                                scratch(".json"))
                ref = (run_reference(args.reference, map_path, scen_path, agents, args.time_limit,
                                     scratch(".csv")) if args.reference else None)
                timed[Case("released-" + OURS, name, str(index), agents, 0)] = ours
                released.append((name, index, ours, ref))

    ours_all = [r for c, r in timed.items() if c.solver.endswith(OURS)]
    solved = [r for r in ours_all if r.status == "solved"]
    timeouts = [r for r in ours_all if r.status == "timeout" and r.solver_cpu is not None]
    comparison = Comparison({c: r for c, r in timed.items() if c.solver in (OURS, REFERENCE)})
    command = "python " + " ".join([shlex.quote(str(Path(__file__).relative_to(REPO))),
                                    *portable_arguments(argv if argv is not None else sys.argv[1:])])
    now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    reference_line = "not run"
    if args.reference:
        reference_line = (f"J. Li's PBS (github.com/Jiaoyang-Li/PBS, commit {args.reference_version}, "
                          "SIPP low level, its defaults)")
        reference_line += (", a local copy whose driver takes `--seed` (srand; the original's "
                           "fixed srand(0) is seed 0) and `--nodeLimit`, nothing else changed"
                           if args.reference_patched else ", its fixed srand(0)")
    map_names = [s.name for s in specs]
    lines = [
        "# PBS benchmark",
        "",
        f"- command: `{command}` (from the repository root)",
        f"- machine: {len(os.sched_getaffinity(0))} CPUs (nproc), {cpu_model()}, shared with other users",
        f"- date: {now}",
        f"- settings: time limit {args.time_limit:g} CPU s, makespan limit 1000 (default); seeds "
        f"{', '.join(map(str, args.seeds))}; scenarios {', '.join(args.scens)}; maps and agents "
        + "; ".join(f"{s.name} {', '.join(map(str, s.agents))}" for s in specs)
        + f"; {args.jobs} run(s) at a time",
        f"- reference: {reference_line}",
        "- load average (1, 5, 15 min) at the start: " + ", ".join(f"{x:.1f}" for x in load_start)
        + "; at the end: " + ", ".join(f"{x:.1f}" for x in os.getloadavg()),
        "",
        "CPU = OS-measured CPU seconds of each solver process (process start and file reading",
        "included); a failed run counts with the CPU it used. HL = high-level nodes expanded;",
        "low-level expansions = SIPP nodes expanded, as each solver counts them (both count a",
        "node when it leaves the open list).",
        "Every solved run of ours was checked with `mapf.validate_paths`: "
        f"{sum(bool(r.valid) for r in solved)}/{len(solved)} valid (the reference checks its own",
        "solutions and exits on an invalid one). Largest solver-reported CPU over our timeouts: "
        f"{max((r.solver_cpu for r in timeouts), default=0):.3f} s (limit {args.time_limit:g} s).",
        "",
        *([f"Not run: {'; '.join(skipped)}.", ""] if skipped else []),
    ]
    if args.reference:
        header = ("| runs | n | ours solved | reference solved | difference (points) "
                  "| HL ours/reference, co-solved | CPU per HL node reference/ours, co-solved "
                  "| low-level expansions per HL node ours/reference, co-solved "
                  "| CPU per low-level expansion reference/ours, co-solved |")
        rule = "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"

        def size_of(name: str) -> str:
            return "x".join(name.split("-")[1:3])

        sizes = sorted({size_of(n) for n in map_names})
        lines += [
            f"## Success at {args.time_limit:g} CPU s (same instance and seed for both)",
            "",
            header,
            rule,
            comparison.summary_row("all", lambda c: True),
            *[comparison.summary_row(f"maps {size}", lambda c, s=size: size_of(c.map_name) == s)
              for size in sizes],
            *[comparison.summary_row(f"scen {kind}", lambda c, k=kind: c.scen.startswith(k))
              for kind in sorted({s.split("-")[0] for s in args.scens})],
            *[comparison.summary_row(name, lambda c, n=name: c.map_name == n) for name in map_names],
            "",
            f"Our success rate minus the reference's, per instance over the seeds, averaged: "
            f"{comparison.paired_difference()}.",
            "",
        ]
        if budget_rows:
            lines += [
                "## Success within an equal high-level node budget (raw speed removed)",
                "",
                budget_note,
                "",
                "| map | agents | budget B (HL) | runs | ours solved | reference solved | undecided |",
                "| --- | --- | --- | --- | --- | --- | --- |",
                *budget_rows,
                "",
            ]
        lines += [
            "## Per instance (solved seeds, median HL of the solved runs)",
            "",
            "| map | scen | agents | ours solved | ours HL | reference solved | reference HL |",
            "| --- | --- | --- | --- | --- | --- | --- |",
            *comparison.instance_rows(),
            "",
        ]
    if figures:
        lines += [
            "## Against the reference figures of shared/notes/solvers.md",
            "",
            "| map | scen | agents | figure s | ours | CPU s | SoC | HL | reference | CPU s | SoC | HL |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
            *figures,
            "",
        ]
    if released:
        lines += released_report(released)
    detail = []
    for case, ours in timed.items():
        if case.solver != OURS:
            continue
        ref = timed.get(replace(case, solver=REFERENCE))
        detail.append(f"| {case.map_name} | {case.scen} | {case.agents} | {case.seed} {fmt(ours)}{fmt(ref)}|")
    lines += [
        "## All benchmark runs",
        "",
        "| map | scen | agents | seed | ours | CPU s | SoC | HL | reference | CPU s | SoC | HL |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        *detail,
        "",
    ]
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text("\n".join(lines))
    print(f"wrote {args.output}")
    return 0


def budget_report(timed: dict[Case, Run], rerun: dict[Case, Run],
                  budgets: dict[tuple[str, str, int], int], cap: float,
                  most: int) -> tuple[list[str], str]:
    """Rows (one per map and agent count) and explanation of the equal-node-budget comparison.

    Parameters
    ----------
    timed : dict
        The runs at the time limit.
    rerun : dict
        Reference reruns with a node limit (Case.node_limit set) for runs the timed run
        could not decide.
    budgets : dict
        (map, scen, agents) -> B.
    cap : float
        The CPU cap of the reruns.
    most : int
        The largest B allowed, for the explanation.
    """
    decided_rerun = {replace(c, node_limit=None): r for c, r in rerun.items()}
    groups: dict[tuple[str, int], list[int]] = {}  # (map, agents) -> [n, ours, ref, undecided]
    group_budgets: dict[tuple[str, int], list[int]] = {}
    for case, ours in timed.items():
        ref_case = replace(case, solver=REFERENCE)
        budget = budgets.get((case.map_name, case.scen, case.agents))
        if case.solver != OURS or ref_case not in timed or budget is None:
            continue
        verdict = within_budget(timed[ref_case], budget)
        if verdict is None and ref_case in decided_rerun:
            verdict = within_budget(decided_rerun[ref_case], budget)
        counts = groups.setdefault((case.map_name, case.agents), [0, 0, 0, 0])
        counts[0] += 1
        counts[1] += bool(within_budget(ours, budget))
        counts[2] += bool(verdict)
        counts[3] += verdict is None
        group_budgets.setdefault((case.map_name, case.agents), []).append(budget)
    rows = []
    totals = [0, 0, 0, 0]
    for (name, agents), (n, ours_ok, ref_ok, undecided) in groups.items():
        spread = group_budgets[(name, agents)]
        totals = [totals[0] + n, totals[1] + ours_ok, totals[2] + ref_ok, totals[3] + undecided]
        rows.append(f"| {name} | {agents} | {min(spread)}-{max(spread)} | {n} | {percent(ours_ok, n)} "
                    f"| {percent(ref_ok, n)} | {undecided} |")
    rows.append(f"| all | | | {totals[0]} | {percent(totals[1], totals[0])} "
                f"| {percent(totals[2], totals[0])} | {totals[3]} |")
    note = ("B per instance (map, scen, agents) = the fewest HL nodes any of our runs of that "
            f"instance (over the seeds) had expanded when it hit the time limit, at most {most}; "
            f"{most} where none of ours timed out. So each of our runs is decided at B by its "
            "timed run, and B does not depend on how many nodes the solved runs needed. A run "
            "counts as solved within B if it solved with at most B expansions. Reference runs "
            f"that timed out before B nodes ({len(rerun)}) were rerun with `--nodeLimit B` and a "
            f"CPU cap of {cap:g} s; 'undecided' = still stopped by that cap before B nodes "
            "(counted as not solved).")
    return rows, note


def released_report(released: list[tuple[str, int, Run, Run | None]]) -> list[str]:
    """The section on the paper's released PBS maps."""
    counts: dict[str, dict[str, int]] = {OURS: {}, REFERENCE: {}}
    rows = []
    for name, index, ours, ref in released:
        counts[OURS][ours.status] = counts[OURS].get(ours.status, 0) + 1
        if ref:
            counts[REFERENCE][ref.status] = counts[REFERENCE].get(ref.status, 0) + 1
        rows.append(f"| {name} | {index} {fmt(ours)}{fmt(ref)}|")
    summary = "; ".join(f"{who}: " + ", ".join(f"{k} {v}" for k, v in sorted(c.items()))
                        for who, c in counts.items() if c)
    by_map = []
    for name in sorted({r[0] for r in released}, key=lambda n: [int(p) for p in n.split("_")]):
        mine = [r[2].status for r in released if r[0] == name]
        theirs = [r[3].status for r in released if r[0] == name and r[3]]
        by_map.append(f"| {name} | {', '.join(mine)} | {', '.join(theirs) or '-'} |")
    return [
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


if __name__ == "__main__":
    raise SystemExit(main())
