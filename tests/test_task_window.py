"""The task window: at most a few Ray tasks per cluster CPU submitted, the rest held back, dropped on stopping."""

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


def test_abandoning_drops_what_waits_and_submits_nothing_more():
    submitted = _Submissions()
    window = TaskWindow(submitted, per_cpu=1, cpus=lambda: 3.0)
    for item in "abcdef":
        window.add(item)
    assert window.abandon() == 3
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
