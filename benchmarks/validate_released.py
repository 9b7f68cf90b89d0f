"""The paper's Table 3 on its released maps: their stored instances (or fresh even or far-band ones), per map and per set."""

import argparse
import datetime
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from mapf import format_map  # noqa: E402
from services import (  # noqa: E402
    Coordinator,
    Settings,
    ValidationRequest,
    ValidationRow,
    read_map_file,
    read_stored_scens,
    report_csv,
    report_text,
)
from workers import cpu_model, current_environment, source_label  # noqa: E402
from workers.instances import INSTANCE_METHODS  # noqa: E402

RELEASED = REPO.parent / "shared" / "data" / "qdmapper-released"
FOLLOWER_LITE = REPO.parent / "shared" / "data" / "ltf" / "follower-lite"
RESULTS = Path(__file__).parent / "results"


@dataclass(frozen=True)
class PaperRow:
    """One map of the paper's Table 3 (200 fresh instances there): mean CPU runtime and SR per algorithm."""

    label: str
    runtime: dict[str, float]
    success: dict[str, float]


@dataclass(frozen=True)
class Study:
    """A released set, the algorithms run on it (T and M per algorithm) and what the paper reports for it."""

    sets: tuple[str, ...]
    algorithms: tuple[dict, ...]
    agents: int  # for fresh instances; stored ones keep what the files store
    # released file -> the paper's Table 3 row (the paper names its maps (a)-(d), not files).
    paper: dict[str, PaperRow]
    mapping_note: str = ""


_SEARCH_T = 20.0
# The paper runs LTF to M = 512 steps with no CPU limit; 600 s only stops a hung run.
_LTF = {"name": "ltf", "time_limit": 600.0, "makespan_limit": 512}

_EECBS_PBS_PAPER = {
    "6_32": PaperRow("(a)", {"eecbs": 4.3, "pbs": 12.5}, {"eecbs": 0.955, "pbs": 0.695}),
    "6_30": PaperRow("(b)", {"eecbs": 9.8, "pbs": 2.0}, {"eecbs": 0.565, "pbs": 0.965}),
    "34_44": PaperRow("(c)", {"eecbs": 18.3, "pbs": 13.7}, {"eecbs": 0.145, "pbs": 0.43}),
    "0_79": PaperRow("(d)", {"eecbs": 1.1, "pbs": 7.4}, {"eecbs": 1.0, "pbs": 0.775}),
}
_PIBT_LTF_PAPER = {
    "47_28": PaperRow("(a)", {}, {"pibt": 0.70, "ltf": 0.56}),
    "30_24": PaperRow("(b) or (c)", {}, {}),
    "66_38": PaperRow("(b) or (c)", {}, {}),
    "2_26": PaperRow("(d)", {}, {"pibt": 0.96, "ltf": 0.96}),
}

STUDIES = {
    "pbs-eecbs": Study(
        ("PBS_EECBS",),
        ({"name": "pbs", "time_limit": _SEARCH_T}, {"name": "eecbs", "time_limit": _SEARCH_T}),
        50,
        _EECBS_PBS_PAPER,
        "Files to the paper's maps (the figure is not in the paper's source; its text and the files' "
        "own stored runtimes tell): 6_32 = (a) (two-wide corridors with one-entry gaps, under 400 "
        "obstacles, EECBS faster), 6_30 = (b) (PBS faster), 34_44 = (c) (one-wide corridors open at "
        "both ends, 482 obstacles, PBS better), 0_79 = (d) (random pattern with one-entry spaces, "
        "307 obstacles, EECBS faster). The stored runtimes agree: EECBS about 1 s on 6_32 and 0_79 "
        "where PBS reaches 20 s, the reverse on 6_30 and 34_44.",
    ),
    "pibt-ltf": Study(
        ("PIBT_LTF",),
        ({"name": "pibt", "time_limit": _SEARCH_T, "makespan_limit": 512}, _LTF),
        150,
        _PIBT_LTF_PAPER,
        "Files to the paper's maps, from its text only (the figure is not in the paper's source and "
        "these files store no results): 47_28 = (a) (over 50 % obstacles, many one-entry spaces), "
        "2_26 = (d) (large empty areas); 30_24 and 66_38 are (b) and (c) in an order that cannot be "
        "told (LTF better on both: paper PIBT/LTF 80/96 % and 52/80 %).",
    ),
    "cbs": Study(("CBS",), ({"name": "cbs", "time_limit": _SEARCH_T},), 50, {}),
    "eecbs": Study(("EECBS",), ({"name": "eecbs", "time_limit": _SEARCH_T},), 50, {}),
    # The authors' one-algorithm EECBS run used w = 1.2 (the paper says 1.5, the registry's default).
    "eecbs-w1.2": Study(("EECBS",), ({"name": "eecbs", "time_limit": _SEARCH_T, "suboptimality": 1.2},), 50, {}),
    "pbs": Study(("PBS",), ({"name": "pbs", "time_limit": _SEARCH_T},), 50, {}),
    "pibt": Study(("PIBT",), ({"name": "pibt", "time_limit": _SEARCH_T, "makespan_limit": 1000},), 150, {}),
    "ltf": Study(("LTF",), (_LTF,), 150, {}),
}


_STATUS_FIELDS = ("solved_runs", "timeout_runs", "no_solution_runs", "makespan_limit_runs", "failed_runs")


def _percent(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.1f} %"


def _seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f} s"


def _authors_runtimes(path: Path, algorithm: str) -> str:
    """The runtimes the released file stores for its instances (PBS_EECBS only): mean, and how many reach T."""
    import json

    values = json.loads(path.read_text()).get(f"times_no_solution_{algorithm.upper()}")
    if not values:
        return "-"
    at_limit = sum(value >= _SEARCH_T for value in values)
    return f"{sum(values) / len(values):.1f} s, {at_limit}/{len(values)} at T"


def summary_table(study: Study, rows: list[ValidationRow], paths: dict[str, Path]) -> str:
    """Per map and algorithm: our counts, SR and runtime beside the paper's Table 3 and the file's stored runtimes."""
    lines = [
        "| map | paper | algorithm | solved / timeout / no_solution / M / failed | SR (instances) | agent SR | "
        "runtime | paper SR | paper T | authors' stored runtimes |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in rows:
        file = row.map.split("/")[-1]
        paper = study.paper.get(file)
        counts = " / ".join(str(getattr(row, field)) for field in _STATUS_FIELDS)
        lines.append(
            f"| {row.map} | {paper.label if paper else '-'} | {row.algorithm} | {counts} (of {row.instances}) | "
            f"{_percent(row.solved_fraction)} | {_percent(row.mean_success_rate)} | {_seconds(row.mean_runtime)} | "
            f"{_percent(paper.success.get(row.algorithm)) if paper else '-'} | "
            f"{_seconds(paper.runtime.get(row.algorithm)) if paper else '-'} | {_authors_runtimes(paths[row.map], row.algorithm)} |"
        )
    return "\n".join(lines)


def set_totals(rows: list[ValidationRow]) -> str:
    """Per set and algorithm: the runs of each status and the success rates over all its maps."""
    groups: dict[tuple[str, str], list[ValidationRow]] = {}
    for row in rows:
        groups.setdefault((row.map.split("/")[0], row.algorithm), []).append(row)
    lines = [
        "| set | algorithm | runs | solved | timeout | no_solution | makespan_limit | failed | SR (instances) | agent SR | mean runtime |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for (name, algorithm), group in groups.items():
        runs = sum(r.instances for r in group)
        totals = [sum(getattr(r, field) for r in group) for field in _STATUS_FIELDS]
        means = [sum(getattr(r, field) * r.instances for r in group) / runs
                 for field in ("solved_fraction", "mean_success_rate", "mean_runtime")]  # fmt: skip
        lines.append(
            f"| {name} | {algorithm} | {runs} | " + " | ".join(map(str, totals)) + " | "
            f"{_percent(means[0])} | {_percent(means[1])} | {_seconds(means[2])} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("study", choices=sorted(STUDIES))
    parser.add_argument("--fresh", type=int, metavar="K",
                        help="K fresh instances per map instead of the stored ones")  # fmt: skip
    parser.add_argument("--instance-method", choices=INSTANCE_METHODS, default="even",
                        help="how fresh instances are drawn: even (the benchmark's) or far-bands (the authors' rule)")  # fmt: skip
    parser.add_argument("--stored", type=int, metavar="K", help="only the first K stored instances (default all 5)")
    parser.add_argument("--ltf-weights", type=Path, default=FOLLOWER_LITE,
                        help="Learn-to-Follow checkpoint folder (default: FollowerLite in shared data)")  # fmt: skip
    args = parser.parse_args()
    study = STUDIES[args.study]
    paths = {}
    sources = []
    for name in study.sets:
        for path in sorted((RELEASED / name).glob("*.json")):
            map_name, obstacles = read_map_file(path)
            paths[map_name] = path
            source = {"name": map_name, "map": format_map(obstacles)}
            if args.fresh is None:
                source["scens"] = list(read_stored_scens(path)[: args.stored])
            sources.append(source)
    if args.fresh is None and args.instance_method != "even":
        parser.error("--instance-method draws fresh instances: give --fresh K")
    fresh = {} if args.fresh is None else {"instances": args.fresh, "agents": study.agents, "method": args.instance_method}
    request = ValidationRequest(maps=sources, algorithms=list(study.algorithms), **fresh)
    coordinator = Coordinator(Settings.from_env(ltf_weights=args.ltf_weights))
    load_before = os.getloadavg()[0]
    commit = source_label(current_environment().record)  # the code that makes the report, read before it runs
    start = time.perf_counter()
    report = coordinator.validate_in_process(request)
    rows = report.rows
    seconds = time.perf_counter() - start
    command = "python benchmarks/validate_released.py " + " ".join(sys.argv[1:])
    algorithms = ", ".join(
        f"{a['name']} (T = {a['time_limit']:g} s" + (f", w = {a['suboptimality']:g}" if "suboptimality" in a else "")
        + (f", M = {a['makespan_limit']})" if "makespan_limit" in a else ")")
        for a in study.algorithms
    )
    instances = (
        f"K = {args.fresh} fresh {args.instance_method} instances per map, {study.agents} agents"
        if args.fresh is not None
        else f"the instances the files store ({args.stored or 5} per map, every stored agent: "
        f"{sorted({count for s in request.maps for count in s.scen_agents})} agents)"
    )
    few = (f"these are {args.fresh}, so a rate moves in steps of 1/{args.fresh}" if args.fresh is not None
           else f"these are the few stored with each file, so a rate moves in steps of 1/{args.stored or 5}")  # fmt: skip
    weights = ""
    if any(a["name"] == "ltf" for a in study.algorithms):
        weights = (
            " LTF runs with the FollowerLite weights (the full Follower's checkpoint the paper uses is not in "
            "shared data: only its config.json is)." if args.ltf_weights == FOLLOWER_LITE
            else f" LTF runs with the weights folder {args.ltf_weights.name}."
        )  # fmt: skip
    header = (
        f"# Validation on the paper's released maps: {', '.join(study.sets)}\n\n"
        f"Command: `{command}` (project commit {commit}); machine: {cpu_model()}, {os.cpu_count()} cores, "
        f"load average {load_before:.1f} at the start and {os.getloadavg()[0]:.1f} at the end (a shared machine); "
        f"date: {datetime.date.today()}; {seconds:.0f} s wall.\n\n"
        f"Algorithms: {algorithms}; {instances}.{weights} 'SR (instances)' is the fraction of instances solved "
        "completely, 'agent SR' the mean fraction of agents at their goals, runtime the mean CPU seconds "
        "(the OS's figure) with unsolved runs counted as T, except a no_solution answer, which counts the CPU "
        f"it took (as the authors recorded PBS's). The paper's Table 3 ran 200 fresh instances per map; {few}: "
        "a rate here is held against the paper's as a sign, not a measurement of the same quantity. The "
        "paper's SR is the instances solved for EECBS and PBS, the agents at their goals for PIBT and LTF.\n\n"
    )
    body = [header, "## Per map and algorithm\n\n" + summary_table(study, rows, paths) + "\n"]
    if study.mapping_note:
        body.append(study.mapping_note + "\n")
    body.append("## Per set\n\n" + set_totals(rows) + "\n")
    body.append("## The report as `qdmapper validate` prints it\n\n```\n" + report_text(rows, report.environments) + "\n```\n")
    kind = "stored" if args.fresh is None else "fresh" if args.instance_method == "even" else f"fresh-{args.instance_method}"
    stem = f"validation-{kind}-{args.study}"
    (RESULTS / f"{stem}.md").write_text("\n".join(body))
    (RESULTS / f"{stem}.csv").write_text(report_csv(rows))
    print("\n".join(body))


if __name__ == "__main__":
    main()
