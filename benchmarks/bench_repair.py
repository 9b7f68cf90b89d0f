"""Benchmark of workers.repair: time distribution, proved-optimal fraction, Hamming vs greedy.

Map families (all seeded):
  blobby32  smoothed noise thresholded at a random 30-70 % quantile (NCA-like blobs),
            32x32, bounds [307, 717];
  noise32   independent per-cell noise at 30-70 % (many tiny regions: the hard case),
            32x32, bounds [307, 717];
  released  the paper's released 32x32 maps with 3 % of cells flipped, bounds [307, 717]
            (skipped when ../shared/data is absent);
  blobby64  as blobby32 at 64x64, bounds [1229, 2867] (30-70 %).
The baseline is the greedy repair alone (same process, same maps).

Run from the repository root:
  python benchmarks/bench_repair.py [--n32 50] [--noise 20] [--n64 5] [--time-limit 10]
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from scipy import ndimage

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from workers.repair import repair_map  # noqa: E402
from workers.repair._greedy import greedy_choice  # noqa: E402
from workers.repair._problem import ContractedGraph, count_bounds, realize  # noqa: E402

RELEASED = Path(__file__).resolve().parents[2] / "shared" / "data" / "qdmapper-released"
OUT = Path(__file__).resolve().parent / "results" / "repair.md"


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


def greedy_baseline(obst: np.ndarray, bounds: tuple[int, int]) -> tuple[int, float]:
    start = time.perf_counter()
    graph = ContractedGraph(obst)
    limits = count_bounds(obst.size, bounds)
    repaired = realize(graph, limits, greedy_choice(graph, limits))
    return int((repaired != obst).sum()), time.perf_counter() - start


def run_family(name: str, maps: list[np.ndarray], bounds: tuple[int, int],
               time_limit: float) -> dict:
    rows = []
    for i, obst in enumerate(maps):
        g_ham, g_sec = greedy_baseline(obst, bounds)
        res = repair_map(obst, bounds, time_limit=time_limit, seed=0)
        _, regions = ndimage.label(~obst)
        rows.append(dict(regions=regions, hamming=res.hamming, lb=res.lower_bound,
                         optimal=res.optimal, seconds=res.seconds, method=res.method,
                         greedy=g_ham, greedy_seconds=g_sec))
        print(f"{name} {i}: regions {regions} {res.method} hamming {res.hamming} "
              f"lb {res.lower_bound} greedy {g_ham} {res.seconds:.2f}s", flush=True)
    return summarize(name, rows, bounds)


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
        median=float(np.median(sec)), p90=float(np.quantile(sec, 0.9)), max=float(sec.max()),
        optimal=float(np.mean([r["optimal"] for r in rows])),
        gap=float(np.mean(ham - lb)),
        hamming=float(ham.mean()), greedy=float(gre.mean()),
        better=int((ham < gre).sum()), equal=int((ham == gre).sum()),
        greedy_median=float(np.median([r["greedy_seconds"] for r in rows])),
        methods=", ".join(f"{k} {v}" for k, v in sorted(methods.items())))


def write_report(summaries: list[dict], args: argparse.Namespace, total: float) -> None:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if "model name" in line)
    except (OSError, StopIteration):
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [
        "# Repair benchmark",
        "",
        f"- Command: `python benchmarks/bench_repair.py --n32 {args.n32} --noise {args.noise} "
        f"--n64 {args.n64} --time-limit {args.time_limit}`",
        f"- Date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}",
        f"- Machine: {cpu}, {os.cpu_count()} cores, load average {load:.1f} at the end "
        "(shared machine: times are wall-clock under that load)",
        f"- Python {platform.python_version()}, CP-SAT 1 worker, time limit "
        f"{args.time_limit} s per map; total {total:.0f} s",
        "",
        "| family | maps | bounds | regions median | time median / p90 / max (s) | "
        "proved optimal | mean gap to bound | mean hamming (greedy) | better / equal vs greedy "
        "| greedy median (s) | methods |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        lines.append(
            f"| {s['family']} | {s['maps']} | {list(s['bounds'])} | {s['regions']} | "
            f"{s['median']:.3f} / {s['p90']:.3f} / {s['max']:.3f} | {s['optimal']:.0%} | "
            f"{s['gap']:.2f} | {s['hamming']:.2f} ({s['greedy']:.2f}) | "
            f"{s['better']} / {s['equal']} | {s['greedy_median']:.3f} | {s['methods']} |")
    lines += [
        "",
        "Families: blobby = smoothed noise thresholded at a random 30-70 % quantile "
        "(NCA-like); noise = independent per-cell noise at 30-70 % (many tiny regions, the "
        "hard case); released = the paper's released maps with 3 % of cells flipped.",
        "A result is proved optimal when its Hamming distance equals the proven lower bound "
        "(exact subset DP, CP-SAT bound, or the trivial bound).",
    ]
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n32", type=int, default=50)
    parser.add_argument("--noise", type=int, default=20)
    parser.add_argument("--n64", type=int, default=5)
    parser.add_argument("--time-limit", type=float, default=10.0)
    args = parser.parse_args()
    start = time.perf_counter()
    rng = np.random.default_rng(2024)
    summaries = [run_family("blobby32", [blobby(rng, 32) for _ in range(args.n32)],
                            (307, 717), args.time_limit)]
    if args.noise:
        summaries.append(run_family("noise32", [noise(rng, 32) for _ in range(args.noise)],
                                    (307, 717), args.time_limit))
    if RELEASED.is_dir():
        summaries.append(run_family("released32+3%", released(rng), (307, 717),
                                    args.time_limit))
    if args.n64:
        summaries.append(run_family("blobby64", [blobby(rng, 64) for _ in range(args.n64)],
                                    (1229, 2867), args.time_limit))
    write_report(summaries, args, time.perf_counter() - start)


if __name__ == "__main__":
    main()
