"""Benchmark: cost per map of every measure (32x32, 64x64) and of building the maze reference.

Run from the repository root:  python benchmarks/bench_measures.py
Writes benchmarks/results/measures.md.
"""

import datetime
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from services.instances import generate_even_instances  # noqa: E402
from services.measures import MEASURE_NAMES, MazeReference, generate_maze, make_measure  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "measures.md"
REPEATS = 3


def connected_random_map(size: int, density: float, seed: int) -> np.ndarray:
    """A random map with its small free pockets filled (what repair would give)."""
    from scipy import ndimage

    obstacles = np.random.default_rng(seed).random((size, size)) < density
    labels, _ = ndimage.label(~obstacles)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return obstacles | (labels != np.argmax(sizes))


def best_ms(function, *args) -> float:
    """Fastest of REPEATS runs in milliseconds (the machine is shared)."""
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        function(*args)
        times.append(time.perf_counter() - start)
    return 1000 * min(times)


def main() -> None:
    start = time.perf_counter()
    reference = MazeReference.generated()
    build_s = time.perf_counter() - start
    rng = np.random.default_rng(0)
    maps = {
        "random 32x32 (30 %)": connected_random_map(32, 0.3, 1),
        "maze 32x32 (w=1)": generate_maze(32, 1, rng),
        "random 64x64 (30 %)": connected_random_map(64, 0.3, 2),
        "maze 64x64 (w=1)": generate_maze(64, 1, rng),
        "maze 64x64 (w=2)": generate_maze(64, 2, rng),
    }
    rows = []
    for name in MEASURE_NAMES:
        measure = make_measure(name, reference)
        rows.append([name] + [f"{best_ms(measure, m):.1f}" for m in maps.values()])
    instance_row = ["instances: 150 agents x 5 (even)"] + [
        f"{best_ms(generate_even_instances, m, min(150, int((~m).sum()) // 2), 5, 0):.1f}"
        for m in maps.values()
    ]
    lines = [
        "# Measure cost per map",
        "",
        "Command: `python benchmarks/bench_measures.py` (from the repository root)",
        f"Date: {datetime.date.today().isoformat()}",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, {platform.processor() or 'cpu'},"
        f" Python {platform.python_version()}, numpy {np.__version__};"
        f" load average at start {os.getloadavg()[0]:.1f} (shared machine: numbers are upper bounds)",
        "",
        f"Maze reference build ({reference.description}): {build_s:.1f} s"
        " (once per process; with `cache_dir` once per machine).",
        "",
        f"Milliseconds per map, best of {REPEATS}:",
        "",
        "| measure | " + " | ".join(maps) + " |",
        "|---" * (len(maps) + 1) + "|",
    ]
    lines += ["| " + " | ".join(r) + " |" for r in rows + [instance_row]]
    lines += [
        "",
        "Free cells: " + ", ".join(f"{k}: {int((~m).sum())}" for k, m in maps.items()) + ".",
        "",
    ]
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
