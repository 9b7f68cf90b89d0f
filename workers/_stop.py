"""A job's stop signal across the cluster: a key the coordinator sets in Ray's GCS store, read by the job's tasks.

The coordinator never cancels a Ray task (see services' task window), so a stopped job's
tasks learn it here: a solver run under way reads the job's key every half second (one
GCS lookup, about 0.5 ms) and ends when it is set. The store is Ray's internal key-value
store (``ray.experimental.internal_kv``, what Ray's own libraries keep their state in):
no actor to start or keep alive. A key is removed once the job's tasks have all
returned; one whose tasks outlived the coordinator's wait stays with the cluster (a few
bytes), since a task of the job may still read it.
"""

import time
from dataclasses import dataclass, field

#: How often (seconds) a running solver's task reads its job's key.
POLL_SECONDS = 0.5
_NAMESPACE = "qdmapper-stops"


@dataclass
class StopSignal:
    """One job's stop signal as its tasks carry it.

    Parameters
    ----------
    job : str
        The job's key (unique per run of a job).

    Calling it is cheap: it reads the key at most every :data:`POLL_SECONDS`, and not in
    a run's first half second (most runs are over by then). A store that cannot be read
    stops nothing; the runs' own limits still hold.
    """

    job: str
    _next_read: float | None = field(default=None, init=False, repr=False, compare=False)
    _stopped: bool = field(default=False, init=False, repr=False, compare=False)

    def __getstate__(self) -> dict:
        # What one process has read is its own; a copy shipped to a task starts afresh.
        return {"job": self.job}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["job"])

    def stop(self) -> None:
        """Tell the job's tasks to stop (the coordinator's side)."""
        from ray.experimental.internal_kv import _internal_kv_put

        _internal_kv_put(self.job, b"stopped", namespace=_NAMESPACE)

    def clear(self) -> None:
        """Remove the job's key once no task of the job is left to read it (the coordinator's side)."""
        from ray.experimental.internal_kv import _internal_kv_del

        _internal_kv_del(self.job, namespace=_NAMESPACE)

    def __call__(self) -> bool:
        """Whether the job was stopped (as last read)."""
        if self._stopped:
            return True
        now = time.monotonic()
        if self._next_read is None:
            self._next_read = now + POLL_SECONDS
        elif now >= self._next_read:
            self._next_read = now + POLL_SECONDS
            self._stopped = self._read()
        return self._stopped

    def _read(self) -> bool:
        from ray.experimental.internal_kv import _internal_kv_get

        try:
            return _internal_kv_get(self.job, namespace=_NAMESPACE) is not None
        except Exception:  # noqa: BLE001 - no store reachable: go on, within the run's limits
            return False
