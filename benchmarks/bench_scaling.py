"""How it scales: one Ray node of 2 CPUs against two of 1 CPU, a 64-core schedule simulation, cost per map by size and agents.

1. The same experiment (configs/quick.yaml, fewer evaluations) on a one-node cluster
   of 2 CPUs and on a two-node cluster of 1 CPU each (ray.cluster_utils.Cluster on
   this machine, loopback, token on), joined as a coordinator joins any cluster:
   maps per core-second of the evaluation phase, and the evaluations of each node.
2. A simulation of a 64-core cluster fed by CMA-MAE (5 emitters x 10 maps), with map
   times drawn from the stored timings (``evaluations.timings_json``) of run 1: the
   per-iteration barrier (every map of an iteration in before the next is asked)
   against per-emitter ask/tell (an emitter asks again as soon as its own batch is
   in), for one experiment and for several sharing the cluster.
3. The worker's cost per map (repair, instances, solve, measures) in this process, as
   the map grows (16, 32, 64, 128 square) and as the agents grow on 32 x 32.
"""

import argparse
import datetime
import heapq
import json
import os
import sqlite3
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from services import BUILTIN_ALGORITHMS, AlgorithmRegistry, Coordinator, ExperimentConfig, Settings, build_evaluation_spec, load_config  # noqa: E402
from services._cluster import DriverFlags  # noqa: E402
from services._reaper import descendants, reap, start_ticks  # noqa: E402
from services.generator import NCAGenerator, seed_map  # noqa: E402
from workers import cpu_model, current_environment, evaluate_map, source_label  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "scaling.md"
STAGES = ("repair", "instances", "solve", "measures")
SIZE_AGENTS = 50  # the size sweep's agents: as many as a 16 x 16 map at 70 % obstacles holds (77 free cells)


def run_on_cluster(config: ExperimentConfig, node_cpus: list[int]) -> dict:
    """Run ``config`` on a fresh loopback cluster of nodes with these CPU counts; figures of the run."""
    import ray
    from ray.cluster_utils import Cluster

    with DriverFlags(loopback=True):
        cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": node_cpus[0], "include_dashboard": False})
        for cpus in node_cpus[1:]:
            cluster.add_node(num_cpus=cpus)
        cluster.wait_for_nodes()
    watched = [(pid, start_ticks(pid)) for pid in descendants(os.getpid())]
    try:
        with tempfile.TemporaryDirectory() as data:
            coordinator = Coordinator(Settings(data_dir=Path(data), ray_address=cluster.address))
            # The coordinator joins before the clock starts: cluster start-up is not the figure.
            from services import ensure_ray

            ensure_ray(coordinator.settings)
            watched += [(pid, start_ticks(pid)) for pid in descendants(os.getpid())]
            start = time.perf_counter()
            row = coordinator.run_in_process(config, export=False)
            elapsed = time.perf_counter() - start
            with sqlite3.connect(Path(data) / "qdmapper.db") as connection:
                rows = connection.execute("select node, success, timings_json from evaluations").fetchall()
    finally:
        ray.shutdown()
        cluster.shutdown()
        reap([(pid, ticks) for pid, ticks in watched if ticks is not None])  # agents left by Ray (services/_cluster.py)
    cores = sum(node_cpus)
    per_node = {}
    for node, _, _ in rows:
        per_node[node] = per_node.get(node, 0) + 1
    timings = [json.loads(t) for _, _, t in rows]
    return {
        "status": row.status.value,
        "maps": len(rows),
        "seconds": elapsed,
        "maps_per_core_second": len(rows) / (elapsed * cores),
        "per_node": sorted(per_node.values(), reverse=True),
        "map_seconds": [sum(t.get(stage, 0.0) for stage in STAGES) for t in timings],
        "stage_seconds": {stage: float(sum(t.get(stage, 0.0) for t in timings)) for stage in STAGES},
        "utilisation": sum(sum(t.get(stage, 0.0) for stage in STAGES) for t in timings) / (elapsed * cores),
    }


class ScheduleSimulation:
    """Event simulation of CMA-MAE experiments feeding a cluster of identical cores.

    Parameters
    ----------
    cores : int
        Cores of the cluster (one map per core at a time).
    emitters, batch : int
        Maps an iteration asks for: ``emitters x batch``.
    iterations : int
        Iterations of each experiment.
    map_seconds : np.ndarray
        Observed per-map worker times; each simulated map draws one.
    """

    def __init__(self, cores: int, emitters: int, batch: int, iterations: int, map_seconds: np.ndarray) -> None:
        self.cores, self.emitters, self.batch, self.iterations = cores, emitters, batch, iterations
        self.map_seconds = map_seconds

    def run(self, experiments: int, per_emitter: bool, seed: int = 0) -> dict:
        """Utilisation and makespan; ``per_emitter`` False is the per-iteration barrier."""
        rng = np.random.default_rng(seed)
        # A group is what must be all in before it asks again: an emitter's batch, or a whole iteration.
        groups = [(e, g) for e in range(experiments) for g in range(self.emitters if per_emitter else 1)]
        size = self.batch if per_emitter else self.batch * self.emitters
        rounds = {group: 0 for group in groups}
        left = {group: 0 for group in groups}
        queue: list[tuple[int, tuple]] = []  # maps waiting for a core, first asked first served
        running: list[tuple[float, tuple]] = []
        now, busy, free = 0.0, 0.0, self.cores

        def ask(group):
            left[group] = size
            queue.extend([group] * size)

        for group in groups:
            ask(group)
        while queue or running:
            while queue and free:
                group = queue.pop(0)
                seconds = float(rng.choice(self.map_seconds))
                busy += seconds
                heapq.heappush(running, (now + seconds, group))
                free -= 1
            now, group = heapq.heappop(running)
            free += 1
            left[group] -= 1
            if left[group] == 0:
                rounds[group] += 1
                if rounds[group] < self.iterations:
                    ask(group)
        return {"makespan": now, "utilisation": busy / (now * self.cores)}


def cost_per_map(config: ExperimentConfig, settings: Settings, maps: int, seed: int) -> dict:
    """Mean worker seconds per stage for ``maps`` NCA maps of a config (random NCA weights)."""
    registry = AlgorithmRegistry(settings.solver_dir, BUILTIN_ALGORITHMS)
    spec = build_evaluation_spec(config, registry, settings)
    generator = NCAGenerator(config.generator.iterations, config.generator.hidden_channels)
    rng = np.random.default_rng(seed)
    params = rng.normal(0.0, config.search.sigma0, size=(maps, generator.num_params))
    raw_maps = generator.generate(params, seed_map(config.map.height, config.map.width))
    timings = [evaluate_map(raw, spec, seed + index, config.instances.agents).timings for index, raw in enumerate(raw_maps)]
    means = {stage: float(np.mean([t.get(stage, 0.0) for t in timings])) for stage in STAGES}
    means["total"] = sum(means.values())
    return means


def sized(base: dict, side: int, agents: int) -> ExperimentConfig:
    """The quick config at ``side x side`` (obstacle bounds and measure range scaled) with ``agents``."""
    config = json.loads(json.dumps(base))
    cells = side * side
    config["map"].update(height=side, width=side, obstacle_bounds=[int(0.3 * cells), int(0.7 * cells)])
    config["measures"][0].update(low=0.3 * cells - 0.2, high=0.7 * cells + 0.2)
    config["instances"]["agents"] = agents
    return ExperimentConfig.model_validate(config)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/quick.yaml")
    parser.add_argument("--evaluations", type=int, default=100, help="maps of each cluster run (default 100)")
    parser.add_argument("--rounds", type=int, default=2, help="runs of each cluster shape, alternating (default 2)")
    parser.add_argument("--cost-maps", type=int, default=4, help="maps per size / agent count (default 4)")
    args = parser.parse_args()
    base = load_config(args.config)
    run_config = base.model_copy(update={"search": base.search.model_copy(update={"evaluations": args.evaluations})})
    loads = [os.getloadavg()[0]]

    runs = {"1 node x 2 CPUs": [], "2 nodes x 1 CPU": []}
    shapes = {"1 node x 2 CPUs": [2], "2 nodes x 1 CPU": [1, 1]}
    for round_index in range(args.rounds):
        # Alternate the order so that a drift of the machine's load hits both alike.
        for name in (list(shapes) if round_index % 2 == 0 else list(shapes)[::-1]):
            runs[name].append(run_on_cluster(run_config, shapes[name]))
            loads.append(os.getloadavg()[0])
    one, two = runs["1 node x 2 CPUs"], runs["2 nodes x 1 CPU"]
    ratios = [b["maps_per_core_second"] / a["maps_per_core_second"] for a, b in zip(one, two)]

    map_seconds = np.array([seconds for run in one + two for seconds in run["map_seconds"]])
    search = base.search
    simulation = ScheduleSimulation(64, search.emitters, search.batch_size, 20, map_seconds)
    simulated = {(n, mode): simulation.run(n, mode == "per-emitter") for n in (1, 2, 4) for mode in ("barrier", "per-emitter")}

    settings = Settings(data_dir=Path(tempfile.mkdtemp()))
    base_dict = base.model_dump(mode="json")
    by_size = {side: cost_per_map(sized(base_dict, side, SIZE_AGENTS), settings, args.cost_maps, 11) for side in (16, 32, 64, 128)}
    by_agents = {agents: cost_per_map(sized(base_dict, 32, agents), settings, args.cost_maps, 11) for agents in (25, 50, 100, 150, 200)}
    loads.append(os.getloadavg()[0])

    git = source_label(current_environment().record)
    command = (f"python benchmarks/bench_scaling.py --config {args.config} --evaluations {args.evaluations} "
               f"--rounds {args.rounds} --cost-maps {args.cost_maps}")
    lines = [
        "# How it scales",
        "",
        f"Command: `{command}`; commit {git}; machine: {cpu_model()}, {os.cpu_count()} cores; "
        f"load average (1 min) before, after each run, at the end: {', '.join(f'{v:.1f}' for v in loads)}; date: {datetime.date.today()}.",
        "",
        "## One node of 2 CPUs against two nodes of 1 CPU",
        "",
        f"`{args.config}` with {args.evaluations} evaluations, on a `ray.cluster_utils.Cluster` bound to loopback with "
        "token authentication on, joined through `QDMAPPER_RAY_ADDRESS`'s code path; the clock runs from the first "
        "ask to the last tell (cluster start-up excluded).",
        "",
        "| cluster | round | status | maps | wall s | maps per core-second | worker utilisation | evaluations per node |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, shape_runs in runs.items():
        for round_index, run in enumerate(shape_runs, 1):
            per_node = " / ".join(map(str, run["per_node"]))
            lines.append(f"| {name} | {round_index} | {run['status']} | {run['maps']} | {run['seconds']:.1f} | "
                         f"{run['maps_per_core_second']:.3f} | {run['utilisation']:.0%} | {per_node} |")  # fmt: skip
    ratio = float(np.median(ratios))
    lines += [
        "",
        f"Two nodes / one node, maps per core-second, per round: {', '.join(f'{r:.2f}' for r in ratios)}; median "
        f"**{ratio:.2f}** ({abs(ratio - 1):.0%} apart; the aim is within 10 %). The machine is shared: the load "
        "average above is the other work running beside each run.",
        "",
        "## 64 cores, simulated",
        "",
        f"{len(map_seconds)} map times of the cluster runs above (worker stage sums; median {np.median(map_seconds):.2f} s, "
        f"p90 {np.percentile(map_seconds, 90):.2f} s, max {map_seconds.max():.2f} s), drawn at random for each simulated map; "
        f"{search.emitters} emitters x {search.batch_size} maps, 20 iterations per experiment. Barrier: an iteration's "
        "maps are all in before the next iteration is asked (the runner today). Per-emitter: an emitter asks again as "
        "soon as its own batch is in. Several experiments: queued experiments share the cluster.",
        "",
        "| experiments at once | scheduling | utilisation of 64 cores | makespan s |",
        "| --- | --- | --- | --- |",
    ]
    for (n, mode), result in simulated.items():
        lines.append(f"| {n} | {mode} | {result['utilisation']:.0%} | {result['makespan']:.0f} |")
    lines += [
        "",
        f"One experiment keeps at most {search.emitters * search.batch_size} maps in flight, so it can never fill more "
        f"than {search.emitters * search.batch_size / 64:.0%} of 64 cores whatever the scheduling; the rest comes from "
        "not waiting for an iteration's slowest map.",
        "",
        "## Cost per map (worker stages, this process, random NCA weights)",
        "",
        f"{args.cost_maps} maps per row; obstacle bounds 30-70 % of the cells; "
        f"{base.instances.count} instances; PIBT as in `{args.config}`.",
        "",
        "| map | agents | repair s | instances s | solve s | measures s | total s |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    rows = [(f"{side} x {side}", SIZE_AGENTS, cost) for side, cost in by_size.items()]
    rows += [("32 x 32", agents, cost) for agents, cost in by_agents.items()]
    for name, agents, cost in rows:
        lines.append(f"| {name} | {agents} | " + " | ".join(f"{cost[key]:.3f}" for key in (*STAGES, "total")) + " |")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
