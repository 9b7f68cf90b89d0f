"""Ray tasks submitted a few per cluster CPU at a time, so that a job stops without ray.cancel.

Ray 2.61's ``ray.cancel`` of a task that finishes at that moment fails a check in the
driver's task manager ("Tried to complete task that was not pending"), which ends the
whole coordinator process (a CI run died of it when an experiment was cancelled; the
race is of the kind ray-project/ray#54798 fixed for retries). So nothing here cancels a
task: a job keeps at most ``per_cpu`` tasks per cluster CPU submitted and holds the
rest back; on stopping it drops what it held back and raises its stop signal, at which
the solver runs under way end within a second (``workers.StopSignal``).
"""

import logging
import time
import uuid
from collections import deque
from collections.abc import Callable
from typing import Generic, TypeVar

import ray

from workers import StopSignal

Item = TypeVar("Item")
_LOG = logging.getLogger("qdmapper.tasks")

#: How often (seconds) the cluster's CPU count is read again: nodes join and leave.
_CPU_REFRESH_SECONDS = 10.0
#: How long (seconds) an abandoned window waits for its stopped tasks to return: a run
#: reads the signal within a second, and a task that returns has killed and reaped its
#: solver, which a worker that Ray shuts down first would leave to init (as a zombie
#: where init does not reap, as here).
_STOP_WAIT_SECONDS = 5.0


def cluster_cpus() -> float:
    """The CPUs of the Ray cluster this process is connected to (at least one)."""
    return max(1.0, ray.cluster_resources().get("CPU", 1.0))


def wait_for_tasks(refs: list[ray.ObjectRef], seconds: float) -> bool:
    """Whether every task of ``refs`` ended within ``seconds`` (returns as soon as they have; never cancels one)."""
    _, not_ready = ray.wait(refs, num_returns=len(refs), timeout=seconds, fetch_local=False)
    return not not_ready


def new_stop_signal() -> StopSignal:
    """A stop signal for a new job (its own random key)."""
    return StopSignal(uuid.uuid4().hex)


class TaskWindow(Generic[Item]):
    """Items waiting to become Ray tasks, and the tasks submitted for them.

    Parameters
    ----------
    submit : callable
        Makes the Ray task of an item; returns its ObjectRef.
    per_cpu : int
        Tasks kept submitted per cluster CPU: one running, the others queued in Ray so
        that a CPU never waits for this process to notice a task has ended.
    cpus : callable
        The cluster's CPU count (read at most every ten seconds).
    stop : StopSignal, optional
        The signal the submitted tasks carry; raised when the window is abandoned.
    wait : callable
        How an abandoned window waits for its stopped tasks (refs, seconds); True
        when all of them have ended, and the stop signal's key can go.
    job : str
        What the tasks are for, as the log names it (e.g. "experiment 3").
    """

    def __init__(self, submit: Callable[[Item], ray.ObjectRef], per_cpu: int = 2,
                 cpus: Callable[[], float] = cluster_cpus, stop: StopSignal | None = None,
                 wait: Callable[[list, float], bool] = wait_for_tasks, job: str = "a job") -> None:  # fmt: skip
        self._submit = submit
        self._job = job
        self._stop = stop
        self._wait = wait
        self._per_cpu = per_cpu
        self._cpus = cpus
        self._limit = 0
        self._limit_read = float("-inf")
        self._waiting: deque[Item] = deque()
        #: The submitted tasks and their items, in submission order.
        self.pending: dict[ray.ObjectRef, Item] = {}

    def __len__(self) -> int:
        """Items not finished yet: submitted or waiting."""
        return len(self.pending) + len(self._waiting)

    def add(self, item: Item) -> None:
        """Queue an item; it is submitted as soon as the window has room."""
        self._waiting.append(item)
        self.fill()

    def fill(self) -> None:
        """Submit waiting items while fewer tasks than the limit are under way."""
        limit = self.limit()
        while self._waiting and len(self.pending) < limit:
            item = self._waiting.popleft()
            self.pending[self._submit(item)] = item

    def limit(self) -> int:
        """How many tasks may be under way at once now."""
        now = time.monotonic()
        if now - self._limit_read >= _CPU_REFRESH_SECONDS:
            self._limit = max(1, int(self._per_cpu * self._cpus()))
            self._limit_read = now
        return self._limit

    def pop(self, ref: ray.ObjectRef) -> Item:
        """Forget a finished task; its item; the window's room is filled again."""
        item = self.pending.pop(ref)
        self.fill()
        return item

    def abandon(self) -> int:
        """Stop: drop the waiting items, tell the tasks under way to stop and wait (bounded) until they have; how many those were.

        Their results are not looked at; the log says how many there were.
        """
        under_way = list(self.pending)
        self._waiting.clear()
        self.pending.clear()
        if under_way:
            _LOG.info("%s: %d tasks under way told to stop; their results are not used", self._job, len(under_way))
            if self._stop is not None:
                self._stop.stop()
                if self._wait(under_way, _STOP_WAIT_SECONDS):
                    self._stop.clear()  # no task is left to read it
        return len(under_way)
