"""Benchmark of the search solvers (eecbs by default) on MAPF benchmark maps and released maps.

Runs the project's binary and, when given, the reference EECBS binary in the same process
on the same instances: first k rows of even/random scenarios of six 32x32 maps, and the
paper's released CBS/EECBS maps (50 agents, 5 instances each). Writes a markdown report.

    python benchmarks/bench_search_solvers.py --solver eecbs --suboptimality 1.2 \
        --reference PATH/TO/EECBS/build/eecbs --out benchmarks/results/eecbs.md
"""

import argparse
import csv
import datetime
import json
import platform
import statistics
import subprocess
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"
MAPS = ["empty-32-32", "random-32-32-10", "random-32-32-20", "maze-32-32-2", "maze-32-32-4", "room-32-32-4"]


@dataclass
class Run:
    """One solver run: status and CPU seconds as the solver reports them."""

    status: str
    seconds: float
    soc: int | None


def run_ours(binary: Path, map_path: Path, scen: Path, agents: int, w: float, limit: float,
             work: Path) -> Run:
    out = work / "out.json"
    out.unlink(missing_ok=True)
    cmd = [str(binary), "--map", str(map_path), "--scen", str(scen), "--agents", str(agents),
           "--time-limit", str(limit), "--output", str(out), "--suboptimality", str(w)]
    # The limit is CPU time; on a loaded shared machine wall time can be several times it.
    try:
        subprocess.run(cmd, capture_output=True, timeout=10 * limit + 60, check=False)
    except subprocess.TimeoutExpired:
        return Run("killed", limit, None)
    if not out.exists():
        return Run("error", limit, None)
    data = json.loads(out.read_text())
    return Run(data["status"], float(data["cpu_seconds"]), data["soc"])


def run_reference(binary: Path, map_path: Path, scen: Path, agents: int, w: float, limit: float,
                  work: Path) -> Run:
    """The reference EECBS; a run it does not end itself within 10 x limit + 60 s wall is a timeout."""
    stats = work / "ref.csv"
    stats.unlink(missing_ok=True)
    cmd = [str(binary), "-m", str(map_path), "-a", str(scen), "-k", str(agents), "-t", str(limit),
           "--suboptimality", str(w), "-o", str(stats)]
    try:
        subprocess.run(cmd, capture_output=True, timeout=10 * limit + 60, check=False, cwd=work)
    except subprocess.TimeoutExpired:
        return Run("timeout", limit, None)
    if not stats.exists():
        return Run("error", limit, None)
    row = list(csv.DictReader(stats.open()))[-1]
    cost = int(float(row["solution cost"]))
    status = "solved" if cost >= 0 else ("timeout" if cost == -1 else "no_solution")
    return Run(status, float(row["runtime"]), cost if cost >= 0 else None)


def extract(name: str, work: Path) -> Path:
    """Unpack a benchmark zip into work/<name>/ and return that folder."""
    target = work / name
    if not target.is_dir():
        target.mkdir(parents=True)
        with zipfile.ZipFile(DATA / "mapf-benchmark" / f"{name}.zip") as bundle:
            for member in bundle.namelist():
                if member.endswith((".map", ".scen")):
                    (target / Path(member).name).write_bytes(bundle.read(member))
    return target


def released_instance(path: Path, index: int, work: Path) -> tuple[Path, Path, int]:
    """Write the released map and its index-th start/goal set as .map/.scen files."""
    data = json.loads(path.read_text())
    rows, cols = data["n_row"], data["n_col"]
    map_path = work / "released.map"
    map_path.write_text(f"type octile\nheight {rows}\nwidth {cols}\nmap\n" + "\n".join(data["layout"]) + "\n")
    lines = ["version 1"]
    for s, g in zip(data["start"][index], data["goal"][index]):
        lines.append(f"0\treleased.map\t{cols}\t{rows}\t{s % cols}\t{s // cols}\t{g % cols}\t{g // cols}\t1")
    scen = work / "released.scen"
    scen.write_text("\n".join(lines) + "\n")
    return map_path, scen, len(data["start"][index])


def summarise(runs: list[Run], limit: float) -> str:
    solved = [r for r in runs if r.status == "solved"]
    times = [r.seconds if r.status == "solved" else limit for r in runs]
    return f"{len(solved)}/{len(runs)}, {statistics.median(times):.3f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--solver", default="eecbs", help="binary name in solvers/build/bin")
    parser.add_argument("--suboptimality", type=float, default=1.2)
    parser.add_argument("--time-limit", type=float, default=20.0)
    parser.add_argument("--agents", type=int, nargs="+", default=[10, 25, 50, 75, 100])
    parser.add_argument("--scens", nargs="+", default=["even-1", "random-1"])
    parser.add_argument("--maps", nargs="+", default=MAPS)
    parser.add_argument("--reference", type=Path, help="reference EECBS binary to run alongside")
    parser.add_argument("--released", action="store_true", help="also run the released CBS/EECBS maps")
    parser.add_argument("--released-time-limit", type=float, default=20.0)
    parser.add_argument("--released-reference", action="store_true",
                        help="run the reference on the released maps too")
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results" / "eecbs.md")
    args = parser.parse_args()
    binary = REPO / "solvers" / "build" / "bin" / args.solver
    solvers = {"ours": lambda *a: run_ours(binary, *a)}
    if args.reference:
        solvers["reference"] = lambda *a: run_reference(args.reference, *a)

    lines = [f"# {args.solver} benchmark", "",
             f"Command: `python benchmarks/bench_search_solvers.py {' '.join(__import__('sys').argv[1:])}`",
             f"Machine: {platform.node()} ({platform.processor() or platform.machine()}, "
             f"{__import__('os').cpu_count()} cores, shared); date: {datetime.date.today()}",
             f"Suboptimality {args.suboptimality}, CPU time limit {args.time_limit} s, agents {args.agents}, "
             f"scenarios {args.scens}. Cells: solved/runs, median CPU s (unsolved counted at the limit).",
             "", "| map | " + " | ".join(solvers) + " |", "|---" * (len(solvers) + 1) + "|"]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name in args.maps:
            folder = extract(name, work)
            results: dict[str, list[Run]] = {s: [] for s in solvers}
            for scen in args.scens:
                rows = len((folder / f"{name}-{scen}.scen").read_text().splitlines()) - 1
                for k in (k for k in args.agents if k <= rows):  # even scens can be shorter
                    for solver, fn in solvers.items():
                        r = fn(folder / f"{name}.map", folder / f"{name}-{scen}.scen", k,
                               args.suboptimality, args.time_limit, work)
                        results[solver].append(r)
                        print(f"{name} {scen} k={k} {solver}: {r.status} {r.seconds:.3f}s soc={r.soc}", flush=True)
            lines.append(f"| {name} | " + " | ".join(summarise(results[s], args.time_limit) for s in solvers) + " |")
        if args.released:
            released = {s: fn for s, fn in solvers.items() if s == "ours" or args.released_reference}
            limit = args.released_time_limit
            lines += ["", f"## Released maps (50 agents, 5 instances each, CPU limit {limit} s)", "",
                      "Cells: status(CPU s) per stored instance.", "",
                      "| set | map | w | " + " | ".join(released) + " |", "|---" * (len(released) + 3) + "|"]
            for set_name, w in (("CBS", 1.0), ("EECBS", 1.5)):
                for path in sorted((DATA / "qdmapper-released" / set_name).glob("*.json")):
                    cells = {s: [] for s in released}
                    for index in range(5):
                        map_path, scen, agents = released_instance(path, index, work)
                        for solver, fn in released.items():
                            r = fn(map_path, scen, agents, w, limit, work)
                            cells[solver].append(f"{r.status}({r.seconds:.2f})")
                            print(f"{set_name} {path.stem} #{index} {solver}: {r.status} {r.seconds:.3f}s", flush=True)
                    lines.append(f"| {set_name} | {path.stem} | {w} | " +
                                 " | ".join(", ".join(cells[s]) for s in released) + " |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
