"""Guards for researcher SPARQL: a per-query deadline and a result-size cap (:class:`Deadline`, used
in the SPARQL worker processes of ``app/services/sparql_pool.py``), and :class:`QueryGuard`, the
thread pool used only for a store that those processes cannot read (one handed to ``create_app``
that neither writes checkpoints nor is shared; every store of ours goes to the processes).

pyoxigraph cannot cancel a running query, but it releases the GIL while evaluating and yields
solutions lazily. So a query runs in one of ``workers`` threads (the event loop and the planner
endpoints stay free); the HTTP answer is 503 once the deadline passes, and the thread itself stops
at the next solution after the deadline. A query that computes for long before its first solution
(ORDER BY, aggregates) keeps its thread until it finishes; while every thread is taken, new queries
answer 503 at once instead of queueing without bound.
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import TypeVar

from app.protocol.request import Operation, ProtocolError
from ontology.sparql_text import remote_targets

T = TypeVar("T")


def refuse_remote(op: Operation, allow: list[str]) -> None:
    """ProtocolError 400 if ``op`` has a ``SERVICE`` or ``LOAD`` whose IRI starts with none of ``allow``.

    A server that fetches what an anonymous query names is a proxy into its own network (SSRF): by
    default (``allow`` empty) no query or update reaches out. With an allow-list, the target must be
    written as a full ``<IRI>`` (no variable, prefixed name or escape) that starts with an allowed prefix.
    Linear in the operation's text.
    """
    try:
        targets = remote_targets(op.text)
    except ValueError as exc:
        raise ProtocolError(400, f"malformed {op.kind}: {exc}") from exc
    for keyword, target in targets:
        if target is not None and any(target.startswith(prefix) for prefix in allow):
            continue
        what = f"<{target}>" if target is not None else "a target that is not a full <IRI>"
        hint = ("remote SERVICE and LOAD are off on this server" if not allow else
                f"allowed targets start with: {', '.join(allow)}")
        raise ProtocolError(400, f"{keyword} {what} is not allowed: {hint} (setting TASKKB_SPARQL_REMOTE_ALLOW)")


class QueryTimeout(RuntimeError):
    """The query passed its deadline (503)."""


class QueryTooLarge(RuntimeError):
    """The result passed the row/triple cap (413)."""


class Busy(RuntimeError):
    """Every researcher-query worker is taken (503)."""


@dataclass
class Deadline:
    """When a researcher query must stop (``at``, monotonic seconds) and how many rows it may yield."""

    at: float
    max_rows: int

    def check(self, rows: int) -> None:
        """Raise QueryTooLarge past ``max_rows`` rows, QueryTimeout past ``at``."""
        if rows > self.max_rows:
            raise QueryTooLarge(f"the result has more than {self.max_rows} rows/triples: add a LIMIT or narrow the query")
        if time.monotonic() > self.at:
            raise QueryTimeout("the query ran past its deadline")


class QueryGuard:
    """Runs blocking query functions off the event loop under a deadline."""

    def __init__(self, workers: int, timeout: float, max_rows: int):
        self.workers = workers
        self.timeout = timeout
        self.max_rows = max_rows
        self._pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="sparql")
        # queries admitted = running + waiting; beyond 2x workers the server says busy
        self._slots = threading.BoundedSemaphore(2 * workers)
        self.timeouts = 0
        self.rejected = 0

    def deadline(self) -> Deadline:
        """A deadline ``timeout`` seconds from now, with the guard's row cap."""
        return Deadline(time.monotonic() + self.timeout, self.max_rows)

    async def run(self, fn: Callable[[Deadline], T]) -> T:
        """``fn(deadline)`` in a worker; raises QueryTimeout / QueryTooLarge / Busy or fn's own errors."""
        if not self._slots.acquire(blocking=False):
            self.rejected += 1
            raise Busy(f"all {self.workers} SPARQL workers are busy with long queries: retry later")
        deadline = self.deadline()

        def job() -> T:
            """Run ``fn`` and free its admission slot, whatever happens."""
            try:
                return fn(deadline)
            finally:
                self._slots.release()

        fut = asyncio.get_running_loop().run_in_executor(self._pool, job)
        try:
            return await asyncio.wait_for(asyncio.shield(fut), self.timeout)
        except (TimeoutError, QueryTimeout):
            # the event loop's timer or the worker's own deadline check, whichever noticed first: one answer
            self.timeouts += 1
            raise QueryTimeout(f"the query took longer than {self.timeout:g} s: add a LIMIT or narrow the query") from None

    def shutdown(self) -> None:
        """Stop taking queries; running ones finish in the background."""
        self._pool.shutdown(wait=False, cancel_futures=True)
