"""Runs every small config (configs/quick*.yaml) to completion through the coordinator's code path."""

import argparse
import datetime
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from services import Coordinator, Settings, load_config  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "small_configs.md"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("configs", nargs="*", type=Path, default=sorted((REPO / "configs").glob("quick*.yaml")))
    parser.add_argument("--ltf-weights", type=Path, default=REPO.parent / "shared" / "data" / "ltf" / "follower-lite")
    args = parser.parse_args()
    lines = [
        "# Small configs run to completion",
        "",
        f"Command: `python benchmarks/bench_small_configs.py`; machine: {platform.machine()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.1f} at start; date: {datetime.date.today()}. Each config goes through "
        "`Coordinator.submit` and the experiment runner, the code path behind POST /experiments. LTF uses FollowerLite.",
        "",
        "| config | status | maps | seconds | maps/s | coverage | QD score | best objective |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    with tempfile.TemporaryDirectory() as data:
        settings = Settings(data_dir=Path(data), ltf_weights=args.ltf_weights if args.ltf_weights.is_dir() else None)
        coordinator = Coordinator(settings)
        for path in args.configs:
            config = load_config(path)
            start = time.perf_counter()
            row = coordinator.run_in_process(config, export=False)
            seconds = time.perf_counter() - start
            best = f"{row.best_objective:.4g}" if row.best_objective is not None else "-"
            lines.append(
                f"| {path.name} | {row.status.value} | {row.evaluations_done} | {seconds:.0f} | {row.evaluations_done / seconds:.2f} "
                f"| {row.coverage:.3f} | {row.qd_score:.4g} | {best} |"
            )
            print(lines[-1], flush=True)
            RESULTS.write_text("\n".join(lines) + "\n")  # after each config, so a cut-short run keeps its rows
    lines.append(f"\nLoad average at the end: {os.getloadavg()[0]:.1f}.")
    RESULTS.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
