"""Which CMA-ES variant for 1,730 NCA parameters: ask+tell cost and checkpoint size per ES."""

import datetime
import io
import os
import pickle
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from services import ExperimentConfig, MapSearch  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "es.md"
ITERATIONS = 15


def measure(es: str) -> dict:
    """Seconds per ask+tell over ITERATIONS iterations (after a warm-up) and pickle size."""
    config = ExperimentConfig(
        name="bench",
        algorithms=[{"name": "pibt"}],
        search={"es": es},
        measures=[{"name": "obstacles", "low": 307.2, "high": 716.8, "bins": 80}, {"name": "tile_kl", "low": 0, "high": 1, "bins": 80}],
    )
    search = MapSearch(config, 1730)
    rng = np.random.default_rng(0)
    times = []
    for iteration in range(ITERATIONS + 1):
        start = time.perf_counter()
        solutions = search.ask()
        n = len(solutions)
        search.tell(solutions, rng.random(n), rng.random((n, 2)) * [409.6, 1] + [307.2, 0], np.ones(n, bool), np.arange(n))
        if iteration:  # the first call pays numba compilation
            times.append(time.perf_counter() - start)
    buffer = io.BytesIO()
    pickle.dump(search.scheduler, buffer)
    return {"median": float(np.median(times)), "max": float(np.max(times)), "pickle_mb": buffer.tell() / 1e6}


def main() -> None:
    rows = {es: measure(es) for es in ("sep_cma_es", "lm_ma_es", "cma_es")}
    base = rows["sep_cma_es"]["median"]
    lines = [
        "# CMA-ES variant for CMA-MAE at 1,730 dimensions (5 emitters x 10)",
        "",
        f"Command: `python benchmarks/bench_es.py`; machine: {platform.machine()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.1f}; date: {datetime.date.today()}. Ratios are within this one run.",
        "",
        "| es | median s per ask+tell | ratio vs sep_cma_es | max s | scheduler pickle MB |",
        "| --- | --- | --- | --- | --- |",
    ]
    for es, row in rows.items():
        lines.append(f"| {es} | {row['median']:.4f} | {row['median'] / base:.1f}x | {row['max']:.3f} | {row['pickle_mb']:.1f} |")
    lines += [
        "",
        "Default: `sep_cma_es` (diagonal covariance). The full `cma_es` pays an O(D^3)",
        "eigendecomposition at D = 1,730 and keeps D x D matrices per emitter, which every",
        "iteration's checkpoint must write; `lm_ma_es` costs about the same as sep-CMA-ES,",
        "which is the cheapest in time and checkpoint size. The pickle size is dominated by",
        "the archives' stored solutions (6,400 cells x 1,730 float32 each).",
    ]
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
