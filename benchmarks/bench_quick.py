"""End-to-end throughput of `qdmapper run` (Ray start-up included): maps per core-second, stage shares, utilisation.

Runs ``configs/quick.yaml`` and then the paper's PIBT setting (``configs/paper/pibt.yaml``
cut to ``--paper-maps`` maps) as a user does, one ``qdmapper run`` process each, and
reads the stored evaluations (``services.Store``) for where the workers' time went. Utilisation is the
workers' stage time over wall time x cores; the paper's rate is 10,000 PIBT maps in
6-7 h on 64 cores (about 0.007 maps per core-second).
"""

import argparse
import datetime
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from services import JobStatus, Store  # noqa: E402
from workers import cpu_model, current_environment, source_label  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "quick.md"
STAGES = ("repair", "instances", "solve", "measures")
PAPER_RATE = 10_000 / (6.5 * 3600 * 64)  # maps per core-second


def run_config(config: dict, cores: int) -> dict:
    """Run one config with `qdmapper run` in a fresh data folder; its figures."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "config.yaml"
        path.write_text(yaml.safe_dump(config))
        env = dict(os.environ, QDMAPPER_NUM_CPUS=str(cores))
        started_at = datetime.datetime.now(datetime.timezone.utc).replace(tzinfo=None)  # stored times are naive UTC
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "api.cli", "run", str(path), "--data-dir", folder],
                              cwd=REPO, env=env, capture_output=True, text=True)  # fmt: skip
        wall = time.perf_counter() - start
        if done.returncode != 0:
            raise SystemExit(f"qdmapper run failed ({done.returncode}): {done.stderr[-2000:]}")
        store = Store(f"sqlite:///{Path(folder) / 'qdmapper.db'}")
        (experiment,) = store.experiments()
        rows = store.evaluations(experiment.id)
        store.engine.dispose()
    stage = {key: float(sum(row.timings.get(key, 0.0) for row in rows)) for key in STAGES}
    repairs = np.array([row.repair["seconds"] for row in rows if "seconds" in row.repair], dtype=np.float64)
    proved = [bool(row.repair["optimal"]) for row in rows if "optimal" in row.repair]
    # Stored times are naive UTC (SQLite keeps no zone).
    stamps = sorted(row.created_at.replace(tzinfo=None) for row in rows)
    return {
        "status": JobStatus(experiment.status).value, "error": experiment.error, "maps": len(rows),
        "succeeded": sum(row.success for row in rows), "system_failures": sum(row.system_failure for row in rows),
        "wall": wall, "stage": stage,
        "evaluating": (stamps[-1] - stamps[0]).total_seconds() if len(stamps) > 1 else 0.0,
        "before_first": (stamps[0] - started_at).total_seconds() if stamps else wall,
        "repair_median": float(np.median(repairs)), "repair_p99": float(np.percentile(repairs, 99)),
        "repair_max": float(repairs.max()), "optimal": float(np.mean(proved)),
    }  # fmt: skip


def report(name: str, command_config: str, figures: dict, cores: int) -> list[str]:
    """Markdown lines for one run."""
    total = sum(figures["stage"].values())
    rate = figures["maps"] / (figures["wall"] * cores)
    lines = [
        f"## {name}",
        "",
        f"Config: `{command_config}`; status {figures['status']}{(' (' + figures['error'] + ')') if figures['error'] else ''}.",
        "",
        f"- maps: {figures['maps']} ({figures['succeeded']} succeeded, {figures['system_failures']} system failures) "
        f"in {figures['wall']:.1f} s wall, Ray start-up and interpreter included "
        f"(first to last stored map: {figures['evaluating']:.1f} s)",
        f"- **maps per core-second: {rate:.3f}** ({figures['maps'] / figures['wall']:.2f} maps/s on {cores} cores); "
        f"**{rate / PAPER_RATE:.0f}x the paper's rate** ({PAPER_RATE:.4f})",
        f"- workers' utilisation: {total / (figures['wall'] * cores):.1%} of wall x cores "
        f"({total:.1f} of {figures['wall'] * cores:.1f} core-seconds in the stages); "
        f"{total / (max(figures['evaluating'], 1e-9) * cores):.1%} from the first stored map to the last",
        f"- wall time: {figures['before_first']:.1f} s to the first stored map (interpreter, imports, Ray start-up, "
        f"workers' start, the first map), {figures['evaluating']:.1f} s evaluating, "
        f"{figures['wall'] - figures['before_first'] - figures['evaluating']:.1f} s after the last (results export, Ray shutdown)",
        "- stage shares of the workers' time: "
        + ", ".join(f"{key} {value / total:.1%} ({value / figures['maps'] * 1000:.0f} ms/map)" for key, value in figures["stage"].items()),
        f"- repair seconds: median {figures['repair_median']:.4f}, p99 {figures['repair_p99']:.3f}, "
        f"max {figures['repair_max']:.3f}; proved optimal {figures['optimal']:.1%}",
        "",
    ]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--config", default="configs/quick.yaml")
    parser.add_argument("--paper-config", default="configs/paper/pibt.yaml")
    parser.add_argument("--paper-maps", type=int, default=1000, help="maps of the paper setting (0: skip it)")
    parser.add_argument("--cores", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    load_before = os.getloadavg()
    commit = source_label(current_environment().record)
    runs = [(f"`{args.config}`", args.config, yaml.safe_load((REPO / args.config).read_text()))]
    if args.paper_maps:
        paper = yaml.safe_load((REPO / args.paper_config).read_text())
        paper["search"]["evaluations"] = args.paper_maps
        runs.append((f"the paper's PIBT setting, {args.paper_maps} maps", f"{args.paper_config} with evaluations {args.paper_maps}", paper))
    lines = [
        "# End-to-end throughput (`qdmapper run`)",
        "",
        f"Command: `python benchmarks/bench_quick.py --config {args.config} --paper-maps {args.paper_maps}`; "
        f"commit {commit}; machine: {cpu_model()}, {args.cores} cores; date: {datetime.date.today()}; "
        f"load average before {load_before[0]:.2f}.",
        "",
    ]
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    for name, described, config in runs:
        figures = run_config(config, args.cores)
        lines += report(name, described, figures, args.cores)
        print("\n".join(lines[-10:]), flush=True)
        # Written after each run, so a long paper run leaves the quick figures behind.
        load = os.getloadavg()
        RESULTS.write_text("\n".join(lines + [f"Load average after it: {load[0]:.2f} (1 min), {load[1]:.2f} (5 min)."]) + "\n")
    print(f"written to {RESULTS}")


if __name__ == "__main__":
    main()
