"""The task window: at most a few Ray tasks per cluster CPU submitted, the rest held back, dropped on stopping."""

import time

import services._task_window as task_window
from services._task_window import TaskWindow


class _Submissions:
    """Stands for Ray's task submission: each item gets a distinct ref, in order."""

    def __init__(self) -> None:
        self.items: list[str] = []

    def __call__(self, item: str) -> str:
        self.items.append(item)
        return f"ref-{item}"


def test_at_most_per_cpu_tasks_per_cpu_are_submitted_in_order():
    submitted = _Submissions()
    window = TaskWindow(submitted, per_cpu=2, cpus=lambda: 2.0)
    for item in "abcdefg":
        window.add(item)
    assert submitted.items == list("abcd") and len(window) == 7
    assert window.pop("ref-b") == "b"
    assert submitted.items == list("abcde") and list(window.pending.values()) == list("acde")


def test_abandoning_drops_what_waits_and_submits_nothing_more(caplog):
    submitted = _Submissions()
    window = TaskWindow(submitted, per_cpu=1, cpus=lambda: 3.0, job="validation")
    for item in "abcdef":
        window.add(item)
    with caplog.at_level("INFO", logger="qdmapper.tasks"):
        assert window.abandon() == 3
    assert caplog.messages == ["validation: 3 tasks under way told to stop; their results are not used"]
    assert len(window) == 0 and window.pending == {}
    window.fill()
    assert submitted.items == list("abc")


def test_the_limit_follows_the_cluster_as_nodes_join(monkeypatch):
    monkeypatch.setattr(task_window, "_CPU_REFRESH_SECONDS", 0.0)
    cpus = [1.0]
    submitted = _Submissions()
    window = TaskWindow(submitted, per_cpu=2, cpus=lambda: cpus[0])
    for item in "abcdef":
        window.add(item)
    assert submitted.items == list("ab")
    cpus[0] = 2.5  # a node joined: five tasks now
    window.fill()
    assert submitted.items == list("abcde")


def test_a_stop_signal_reaches_the_tasks_of_its_job_only(ray_cluster):
    from services._task_window import new_stop_signal

    stopped, other = new_stop_signal(), new_stop_signal()

    @ray_cluster.remote(num_cpus=0)
    def watch(signal, seconds: float) -> bool:
        """What a task's signal says after polling it for a while (as a running solver does)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end and not signal():
            time.sleep(0.02)
        return signal()

    assert ray_cluster.get(watch.remote(stopped, 1.0)) is False
    stopped.stop()
    assert ray_cluster.get([watch.remote(stopped, 30.0), watch.remote(other, 1.5)]) == [True, False]


def test_abandoning_a_window_raises_its_stop_signal_only_when_tasks_are_under_way():
    class Signal:
        def __init__(self) -> None:
            self.raised = self.cleared = 0

        def stop(self) -> None:
            self.raised += 1

        def clear(self) -> None:
            self.cleared += 1

    idle, busy, slow = Signal(), Signal(), Signal()
    waited = []

    def ended(refs, seconds) -> bool:
        waited.append(refs)
        return True

    TaskWindow(_Submissions(), stop=idle, cpus=lambda: 1.0, wait=ended).abandon()
    window = TaskWindow(_Submissions(), per_cpu=1, stop=busy, cpus=lambda: 1.0, wait=ended)
    window.add("a")
    window.add("b")
    window.abandon()
    # The task under way is waited for (its solver reaped by its worker), the one held back never ran;
    # once it has returned nothing reads the key, which goes.
    assert (idle.raised, busy.raised, busy.cleared) == (0, 1, 1) and waited == [["ref-a"]]
    window = TaskWindow(_Submissions(), stop=slow, cpus=lambda: 1.0, wait=lambda refs, seconds: False)
    window.add("c")
    window.abandon()
    assert (slow.raised, slow.cleared) == (1, 0)  # a task still under way may yet read it


def test_a_cleared_stop_signal_is_gone_from_the_store(ray_cluster):
    from ray.experimental.internal_kv import _internal_kv_list

    from services._task_window import new_stop_signal

    signal = new_stop_signal()
    signal.stop()
    assert signal.job.encode() in _internal_kv_list(signal.job, namespace="qdmapper-stops")
    signal.clear()
    assert _internal_kv_list(signal.job, namespace="qdmapper-stops") == []
