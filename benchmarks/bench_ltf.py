"""Benchmark of the Learn-to-Follow solver (ltf): time per step and per run, success rates; writes benchmarks/results/ltf.md.

Parts:
1. time per step for 150 agents on random-32-32-20 (random-1 scenario), split into the
   phases of a step, for FollowerLite (official weights) and Follower (official weights
   when given, else random weights with the official shapes), in the same process and
   with the same thread count, before (the planner, observation and network modules of
   BASELINE_COMMIT, read from git) and after; the network's FLOPs against this
   machine's FP32 matmul peak, measured in the same process;
2. start-up: one CLI process per instance against one batch process for a map's 5
   instances (the batch contract), CPU per instance and start-up as the outputs say;
3. FollowerLite success rates and CPU seconds per run, 150 agents, makespan limit 512:
   on the MAPF benchmark's 32x32 maps (random-1 scenario) and on the paper's released
   LTF maps (their 5 stored instances each); every run's paths pass mapf.validate_paths;
   runs per core-hour and the projected time of the paper's LTF experiment on 2 cores.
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
from mapf import SolverResult, read_map, read_scen, validate_paths  # noqa: E402
from workers import cpu_model  # noqa: E402

DEFAULT_DATA = REPO.parent / "shared" / "data"
DEFAULT_OUTPUT = REPO / "benchmarks" / "results" / "ltf.md"
AGENTS = 150
MAKESPAN = 512
BENCHMARK_MAPS = ["empty-32-32", "random-32-32-10", "random-32-32-20", "room-32-32-4", "maze-32-32-4", "maze-32-32-2"]
TIMING_MAP = "random-32-32-20"
PHASES = ("dynamic costs + guide paths", "observations", "network", "sampling", "collisions")
BASELINE_COMMIT = "c32f1bc"  # the last commit with the scipy planner and the contiguous-only network
PAPER_MAPS, PAPER_INSTANCES, CORES = 10_000, 5, 2


def baseline_module(name: str):
    """solvers/ltf/<name>.py as of BASELINE_COMMIT, imported under a private name (None without git)."""
    import types

    try:
        source = subprocess.run(["git", "show", f"{BASELINE_COMMIT}:solvers/ltf/{name}.py"], cwd=REPO,
                                capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    module = types.ModuleType(f"ltf_baseline{name}")
    exec(compile(source, f"{BASELINE_COMMIT}:{name}", "exec"), module.__dict__)
    return module


class BaselinePipeline:
    """The planner, observation builder, collision rule and network class of BASELINE_COMMIT (None without git)."""

    def __init__(self) -> None:
        modules = [baseline_module(n) for n in ("_guide", "_observation", "_collisions", "_network")]
        guide, observation, collisions, network = modules
        self.available = None not in modules
        self.planner = guide.GuidePlanner if self.available else None
        self.builder = observation.ObservationBuilder if self.available else None
        self.rule = collisions.SoftCollisionRule if self.available else None
        self._network = network

    def network(self, current: "ltf.FollowerNetwork") -> "ltf.FollowerNetwork":
        """The same weights in the baseline's network class."""
        return self._network.build_network(current.config, current.state_dict())


def follower_flops(config: FollowerConfig) -> int:
    """Multiply-adds x 2 of one agent's forward pass (convolutions, linear layer, GRU, head)."""
    side = 2 * config.network_input_radius + 1
    channels, cells = config.num_filters, side * side
    flops = 2 * 2 * channels * 9 * cells + config.num_res_blocks * 2 * (2 * channels * channels * 9 * cells)
    features = channels * cells
    if config.extra_fc:
        flops += 2 * features * config.hidden_size
        features = config.hidden_size
    if config.use_rnn:
        flops += 2 * 3 * config.rnn_size * (features + config.rnn_size)
        features = config.rnn_size
    return flops + 2 * features * ltf.NUM_ACTIONS


def matmul_peak_gflops(size: int = 1024, repeats: int = 12) -> float:
    """FP32 GFLOP/s of torch's square matmul at the current thread count, best of 3 rounds (CPU time)."""
    a, b = torch.randn(size, size), torch.randn(size, size)
    a @ b
    best = 0.0
    for _ in range(3):
        begin = time.process_time()
        for _ in range(repeats):
            a @ b
        best = max(best, 2 * size**3 * repeats / (time.process_time() - begin) / 1e9)
    return best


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
    trajectory: list = field(default_factory=list)

    def per_step_ms(self, phase: str | None = None) -> float:
        total = self.phases[phase] if phase else sum(self.phases.values())
        return 1000 * total / max(self.steps, 1)


def timed_steps(network: ltf.FollowerNetwork, obstacles: np.ndarray, starts: np.ndarray, goals: np.ndarray,
                steps: int, seed: int, planner_class=GuidePlanner, builder_class=ObservationBuilder,
                rule_class=SoftCollisionRule) -> StepTiming:
    """The loop of FollowerSolver.solve with a CPU timer around each phase."""
    FollowerSolver(network).warm_up()  # compiled kernels: start-up, not steps
    timing = StepTiming()
    clock = time.process_time
    begin = clock()
    config = network.config
    planner = planner_class(obstacles, goals, config.obs_radius, config.use_static_cost, config.use_dynamic_cost)
    builder = builder_class(obstacles, config.obs_radius, config.network_input_radius)
    rule = rule_class(obstacles)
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
        timing.trajectory.append(positions.copy())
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


def phase_table(timings: dict[str, StepTiming], columns: list[str]) -> list[str]:
    """Markdown rows: ms per step of each phase, totals and the outside/network ratio per column."""
    rows = ["| phase (ms per step) | " + " | ".join(columns) + " |", "| --- |" + " --- |" * len(columns)]
    for phase in PHASES:
        rows.append(f"| {phase} | " + " | ".join(f"{timings[c].per_step_ms(phase):.2f}" for c in columns) + " |")
    rows.append("| **total per step** | " + " | ".join(f"**{timings[c].per_step_ms():.2f}**" for c in columns) + " |")
    rows.append("| outside the network / network | " + " | ".join(
        f"{(timings[c].per_step_ms() - timings[c].per_step_ms('network')) / timings[c].per_step_ms('network'):.2f}"
        for c in columns) + " |")
    rows.append("| agents moving per step (mean) | " + " | ".join(
        f"{timings[c].agent_steps / max(timings[c].steps, 1):.0f}" for c in columns) + " |")
    rows.append("| setup per run (static costs, s) | " + " | ".join(f"{timings[c].setup:.3f}" for c in columns) + " |")
    return rows


def cli_batch(map_path: Path, scens: list[Path], weights: Path, threads: int, agents: int, makespan: int,
              seed: int) -> tuple[float, list[SolverResult]]:
    """One CLI process for ``scens`` (the batch contract): its OS CPU seconds and its outputs."""
    with tempfile.TemporaryDirectory() as work:
        args = [sys.executable, "-m", "ltf.cli", "--map", str(map_path), "--agents", str(agents), "--time-limit", "600",
                "--makespan-limit", str(makespan), "--weights", str(weights), "--threads", str(threads)]
        for index, scen in enumerate(scens):
            args += ["--scen", str(scen), "--output", f"{work}/out{index}.json", "--seed", str(seed)]
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO / "solvers"), str(REPO)]))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run(args, check=True, capture_output=True, env=env)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        results = [SolverResult.model_validate_json(Path(f"{work}/out{i}.json").read_text()) for i in range(len(scens))]
    return (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime), results


def machine() -> str:
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    return (f"{cpu_model()}, {os.cpu_count()} logical CPUs (shared; load average {load} at the start), "
            f"Python {platform.python_version()}, torch {torch.__version__}")


def run_table(runs: list[Run]) -> list[str]:
    lines = ["| instance | SR | solved | SoC | steps | CPU s | paths valid |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in runs:
        lines.append(f"| {r.label} | {r.success_rate:.3f} | {'yes' if r.solved else 'no'} | {r.soc if r.soc is not None else '-'} "
                     f"| {r.steps} | {r.cpu_seconds:.2f} | {'yes' if r.valid else 'NO'} |")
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
    baseline = BaselinePipeline()
    work = Path(tempfile.mkdtemp(prefix="bench_ltf_"))
    obstacles, starts, goals, map_path, scen_path = benchmark_instance(args.data, TIMING_MAP, "random-1", work)

    out = ["# Learn-to-Follow (ltf) benchmark", "",
           f"- command: `{shlex.join(['python', *sys.argv])}`",
           f"- machine: {machine()}",
           f"- date: {datetime.datetime.now().astimezone().isoformat(timespec='seconds')}",
           f"- torch threads: {args.threads}; CPU time from `time.process_time()` in this process; "
           f"\"before\" = the planner, observation, collision and network modules of commit {BASELINE_COMMIT} "
           "(scipy planner), timed in the same process", ""]

    print("timing steps ...", flush=True)
    timings, columns = {}, []
    for name, network in (("FollowerLite", lite), ("Follower", full)):
        if baseline.available:
            timings[f"{name} before"] = timed_steps(baseline.network(network), obstacles, starts, goals,
                                                    args.timing_steps, args.seed, baseline.planner, baseline.builder,
                                                    baseline.rule)
            columns.append(f"{name} before")
        timings[f"{name} after"] = timed_steps(network, obstacles, starts, goals, args.timing_steps, args.seed)
        columns.append(f"{name} after")
    same = {name: all(np.array_equal(a, b) for a, b in zip(timings[f"{name} before"].trajectory,
                                                          timings[f"{name} after"].trajectory))
            for name in ("FollowerLite", "Follower") if baseline.available}
    peak = matmul_peak_gflops()
    out += [f"## 1. Time per step, {AGENTS} agents, {TIMING_MAP} (random-1), first {args.timing_steps} steps", "",
            f"Follower: {full_source}. FollowerLite: official weights. Same instance, same process, same seed.", "",
            *phase_table(timings, columns)]
    if same:
        out += ["", "Same trajectories before and after: " + ", ".join(
            f"{name} {'yes' if ok else 'NO'}" for name, ok in same.items()) + "."]
    flops = follower_flops(full.config)
    net_ms = timings["Follower after"].per_step_ms("network")
    moving = timings["Follower after"].agent_steps / max(timings["Follower after"].steps, 1)
    achieved = flops * moving / (net_ms / 1000) / 1e9
    out += ["", f"Follower network: {flops / 1e6:.1f} MFLOP per agent and step, {moving:.0f} agents: "
            f"{achieved:.1f} GFLOP/s against this process's FP32 matmul peak of {peak:.1f} GFLOP/s "
            f"(torch 1024x1024 matmul, {args.threads} thread(s), best of 3): **{peak / achieved:.2f}x** the time "
            f"the FLOPs need at peak (goal: <= 1.5x)."]
    if baseline.available:
        before_ms = timings["Follower before"].per_step_ms("network")
        out.append(f"Before (contiguous layout): {before_ms:.1f} ms, {peak / (flops * moving / (before_ms / 1000) / 1e9):.2f}x.")
    out.append("")

    print("timing a hard map ...", flush=True)
    hard = args.data / "qdmapper-released" / "LTF" / "0_52.json"
    if hard.is_file():
        hard_obstacles, hard_instances = released_instances(hard)
        hard_starts, hard_goals = hard_instances[0]
        hard_timings = {"FollowerLite after": timed_steps(lite, hard_obstacles, hard_starts, hard_goals, MAKESPAN,
                                                          args.seed)}
        hard_columns = ["FollowerLite after"]
        if baseline.available:
            hard_timings["FollowerLite before"] = timed_steps(baseline.network(lite), hard_obstacles, hard_starts,
                                                              hard_goals, MAKESPAN, args.seed, baseline.planner,
                                                              baseline.builder, baseline.rule)
            hard_columns.insert(0, "FollowerLite before")
        out += [f"### 1b. The same split over a whole run on a hard map: released LTF map 0_52, instance 0, "
                f"{MAKESPAN} steps", "",
                "Most agents stay jammed, so sightings make most cached paths dearer every step and nearly every "
                "moving agent searches anew, over a wider region.", "", *phase_table(hard_timings, hard_columns), ""]

    print("start-up ...", flush=True)
    scens = []
    for index in range(PAPER_INSTANCES):
        _, _, _, _, scen = benchmark_instance(args.data, TIMING_MAP, f"random-{index + 1}", work)
        scens.append(scen)
    single_cpu, single = cli_batch(map_path, scens[:1], lite_weights, args.threads, AGENTS, 64, args.seed)
    batch_cpu, batch = cli_batch(map_path, scens, lite_weights, args.threads, AGENTS, 64, args.seed)
    instance_cpu = [r.cpu_seconds for r in batch]
    out += ["## 2. Start-up: one process per instance against one per map", "",
            f"FollowerLite, {AGENTS} agents, {TIMING_MAP} random-1..{PAPER_INSTANCES}, makespan limit 64, through "
            "`python -m ltf.cli` (OS CPU of the child process; the outputs' own figures):", "",
            "| run | process CPU s | startup_cpu_seconds | instances' cpu_seconds | unaccounted |",
            "| --- | --- | --- | --- | --- |",
            f"| 1 instance | {single_cpu:.2f} | {single[0].startup_cpu_seconds:.2f} | {single[0].cpu_seconds:.2f} "
            f"| {single_cpu - single[0].startup_cpu_seconds - single[0].cpu_seconds:.2f} |",
            f"| {PAPER_INSTANCES} instances, one process | {batch_cpu:.2f} | {batch[0].startup_cpu_seconds:.2f} "
            f"| {' + '.join(f'{c:.2f}' for c in instance_cpu)} "
            f"| {batch_cpu - batch[0].startup_cpu_seconds - sum(instance_cpu):.2f} |", "",
            f"Start-up is paid once per map instead of {PAPER_INSTANCES} times: {PAPER_INSTANCES} single processes "
            f"would cost about {PAPER_INSTANCES * single[0].startup_cpu_seconds:.1f} CPU s of start-up, the batch "
            f"{batch[0].startup_cpu_seconds:.1f}. (\"unaccounted\": writing outputs and exiting.)", ""]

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
        mean_run = float(np.mean([r.cpu_seconds for r in all_released]))
        per_map = batch[0].startup_cpu_seconds + PAPER_INSTANCES * mean_run
        hours = PAPER_MAPS * per_map / CORES / 3600
        out += [f"## 3. FollowerLite success, {AGENTS} agents, makespan limit {MAKESPAN}, seed {args.seed}", "",
                "SR = fraction of agents at their goal at the end; solved = all of them. Agents stop at their first "
                "goal and stay there (classical MAPF, as in the paper).", "",
                "| set | runs | mean SR | solved | mean CPU s | median CPU s | max CPU s | paths valid |",
                "| --- | --- | --- | --- | --- | --- | --- | --- |",
                summary_line("MAPF benchmark 32x32 (random-1)", bench_runs),
                summary_line("released LTF maps (stored instances)", all_released), "",
                f"**Runs per core-hour** on the released LTF maps (the hard case: most runs go to {MAKESPAN} steps): "
                f"{3600 / (mean_run + batch[0].startup_cpu_seconds / PAPER_INSTANCES):.0f} "
                f"({mean_run:.2f} CPU s per run plus start-up {batch[0].startup_cpu_seconds:.2f} s per map of "
                f"{PAPER_INSTANCES}).", "",
                f"**Projected paper-size LTF experiment** ({PAPER_MAPS:,} maps x {PAPER_INSTANCES} instances, "
                f"FollowerLite, {CORES} cores, LTF runs only): {PAPER_MAPS:,} x {per_map:.1f} CPU s / {CORES} = "
                f"**{hours:.1f} h** (before: 10,000 x (5 x (10.2 + 2.45)) / 2 = 87.8 h from the previous report's "
                "means). Follower (the full model) costs its network time per step on top "
                f"({timings['Follower after'].per_step_ms('network'):.0f} ms per step with {moving:.0f} agents).", "",
                "### MAPF benchmark maps", "", *run_table(bench_runs), "",
                "### Released LTF maps (the paper's hard maps for LTF), per map", "",
                "| map | obstacles | mean SR | solved of 5 | mean CPU s |", "| --- | --- | --- | --- | --- |"]
        for stem, runs in released_runs.items():
            obs, _ = released_instances(args.data / "qdmapper-released" / "LTF" / f"{stem}.json")
            out.append(f"| {stem} | {int(obs.sum())} | {np.mean([r.success_rate for r in runs]):.3f} "
                       f"| {sum(r.solved for r in runs)} | {np.mean([r.cpu_seconds for r in runs]):.2f} |")
        out += ["", "### Released LTF maps, per instance", "", *run_table(all_released), ""]

    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text("\n".join(out) + "\n")
    print(f"wrote {args.output}")

if __name__ == "__main__":
    main()
