"""Latency of the archive and cell endpoints under 50 concurrent clients while an experiment runs (real uvicorn, loopback)."""

import argparse
import asyncio
import datetime
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import aiohttp
import httpx
import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from workers import cpu_model, current_environment, source_label  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "api_load.md"
TARGET_P99_MS = 200.0


def free_port() -> int:
    """A TCP port free on the loopback now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class Coordinator:
    """A `qdmapper serve` subprocess on the loopback, in its own process group, stopped on exit."""

    def __init__(self, data_dir: Path, port: int, num_cpus: int, log: Path) -> None:
        self.url = f"http://127.0.0.1:{port}"
        environment = {**os.environ, "QDMAPPER_DATA_DIR": str(data_dir), "QDMAPPER_NUM_CPUS": str(num_cpus),
                       "RAY_ADDRESS": "local"}  # its own Ray, even where a `ray start` cluster runs on the machine  # fmt: skip
        command = [sys.executable, "-m", "api.cli", "serve", "--host", "127.0.0.1", "--port", str(port)]
        self.log = open(log, "w")
        self.process = subprocess.Popen(command, cwd=REPO, env=environment, stdout=self.log, stderr=subprocess.STDOUT,
                                        start_new_session=True)  # fmt: skip

    def wait_ready(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"the coordinator exited with {self.process.returncode}; see {self.log.name}")
            try:
                if httpx.get(f"{self.url}/health", timeout=1.0).status_code == 200:
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.3)
        raise RuntimeError(f"the coordinator did not answer within {seconds:g} s")

    def log_tail(self, lines: int = 40) -> str:
        """The end of the coordinator's log (to show why a run broke)."""
        self.log.flush()
        return "\n".join(Path(self.log.name).read_text().splitlines()[-lines:])

    def stop(self) -> None:
        """SIGTERM (the coordinator stops its queue and Ray), then SIGKILL of the group if it lingers."""
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGTERM)
            try:
                self.process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()
        self.log.close()


def wait_for_cells(client: httpx.Client, experiment_id: int, cells: int, seconds: float) -> int:
    """Wait until the running experiment's archive has ``cells`` cells; return how many it has."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        view = client.get(f"/experiments/{experiment_id}").json()
        if view["status"] in ("done", "failed", "cancelled"):
            raise RuntimeError(f"the experiment ended ({view['status']} {view['error']}) before the load; raise its evaluations")
        filled = len(client.get(f"/experiments/{experiment_id}/archive").json())
        if filled >= cells:
            return filled
        time.sleep(1.0)
    raise RuntimeError(f"the archive did not reach {cells} cells within {seconds:g} s")


async def load(url: str, experiment_id: int, cells: list[int], clients: int, requests: int, think: float = 0.0,
               library: str = "aiohttp") -> dict[str, list]:  # fmt: skip
    """``requests`` GETs spread over ``clients`` concurrent connections, half archive, half one cell.

    Each client waits ``think`` seconds after each answer (0: a closed loop, the next request at once;
    a dashboard polls about once a second), starting at a random point of its first wait. ``library``
    is the HTTP client, aiohttp or httpx (httpx costs about 4 ms of CPU per request on this machine,
    aiohttp about 1 ms, on the cores the server shares).
    Returns the latencies in ms per endpoint, and under "errors" the requests whose connection failed.
    """
    latencies: dict[str, list[float]] = {"archive": [], "cell": [], "errors": []}
    queue: asyncio.Queue = asyncio.Queue()
    picker = random.Random(0)
    for number in range(requests):
        queue.put_nowait(("archive", f"/experiments/{experiment_id}/archive") if number % 2 == 0
                         else ("cell", f"/experiments/{experiment_id}/archive/{picker.choice(cells)}"))  # fmt: skip

    async def client_loop(get, offset: float) -> None:
        await asyncio.sleep(offset)
        while not queue.empty():
            kind, path = queue.get_nowait()
            start = time.perf_counter()
            try:
                status, text = await get(path)
            except (httpx.TransportError, aiohttp.ClientConnectionError) as error:  # a dropped connection: reported
                latencies["errors"].append(f"GET {path}: {type(error).__name__} {error}")
                continue
            elapsed = (time.perf_counter() - start) * 1000
            if status != 200:
                raise RuntimeError(f"GET {path}: {status} {text[:200]}")
            latencies[kind].append(elapsed)
            await asyncio.sleep(think)

    offsets = [picker.uniform(0, think) for _ in range(clients)]
    if library == "aiohttp":
        timeout = aiohttp.ClientTimeout(total=60.0)
        async with aiohttp.ClientSession(url, connector=aiohttp.TCPConnector(limit=clients), timeout=timeout) as session:

            async def get(path: str) -> tuple[int, str]:
                async with session.get(path) as response:
                    body = await response.read()
                    return response.status, body.decode(errors="replace")

            await asyncio.gather(*(client_loop(get, offset) for offset in offsets))
    else:
        limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
        async with httpx.AsyncClient(base_url=url, limits=limits, timeout=60.0) as client:

            async def get(path: str) -> tuple[int, str]:
                response = await client.get(path)
                return response.status_code, response.text

            await asyncio.gather(*(client_loop(get, offset) for offset in offsets))
    return latencies


def process_cpu_seconds(pid: int) -> float:
    """User and system CPU seconds of a process so far (all its threads), from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def percentiles(values: list[float]) -> tuple[float, float, float]:
    return tuple(float(np.percentile(values, q)) for q in (50, 95, 99))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--config", type=Path, default=REPO / "configs" / "quick.yaml")
    parser.add_argument("--evaluations", type=int, default=2000, help="the experiment's budget (it must outlast the load)")
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--requests", type=int, default=3000, help="GETs under load in total")
    parser.add_argument("--think-seconds", type=float, default=1.0, help="each client's wait between requests in the polling phase")
    parser.add_argument("--baseline-requests", type=int, default=200, help="GETs of the one-client baseline")
    parser.add_argument("--min-cells", type=int, default=50, help="archive cells before the load starts")
    parser.add_argument("--num-cpus", type=int, default=2, help="the coordinator's local Ray")
    parser.add_argument("--warmup-seconds", type=float, default=900)
    parser.add_argument("--server-log", type=Path, help="keep the coordinator's log here (default: with its data, removed)")
    parser.add_argument("--libraries", type=lambda text: text.split(","), default=["aiohttp", "httpx"],
                        help="the clients' HTTP libraries, comma-separated; the first one's phases decide the verdict")
    parser.add_argument("--no-write", action="store_true", help="print the report only")
    args = parser.parse_args()

    config = yaml.safe_load(args.config.read_text())
    config["search"]["evaluations"] = args.evaluations
    load_average = os.getloadavg()
    with tempfile.TemporaryDirectory() as data:
        server = Coordinator(Path(data), free_port(), args.num_cpus, args.server_log or Path(data) / "server.log")
        try:
            server.wait_ready(120)
            with httpx.Client(base_url=server.url, timeout=60.0) as client:
                submitted = client.post("/experiments", json=config)
                submitted.raise_for_status()
                experiment_id = submitted.json()["id"]
                filled = wait_for_cells(client, experiment_id, args.min_cells, args.warmup_seconds)
                cells = [cell["index"] for cell in client.get(f"/experiments/{experiment_id}/archive").json()]
                start_view = client.get(f"/experiments/{experiment_id}").json()
                baseline = asyncio.run(load(server.url, experiment_id, cells, 1, args.baseline_requests))
                phases = {}
                for library in args.libraries:
                    for name, think in (("polling", args.think_seconds), ("closed loop", 0.0)):
                        started, client_cpu = time.perf_counter(), time.process_time()
                        server_cpu = process_cpu_seconds(server.process.pid)
                        latencies = asyncio.run(load(server.url, experiment_id, cells, args.clients, args.requests, think, library))
                        cpu = ((time.process_time() - client_cpu) * 1000 / args.requests,
                               (process_cpu_seconds(server.process.pid) - server_cpu) * 1000 / args.requests)
                        phases[(library, name)] = (latencies, time.perf_counter() - started, cpu)
                end_view = client.get(f"/experiments/{experiment_id}").json()
                filled_after = len(client.get(f"/experiments/{experiment_id}/archive").json())
                client.post(f"/experiments/{experiment_id}/cancel")
        except Exception:
            print(f"--- the coordinator's log, last lines ---\n{server.log_tail()}", file=sys.stderr)
            raise
        finally:
            server.stop()

    rows, summaries, errors = [], [], list(baseline["errors"])
    for (library, name), (latencies, seconds, (client_cpu, server_cpu)) in phases.items():
        for kind in ("archive", "cell"):
            one, many = percentiles(baseline[kind]), percentiles(latencies[kind])
            rows.append(f"| {library} | {name} | {kind} | {len(latencies[kind])} | {many[0]:.1f} | {many[1]:.1f} | {many[2]:.1f} | "
                        f"{one[0]:.1f} | {one[2]:.1f} | {many[0] / one[0]:.2f} |")  # fmt: skip
        both = percentiles(latencies["archive"] + latencies["cell"])
        verdict = "met" if both[2] < TARGET_P99_MS and not latencies["errors"] else "NOT met"
        summaries.append(f"- {library}, {name}: p50 {both[0]:.1f} ms, p95 {both[1]:.1f} ms, p99 {both[2]:.1f} ms; "
                         f"{args.requests / seconds:.0f} requests/s over {seconds:.1f} s; {len(latencies['errors'])} failed "
                         f"connections; CPU per request: clients {client_cpu:.2f} ms, coordinator {server_cpu:.2f} ms (its "
                         f"experiment's share included); p99 < {TARGET_P99_MS:g} ms {verdict}.")  # fmt: skip
        errors += latencies["errors"]
    command = (f"python benchmarks/bench_api_load.py --config {args.config.relative_to(REPO)} --evaluations {args.evaluations} "
               f"--clients {args.clients} --requests {args.requests} --think-seconds {args.think_seconds:g} "
               f"--baseline-requests {args.baseline_requests} --min-cells {args.min_cells} --num-cpus {args.num_cpus} "
               f"--libraries {','.join(args.libraries)}")  # fmt: skip
    report = "\n".join([
        "# API under load: archive and cell endpoints during a run",
        "",
        f"Command: `{command}`  ",
        f"Code: {source_label(current_environment().record)}  ",
        f"Machine: {cpu_model()}, {os.cpu_count()} cores; load average {load_average[0]:.2f} / {load_average[1]:.2f} / "
        f"{load_average[2]:.2f} (1/5/15 min) at start, {os.getloadavg()[0]:.2f} at the end; date: {datetime.date.today()}.",
        "",
        f"A real coordinator (`qdmapper serve`, uvicorn on 127.0.0.1, SQLite in WAL mode, a local Ray of {args.num_cpus} CPUs) "
        f"runs `{args.config.name}` with {args.evaluations} evaluations while the load runs. The load starts once the archive "
        f"holds {filled} cells ({start_view['evaluations_done']} maps evaluated) and the experiment was still "
        f"`{end_view['status']}` at its end ({end_view['evaluations_done']} maps, {filled_after} cells). In each phase "
        f"{args.clients} concurrent asyncio clients (one process, one connection each) share {args.requests} GETs, "
        "alternately the whole archive "
        f"(`/experiments/{{id}}/archive`) and one random filled cell (`/experiments/{{id}}/archive/{{cell}}`): 'polling' "
        f"clients wait {args.think_seconds:g} s after each answer, as a dashboard does; 'closed loop' clients send the next "
        f"request at once. Each pair of phases runs with one HTTP client library ({', '.join(args.libraries)}); the clients "
        "share the 2 cores with the server and the experiment, so their own CPU per request is reported. "
        f"The baseline is {args.baseline_requests} GETs by one aiohttp client just before, in the same process, "
        "against the same server. Latencies in ms, from request to full body.",
        "",
        "| client | phase | endpoint | requests | p50 | p95 | p99 | 1-client p50 | 1-client p99 | p50 / 1-client p50 |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        *rows,
        "",
        *summaries,
        "",
        *[f"- failed: {error}" for error in errors[:10]],
    ])  # fmt: skip
    print(report)
    if not args.no_write:
        RESULTS.write_text(report)


if __name__ == "__main__":
    main()
