"""The coordinator's job queue: one background thread that runs queued experiments in order."""

import logging
import threading
from collections.abc import Callable

from services._runner import ExperimentRunner
from services._storage import ExperimentStatus, Store

_LOG = logging.getLogger("qdmapper.queue")
_POLL_SECONDS = 0.5


class ExperimentQueue:
    """Runs queued experiments one at a time in a thread owned by the app's lifespan.

    State lives in the database, so a restarted coordinator picks up where it stopped:
    experiments left 'running' go back to 'queued' at start.
    """

    def __init__(self, store: Store, runner: ExperimentRunner, on_finished: Callable[[int], None] | None = None) -> None:
        self.store = store
        self.runner = runner
        self._on_finished = on_finished
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        """Requeue interrupted experiments and start the worker thread."""
        requeued = self.store.requeue_interrupted()
        if requeued:
            _LOG.info("requeued interrupted experiments %s", requeued)
        self._thread = threading.Thread(target=self._loop, name="qdmapper-queue", daemon=True)
        self._thread.start()

    def notify(self) -> None:
        """Wake the worker after a submission."""
        self._wake.set()

    def cancel(self, experiment_id: int) -> None:
        """Cancel a queued experiment now, or ask a running one to stop."""
        row = self.store.experiment(experiment_id)
        if row.status == ExperimentStatus.QUEUED:
            self.store.update_experiment(experiment_id, status=ExperimentStatus.CANCELLED, cancel_requested=True)
        elif row.status == ExperimentStatus.RUNNING:
            self.store.update_experiment(experiment_id, cancel_requested=True)

    def stop(self, timeout: float = 30.0) -> None:
        """Stop after the current evaluation batch returns (the experiment is requeued)."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout)

    def _loop(self) -> None:
        while not self._stop.is_set():
            row = self.store.claim_next_queued()
            if row is None:
                self._wake.wait(_POLL_SECONDS)
                self._wake.clear()
                continue
            _LOG.info("running experiment %d (%s)", row.id, row.name)
            status = self.runner.run(row.id, should_stop=self._stop.is_set, finalize=self._on_finished)
            _LOG.info("experiment %d ended: %s", row.id, status.value)
