"""Benchmark of the Learn-to-Follow solver (ltf): time per step and per run, success rates; writes benchmarks/results/ltf.md.

Parts:
1. time per step for 150 agents on random-32-32-20 (random-1 scenario), split into the
   phases of a step, for FollowerLite (official weights) and Follower (official weights
   when given, else random weights with the official shapes), in the same process and
   with the same thread count; the network cost of Follower as a ratio of FollowerLite's;
2. the solver's start-up as a subprocess (torch import, checkpoint loading);
3. FollowerLite success rates and CPU seconds per run, 150 agents, makespan limit 512:
   on the MAPF benchmark's 32x32 maps (random-1 scenario) and on the paper's released
   LTF maps (their 5 stored instances each); every run's paths pass mapf.validate_paths.
"""

import argparse
import datetime
import json
import os
import platform
import resource
import shlex
import subprocess
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "solvers")]

import ltf  # noqa: E402
from ltf import FollowerConfig, FollowerSolver, GuidePlanner, ObservationBuilder, SoftCollisionRule  # noqa: E402
from mapf import read_map, read_scen, validate_paths  # noqa: E402

DEFAULT_DATA = REPO.parent / "shared" / "data"
DEFAULT_OUTPUT = REPO / "benchmarks" / "results" / "ltf.md"
AGENTS = 150
MAKESPAN = 512
BENCHMARK_MAPS = ["empty-32-32", "random-32-32-10", "random-32-32-20", "room-32-32-4", "maze-32-32-4", "maze-32-32-2"]
TIMING_MAP = "random-32-32-20"
PHASES = ("dynamic costs + guide paths", "observations", "network", "sampling", "collisions")


def benchmark_instance(data: Path, name: str, scen: str, work: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, Path, Path]:
    """Map and first AGENTS rows of a benchmark scenario, extracted into ``work``."""
    with zipfile.ZipFile(data / "mapf-benchmark" / f"{name}.zip") as bundle:
        members = {Path(member).name: member for member in bundle.namelist()}
        paths = []
        for wanted in (f"{name}.map", f"{name}-{scen}.scen"):
            target = work / wanted
            target.write_bytes(bundle.read(members[wanted]))
            paths.append(target)
    obstacles = read_map(paths[0])
    entries = read_scen(paths[1])[:AGENTS]
    return obstacles, np.array([e.start for e in entries]), np.array([e.goal for e in entries]), paths[0], paths[1]


def released_instances(path: Path) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
    """A released map and its stored (starts, goals) instances in (row, col)."""
    record = json.loads(path.read_text())
    obstacles = np.array([[c == "@" for c in row] for row in record["layout"]], dtype=bool)
    width = record["n_col"]
    instances = [
        (np.array([divmod(s, width) for s in starts[:AGENTS]]), np.array([divmod(g, width) for g in goals[:AGENTS]]))
        for starts, goals in zip(record["start"], record["goal"])
    ]
    return obstacles, instances


def follower_network(data: Path, weights: Path | None) -> tuple[ltf.FollowerNetwork, str]:
    """Follower with official weights when given, else random weights of the official shapes."""
    if weights is not None:
        return ltf.load_network(ltf.load_weights(weights)), f"official weights ({weights})"
    config = FollowerConfig.from_dict(json.loads((data / "ltf" / "follower" / "config.json").read_text()))
    torch.manual_seed(0)
    network = ltf.FollowerNetwork(config)
    return ltf.build_network(config, network.state_dict()), "random weights, official shapes"


@dataclass
class StepTiming:
    """CPU seconds per phase over the timed steps."""

    setup: float = 0.0
    phases: dict[str, float] = field(default_factory=lambda: dict.fromkeys(PHASES, 0.0))
    steps: int = 0
    agent_steps: int = 0

    def per_step_ms(self, phase: str | None = None) -> float:
        total = self.phases[phase] if phase else sum(self.phases.values())
        return 1000 * total / max(self.steps, 1)


def timed_steps(network: ltf.FollowerNetwork, obstacles: np.ndarray, starts: np.ndarray, goals: np.ndarray,
                steps: int, seed: int) -> StepTiming:
    """The loop of FollowerSolver.solve with a CPU timer around each phase."""
    timing = StepTiming()
    clock = time.process_time
    begin = clock()
    config = network.config
    planner = GuidePlanner(obstacles, goals, config.obs_radius, config.use_static_cost, config.use_dynamic_cost)
    builder = ObservationBuilder(obstacles, config.obs_radius, config.network_input_radius)
    rule = SoftCollisionRule(obstacles)
    sampler = ltf.ActionSampler(seed)
    hidden = network.initial_hidden(len(starts))
    timing.setup = clock() - begin
    positions = starts.copy()
    at_goal = (positions == goals).all(axis=1)
    for _ in range(steps):
        moving = np.flatnonzero(~at_goal)
        if not len(moving):
            break
        marks = [clock()]
        planner.observe(positions, moving)
        paths = planner.plan(positions, moving)
        marks.append(clock())
        batch = torch.from_numpy(builder.build(positions, moving, paths))
        marks.append(clock())
        with torch.inference_mode():
            logits, new_hidden = network(batch, hidden[moving])
            hidden[moving] = new_hidden
        marks.append(clock())
        actions = np.zeros(len(positions), dtype=np.int64)
        actions[moving] = sampler.sample(logits).numpy()
        marks.append(clock())
        positions = rule.step(positions, actions)
        at_goal |= (positions == goals).all(axis=1)
        marks.append(clock())
        for phase, start, end in zip(PHASES, marks, marks[1:]):
            timing.phases[phase] += end - start
        timing.steps += 1
        timing.agent_steps += len(moving)
    return timing


@dataclass
class Run:
    label: str
    success_rate: float
    solved: bool
    soc: int | None
    steps: int
    cpu_seconds: float
    valid: bool


def solve_and_check(solver: FollowerSolver, label: str, obstacles: np.ndarray, starts: np.ndarray,
                    goals: np.ndarray, seed: int) -> Run:
    begin = time.process_time()
    episode = solver.solve(obstacles, starts, goals, MAKESPAN, seed)
    cpu = time.process_time() - begin
    report = validate_paths(obstacles, [tuple(s) for s in starts], [tuple(g) for g in goals], episode.paths())
    ok = report.valid and report.agents_at_goal == episode.agents_at_goal and report.soc == episode.soc
    return Run(label, episode.success_rate, episode.status == "solved", episode.soc, episode.steps, cpu, ok)


def startup_cost(map_path: Path, scen_path: Path, weights: Path, threads: int) -> tuple[float, float]:
    """OS-measured CPU and wall seconds of one CLI run with 1 agent and makespan 0."""
    with tempfile.TemporaryDirectory() as work:
        args = [sys.executable, "-m", "ltf.cli", "--map", str(map_path), "--scen", str(scen_path), "--agents", "1",
                "--time-limit", "60", "--makespan-limit", "0", "--seed", "0", "--output", f"{work}/out.json",
                "--weights", str(weights), "--threads", str(threads)]
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO / "solvers"), str(REPO)]))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        wall = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True, env=env)
        wall = time.perf_counter() - wall
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime), wall


def machine() -> str:
    cpu = platform.processor() or "unknown CPU"
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip()
            break
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    return (f"{cpu}, {os.cpu_count()} logical CPUs (shared; load average {load}), "
            f"Python {platform.python_version()}, torch {torch.__version__}")


def run_table(runs: list[Run]) -> list[str]:
    lines = ["| instance | SR | solved | SoC | steps | CPU s | paths valid |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in runs:
        lines.append(f"| {r.label} | {r.success_rate:.3f} | {'yes' if r.solved else 'no'} | {r.soc if r.soc is not None else '-'} "
                     f"| {r.steps} | {r.cpu_seconds:.1f} | {'yes' if r.valid else 'NO'} |")
    return lines


def summary_line(name: str, runs: list[Run]) -> str:
    return (f"| {name} | {len(runs)} | {np.mean([r.success_rate for r in runs]):.3f} | {sum(r.solved for r in runs)} "
            f"| {np.mean([r.cpu_seconds for r in runs]):.1f} | {np.median([r.cpu_seconds for r in runs]):.1f} "
            f"| {max(r.cpu_seconds for r in runs):.1f} | {'all' if all(r.valid for r in runs) else 'NOT ALL'} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT)
    parser.add_argument("--follower-weights", type=Path, default=None, help="official Follower weights dir, if any")
    parser.add_argument("--timing-steps", type=int, default=16)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--skip-success", action="store_true", help="only the timing parts")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    lite_weights = args.data / "ltf" / "follower-lite"
    lite = ltf.load_network(ltf.load_weights(lite_weights))
    full, full_source = follower_network(args.data, args.follower_weights)
    work = Path(tempfile.mkdtemp(prefix="bench_ltf_"))
    obstacles, starts, goals, map_path, scen_path = benchmark_instance(args.data, TIMING_MAP, "random-1", work)

    out = [f"# Learn-to-Follow (ltf) benchmark", "",
           f"- command: `{shlex.join(['python', *sys.argv])}`",
           f"- machine: {machine()}",
           f"- date: {datetime.datetime.now().astimezone().isoformat(timespec='seconds')}",
           f"- torch threads: {args.threads}; CPU time from `time.process_time()` in this process", ""]

    print("timing steps ...", flush=True)
    timings = {}
    for name, network in (("FollowerLite", lite), ("Follower", full)):
        timings[name] = timed_steps(network, obstacles, starts, goals, args.timing_steps, args.seed)
    out += [f"## 1. Time per step, {AGENTS} agents, {TIMING_MAP} (random-1), first {args.timing_steps} steps", "",
            f"Follower: {full_source}. FollowerLite: official weights. Same instance, same process.", "",
            "| phase (ms per step) | FollowerLite | Follower |", "| --- | --- | --- |"]
    for phase in PHASES:
        out.append(f"| {phase} | {timings['FollowerLite'].per_step_ms(phase):.1f} | {timings['Follower'].per_step_ms(phase):.1f} |")
    out.append(f"| **total per step** | **{timings['FollowerLite'].per_step_ms():.1f}** | **{timings['Follower'].per_step_ms():.1f}** |")
    out.append(f"| agents moving per step (mean) | {timings['FollowerLite'].agent_steps / max(timings['FollowerLite'].steps, 1):.0f} "
               f"| {timings['Follower'].agent_steps / max(timings['Follower'].steps, 1):.0f} |")
    out.append(f"| setup per run (static costs, s) | {timings['FollowerLite'].setup:.2f} | {timings['Follower'].setup:.2f} |")
    ratio = timings["Follower"].per_step_ms("network") / max(timings["FollowerLite"].per_step_ms("network"), 1e-9)
    worst = timings["Follower"].setup + MAKESPAN * timings["Follower"].per_step_ms() / 1000
    out += ["", f"Network time per step, Follower / FollowerLite: **{ratio:.0f}x**. A Follower run in which all "
            f"{AGENTS} agents keep moving for {MAKESPAN} steps (the worst case) would take about "
            f"**{worst:.0f} CPU s** (extrapolated from the per-step time; FollowerLite's measured runs are in part 3).", ""]

    cpu, wall = startup_cost(map_path, scen_path, lite_weights, args.threads)
    out += ["## 2. Start-up of the solver process", "",
            f"`python -m ltf.cli` (FollowerLite, 1 agent, makespan limit 0): {cpu:.2f} CPU s, {wall:.2f} s wall "
            "(torch import and checkpoint loading; counted by the worker's OS measurement and by the solver's own "
            "CPU deadline).", ""]

    if not args.skip_success:
        solver = FollowerSolver(lite)
        bench_runs = []
        for name in BENCHMARK_MAPS:
            print(f"benchmark {name} ...", flush=True)
            obs, s, g, _, _ = benchmark_instance(args.data, name, "random-1", work)
            bench_runs.append(solve_and_check(solver, f"{name} random-1", obs, s, g, args.seed))
        released_runs: dict[str, list[Run]] = {}
        for path in sorted((args.data / "qdmapper-released" / "LTF").glob("*.json")):
            print(f"released {path.name} ...", flush=True)
            obs, instances = released_instances(path)
            released_runs[path.stem] = [solve_and_check(solver, f"{path.stem} #{i}", obs, s, g, args.seed)
                                        for i, (s, g) in enumerate(instances)]
        all_released = [r for runs in released_runs.values() for r in runs]
        out += [f"## 3. FollowerLite success, {AGENTS} agents, makespan limit {MAKESPAN}, seed {args.seed}", "",
                "SR = fraction of agents at their goal at the end; solved = all of them. Agents stop at their first "
                "goal and stay there (classical MAPF, as in the paper).", "",
                "| set | runs | mean SR | solved | mean CPU s | median CPU s | max CPU s | paths valid |",
                "| --- | --- | --- | --- | --- | --- | --- | --- |",
                summary_line("MAPF benchmark 32x32 (random-1)", bench_runs),
                summary_line("released LTF maps (stored instances)", all_released), "",
                "### MAPF benchmark maps", "", *run_table(bench_runs), "",
                "### Released LTF maps (the paper's hard maps for LTF), per map", "",
                "| map | obstacles | mean SR | solved of 5 | mean CPU s |", "| --- | --- | --- | --- | --- |"]
        for stem, runs in released_runs.items():
            obs, _ = released_instances(args.data / "qdmapper-released" / "LTF" / f"{stem}.json")
            out.append(f"| {stem} | {int(obs.sum())} | {np.mean([r.success_rate for r in runs]):.3f} "
                       f"| {sum(r.solved for r in runs)} | {np.mean([r.cpu_seconds for r in runs]):.1f} |")
        out += ["", "### Released LTF maps, per instance", "", *run_table(all_released), ""]

    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text("\n".join(out) + "\n")
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
