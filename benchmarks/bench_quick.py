"""Throughput of configs/quick.yaml: maps per second and per core, and the repair time distribution."""

import argparse
import datetime
import json
import os
import platform
import sqlite3
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from services import Coordinator, Settings, load_config  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "quick.md"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--config", default="configs/quick.yaml")
    args = parser.parse_args()
    config = load_config(args.config)
    cores = os.cpu_count() or 1
    with tempfile.TemporaryDirectory() as data:
        coordinator = Coordinator(Settings(data_dir=Path(data), num_cpus=cores))
        start = time.perf_counter()
        row = coordinator.run_in_process(config, export=False)
        elapsed = time.perf_counter() - start
        with sqlite3.connect(Path(data) / "qdmapper.db") as connection:
            rows = connection.execute("select success, repair_json, timings_json from evaluations").fetchall()
    repairs = [json.loads(r[1]) for r in rows if r[1] != "{}"]
    seconds = np.array([r["seconds"] for r in repairs])
    timings = [json.loads(r[2]) for r in rows]
    stage = {key: float(np.mean([t.get(key, 0.0) for t in timings])) for key in ("repair", "instances", "solve", "measures")}
    rate = len(rows) / elapsed
    lines = [
        f"# Throughput of `{args.config}`",
        "",
        f"Command: `python benchmarks/bench_quick.py --config {args.config}`; machine: {platform.machine()}, "
        f"{cores} cores, load average {os.getloadavg()[0]:.1f} at the end; date: {datetime.date.today()}; "
        f"status {row.status.value}, coverage {row.coverage:.3f}.",
        "",
        f"- maps evaluated: {len(rows)} ({sum(r[0] for r in rows)} succeeded) in {elapsed:.1f} s wall (Ray start-up included)",
        f"- maps per second: {rate:.2f}; per core: {rate / cores:.2f}",
        "- mean seconds per map by stage (inside the worker): "
        + ", ".join(f"{key} {value:.3f}" for key, value in stage.items()),
        f"- repair seconds: median {np.median(seconds):.3f}, p90 {np.percentile(seconds, 90):.3f}, max {seconds.max():.3f}",
        f"- repairs proved optimal: {np.mean([r['optimal'] for r in repairs]):.1%}; methods: "
        + ", ".join(f"{m} {sum(r['method'] == m for r in repairs)}" for m in sorted({r['method'] for r in repairs})),
        f"- mean Hamming distance of a repair: {np.mean([r['hamming'] for r in repairs]):.1f}",
    ]
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
