"""The garbage collector of a long-running coordinator: what start-up leaves behind is not scanned again."""

import gc


def freeze_long_lived_objects() -> None:
    """Collect once, then move every object alive now out of the collector's reach.

    A coordinator holds about half a million objects from its imports (torch, Ray,
    SQLAlchemy, FastAPI) that live as long as the process; every full collection scanned
    them all again, a pause of 0.4-0.5 s on this machine that stalled the HTTP answers of
    the whole process (measured during a run). Frozen, they are never scanned; whatever
    the process makes later is collected as usual. Called once the process is set up
    (the server's start, a Ray started): the collection first, so that no garbage of the
    set-up is frozen with them.
    """
    gc.collect()
    gc.freeze()
