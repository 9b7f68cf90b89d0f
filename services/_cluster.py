"""Connecting to Ray: a local cluster bound to loopback by default, or an existing one by address.

Ray 2.61 turns a node address of 127.0.0.1 into the host's own address before it
starts or joins a node, so its servers listen on every interface. Only in its
single-machine mode (the one it uses on macOS and Windows, environment variable
``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``) does it keep 127.0.0.1, and then the GCS,
the raylet, the workers, the dashboard head and both agents bind loopback.
:class:`DriverFlags` switches that mode on for the one ``ray.init`` call that needs it.

The dashboard head (its minimal form: usage stats, no web UI), the dashboard agent and
the runtime-env agent start with every Ray node whatever ``include_dashboard`` says;
on a local Ray they listen on loopback only. When the raylet dies the two agents try
to report it to the dead GCS and hang there for minutes instead of exiting, so
:class:`LocalRay` stops them itself, and a watcher process (``services/_reaper.py``)
stops them when the coordinator dies without running its exit hooks (SIGKILL, or
uvicorn ending on the SIGTERM it received).
"""

import atexit
import ipaddress
import logging
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Callable

import ray
from ray._private import ray_constants

from services._memory import freeze_long_lived_objects
from services._reaper import command_line, descendants, reap, start_ticks
from services._settings import Settings

_LOG = logging.getLogger("qdmapper.cluster")
_OBJECT_STORE_BYTES = 512 * 1024**2
_LOOPBACK = "127.0.0.1"
_LOOPBACK_NAMES = {"127.0.0.1", "localhost", "::1"}
_AGENTS = {"ray::DashboardAgent", "ray::RuntimeEnvAgent"}
_AGENT_WAIT_SECONDS = 10.0
_DRIVER_POLL_SECONDS = 1.0
_REAPER = Path(__file__).with_name("_reaper.py")


class ClusterError(RuntimeError):
    """Ray could not be joined (a missing or wrong token, nobody at the address)."""


class DriverFlags:
    """Context manager: how the ``ray.init`` inside it sets this process up; restored on exit.

    Parameters
    ----------
    loopback : bool
        Keep 127.0.0.1 as the node address instead of the host's: the flag that
        ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0`` sets at import.

    Ray's C++ failure-signal handler (``RAY_DISABLE_FAILURE_SIGNAL_HANDLER``) is left
    out of this process: it takes SIGTERM over from Python and aborts, so neither the
    server's graceful shutdown nor the atexit hook that stops the local Ray would run.
    """

    def __init__(self, loopback: bool) -> None:
        self.loopback = loopback

    #: The constants of Ray 2.61 that this module sets or reads (ray is not pinned outside constraints.txt).
    NAMES = ("ENABLE_RAY_CLUSTER", "RAY_DISABLE_FAILURE_SIGNAL_HANDLER", "PROCESS_TYPE_RAYLET")

    def __enter__(self) -> "DriverFlags":
        missing = [name for name in self.NAMES if not hasattr(ray_constants, name)]
        if missing:
            raise ClusterError(f"ray {ray.__version__} lacks {', '.join(missing)} (ray._private.ray_constants), which "
                               "QD-MAPPER sets to keep a local Ray on loopback; install the tested ray "
                               "(pip install -c constraints.txt -e ., as `make install` does)")  # fmt: skip
        self._previous = (ray_constants.ENABLE_RAY_CLUSTER, ray_constants.RAY_DISABLE_FAILURE_SIGNAL_HANDLER)
        if self.loopback:
            ray_constants.ENABLE_RAY_CLUSTER = False
        ray_constants.RAY_DISABLE_FAILURE_SIGNAL_HANDLER = True
        return self

    def __exit__(self, *exc_info) -> None:
        ray_constants.ENABLE_RAY_CLUSTER, ray_constants.RAY_DISABLE_FAILURE_SIGNAL_HANDLER = self._previous


class LocalRay:
    """The Ray processes this coordinator started, and how to stop every one of them.

    ``ray.shutdown()`` stops what ``ray.init`` started itself (GCS, raylet, monitor,
    dashboard head, log monitor); the raylet's children (the two agents, workers) are
    recorded here with their start times and stopped by pid, never by name.
    """

    def __init__(self) -> None:
        self._watched: list[tuple[int, int]] = []
        self._reaper: subprocess.Popen | None = None
        self._raylet: int | None = None
        self._lock = threading.Lock()
        self._stopped = False

    def adopt(self) -> None:
        """Record the local node's processes (waiting for both agents) and start the watcher."""
        node = ray._private.worker._global_node
        head = [info.process.pid for infos in node.all_processes.values() for info in infos]
        raylet = self._raylet = node.all_processes[ray_constants.PROCESS_TYPE_RAYLET][0].process.pid
        deadline = time.monotonic() + _AGENT_WAIT_SECONDS
        children = descendants(raylet)
        while not _AGENTS <= {command_line(pid) for pid in children} and time.monotonic() < deadline:
            time.sleep(0.1)
            children = descendants(raylet)
        self._watch(head + children)
        self._reaper = subprocess.Popen(
            [sys.executable, "-I", str(_REAPER)],
            stdin=subprocess.PIPE,
            text=True,
            start_new_session=True,  # a Ctrl-C or SIGTERM meant for the coordinator's group is not for it
        )
        self._reaper.stdin.write("".join(f"{pid} {ticks}\n" for pid, ticks in self._watched))
        self._reaper.stdin.flush()

    @property
    def pids(self) -> list[int]:
        """The pids of the processes this local Ray is known to have started."""
        return [pid for pid, _ in self._watched]

    def stop(self) -> None:
        """Disconnect and stop the local Ray, its agents and workers included (idempotent)."""
        with self._lock:
            if self._stopped:
                return
            self._stopped = True
            if self._raylet is not None:
                self._watch(descendants(self._raylet))  # workers started since adopt()
            ray.shutdown()
            reap(self._watched)
            if self._reaper is not None:
                # Nothing is left for the watcher, whose grace period is for a coordinator
                # that died: stopped now, not after that grace (2 s at every exit).
                self._reaper.kill()
                self._reaper.wait(timeout=30)
                self._reaper.stdin.close()

    def _watch(self, pids: list[int]) -> None:
        known = {pid for pid, _ in self._watched}
        for pid in pids:
            ticks = start_ticks(pid)
            if ticks is not None and pid not in known:
                self._watched.append((pid, ticks))


#: Ray is one per process: jobs that start at once (experiment and validation threads)
#: must start it once, the others waiting and then using it.
_RAY_START = threading.Lock()


def ensure_ray(settings: Settings) -> None:
    """Start or join Ray once per process.

    A local Ray (no ``settings.ray_address``) listens on 127.0.0.1 only and is stopped,
    agents included, when this process exits (normal exit or SIGTERM). Ray's token
    authentication stays as Ray sets it: a new local cluster makes a token
    (``~/.ray/auth_token``) that its own workers share; joining a cluster needs that
    cluster's token (``RAY_AUTH_TOKEN_PATH`` or ``~/.ray/auth_token``). A user who sets
    ``RAY_AUTH_MODE`` sets it for Ray itself; nothing here changes it.

    Raises
    ------
    ClusterError
        When the cluster at ``settings.ray_address`` refuses this process (its token is
        missing or wrong) or cannot be reached.
    """
    with _RAY_START:
        if ray.is_initialized():
            return
        if settings.ray_address:
            start = lambda: join_ray(settings.ray_address)  # noqa: E731
        else:
            start = lambda: start_local_ray(settings.num_cpus)  # noqa: E731
        if threading.current_thread() is threading.main_thread():
            start()
        else:
            _start_on_driver_thread(start)
        freeze_long_lived_objects()  # Ray's own objects live as long as the connection


def _start_on_driver_thread(start: Callable[[], object]) -> None:
    """Run ``start`` (a ``ray.init``) on a thread that lives as long as the connection.

    Ray's driver polls the GCS for error messages on a thread of its own; once the thread
    that called ``ray.init`` has exited, that poll returns at once, every time, and the
    loop spins a whole core for as long as the process lives (Ray 2.61, measured). A
    server starts Ray from an experiment's or a validation's thread, which ends with its
    job, so the call runs here instead, on a thread that waits for ``ray.shutdown``.
    """
    started = threading.Event()
    failure: list[BaseException] = []

    def host() -> None:
        try:
            start()
        except BaseException as error:  # handed to the caller's thread
            failure.append(error)
            return
        finally:
            started.set()
        while ray.is_initialized():
            time.sleep(_DRIVER_POLL_SECONDS)

    threading.Thread(target=host, name="ray-driver", daemon=True).start()
    started.wait()
    if failure:
        raise failure[0]


def join_ray(address: str) -> None:
    """Join the Ray cluster at ``address`` (``HOST:PORT``), or raise :class:`ClusterError`."""
    _LOG.info("joining Ray cluster at %s", address)
    host = address.rsplit(":", 1)[0].strip("[]")
    try:
        # A cluster on this machine bound to loopback is reached on loopback.
        with DriverFlags(loopback=host in _LOOPBACK_NAMES):
            ray.init(address=address, include_dashboard=False, log_to_driver=False)
    except ray.exceptions.AuthenticationError as error:
        raise ClusterError(
            f"the Ray cluster at {address} refused this coordinator ({_first_sentence(error)}) "
            "Copy the cluster's token (`ray get-auth-token` on its head) to ~/.ray/auth_token "
            "here, or to a file named by RAY_AUTH_TOKEN_PATH."
        ) from error
    except (ConnectionError, TimeoutError, ValueError) as error:
        raise ClusterError(f"cannot join the Ray cluster at {address}: {_first_sentence(error)}") from error


def start_local_ray(num_cpus: int) -> LocalRay:
    """Start a Ray of ``num_cpus`` CPUs on 127.0.0.1, stopped when this process exits."""
    _LOG.info("starting a local Ray with %d CPUs on %s", num_cpus, _LOOPBACK)
    with DriverFlags(loopback=True):
        ray.init(
            # "local": a new Ray even where another was started with `ray start` on this
            # machine (Ray would join that one and refuse num_cpus); joining is by address.
            address="local",
            num_cpus=num_cpus,
            include_dashboard=False,
            object_store_memory=_OBJECT_STORE_BYTES,
            log_to_driver=False,
            _node_ip_address=_LOOPBACK,
        )
    local = LocalRay()
    local.adopt()
    # Ray's own processes only: this one may serve the API on an address its user chose.
    exposed = [address for address in listening_addresses(set(local.pids)) if not _on_loopback(address)]
    if exposed:
        # Security first: a Ray that ignored the single-machine mode serves every interface.
        local.stop()
        raise ClusterError(f"the local Ray listened beyond loopback ({', '.join(sorted(exposed))}): ray "
                           f"{ray.__version__} does not keep the single-machine mode QD-MAPPER relies on; install the "
                           "tested ray (constraints.txt), or start Ray yourself behind a firewall and set "
                           "QDMAPPER_RAY_ADDRESS")  # fmt: skip
    # SIGTERM ends the process through atexit too: in the main thread ray.init sets a
    # handler that exits; the server's uvicorn exits normally on it (see DriverFlags).
    atexit.register(local.stop)  # runs before Ray's own atexit shutdown (registered at import)
    return local


def listening_addresses(pids: set[int]) -> list[str]:
    """Local addresses ("ip:port") of the TCP sockets these processes listen on (Linux /proc)."""
    inodes = set()
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
                if target.startswith("socket:["):
                    inodes.add(target[8:-1])
        except OSError:
            continue  # gone, or not ours to read
    found = []
    for table, family in (("tcp", socket.AF_INET), ("tcp6", socket.AF_INET6)):
        try:
            rows = Path(f"/proc/net/{table}").read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            fields = row.split()
            if fields[3] == "0A" and fields[9] in inodes:  # 0A: LISTEN
                address, port = fields[1].split(":")
                found.append(f"{_decode_address(address, family)}:{int(port, 16)}")
    return found


def _decode_address(hex_address: str, family: int) -> str:
    """An address of /proc/net/tcp{,6} as text (an IPv4-mapped IPv6 address as its IPv4)."""
    raw = bytes.fromhex(hex_address)
    words = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))  # each 32-bit word in host order
    if family == socket.AF_INET6 and words[:12] == b"\0" * 10 + b"\xff\xff":
        return socket.inet_ntop(socket.AF_INET, words[12:])
    return socket.inet_ntop(family, words)


def _on_loopback(address: str) -> bool:
    return ipaddress.ip_address(address.rsplit(":", 1)[0]).is_loopback


def _first_sentence(error: BaseException) -> str:
    text = str(error).strip() or type(error).__name__
    return text.split(". ")[0].rstrip(".") + "."
