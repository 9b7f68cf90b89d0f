"""The `qdmapper` command line: serve, submit, run, status, validate, measure, figure, export."""

import argparse
import json
import logging
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

import httpx
import yaml
from pydantic import ValidationError

from mapf import format_map

if TYPE_CHECKING:  # the commands import the services they use when they run
    from services import Coordinator, Settings

DEFAULT_URL = "http://127.0.0.1:8000"
_POLL_SECONDS = 2.0
_FINAL = {"done", "failed", "cancelled"}
_MAX_PORT = 65535
_LOOPBACK_HOSTS = ("127.0.0.1", "localhost")


class UsageError(Exception):
    """Bad input from the user: printed, exit code 2."""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are UsageErrors, so they print as every other bad input: one `qdmapper:` line."""

    def error(self, message: str) -> NoReturn:
        """Raise the parse error as a UsageError (argparse would print its usage block and exit by itself)."""
        command = self.prog.removeprefix("qdmapper").strip()
        where = f"{command}: " if command else ""
        raise UsageError(f"{where}{message} (see `{self.prog} --help`)")


class _DuplicateKeyError(yaml.YAMLError):
    """A YAML mapping that names one key twice (PyYAML would keep the last value silently)."""


class _UniqueKeyLoader(yaml.SafeLoader):
    """A SafeLoader that refuses repeated mapping keys instead of letting the last one win."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        """Build the mapping as SafeLoader does, after checking that no key appears twice."""
        first_lines: dict = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue  # '<<: *base' brings keys this mapping may override; only its own keys must be unique
            key = self.construct_object(key_node, deep=True)
            line = key_node.start_mark.line + 1
            try:
                seen = first_lines.get(key)
            except TypeError:
                continue  # an unhashable key: SafeLoader's own check refuses it
            if seen is not None:
                raise _DuplicateKeyError(f"duplicate key {key!r} on line {line} (first on line {seen})")
            first_lines[key] = line
        return super().construct_mapping(node, deep=deep)


def _yaml_problem(error: yaml.YAMLError) -> str:
    """A YAML error on one line: its problem and where (PyYAML's own text spans several lines)."""
    problem = getattr(error, "problem", None)
    mark = getattr(error, "problem_mark", None)
    if problem and mark is not None:
        return f"{problem} at line {mark.line + 1}, column {mark.column + 1}"
    return " ".join(str(error).split())


def _read_config(path: str):
    """Read and validate a YAML experiment config (UsageError with field: reason)."""
    from services import ExperimentConfig

    data = _read_config_data(path)
    try:
        return ExperimentConfig.model_validate(data)
    except ValidationError as error:
        raise UsageError(f"{path}: invalid config\n{_format_errors(error.errors())}") from error


def _read_config_data(path: str) -> object:
    """A YAML experiment config as data, not validated (UsageError if it cannot be read or parsed)."""
    try:
        text = Path(path).read_bytes().decode("utf-8")  # UTF-8 whatever the locale, as the configs are written
    except OSError as error:
        raise UsageError(f"cannot read config {path}: {error.strerror}") from error
    except UnicodeDecodeError as error:
        byte = error.object[error.start]
        raise UsageError(f"cannot read config {path}: not UTF-8 text (byte {byte:#04x} at offset {error.start})") from error
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader: no arbitrary objects
    except yaml.YAMLError as error:
        raise UsageError(f"{path} is not valid YAML: {_yaml_problem(error)}") from error
    return data


def _format_errors(errors: list[dict]) -> str:
    return "\n".join(f"  {'.'.join(str(p) for p in e['loc'] if p != 'body')}: {e['msg']}" for e in errors)


def _progress_line(view: dict) -> str:
    """One line of an experiment's progress, from its HTTP view or the in-process one."""
    rate = view.get("evaluations_per_second")
    eta = view.get("eta_seconds")
    best = view.get("best_objective")
    status = getattr(view["status"], "value", view["status"])  # in process it is a JobStatus, whose str() is 'JobStatus.DONE'
    parts = [
        f"[{view['id']}] {status}",
        f"{view['evaluations_done']}/{view['evaluations_total']} maps ({100 * view['progress']:.0f}%)",
        f"{rate:.2f} maps/s" if rate else "- maps/s",
        f"ETA {eta:.0f} s" if eta is not None else "ETA -",
        f"coverage {100 * view['coverage']:.1f}%",
        f"QD score {view['qd_score']:.4g}",
        f"best {best:.10g}" if best is not None else "best -",
    ]
    return ", ".join(parts)


def _client(url: str) -> httpx.Client:
    return httpx.Client(base_url=url, timeout=60.0)


def _wait_for_server(client: httpx.Client, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while True:
        try:
            if client.get("/health").status_code == 200:
                return
        except httpx.TransportError:
            pass
        if time.monotonic() > deadline:
            raise UsageError(f"no QD-MAPPER server answers at {client.base_url} (start one with `qdmapper serve`)")
        time.sleep(0.5)


def _follow(client: httpx.Client, experiment_id: int) -> dict:
    last = ""
    while True:
        view = client.get(f"/experiments/{experiment_id}").json()
        line = _progress_line(view)
        if line != last:
            print(line, flush=True)
            last = line
        if view["status"] in _FINAL:
            return view
        time.sleep(_POLL_SECONDS)


def _settings(data_dir: Path | None = None) -> "Settings":
    """Settings from the environment and --data-dir; a bad variable is a UsageError naming it and why."""
    from services import Settings

    try:
        return Settings.from_env(data_dir=data_dir)
    except ValidationError as error:
        raise UsageError("; ".join(_setting_problem(problem, data_dir) for problem in error.errors())) from error


def _setting_problem(problem: dict, data_dir: Path | None) -> str:
    """One refused setting as `$VARIABLE='value': reason` (or --data-dir when that gave it)."""
    from services import Settings

    field = str(problem["loc"][0]) if problem["loc"] else "settings"
    source = "--data-dir" if field == "data_dir" and data_dir is not None else f"${Settings.VARIABLES.get(field, field)}"
    return f"{source}={problem.get('input')!r}: {problem['msg']}"


def _data_dir_source(data_dir: Path | None) -> str:
    """Where the data directory came from, for messages: the option, the variable or the default."""
    if data_dir is not None:
        return "--data-dir"
    from services import Settings

    variable = Settings.VARIABLES["data_dir"]
    return f"${variable}" if os.environ.get(variable) else "the default data directory"


def _data_settings(data_dir: Path | None) -> "Settings":
    """Settings whose data directory is a directory or can be made one (the Coordinator makes it, and would raise)."""
    settings = _settings(data_dir)
    folder, source = settings.data_dir, _data_dir_source(data_dir)
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"{source} {folder} is not a directory")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UsageError(f"{source} {folder}: cannot create it: {error.strerror}") from error
    return settings


def _coordinator(data_dir: Path | None) -> "Coordinator":
    """The in-process Coordinator over the data directory, every setting checked first."""
    from services import Coordinator, SolversFileError

    try:
        return Coordinator(_data_settings(data_dir))
    except SolversFileError as error:
        raise _solvers_file_problem(error) from error


def _solvers_file_problem(error: Exception) -> UsageError:
    """A server-side solvers file that cannot be used, as the UsageError naming its variable."""
    from services import Settings

    return UsageError(f"${Settings.VARIABLES['solvers_file']}: {error}")


def cmd_serve(args) -> int:
    """Run the HTTP coordinator (queue included) until interrupted."""
    import uvicorn

    from api.app import create_app
    from services import SolversFileError

    settings = _data_settings(args.data_dir)
    # On loopback, requests must address the server by a loopback name (DNS rebinding).
    allowed = _LOOPBACK_HOSTS if args.host in _LOOPBACK_HOSTS else None
    try:
        app = create_app(settings, allowed_hosts=allowed)
    except SolversFileError as error:
        raise _solvers_file_problem(error) from error
    print(f"QD-MAPPER serving on http://{args.host}:{args.port} (docs at /docs), data in {settings.data_dir.resolve()}", flush=True)
    uvicorn.run(app, host=args.host, port=args.port, log_level="info")
    return 0


def cmd_submit(args) -> int:
    """POST a config, then print progress until it ends (unless --no-wait).

    The server validates it (422 names each field), so this command starts without the service's imports.
    """
    data = _read_config_data(args.config)
    try:
        body = json.dumps(data)
    except (TypeError, ValueError) as error:  # e.g. an unquoted YAML date, which JSON cannot carry
        raise UsageError(f"{args.config}: invalid config: {error} (quote the value)") from error
    with _client(args.url) as client:
        _wait_for_server(client, args.wait_for_server)
        response = client.post("/experiments", content=body, headers={"Content-Type": "application/json"})
        if response.status_code == 422:
            raise UsageError(f"{args.config}: invalid config\n{_format_errors(response.json()['detail'])}")
        if response.status_code == 429:
            raise UsageError(f"the server refused {args.config}: {response.json()['detail']}")
        response.raise_for_status()
        experiment_id = response.json()["id"]
        name = client.get(f"/experiments/{experiment_id}").json()["name"]
        print(f"submitted experiment {experiment_id} ({name}) to {args.url}", flush=True)
        if args.no_wait:
            return 0
        view = _follow(client, experiment_id)
        environments = client.get(f"/experiments/{experiment_id}/environments").json()
    return _report(view, args.url, environments)


def cmd_cancel(args) -> int:
    """Cancel a queued or running experiment over HTTP; print its progress line."""
    with _client(args.url) as client:
        _wait_for_server(client, args.wait_for_server)
        response = client.post(f"/experiments/{args.id}/cancel")
        if response.status_code == 404:
            raise UsageError(response.json()["detail"])
        response.raise_for_status()
        print(_progress_line(response.json()), flush=True)
    return 0


def _report(view: dict, url: str | None, environments: list[dict]) -> int:
    """The end of a run: its set-ups, clipped and repaired shares and where its results are (lines the server wrote)."""
    if view["status"] != "done":
        print(f"experiment {view['id']} ended {view['status']}: {view.get('error', '')}", file=sys.stderr)
        return 1
    workers = [entry for entry in environments if entry["role"] == "worker"]
    for line in [entry["line"] for entry in workers] + [entry["warning"] for entry in workers if entry["warning"]]:
        print(line, flush=True)
    if view.get("clipping"):
        print(_clipping_line(view["clipping"]), flush=True)
    if view.get("repairs") and view["repairs"]["elites"] and view["repairs"]["evaluated"]:
        print(_repairs_line(view["repairs"]), flush=True)
    if view.get("results_dir"):
        folder = view["results_dir"]
        print(f"results: {folder} (heatmap.png, archive.csv, config.yaml, summary.json, environments.json, elites/ with "
              ".map, .scen and .png)", flush=True)  # fmt: skip
    if url:
        print(f"archive: {url}/experiments/{view['id']}/archive", flush=True)
        print(f"heatmap: {url}/experiments/{view['id']}/heatmap.png", flush=True)
    return 0


def _clipping_line(clipping: dict) -> str:
    """How many elites and maps lay beyond the measure ranges (the paper's archives store them in the edge cells)."""
    elites, evaluated = clipping["elites"], clipping["evaluated"]
    measures = ", ".join(f"{name} {100 * share:.1f}%" for name, share in evaluated["per_measure"].items())
    return (f"beyond the measure ranges, in edge cells: {elites['clipped']} of {elites['maps']} elites, "
            f"{evaluated['clipped']} of {evaluated['maps']} maps ({measures})")  # fmt: skip


def _repairs_line(repairs: dict) -> str:
    """How close the elites' and all maps' repairs came to the fewest changes (unproved: the best found in the budget)."""
    elites, evaluated = repairs["elites"], repairs["evaluated"]
    line = (f"repairs proved to change the fewest cells: {elites['proved']} of {elites['maps']} elites, "
            f"{evaluated['proved']} of {evaluated['maps']} maps ({evaluated['within_5_percent']} within 5 % of their "
            f"lower bound, at most {evaluated['max_gap']} cells above it)")  # fmt: skip
    if evaluated["wall_capped"]:
        line += f"; {evaluated['wall_capped']} stopped by the wall-clock safety cap"
    return line


def cmd_run(args) -> int:
    """Run a config in this process (no HTTP), with progress log lines."""
    from services import ClusterError, ConfigProblem, QueueFull, ensure_ray

    config = _read_config(args.config)
    coordinator = _coordinator(args.data_dir)
    if coordinator.settings.ray_address:
        try:
            ensure_ray(coordinator.settings)  # a cluster that refuses us is the user's to fix: exit 2
        except ClusterError as error:
            raise UsageError(str(error)) from error
    try:
        row = coordinator.run_in_process(config)
    except (ConfigProblem, QueueFull) as problem:
        raise UsageError(str(problem)) from problem
    view = coordinator.progress(row)
    print(_progress_line(view), flush=True)
    return _report(view, None, coordinator.environments(row.id))


def _algorithm_spec(text: str) -> dict:
    """NAME or NAME:TIME_LIMIT, as given to --algorithm."""
    name, colon, limit = text.partition(":")
    if not colon:
        return {"name": name}
    if not limit.strip():  # 'pibt:' is a limit left out, not a wish for the default
        raise UsageError(f"--algorithm {text}: give the time limit in seconds after ':', or leave out the ':' for the default")
    try:
        return {"name": name, "time_limit": float(limit)}
    except ValueError as error:
        raise UsageError(f"--algorithm {text}: the time limit after ':' must be a number") from error


def _validation_map(path: Path, stored: bool, instances: int | None) -> dict:
    """The map source of a map file: its map text, and with ``stored`` its first ``instances`` stored scens."""
    from services import read_map_file, read_stored_scens

    try:
        name, obstacles = read_map_file(path)
        source = {"name": name, "map": format_map(obstacles)}
        if stored:
            scens = read_stored_scens(path)
            if instances is not None and not 1 <= instances <= len(scens):
                raise UsageError(f"--instances {instances}: {path} stores {len(scens)} instances; give 1 to {len(scens)}")
            source["scens"] = list(scens[:instances])
    except (OSError, ValueError, KeyError) as error:
        raise UsageError(f"cannot read map {path}: {error}") from error
    return source


def cmd_validate(args) -> int:
    """Run algorithms on K fresh instances (even or far-band) of map files, or on the ones they store; print a table, write CSV."""
    from services import ConfigProblem, ValidationRequest, report_csv, report_text

    if args.csv:
        _check_writable(args.csv, "--csv")  # before the runs: a CSV that cannot be written would be lost after them
    if args.agents is None and not args.stored_instances:
        raise UsageError("--agents is needed unless --stored-instances runs the instances the map files store")
    fresh = {} if args.stored_instances or args.instances is None else {"instances": args.instances}
    if args.instance_method is not None:
        if args.stored_instances:
            raise UsageError("--instance-method draws fresh instances; --stored-instances runs the stored ones")
        fresh["method"] = args.instance_method
    try:
        request = ValidationRequest(
            maps=[_validation_map(path, args.stored_instances, args.instances) for path in args.maps],
            algorithms=[_algorithm_spec(text) for text in args.algorithm],
            agents=args.agents,
            seed=args.seed,
            **fresh,
        )
    except ValidationError as error:
        raise UsageError(f"invalid validation request\n{_format_errors(error.errors())}") from error
    coordinator = _coordinator(args.data_dir)
    started = time.monotonic()
    shown = [0.0]
    interactive = sys.stderr.isatty()

    def progress(done: int, total: int) -> None:
        elapsed = time.monotonic() - started
        if not interactive and done < total and elapsed - shown[0] < 10:
            return  # one line every 10 s in logs; a live line on a terminal
        shown[0] = elapsed
        rate = done / elapsed if elapsed else 0.0
        eta = f"{(total - done) / rate:.0f} s" if rate else "-"
        line = f"{done}/{total} runs, {rate:.1f} runs/s, ETA {eta}"
        print(f"\r{line}   " if interactive else line, end="" if interactive else "\n", file=sys.stderr, flush=True)

    try:
        report = coordinator.validate_in_process(request, progress)
    except ConfigProblem as problem:
        raise UsageError(str(problem)) from problem
    print(file=sys.stderr)
    print(report_text(report.rows, report.environments))
    if args.csv:
        _write_text(args.csv, report_csv(report.rows), "--csv")
        print(f"CSV: {args.csv}")
    return 0


def _check_writable(path: Path, option: str) -> None:
    """UsageError unless ``path`` can be written: its folder exists and is a directory we may write into."""
    folder = path.parent
    if not folder.is_dir():
        state = "is not a directory" if folder.exists() else "does not exist"
        raise UsageError(f"{option} {path}: folder {folder} {state}")
    if path.is_dir():
        raise UsageError(f"{option} {path} is a directory")
    if not os.access(path if path.exists() else folder, os.W_OK):
        raise UsageError(f"{option} {path}: not writable")


def _write_text(path: Path, text: str, option: str) -> None:
    """Write a report; a failure the check before the runs could not foresee is still a UsageError."""
    try:
        path.write_text(text)
    except OSError as error:
        raise UsageError(f"{option} {path}: cannot write it: {error.strerror} (the report is printed above)") from error


def cmd_measure(args) -> int:
    """Print the measures and archive cell of map files under a config, as CSV."""
    from services import measure_maps

    config = _read_config(args.config)
    settings = _settings()
    try:
        print(measure_maps(config, args.maps, settings), end="")
    except ValueError as error:
        raise UsageError(str(error)) from error
    return 0


def cmd_status(args) -> int:
    """Print one experiment's status, or all of them."""
    with _client(args.url) as client:
        _wait_for_server(client, args.wait_for_server)
        if args.id is None:
            for view in client.get("/experiments").json():
                print(_progress_line(view))
            return 0
        response = client.get(f"/experiments/{args.id}")
        if response.status_code == 404:
            raise UsageError(response.json()["detail"])
        view = response.json()
        print(_progress_line(view) if not args.json else json.dumps(view, indent=2))
    return 0


_FIGURE_CELLS = {"archive": 0, "maps": 4, "growth": 1, "history": 0}  # how many --cell each figure takes
_FIGURES = tuple(_FIGURE_CELLS)


def _check_cells(kind: str, cells: list[int] | None) -> None:
    """UsageError when --cell is given more times than the figure shows cells (they would be ignored)."""
    given, most = len(cells or ()), _FIGURE_CELLS[kind]
    if given <= most:
        return
    takes = {0: "no --cell", 1: "one --cell"}.get(most, f"at most {most} --cell")
    raise UsageError(f"figure {kind} takes {takes}, got {given}")


def cmd_figure(args) -> int:
    """Write one of the paper's figures of a stored experiment as PNG."""
    from services import ExperimentFigures, NotFoundError, StoredRecordError

    _check_cells(args.kind, args.cell)
    figures = ExperimentFigures(_coordinator(args.data_dir))
    try:
        if args.kind == "maps":
            image = figures.maps_png(args.id, args.cell or None)
        elif args.kind == "growth":
            image = figures.growth_png(args.id, args.cell[0] if args.cell else None)
        else:
            image = getattr(figures, f"{args.kind}_png")(args.id)
    except (NotFoundError, StoredRecordError) as error:
        raise UsageError(str(error)) from error
    output = args.output or Path(f"experiment-{args.id}-{args.kind}.png")
    try:
        output.write_bytes(image)
    except OSError as error:
        raise UsageError(f"cannot write {output}: {error.strerror}") from error
    print(f"{args.kind} figure of experiment {args.id}: {output}")
    return 0


def cmd_export(args) -> int:
    """Write an experiment's archive as a benchmark suite: .map, even .scen files, index.csv."""
    from services import BenchmarkExporter, NotFoundError

    coordinator = _coordinator(args.data_dir)
    try:
        exporter = BenchmarkExporter(coordinator, scens=args.scens, per_bucket=args.per_bucket, seed=args.seed)
        index = exporter.export(args.id, args.directory)
    except (NotFoundError, ValueError) as error:
        raise UsageError(str(error)) from error
    except OSError as error:
        raise UsageError(f"cannot write to {args.directory}: {error.strerror}") from error
    maps = len(index.read_text().splitlines()) - 1
    print(f"experiment {args.id}: {maps} maps with {args.scens} even scenarios each in {args.directory} (index: {index})")
    return 0


def cmd_delete(args) -> int:
    """Delete a finished experiment's stored maps, runs, archive and result files."""
    from services import JobInUse, NotFoundError

    coordinator = _coordinator(args.data_dir)
    try:
        deleted = coordinator.delete(args.id)
    except (NotFoundError, JobInUse) as error:
        raise UsageError(str(error)) from error
    print(f"deleted experiment {deleted['id']} ({deleted['name']}): {deleted['evaluations']} maps, {deleted['runs']} solver runs")
    for problem in deleted["files_left"]:
        print(f"qdmapper: could not remove {problem}", file=sys.stderr)
    return 1 if deleted["files_left"] else 0


def _bounded_int(low: int, high: int | Callable[[], int] | None) -> Callable[[str], int]:
    """An argparse type: an integer from ``low`` to ``high`` (None: no bound; a callable: read when parsing)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError as error:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from error
        most = high() if callable(high) else high
        if value < low or (most is not None and value > most):
            wanted = f"from {low} to {most}" if most is not None else f"of at least {low}"
            raise argparse.ArgumentTypeError(f"{text} is out of range: give an integer {wanted}")
        return value

    return parse


def _stored_integer_max() -> int:
    """The largest id the database stores: ids past it name nothing, and overflow SQLite (commands that open the database)."""
    from services import SQLITE_INTEGER_MAX

    return SQLITE_INTEGER_MAX


_experiment_id = _bounded_int(1, _stored_integer_max)  # as the HTTP API's ExperimentId
_cell_index = _bounded_int(0, _stored_integer_max)  # as the HTTP API's CellIndex
# The commands over HTTP start without the service's imports: the server answers an id past its range with a 404.
_requested_experiment_id = _bounded_int(1, None)
_port = _bounded_int(1, _MAX_PORT)


def _host(text: str) -> str:
    """An argparse type: a non-empty host to listen on."""
    if not text.strip():
        raise argparse.ArgumentTypeError("give a host name or address to listen on")
    return text


def _url(text: str) -> str:
    """An argparse type: an http(s) URL with a host, checked here so that httpx does not raise later."""
    try:
        url = httpx.URL(text)
    except httpx.InvalidURL as error:
        raise argparse.ArgumentTypeError(f"{text!r} is not a valid URL: {error}") from error
    if url.scheme not in ("http", "https") or not url.host:
        raise argparse.ArgumentTypeError(f"{text!r} is not an http(s) URL with a host, such as {DEFAULT_URL}")
    if url.port is not None and not 1 <= url.port <= _MAX_PORT:
        raise argparse.ArgumentTypeError(f"{text!r}: port {url.port} is out of range 1 to {_MAX_PORT}")
    return text


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of `qdmapper`."""
    parser = _Parser(prog="qdmapper", description="Find the maps on which MAPF algorithms break.")
    commands = parser.add_subparsers(dest="command", required=True)

    serve = commands.add_parser("serve", help="run the HTTP coordinator")
    serve.add_argument("--host", type=_host, default="127.0.0.1")
    serve.add_argument("--port", type=_port, default=8000, help="1 to 65535 (default 8000)")
    serve.add_argument("--data-dir", type=Path, help="SQLite file and results (default qdmapper-data or $QDMAPPER_DATA_DIR)")
    serve.set_defaults(handler=cmd_serve)

    over_http = (("submit", cmd_submit, "submit a YAML config over HTTP"), ("status", cmd_status, "show progress"),
                 ("cancel", cmd_cancel, "cancel a queued or running experiment (running: its runs under way stop)"))  # fmt: skip
    for name, handler, text in over_http:
        sub = commands.add_parser(name, help=text)
        sub.add_argument("--url", type=_url, default=DEFAULT_URL)
        sub.add_argument("--wait-for-server", type=float, default=0.0, metavar="SECONDS",
                         help="wait this long for the server to come up")
        sub.set_defaults(handler=handler)
        if name == "submit":
            sub.add_argument("config", help="experiment config (YAML)")
            sub.add_argument("--no-wait", action="store_true", help="return after submitting")
        elif name == "status":
            sub.add_argument("id", nargs="?", type=_requested_experiment_id)
            sub.add_argument("--json", action="store_true")
        else:
            sub.add_argument("id", type=_requested_experiment_id, help="experiment id")

    run = commands.add_parser("run", help="run a YAML config in this process, without HTTP")
    run.add_argument("config")
    run.add_argument("--data-dir", type=Path)
    run.set_defaults(handler=cmd_run)

    validate = commands.add_parser("validate", help="run algorithms on K fresh instances of map files, or stored ones")
    validate.add_argument("maps", nargs="+", type=Path, help="MovingAI .map files or released QD-MAPPER .json maps")
    validate.add_argument("--algorithm", action="append", required=True, metavar="NAME[:SECONDS]",
                          help="algorithm and optional time limit; repeat for several")
    validate.add_argument("--stored-instances", action="store_true",
                          help="run the instances the released .json maps store instead of fresh ones")
    validate.add_argument("--agents", type=int,
                          help="agents per instance (needed for fresh instances; stored: default all stored)")
    validate.add_argument("--instances", type=int,
                          help="K fresh instances per map (default 200); stored: the first K (default all)")
    validate.add_argument("--instance-method", choices=("even", "far-bands"),
                          help="how fresh instances are drawn: even (default, the benchmark's) or far-bands (the authors')")
    validate.add_argument("--seed", type=int, default=0)
    validate.add_argument("--csv", type=Path, help="also write the report as CSV")
    validate.add_argument("--data-dir", type=Path)
    validate.set_defaults(handler=cmd_validate)

    measure = commands.add_parser("measure", help="the measures and archive cell of map files under a config (CSV)")
    measure.add_argument("--config", required=True, help="experiment config (YAML) whose measures to use")
    measure.add_argument("maps", nargs="+", type=Path, help="MovingAI .map files or released QD-MAPPER .json maps")
    measure.set_defaults(handler=cmd_measure)

    figure = commands.add_parser("figure", help="write a paper figure of a stored experiment (PNG)")
    figure.add_argument("id", type=_experiment_id, help="experiment id")
    figure.add_argument("kind", choices=_FIGURES,
                        help="archive heatmap, archive with four maps, NCA growth of a map, QD score and coverage")
    figure.add_argument("--cell", type=_cell_index, action="append", help="cell(s) to show (maps: up to 4; growth: one)")
    figure.add_argument("-o", "--output", type=Path, help="PNG file (default experiment-ID-KIND.png)")
    figure.add_argument("--data-dir", type=Path)
    figure.set_defaults(handler=cmd_figure)

    export = commands.add_parser("export", help="write an experiment's archive as a MAPF benchmark suite")
    export.add_argument("id", type=_experiment_id, help="experiment id")
    export.add_argument("directory", type=Path)
    export.add_argument("--scens", type=int, default=25, help="even scenarios per map (default 25, as the benchmark)")
    export.add_argument("--per-bucket", type=int, default=10, help="start/goal pairs per distance bucket (default 10)")
    export.add_argument("--seed", type=int, default=0)
    export.add_argument("--data-dir", type=Path)
    export.set_defaults(handler=cmd_export)

    remove = commands.add_parser("delete", help="delete a done, failed or cancelled experiment and its result files")
    remove.add_argument("id", type=_experiment_id, help="experiment id")
    remove.add_argument("--data-dir", type=Path)
    remove.set_defaults(handler=cmd_delete)
    return parser


def _configure_logging() -> None:
    """Our progress lines (the qdmapper.* loggers) at INFO; chatty libraries only from WARNING."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s", datefmt="%H:%M:%S")
    logging.getLogger("httpx").setLevel(logging.WARNING)  # one line per poll is noise
    logging.getLogger("alembic").setLevel(logging.WARNING)  # two lines per database opened, before any error we print
    logging.getLogger("matplotlib").setLevel(logging.WARNING)  # "generated new fontManager" on a first run


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `qdmapper` console script."""
    _configure_logging()
    try:
        args = build_parser().parse_args(argv)  # inside: its errors are UsageErrors too
        return args.handler(args)
    except UsageError as error:
        print(f"qdmapper: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
