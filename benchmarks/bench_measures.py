"""Benchmark: cost per map of every measure (32x32, 64x64) and of building the maze reference.

Run from the repository root:  python benchmarks/bench_measures.py
Writes benchmarks/results/measures.md. Betweenness and instance generation are also
timed in their pre-numba form (read from git at BASELINE_COMMIT) in the same process,
so the speed-ups are ratios measured under the same machine load.
"""

import datetime
import os
import platform
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from workers.instances import generate_even_instances, generate_far_band_instances  # noqa: E402
from workers.measures import MEASURE_NAMES, MazeReference, generate_maze, make_measure  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).resolve().parent / "results" / "measures.md"
REPEATS = 3
# Last commit with the scipy/numpy betweenness and all-pairs scipy Dijkstra instances.
BASELINE_COMMIT = "0afffa1"
BASELINE_REPEATS = 1  # the old code takes seconds per 64x64 map; once is enough


def connected_random_map(size: int, density: float, seed: int) -> np.ndarray:
    """A random map with its small free pockets filled (what repair would give)."""
    from scipy import ndimage

    obstacles = np.random.default_rng(seed).random((size, size)) < density
    labels, _ = ndimage.label(~obstacles)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return obstacles | (labels != np.argmax(sizes))


def best_ms(function, *args, repeats: int = REPEATS) -> float:
    """Fastest of ``repeats`` runs in CPU milliseconds of this process (the machine is shared)."""
    times = []
    for _ in range(repeats):
        start = time.process_time()
        function(*args)
        times.append(time.process_time() - start)
    return 1000 * min(times)


def baseline_module(name: str, path: str, rename: dict[str, str]) -> types.ModuleType | None:
    """Module ``path`` as of BASELINE_COMMIT, imported under ``name`` (None without git)."""
    try:
        source = subprocess.run(
            ["git", "show", f"{BASELINE_COMMIT}:{path}"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    for old, new in rename.items():
        source = source.replace(old, new)
    module = types.ModuleType(name)
    sys.modules[name] = module
    exec(compile(source, f"{BASELINE_COMMIT}:{path}", "exec"), module.__dict__)
    return module


def baselines() -> tuple[object, object] | None:
    """(betweenness_centrality, generate_even_instances) of BASELINE_COMMIT."""
    graphs = baseline_module("baseline_graphs", "services/measures/_graphs.py", {})
    rename = {"services.instances._graph": "baseline_instance_graph"}
    graph = baseline_module("baseline_instance_graph", "services/instances/_graph.py", rename)
    even = baseline_module("baseline_even", "services/instances/_even.py", rename)
    if graphs is None or graph is None or even is None:
        return None
    return graphs.betweenness_centrality, even.generate_even_instances


def first_call_s() -> float:
    """Wall time of the first calls in a process: numba compiles, or loads its disk cache."""
    from workers.measures import betweenness_centrality

    start = time.perf_counter()
    betweenness_centrality(np.zeros((3, 3), dtype=bool))
    generate_even_instances(np.zeros((4, 4), dtype=bool), 2, 1, 0)
    generate_far_band_instances(np.zeros((4, 4), dtype=bool), 2, 1, 0)
    return time.perf_counter() - start


def main() -> None:
    load = os.getloadavg()[0]
    jit_s = first_call_s()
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
    agents = {k: min(150, int((~m).sum()) // 2) for k, m in maps.items()}
    instance_ms = [best_ms(generate_even_instances, m, agents[k], 5, 0) for k, m in maps.items()]
    rows.append(["instances: 150 agents x 5 (even)"] + [f"{t:.1f}" for t in instance_ms])
    far_ms = [best_ms(generate_far_band_instances, m, agents[k], 5, 0) for k, m in maps.items()]
    rows.append(["instances: 150 agents x 5 (far-bands)"] + [f"{t:.1f}" for t in far_ms])
    rows.append(["far-bands / even"] + [f"{f / e:.2f}x" for f, e in zip(far_ms, instance_ms)])
    from workers.measures import betweenness_centrality

    between_ms = [best_ms(betweenness_centrality, m) for m in maps.values()]
    old = baselines()
    before = []
    if old is not None:
        old_between, old_instances = old
        old_b = [best_ms(old_between, m, repeats=BASELINE_REPEATS) for m in maps.values()]
        old_i = [
            best_ms(old_instances, m, agents[k], 5, 0, repeats=BASELINE_REPEATS) for k, m in maps.items()
        ]
        before = [
            [f"betweenness, before ({BASELINE_COMMIT})"] + [f"{t:.1f}" for t in old_b],
            ["betweenness speed-up"] + [f"{o / n:.1f}x" for o, n in zip(old_b, between_ms)],
            [f"instances, before ({BASELINE_COMMIT})"] + [f"{t:.1f}" for t in old_i],
            ["instances speed-up"] + [f"{o / n:.1f}x" for o, n in zip(old_i, instance_ms)],
        ]
    lines = [
        "# Measure cost per map",
        "",
        "Command: `python benchmarks/bench_measures.py` (from the repository root)",
        f"Date: {datetime.date.today().isoformat()}",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, {platform.processor() or 'cpu'},"
        f" Python {platform.python_version()}, numpy {np.__version__};"
        f" load average at start {load:.1f}, at end {os.getloadavg()[0]:.1f}"
        " (shared machine: numbers are upper bounds)",
        "",
        f"Maze reference build ({reference.description}): {build_s:.1f} s"
        " (once per process; with `cache_dir` once per machine).",
        f"First betweenness and instance calls in a process: {jit_s:.2f} s"
        " (numba compiles its kernels once, then loads them from `__pycache__`).",
        "",
        f"CPU milliseconds per map (this process), best of {REPEATS}; the pre-numba code of"
        f" commit {BASELINE_COMMIT}, timed in the same run, best of {BASELINE_REPEATS}:",
        "",
        "| measure | " + " | ".join(maps) + " |",
        "|---" * (len(maps) + 1) + "|",
    ]
    lines += ["| " + " | ".join(r) + " |" for r in rows + before]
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
