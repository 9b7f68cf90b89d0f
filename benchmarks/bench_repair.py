"""Benchmark of workers.repair: time distribution, proved-optimal fraction, Hamming vs greedy.

Map families (all seeded):
  blobby32  smoothed noise thresholded at a random 30-70 % quantile (NCA-like blobs),
            32x32, bounds [307, 717];
  noise32   independent per-cell noise at 30-70 % (many tiny regions), 32x32;
  released  the paper's released 32x32 maps with 3 % of cells flipped, bounds [307, 717]
            (skipped when ../shared/data is absent);
  blobby64  as blobby32 at 64x64, bounds [1229, 2867] (30-70 %);
  nca<N>-s<sigma>  outputs of the project's NCA generator (50 steps, 32 hidden channels,
            the fixed seed map) for parameter vectors drawn as CMA-MAE's first
            iteration draws them (x0 = 0, step size sigma: N(0, sigma^2 I)), sigma 0.2
            and 0.5 as in the paper and quick configs, at 32x32 and 64x64. Many such
            maps are all free or all obstacles: the "non-trivial" line of a family keeps
            only the maps whose repair needs more than the count bounds' trivial bound.
            The paper configs (configs/paper/*.yaml) use these generator settings,
            sigma0 0.2 and 32x32 or 64x64 maps: nca32-s0.2 and nca64-s0.2 are their
            first-iteration outputs.
  search    with ``--search DB``: the raw (unrepaired) maps of an experiment that
            ``qdmapper run`` stored in the database DB, every K-th of them
            (``--search-every K``), in ``--search-parts`` families by iteration: what
            the repair meets as a search moves on (the paper configs' later iterations
            reach many-region maps that the first draws above do not).
Reproducibility: every map is repaired a second time right after the first and the two
results compared (map, Hamming distance, bound, method); "wall-capped" counts repairs
that the wall-clock safety cap, not their work budget, stopped.
Baselines, in the same process on the same maps: the greedy repair alone, and with
``--baseline COMMIT`` the whole repair of an earlier commit (its workers/repair read with
``git show`` into a temporary package), given the same time limit.

Run from the repository root:
  python benchmarks/bench_repair.py [--n32 50] [--noise 20] [--n64 5] [--nca 100]
                                    [--time-limit 1] [--baseline COMMIT]
                                    [--search DB [--search-experiment 1] [--search-every 1]
                                     [--search-parts 3]] [--output FILE]
"""
from __future__ import annotations

import argparse
import datetime
import importlib.util
import json
import os
import platform
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np
from scipy import ndimage

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from mapf import parse_map  # noqa: E402
from services.generator import NCAGenerator, seed_map  # noqa: E402
from workers import cpu_model  # noqa: E402
from workers.repair import repair_map  # noqa: E402
from workers.repair._greedy import greedy_choice  # noqa: E402
from workers.repair._problem import ContractedGraph, count_bounds, realize  # noqa: E402

RELEASED = REPO.parent / "shared" / "data" / "qdmapper-released"
OUT = REPO / "benchmarks" / "results" / "repair.md"


def load_baseline(commit: str) -> Callable:
    """``repair_map`` of workers/repair at ``commit``, imported as a separate package."""
    folder = Path(tempfile.mkdtemp(prefix="repair-baseline-")) / "baseline_repair"
    folder.mkdir()
    names = subprocess.run(["git", "ls-tree", "--name-only", f"{commit}:workers/repair"],
                           cwd=REPO, check=True, capture_output=True, text=True).stdout.split()
    for name in names:
        if name.endswith(".py"):
            text = subprocess.run(["git", "show", f"{commit}:workers/repair/{name}"], cwd=REPO,
                                  check=True, capture_output=True, text=True).stdout
            # The package imports its own modules absolutely: point them at the copy,
            # or the baseline would run the current modules.
            text = text.replace("workers.repair.", "baseline_repair.")
            (folder / name).write_text(text)
    spec = importlib.util.spec_from_file_location(
        "baseline_repair", folder / "__init__.py", submodule_search_locations=[str(folder)])
    module = importlib.util.module_from_spec(spec)
    sys.modules["baseline_repair"] = module
    spec.loader.exec_module(module)
    return module.repair_map


def blobby(rng: np.random.Generator, n: int) -> np.ndarray:
    field = ndimage.gaussian_filter(rng.random((n, n)), rng.uniform(0.9, 1.8))
    return field < np.quantile(field, rng.uniform(0.3, 0.7))


def noise(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.random((n, n)) < rng.uniform(0.3, 0.7)


def released(rng: np.random.Generator) -> list[np.ndarray]:
    maps = []
    for path in sorted(RELEASED.glob("*/*.json")):
        layout = json.loads(path.read_text())["layout"]
        obst = np.array([[ch != "." for ch in row] for row in layout])
        maps.append(obst ^ (rng.random(obst.shape) < 0.03))
    return maps


def nca_maps(rng: np.random.Generator, n: int, sigma: float, count: int) -> list[np.ndarray]:
    """NCA outputs for N(0, sigma^2 I) parameter vectors (CMA-MAE's first draws)."""
    generator = NCAGenerator(iterations=50, hidden_channels=32)
    params = rng.normal(0.0, sigma, (count, generator.num_params))
    maps: list[np.ndarray] = []
    for lo in range(0, count, 50):
        maps.extend(generator.generate(params[lo:lo + 50], seed_map(n, n)))
    return maps


def search_families(db: Path, experiment: int, every: int, parts: int) -> list[tuple[str, list[np.ndarray], tuple[int, int]]]:
    """The raw maps of a stored experiment, every ``every``-th, split by iteration into ``parts`` families."""
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as connection:
        found = connection.execute("SELECT config_json FROM experiments WHERE id = ?", (experiment,)).fetchone()
        if found is None:
            raise SystemExit(f"bench_repair: no experiment {experiment} in {db}")
        stored = connection.execute("SELECT iteration, raw_map FROM evaluations WHERE experiment_id = ? "
                                    "ORDER BY iteration, batch_index", (experiment,)).fetchall()  # fmt: skip
    config = json.loads(found[0])
    bounds = tuple(config["map"]["obstacle_bounds"])
    chosen = stored[::every]
    families = []
    for part in np.array_split(np.arange(len(chosen)), parts):
        if part.size:
            first, last = chosen[part[0]][0], chosen[part[-1]][0]
            maps = [parse_map(chosen[index][1]) for index in part]
            families.append((f"search {config['name']} it. {first}-{last}", maps, bounds))
    return families


def bounds_for(n: int) -> tuple[int, int]:
    """The paper configs' 30-70 % obstacle bounds ([307, 717] on 32x32, [1229, 2867] on
    64x64)."""
    return round(0.3 * n * n), round(0.7 * n * n)


def greedy_baseline(obst: np.ndarray, bounds: tuple[int, int]) -> tuple[int, float]:
    start = time.perf_counter()
    graph = ContractedGraph(obst)
    limits = count_bounds(obst.size, bounds)
    repaired = realize(graph, limits, greedy_choice(graph, limits))
    return int((repaired != obst).sum()), time.perf_counter() - start


def trivial_bound(obst: np.ndarray, bounds: tuple[int, int]) -> int:
    """The count bounds' bound: cells that must flip to bring the free count in range."""
    limits = count_bounds(obst.size, bounds)
    free = int((~obst).sum())
    return max(limits.free_lo - free, free - limits.free_hi, 0)


def run_family(name: str, maps: list[np.ndarray], bounds: tuple[int, int],
               time_limit: float, baseline: Callable | None) -> list[dict]:
    rows = []
    for i, obst in enumerate(maps):
        g_ham, g_sec = greedy_baseline(obst, bounds)
        res = repair_map(obst, bounds, time_limit=time_limit, seed=0)
        again = repair_map(obst, bounds, time_limit=time_limit, seed=0)
        _, regions = ndimage.label(~obst)
        row = dict(regions=regions, hamming=res.hamming, lb=res.lower_bound,
                   optimal=res.optimal, seconds=res.seconds, method=res.method,
                   greedy=g_ham, greedy_seconds=g_sec,
                   trivial=res.hamming == trivial_bound(obst, bounds),
                   capped=getattr(res, "wall_capped", False),
                   repeated=(res.method, res.hamming, res.lower_bound)
                   == (again.method, again.hamming, again.lower_bound)
                   and bool(np.array_equal(res.obstacles, again.obstacles)))
        if baseline is not None:
            base = baseline(obst, bounds, time_limit=time_limit, seed=0)
            base_again = baseline(obst, bounds, time_limit=time_limit, seed=0)
            row.update(base_seconds=base.seconds, base_optimal=base.optimal,
                       base_hamming=base.hamming,
                       base_repeated=(base.hamming, base.lower_bound)
                       == (base_again.hamming, base_again.lower_bound)
                       and bool(np.array_equal(base.obstacles, base_again.obstacles)))
        rows.append(row)
        print(f"{name} {i}: regions {regions} {res.method} hamming {res.hamming} "
              f"lb {res.lower_bound} greedy {g_ham} {res.seconds:.3f}s", flush=True)
    return rows


def summarize(name: str, rows: list[dict], bounds: tuple[int, int]) -> dict:
    sec = np.array([r["seconds"] for r in rows])
    ham = np.array([r["hamming"] for r in rows])
    lb = np.array([r["lb"] for r in rows])
    gre = np.array([r["greedy"] for r in rows])
    reg = np.array([r["regions"] for r in rows])
    methods: dict[str, int] = {}
    for r in rows:
        methods[r["method"]] = methods.get(r["method"], 0) + 1
    return dict(
        family=name, maps=len(rows), bounds=bounds,
        regions=f"{int(np.median(reg))} (max {int(reg.max())})",
        median=float(np.median(sec)), p90=float(np.quantile(sec, 0.9)),
        p99=float(np.quantile(sec, 0.99)), max=float(sec.max()), mean=float(sec.mean()),
        optimal=float(np.mean([r["optimal"] for r in rows])),
        within5=float(np.mean(ham - lb <= 0.05 * lb)),
        gap=float(np.mean(ham - lb)), max_gap=int((ham - lb).max()),
        hamming=float(ham.mean()), greedy=float(gre.mean()),
        better=int((ham < gre).sum()), equal=int((ham == gre).sum()),
        greedy_median=float(np.median([r["greedy_seconds"] for r in rows])),
        methods=", ".join(f"{k} {v}" for k, v in sorted(methods.items())),
        repeated=int(sum(r["repeated"] for r in rows)), capped=int(sum(r["capped"] for r in rows)),
        baseline=_baseline_summary(rows, sec, ham) if "base_seconds" in rows[0] else None)


def _baseline_summary(rows: list[dict], sec: np.ndarray, ham: np.ndarray) -> dict:
    base = np.array([r["base_seconds"] for r in rows])
    return dict(median=float(np.median(base)), p99=float(np.quantile(base, 0.99)),
                max=float(base.max()), ratio=float(base.sum() / sec.sum()),
                optimal=float(np.mean([r["base_optimal"] for r in rows])),
                repeated=int(sum(r["base_repeated"] for r in rows)),
                hamming=float(np.mean([r["base_hamming"] for r in rows])),
                better=int((ham < np.array([r["base_hamming"] for r in rows])).sum()),
                worse=int((ham > np.array([r["base_hamming"] for r in rows])).sum()))


def write_report(summaries: list[dict], command: str, time_limit: float,
                 total: float, baseline: str | None, output: Path) -> None:
    load = os.getloadavg()
    lines = [
        "# Repair benchmark",
        "",
        f"- Command: `{command}`",
        f"- Date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}",
        f"- Machine: {cpu_model()}, {os.cpu_count()} cores, load average "
        f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} (1 / 5 / 15 min) at the end "
        "(shared machine: times are wall-clock under that load)",
        f"- Python {platform.python_version()}, CP-SAT 1 worker, time limit "
        f"{time_limit} s per map; total {total:.0f} s",
        "",
        "| family | maps | bounds | regions median | time median / p90 / p99 / max (s) | "
        "mean (s) | proved optimal | within 5 % of bound | mean / max gap to bound | mean hamming (greedy) | "
        "better / equal vs greedy | greedy median (s) | methods | repeated identically | "
        "wall-capped |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        lines.append(
            f"| {s['family']} | {s['maps']} | {list(s['bounds'])} | {s['regions']} | "
            f"{s['median']:.3f} / {s['p90']:.3f} / {s['p99']:.3f} / {s['max']:.3f} | "
            f"{s['mean']:.3f} | {s['optimal']:.0%} | {s['within5']:.0%} | {s['gap']:.2f} / {s['max_gap']} | "
            f"{s['hamming']:.2f} ({s['greedy']:.2f}) | {s['better']} / {s['equal']} | "
            f"{s['greedy_median']:.3f} | {s['methods']} | {s['repeated']} / {s['maps']} | "
            f"{s['capped']} |")
    if baseline is not None:
        lines += [
            "",
            f"Baseline: workers/repair at commit {baseline}, same maps, same time limit, "
            "same process (run right after each map of this version).",
            "",
            "| family | baseline time median / p99 / max (s) | baseline total / this total "
            "| baseline proved optimal | this proved optimal | baseline mean hamming | "
            "this better / worse | baseline repeated identically |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for s in summaries:
            b = s["baseline"]
            lines.append(
                f"| {s['family']} | {b['median']:.3f} / {b['p99']:.3f} / {b['max']:.3f} | "
                f"{b['ratio']:.1f}x | {b['optimal']:.0%} | {s['optimal']:.0%} | "
                f"{b['hamming']:.2f} | {b['better']} / {b['worse']} | "
                f"{b['repeated']} / {s['maps']} |")
    lines += [
        "",
        "Families: blobby = smoothed noise thresholded at a random 30-70 % quantile "
        "(NCA-like); noise = independent per-cell noise at 30-70 % (many tiny regions); "
        "released = the paper's released maps with 3 % of cells flipped; nca = the NCA "
        "generator on N(0, sigma^2 I) parameters (\"non-trivial\": only maps whose optimum "
        "is above the count bounds' trivial bound, i.e. not all-free or all-obstacle maps).",
        "A result is proved optimal when its Hamming distance equals the proven lower bound "
        "(dual ascent, exact subset DP, cut LP, branch and cut, CP-SAT bound, or the trivial "
        "bound); the gap is "
        "the difference.",
        "Times are of the first of the two repairs of each map.",
    ]
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n32", type=int, default=50)
    parser.add_argument("--noise", type=int, default=20)
    parser.add_argument("--n64", type=int, default=5)
    parser.add_argument("--nca", type=int, default=100, help="maps per NCA family")
    parser.add_argument("--time-limit", type=float, default=1.0)
    parser.add_argument("--baseline", help="also run workers/repair of this commit")
    parser.add_argument("--search", type=Path, metavar="DB", help="also the raw maps of an experiment in this database")
    parser.add_argument("--search-experiment", type=int, default=1)
    parser.add_argument("--search-every", type=int, default=1, metavar="K")
    parser.add_argument("--search-parts", type=int, default=3)
    parser.add_argument("--output", type=Path, default=OUT)
    args = parser.parse_args()
    command = (f"python benchmarks/bench_repair.py --n32 {args.n32} --noise {args.noise} "
               f"--n64 {args.n64} --nca {args.nca} --time-limit {args.time_limit}")
    if args.search:
        command += (f" --search <{args.search.name} of a qdmapper run> --search-experiment {args.search_experiment}"
                    f" --search-every {args.search_every} --search-parts {args.search_parts}")
    if args.output != OUT:
        command += f" --output {args.output.resolve().relative_to(REPO) if args.output.resolve().is_relative_to(REPO) else args.output}"
    baseline = None
    if args.baseline:
        args.baseline = subprocess.run(["git", "rev-parse", "--short", args.baseline], cwd=REPO,
                                       check=True, capture_output=True, text=True).stdout.strip()
        command += f" --baseline {args.baseline}"
        baseline = load_baseline(args.baseline)
    start = time.perf_counter()
    rng = np.random.default_rng(2024)
    families: list[tuple[str, list[np.ndarray], tuple[int, int]]] = []
    if args.n32:
        families.append(("blobby32", [blobby(rng, 32) for _ in range(args.n32)], bounds_for(32)))
    if args.noise:
        families.append(("noise32", [noise(rng, 32) for _ in range(args.noise)],
                         bounds_for(32)))
    if RELEASED.is_dir():
        families.append(("released32+3%", released(rng), bounds_for(32)))
    if args.n64:
        families.append(("blobby64", [blobby(rng, 64) for _ in range(args.n64)],
                         bounds_for(64)))
    if args.nca:
        for n in (32, 64):
            for sigma in (0.2, 0.5):
                families.append((f"nca{n}-s{sigma}", nca_maps(rng, n, sigma, args.nca),
                                 bounds_for(n)))
    if args.search:
        families += search_families(args.search, args.search_experiment, args.search_every, args.search_parts)
    summaries = []
    for name, maps, bounds in families:
        rows = run_family(name, maps, bounds, args.time_limit, baseline)
        summaries.append(summarize(name, rows, bounds))
        if name.startswith("nca"):
            hard = [r for r in rows if not r["trivial"]]
            if hard:
                summaries.append(summarize(f"{name} non-trivial", hard, bounds))
    write_report(summaries, command, args.time_limit, time.perf_counter() - start,
                 args.baseline, args.output)


if __name__ == "__main__":
    main()
