"""Ray closed to strangers and a real two-node run: loopback binds, token refusals, a node killed mid-run.

Every Ray here runs in its own process with a fresh HOME (so no developer's token
leaks in) and is stopped by the pids it started, never by `ray stop`.
"""

import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from contextlib import closing
from pathlib import Path

import httpx
import pytest
import yaml

from conftest import REPO
from services import Store
from services._cluster import listening_addresses
from services._reaper import command_line, descendants, reap, start_ticks
from tiny_config import tiny_config

# A two-node cluster on this machine: head and worker node of 1 CPU each, bound to
# loopback (Ray's single-machine mode), token authentication on. Commands on stdin:
# "kill-worker" waits until the worker node runs an evaluation, then SIGKILLs it.
CLUSTER_HOST = r"""
import json, os, sys, time
from ray.cluster_utils import Cluster
from services._reaper import command_line, descendants, start_ticks

def tree():
    return [[pid, start_ticks(pid)] for pid in descendants(os.getpid()) if start_ticks(pid) is not None]

cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
worker = cluster.add_node(num_cpus=1)
cluster.wait_for_nodes()
raylet = worker.all_processes["raylet"][0].process.pid
time.sleep(2)  # the agents start after the nodes register
print(json.dumps({"address": cluster.address, "head": cluster.head_node.node_id, "worker": worker.node_id,
                  "pids": tree()}), flush=True)
for line in sys.stdin:
    if line.strip() == "kill-worker":
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            running = [p for p in descendants(raylet) if "evaluate_map_on_node" in command_line(p)]
            if running:
                break
            time.sleep(0.05)
        pids = tree()
        cluster.remove_node(worker, allow_graceful=False)
        print(json.dumps({"killed": worker.node_id, "running": len(running), "pids": pids}), flush=True)
print(json.dumps({"pids": tree()}), flush=True)
cluster.shutdown()
"""

# A coordinator-side local Ray as ensure_ray starts it: reports its pids and the GCS address.
LOCAL_RAY = r"""
import json, os, sys
import ray
from services._cluster import start_local_ray
local = start_local_ray(1)
node = ray.get(ray.remote(lambda: ray.get_runtime_context().get_node_id()).remote())
print(json.dumps({"pids": local.pids, "gcs": ray.get_runtime_context().gcs_address, "node": node}), flush=True)
sys.stdin.read()
"""

# Ray started from a job's thread that then ends, as a served coordinator starts it; then
# the driver's CPU over 3 idle seconds (Ray's error listener spun a core once that thread
# was gone).
RAY_FROM_A_THREAD = r"""
import json, threading, time
import ray
from services import Settings, ensure_ray
job = threading.Thread(target=ensure_ray, args=(Settings(num_cpus=1),))
job.start()
job.join()
assert ray.is_initialized()
assert ray.get(ray.remote(lambda: 1).remote()) == 1
time.sleep(1.0)
cpu = time.process_time()
time.sleep(3.0)
print(json.dumps({"idle_cpu": time.process_time() - cpu}), flush=True)
"""

# Jobs that start together (validations submitted at once) each ask for Ray.
RAY_FROM_JOBS_AT_ONCE = r"""
import json, threading
import ray
from services import Settings, ensure_ray
errors = []
def job():
    try:
        ensure_ray(Settings(num_cpus=1))
        assert ray.get(ray.remote(lambda: 1).remote()) == 1
    except BaseException as error:
        errors.append(repr(error))
jobs = [threading.Thread(target=job) for _ in range(4)]
for thread in jobs:
    thread.start()
for thread in jobs:
    thread.join()
print(json.dumps({"errors": errors}), flush=True)
"""

# A Ray that ignores the single-machine mode (as a later Ray might): the loopback flag is
# not set, so Ray serves the host's address; start_local_ray must stop it and refuse.
EXPOSED_RAY = r"""
import json
import services._cluster as cluster
plain = cluster.DriverFlags.__init__
cluster.DriverFlags.__init__ = lambda self, loopback: plain(self, False)
try:
    cluster.start_local_ray(1)
except cluster.ClusterError as error:
    print(json.dumps({"error": str(error)}), flush=True)
"""

# A coordinator that serves its API on every interface (the user's choice, `serve --host
# 0.0.0.0`) starts its local Ray: only Ray's own sockets are held to loopback.
API_EVERYWHERE = r"""
import socket
from services._cluster import start_local_ray
api = socket.create_server(("0.0.0.0", 0))
start_local_ray(1)
print("started", flush=True)
"""

JOIN = r"""
import sys
from services import ClusterError
from services._cluster import join_ray
try:
    join_ray(sys.argv[1])
except ClusterError as error:
    print(error)
    sys.exit(3)
"""


def ray_env(home: Path, **extra: str) -> dict:
    """The environment of a process with its own HOME (its own ~/.ray/auth_token)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("RAY_", "QDMAPPER_"))}
    env.update(HOME=str(home), PYTHONPATH=str(REPO), **extra)
    return env


def alive(watched: list[tuple[int, int]]) -> list[int]:
    """The watched processes still running (same pid and start time)."""
    return [pid for pid, ticks in watched if start_ticks(pid) == ticks]


def evaluations_on(data_dir: Path, experiment_id: int, node: str) -> int:
    """Evaluations of one experiment a running coordinator has stored for one Ray node (a read-only look at its SQLite)."""
    database = data_dir / "qdmapper.db"
    if not database.exists():
        return 0
    with closing(sqlite3.connect(f"file:{database}?mode=ro", uri=True, timeout=10)) as connection:
        query = "select count(*) from evaluations where experiment_id = ? and node = ?"
        return connection.execute(query, (experiment_id, node)).fetchone()[0]


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class ClusterHost:
    """The two-node cluster process; remembers every pid it reported, to reap them all."""

    def __init__(self, home: Path) -> None:
        env = ray_env(home, RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0")
        self.process = subprocess.Popen([sys.executable, "-c", CLUSTER_HOST], env=env, cwd=REPO, text=True,
                                        stdin=subprocess.PIPE, stdout=subprocess.PIPE)  # fmt: skip
        self.watched: list[tuple[int, int]] = [(self.process.pid, start_ticks(self.process.pid))]
        self.info = self.read()

    def read(self) -> dict:
        line = self.process.stdout.readline()
        assert line, f"the cluster host ended (exit code {self.process.poll()})"
        message = json.loads(line)
        self.watched += [tuple(pair) for pair in message.get("pids", [])]
        return message

    def kill_worker(self) -> dict:
        self.process.stdin.write("kill-worker\n")
        self.process.stdin.flush()
        return self.read()

    def stop(self) -> None:
        self.process.stdin.close()
        try:
            self.read()
            self.process.wait(timeout=60)
        except (AssertionError, subprocess.TimeoutExpired):
            pass
        reap(self.watched)  # the agents of killed nodes hang instead of exiting (see services/_cluster.py)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    home = tmp_path_factory.mktemp("cluster-home")
    host = ClusterHost(home)
    host.home = home
    yield host
    host.stop()
    assert not alive(host.watched), "the cluster's processes outlived it"


class Server:
    """`qdmapper serve` in its own process, with its own HOME and data directory."""

    def __init__(self, home: Path, data_dir: Path, ray_address: str) -> None:
        """``ray_address`` empty: the coordinator starts its own local Ray."""
        self.port = free_port()
        env = ray_env(home, **({"QDMAPPER_RAY_ADDRESS": ray_address} if ray_address else {}))
        command = [sys.executable, "-m", "api.cli", "serve", "--port", str(self.port), "--data-dir", str(data_dir)]
        self.log = data_dir.parent / f"serve-{self.port}.log"  # a file: a full pipe would block the server
        with self.log.open("wb") as log:
            self.process = subprocess.Popen(command, env=env, cwd=REPO, stdout=log, stderr=subprocess.STDOUT)
        self.client = httpx.Client(base_url=f"http://127.0.0.1:{self.port}", timeout=10)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                self.client.get("/health").raise_for_status()
                return
            except httpx.TransportError:
                assert self.process.poll() is None, self.log.read_text()[-2000:]
                time.sleep(0.2)
        raise AssertionError("the coordinator did not start")

    def wait(self, experiment_id: int, until, seconds: float) -> dict:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            view = self.client.get(f"/experiments/{experiment_id}").json()
            if until(view):
                return view
            time.sleep(0.1)
        raise AssertionError(f"experiment {experiment_id} stuck: {view}")

    def stop(self) -> None:
        """SIGTERM: uvicorn shuts the app down, then ends by the same signal (exit code -15)."""
        self.process.send_signal(signal.SIGTERM)
        code = self.process.wait(timeout=60)
        assert code in (0, -signal.SIGTERM), self.log.read_text()[-2000:]


@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGKILL], ids=["sigterm", "sigkill"])
def test_a_local_ray_listens_on_loopback_asks_for_its_token_and_stops_with_the_coordinator(tmp_path, stop):
    home, stranger = tmp_path / "home", tmp_path / "stranger"
    home.mkdir(), stranger.mkdir()
    coordinator = subprocess.Popen([sys.executable, "-c", LOCAL_RAY], env=ray_env(home), cwd=REPO, text=True,
                                   stdin=subprocess.PIPE, stdout=subprocess.PIPE)  # fmt: skip
    try:
        info = json.loads(coordinator.stdout.readline())
        watched = [(pid, start_ticks(pid)) for pid in info["pids"]]
        tree = {coordinator.pid, *info["pids"], *descendants(coordinator.pid)}
        sockets = listening_addresses(tree)
        assert len(sockets) >= 5, sockets  # GCS, raylet (2), driver, worker, agents, metrics
        assert all(address.startswith("127.0.0.1:") for address in sockets), sockets
        assert info["gcs"].startswith("127.0.0.1:")
        assert (home / ".ray" / "auth_token").is_file()  # Ray made the token: authentication is on

        refused = subprocess.run([sys.executable, "-c", JOIN, info["gcs"]], env=ray_env(stranger), cwd=REPO,
                                 capture_output=True, text=True, timeout=120)  # fmt: skip
        assert refused.returncode == 3, refused.stderr[-2000:]
        assert "refused this coordinator" in refused.stdout and "token" in refused.stdout
        assert "Traceback" not in refused.stdout + refused.stderr
    finally:
        coordinator.send_signal(stop)
        coordinator.wait(timeout=60)
    deadline = time.monotonic() + 20
    while alive(watched) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = alive(watched)
    reap(watched)
    assert not left, f"left behind after {stop.name}: {left}"


def _run_script(tmp_path: Path, script: str) -> tuple[Path, subprocess.CompletedProcess]:
    """Run a script as a coordinator with its own HOME (tmp_path / "home"): the HOME and the finished process."""
    home = tmp_path / "home"
    home.mkdir()
    run = subprocess.run([sys.executable, "-c", script], env=ray_env(home), cwd=REPO,
                         capture_output=True, text=True, timeout=180)  # fmt: skip
    return home, run


def test_the_sockets_of_a_process_are_read_with_their_addresses():
    with socket.create_server(("127.0.0.1", 0)) as near, socket.create_server(("0.0.0.0", 0)) as far:
        expected = {f"127.0.0.1:{near.getsockname()[1]}", f"0.0.0.0:{far.getsockname()[1]}"}
        assert expected <= set(listening_addresses({os.getpid()}))
    assert not expected & set(listening_addresses({os.getpid()}))  # closed: no longer listening


def test_a_ray_without_the_constants_it_needs_is_refused_with_the_reason(monkeypatch):
    from ray._private import ray_constants

    from services import ClusterError
    from services._cluster import DriverFlags

    monkeypatch.delattr(ray_constants, "ENABLE_RAY_CLUSTER")  # as a Ray that renamed it would be
    with pytest.raises(ClusterError, match="lacks ENABLE_RAY_CLUSTER .*constraints.txt"):
        with DriverFlags(loopback=True):
            pass


def test_an_api_served_on_every_interface_does_not_stop_the_local_ray(tmp_path):
    _, run = _run_script(tmp_path, API_EVERYWHERE)
    assert run.returncode == 0 and run.stdout.strip().endswith("started"), run.stderr[-2000:]


def _host_address() -> str | None:
    """The host's own address as Ray finds it without a node (the source of a route out), or None."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.connect(("8.8.8.8", 80))  # a UDP connect sends nothing: it only picks a route
        except OSError:
            return None
        address = probe.getsockname()[0]
    return None if address.startswith("127.") else address


def _processes_with_home(home: Path) -> list[int]:
    """Processes whose environment has HOME=home (what a Ray started with that HOME left running)."""
    marker = f"HOME={home}".encode()
    found = []
    for entry in Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and marker in (entry / "environ").read_bytes().split(b"\0"):
                found.append(int(entry.name))
        except OSError:
            continue
    return found


def _assert_nothing_left(home: Path, message: str) -> None:
    """Within 20 s no process with that HOME is left (a Ray's agents take a moment to exit)."""
    deadline = time.monotonic() + 20
    while _processes_with_home(home) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _processes_with_home(home), message


def test_a_local_ray_that_listens_beyond_loopback_is_stopped_and_refused(tmp_path):
    if _host_address() is None:
        pytest.skip("this host has no route beyond loopback: Ray could not expose anything")
    home, run = _run_script(tmp_path, EXPOSED_RAY)
    assert run.returncode == 0, run.stderr[-2000:]
    error = json.loads(run.stdout.strip().splitlines()[-1])["error"]
    assert "listened beyond loopback" in error and "constraints.txt" in error and "127.0.0.1:" not in error
    _assert_nothing_left(home, "the exposed Ray was left running")


def test_jobs_that_start_at_once_start_one_ray_and_leave_nothing_behind(tmp_path):
    home, run = _run_script(tmp_path, RAY_FROM_JOBS_AT_ONCE)
    assert run.returncode == 0, run.stderr[-2000:]
    assert json.loads(run.stdout.strip().splitlines()[-1])["errors"] == []  # were: "called ray.init twice"
    _assert_nothing_left(home, "a Ray was left running")


def test_ray_started_from_a_job_thread_that_ends_leaves_the_coordinator_idle(tmp_path):
    _, run = _run_script(tmp_path, RAY_FROM_A_THREAD)
    assert run.returncode == 0, run.stderr[-2000:]
    idle_cpu = json.loads(run.stdout.strip().splitlines()[-1])["idle_cpu"]
    assert idle_cpu < 1.0, f"the idle driver used {idle_cpu:.2f} CPU seconds in 3 s (a spinning thread)"


def test_a_served_coordinator_stopped_mid_run_leaves_no_ray_behind(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    server = Server(home, tmp_path / "data", ray_address="")
    try:
        response = server.client.post("/experiments", json=tiny_config("stopped", evaluations=64))
        assert response.status_code == 201, response.text
        server.wait(response.json()["id"], lambda v: v["evaluations_done"] >= 1, 180)
        tree = descendants(server.process.pid)
        watched = [(pid, start_ticks(pid)) for pid in tree]
        sockets = listening_addresses({server.process.pid, *tree})
        assert all(address.startswith("127.0.0.1:") for address in sockets), sockets
        assert any("ray::DashboardAgent" in command_line(pid) for pid in tree)  # the agents are in the count
    finally:
        server.stop()
    deadline = time.monotonic() + 30
    while alive(watched) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = [(pid, command_line(pid)) for pid in alive(watched)]
    reap([(pid, ticks) for pid, ticks in watched if ticks is not None])
    assert not left, f"left behind after SIGTERM: {left}"


def test_joining_without_the_token_is_a_clear_error_over_http_and_on_the_command_line(cluster, tmp_path):
    stranger = tmp_path / "stranger"
    stranger.mkdir()
    address = cluster.info["address"]
    server = Server(stranger, tmp_path / "data", address)
    try:
        response = server.client.post("/experiments", json=tiny_config("refused"))
        assert response.status_code == 201, response.text
        view = server.wait(response.json()["id"], lambda v: v["status"] in ("failed", "done"), 120)
        assert view["status"] == "failed"
        assert "refused this coordinator" in view["error"] and "RAY_AUTH_TOKEN_PATH" in view["error"]
    finally:
        server.stop()

    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(tiny_config("refused-cli")))
    run = subprocess.run([sys.executable, "-m", "api.cli", "run", str(config), "--data-dir", str(tmp_path / "cli")],
                         env=ray_env(stranger, QDMAPPER_RAY_ADDRESS=address), cwd=REPO,
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert run.returncode == 2, run.stderr[-2000:]
    assert "refused this coordinator" in run.stderr and "Traceback" not in run.stderr


def test_an_experiment_runs_on_both_nodes_and_survives_losing_one(cluster, tmp_path):
    head, worker = cluster.info["head"], cluster.info["worker"]
    data_dir = tmp_path / "data"
    server = Server(cluster.home, data_dir, cluster.info["address"])
    try:
        # A first experiment warms both nodes: a node's first Ray worker takes a while to
        # import, and on a slow machine the head alone could otherwise finish the measured run
        # before the worker node delivered anything.
        warm_up = server.client.post("/experiments", json=tiny_config("warm-up", evaluations=16)).json()["id"]
        server.wait(warm_up, lambda v: v["status"] not in ("queued", "running"), 180)
        config = tiny_config("two-nodes", evaluations=48)
        response = server.client.post("/experiments", json=config)
        assert response.status_code == 201, response.text
        experiment_id = response.json()["id"]
        def worker_delivered_or_ended(view: dict) -> bool:
            return evaluations_on(data_dir, experiment_id, worker) >= 1 or view["status"] not in ("queued", "running")

        at_first = server.wait(experiment_id, worker_delivered_or_ended, 120)
        killed = cluster.kill_worker()
        assert killed["running"] >= 1, f"the worker node ran no evaluation in 60 s; the run at its first: {at_first}"
        before = server.client.get(f"/experiments/{experiment_id}").json()
        assert before["evaluations_done"] < before["evaluations_total"], "killed too late: the run was over"
        view = server.wait(experiment_id, lambda v: v["status"] not in ("queued", "running"), 180)
        assert view["status"] == "done", view
        cells = server.client.get(f"/experiments/{experiment_id}/archive").json()
        environments = server.client.get(f"/experiments/{experiment_id}/environments").json()
    finally:
        server.stop()

    evaluations = Store(f"sqlite:///{data_dir / 'qdmapper.db'}").evaluations(experiment_id)
    assert len(evaluations) == view["evaluations_total"] == 48
    assert len({(e.iteration, e.batch_index) for e in evaluations}) == 48  # no map twice
    assert {e.node for e in evaluations} == {head, worker}
    assert not [e.failure_reason for e in evaluations if "worker error" in (e.failure_reason or "")]
    assert cells and {cell["node"] for cell in cells} <= {head, worker}
    # Both nodes run the same checkout and build: one worker set-up, its maps from both nodes.
    (setup,) = [entry for entry in environments if entry["role"] == "worker"]
    assert setup["nodes"] == sorted({head, worker}) and setup["maps"] == 48
