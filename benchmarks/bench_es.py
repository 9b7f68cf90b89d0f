"""Which CMA-ES variant for 1,730 NCA parameters: ask+tell cost and checkpoint size per search set-up."""

import datetime
import io
import os
import pickle
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from services import ExperimentConfig, MapSearch  # noqa: E402
from workers import cpu_model  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "es.md"
ITERATIONS = 12
# (label, search section): the project's default and the authors' set-up of configs/paper.
SETUPS = (
    ("cma-mae sep_cma_es 5x10", {"algorithm": "cma-mae", "es": "sep_cma_es", "batch_size": 10}),
    ("cma-mae lm_ma_es 5x10", {"algorithm": "cma-mae", "es": "lm_ma_es", "batch_size": 10}),
    ("cma-me cma_es 5x20 (paper configs)", {"algorithm": "cma-me", "es": "cma_es", "batch_size": 20}),
)


def measure(search_section: dict) -> dict:
    """Seconds per ask+tell over ITERATIONS iterations (after a warm-up) and pickle size."""
    config = ExperimentConfig(
        name="bench",
        algorithms=[{"name": "pibt"}],
        search=search_section,
        measures=[{"name": "obstacles", "low": 307, "high": 717, "bins": 80}, {"name": "tile_kl", "low": 0, "high": 1, "bins": 80}],
    )
    search = MapSearch(config, 1730)
    rng = np.random.default_rng(0)
    times = []
    for iteration in range(ITERATIONS + 1):
        start = time.perf_counter()
        solutions = search.ask()
        n = len(solutions)
        search.tell(solutions, rng.random(n), rng.random((n, 2)) * [410, 1] + [307, 0], np.ones(n, bool), np.arange(n))
        if iteration:  # the first call pays numba compilation
            times.append(time.perf_counter() - start)
    buffer = io.BytesIO()
    pickle.dump(search, buffer)
    return {"median": float(np.median(times)), "max": float(np.max(times)), "pickle_mb": buffer.tell() / 1e6}


def main() -> None:
    rows = {label: measure(section) for label, section in SETUPS}
    base = rows[SETUPS[0][0]]["median"]
    lines = [
        "# Search set-ups at 1,730 dimensions: cost per iteration (ask + tell) and checkpoint size",
        "",
        f"Command: `python benchmarks/bench_es.py`; machine: {cpu_model()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.1f}; date: {datetime.date.today()}. Ratios are within this one run; "
        f"{ITERATIONS} iterations after a warm-up, random objectives and measures.",
        "",
        "| set-up | median s per iteration | ratio vs first | max s | search pickle MB |",
        "| --- | --- | --- | --- | --- |",
    ]
    for label, row in rows.items():
        lines.append(f"| {label} | {row['median']:.4f} | {row['median'] / base:.1f}x | {row['max']:.3f} | {row['pickle_mb']:.1f} |")
    lines += [
        "",
        "configs/paper use the authors' set-up (full-covariance CMA-ES, 5 emitters x 20).",
        "Its cost per iteration stays far below one iteration's 100 map evaluations (each",
        "runs solvers for up to 5 x 20 s), so it is kept; its pickle holds five 1,730 x 1,730",
        "covariance matrices and eigenbases, written with every iteration's checkpoint.",
        "The quick configs keep sep-CMA-ES.",
    ]
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
