"""The coordinator's job queue: a thread that starts queued experiments while the cluster has room."""

import logging
import threading
import time
from collections.abc import Callable

import ray

from services._experiment_runner import ExperimentRunner
from services._storage import JobStatus, Store

_LOG = logging.getLogger("qdmapper.queue")
_POLL_SECONDS = 0.5


class ClusterLoad:
    """Maps under way per running experiment, and whether the cluster has been idle in part.

    Parameters
    ----------
    idle_seconds : float
        How long the maps under way must stay fewer than the cluster's CPUs before
        another experiment may start (a round boundary dips for a moment).
    """

    def __init__(self, idle_seconds: float = 2.0) -> None:
        self.idle_seconds = idle_seconds
        self._lock = threading.Lock()
        # None: an experiment starting up, which has not shipped its maps yet.
        self._in_flight: dict[int, int | None] = {}
        self._underfilled_since: float | None = None

    def starting(self, experiment_id: int) -> None:
        """An experiment starts: the cluster counts as full until it reports its maps."""
        with self._lock:
            self._in_flight[experiment_id] = None

    def report(self, experiment_id: int, in_flight: int) -> None:
        """Record how many maps one experiment has under way."""
        with self._lock:
            self._in_flight[experiment_id] = in_flight

    def forget(self, experiment_id: int) -> None:
        """An experiment ended."""
        with self._lock:
            self._in_flight.pop(experiment_id, None)
            self._underfilled_since = None

    def running(self) -> int:
        """How many experiments run now."""
        with self._lock:
            return len(self._in_flight)

    def has_room(self, cpus: float, now: float) -> bool:
        """True once fewer maps than ``cpus`` have been under way for ``idle_seconds``."""
        with self._lock:
            counts = self._in_flight.values()
            if None in counts or sum(counts) >= cpus:
                self._underfilled_since = None
                return False
            if self._underfilled_since is None:
                self._underfilled_since = now
            return now - self._underfilled_since >= self.idle_seconds


class ExperimentQueue:
    """Runs queued experiments in threads owned by the app's lifespan, oldest first.

    The oldest queued experiment starts when nothing runs; a further one starts while
    fewer than ``max_running`` run and the running ones have left part of the
    cluster's CPUs idle for a while (an experiment whose rounds are smaller than the
    cluster, or one in its last maps). Each experiment's results depend only on its
    config, never on what shares the cluster with it.

    State lives in the database, so a restarted coordinator picks up where it stopped:
    experiments left 'running' go back to 'queued' at start.

    Parameters
    ----------
    store : Store
        The database.
    runner : ExperimentRunner
        Runs one experiment.
    on_finished : callable, optional
        Called with the id and the status of an experiment that ended done or cancelled, before it is marked so.
    max_running : int
        Experiments that may run at once.
    load : ClusterLoad, optional
        The bookkeeping of maps under way (its idle time can be set for tests).
    """

    def __init__(self, store: Store, runner: ExperimentRunner, on_finished: Callable[[int, JobStatus], None] | None = None,
                 max_running: int = 4, load: ClusterLoad | None = None) -> None:
        self.store = store
        self.runner = runner
        self.max_running = max_running
        self.load = load or ClusterLoad()
        self._on_finished = on_finished
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        self._experiments: dict[int, threading.Thread] = {}

    def start(self) -> None:
        """Requeue interrupted experiments and start the queue thread."""
        requeued = self.store.requeue_interrupted()
        if requeued:
            _LOG.info("requeued interrupted experiments %s", requeued)
        self._thread = threading.Thread(target=self._loop, name="qdmapper-queue", daemon=True)
        self._thread.start()

    def notify(self) -> None:
        """Wake the queue after a submission."""
        self._wake.set()

    def cancel(self, experiment_id: int) -> None:
        """Cancel a queued experiment now, or ask a running one to stop."""
        self.store.cancel_experiment(experiment_id)

    def stop(self, timeout: float = 30.0) -> None:
        """Stop after the maps under way return (running experiments are requeued)."""
        self._stop.set()
        self._wake.set()
        deadline = time.monotonic() + timeout
        if self._thread is not None:
            self._thread.join(timeout)
        for thread in list(self._experiments.values()):
            thread.join(max(0.0, deadline - time.monotonic()))

    def _loop(self) -> None:
        while not self._stop.is_set():
            self._experiments = {key: thread for key, thread in self._experiments.items() if thread.is_alive()}
            row = self.store.claim_next_queued() if self._may_start() else None
            if row is None:
                self._wake.wait(_POLL_SECONDS)
                self._wake.clear()
                continue
            _LOG.info("running experiment %d (%s)", row.id, row.name)
            self.load.starting(row.id)
            thread = threading.Thread(target=self._run, args=(row.id,), name=f"experiment-{row.id}", daemon=True)
            self._experiments[row.id] = thread
            thread.start()

    def _may_start(self) -> bool:
        running = self.load.running()
        if running == 0:
            return True
        if running >= self.max_running or not ray.is_initialized():
            return False
        return self.load.has_room(ray.cluster_resources().get("CPU", 0.0), time.monotonic())

    def _run(self, experiment_id: int) -> None:
        try:
            status = self.runner.run(
                experiment_id,
                should_stop=self._stop.is_set,
                finalize=self._on_finished,
                report_load=lambda in_flight: self.load.report(experiment_id, in_flight),
            )
            _LOG.info("experiment %d ended: %s", experiment_id, status.value)
        finally:
            self.load.forget(experiment_id)
