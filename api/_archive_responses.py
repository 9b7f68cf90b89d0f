"""Serialised archive answers kept per version: many clients polling one archive cost one serialisation per change."""

import asyncio
import threading
import time
from collections import OrderedDict
from typing import Callable

from fastapi import Request, Response
from starlette.concurrency import run_in_threadpool


class ArchiveResponses:
    """JSON bodies of archive reads by key and version, least recently used out first.

    A key names an answer (an experiment's archive, or one of its cells); its version
    changes whenever the answer may: the archive's version at every rewrite of its
    cells, a cell's with its elite (the elite's evaluation id, since an elite's map,
    runs and instances never change). A body stored under a version stays right for it.
    Bodies carry key and version as their ETag; a client that sends it back in
    ``If-None-Match`` gets 304 without a body.

    Parameters
    ----------
    max_entries : int
        Keys (an archive, or one of its cells) whose latest body is kept, at most.
    """

    #: A key whose last build took at most this much CPU is rebuilt on the event loop:
    #: under load a build in a worker thread competes for the interpreter with the loop
    #: that serves everyone else, and took ten times its CPU time (measured: 7 ms of CPU,
    #: 100+ ms of wall time for a listing of 100 cells at 700 requests/s).
    INLINE_BUILD_SECONDS = 0.02

    def __init__(self, max_entries: int = 256) -> None:
        # One body per key, the newest version seen, with the CPU seconds its build took
        # (where the key's next build runs): an archive rewritten during a run does not
        # leave its older versions behind.
        self._bodies: OrderedDict[tuple, tuple[int, bytes, float]] = OrderedDict()
        self._max_entries = max_entries
        self._lock = threading.Lock()
        # Builds under way by (key, version), on the event loop: when a new version appears,
        # the clients polling it wait for one build instead of each making its own.
        self._building: dict[tuple, asyncio.Future] = {}

    async def respond(self, request: Request, key: tuple, version: int, build: Callable[[], bytes]) -> Response:
        """The body stored for ``key`` at ``version`` (``build()`` on a miss), or 304 when the client has it."""
        etag = f'"{"-".join(str(part) for part in key)}-v{version}"'
        if request.headers.get("if-none-match") == etag:
            return Response(status_code=304, headers={"ETag": etag})
        with self._lock:
            stored = self._bodies.get(key)
            body = stored[1] if stored is not None and stored[0] == version else None
            if body is not None:
                self._bodies.move_to_end(key)
        if body is None:
            body = await self._build_once(key, version, build)
        return Response(content=body, media_type="application/json", headers={"ETag": etag})

    async def _build_once(self, key: tuple, version: int, build: Callable[[], bytes]) -> bytes:
        """``build()`` once for all requests that miss ``key`` at ``version`` meanwhile.

        In a worker thread, unless the key's last build took at most ``INLINE_BUILD_SECONDS``
        of CPU: then on the event loop, which it holds that long.
        """
        building = self._building.get((key, version))
        if building is not None:
            return await asyncio.shield(building)
        building = asyncio.get_running_loop().create_future()
        self._building[(key, version)] = building
        with self._lock:
            stored = self._bodies.get(key)
        try:
            if stored is not None and stored[2] <= self.INLINE_BUILD_SECONDS:
                body, cpu = _timed(build)
            else:
                body, cpu = await run_in_threadpool(_timed, build)  # off the event loop: hits go on meanwhile
        except Exception as error:
            building.set_exception(error)
            building.exception()  # retrieved: nobody else need be waiting
            raise
        finally:
            del self._building[(key, version)]
        building.set_result(body)
        with self._lock:
            stored = self._bodies.get(key)
            if stored is None or stored[0] <= version:
                self._bodies[key] = (version, body, cpu)
                self._bodies.move_to_end(key)
            while len(self._bodies) > self._max_entries:
                self._bodies.popitem(last=False)
        return body


def _timed(build: Callable[[], bytes]) -> tuple[bytes, float]:
    """``build()`` and the CPU seconds it took on its thread."""
    start = time.thread_time()
    body = build()
    return body, time.thread_time() - start
