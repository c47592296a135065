"""In-process cache of canned answers, invalidated on every write, and the ASGI layer that answers a
GET from it before routing (:class:`CachedAnswers`).

A write through this server calls :meth:`invalidate`, which also bumps the store version the job
queue keeps (``on_invalidate``); writes by the ingest workers and by other API processes are seen
through ``version``, a cheap callable (the queue's write counter, shared by every process on the
same queue) checked on each lookup.
Bounded by count (``max_entries``) and size (``max_bytes`` of answer bodies; an answer above a
quarter of it is not kept): past either the cache is cleared rather than tracking recency.

Warm answers across the writer's commits (:func:`warm_around`): after a write every reader of a URL
would otherwise wait for its one recomputation, so the ingest writer of this process recomputes the
answers asked again since they were computed *before* it publishes its jobs as done (the answers
then become current at the same moment as the write).
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
from collections.abc import Awaitable, Callable, Hashable, MutableMapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

from fastapi import Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.encoders import jsonable_encoder

T = TypeVar("T")


def _size(value: Any) -> int:
    """Bytes an answer holds: its body (bytes, or the bytes of a (body, media type) pair); 1 otherwise."""
    if isinstance(value, bytes | bytearray):
        return len(value)
    if isinstance(value, tuple) and value and isinstance(value[0], bytes | bytearray):
        return len(value[0])
    return 1


class ResponseCache:
    """Answers by key, each stamped with the write generation and ``version()`` it was computed at."""

    def __init__(self, version: Callable[[], Hashable] | None = None, max_entries: int = 4096,
                 on_invalidate: Callable[[], None] | None = None, max_bytes: int = 64 * 2**20):
        self._version = version or (lambda: 0)
        self._on_invalidate = on_invalidate  # tells the other processes (a shared store version)
        self._generation = 0
        self._entries: dict[Hashable, tuple[Hashable, Any]] = {}
        self._max = max_entries
        self._max_bytes = max_bytes  # answers are bytes (a PNG, an SVG): bounded by size as well as count
        self._bytes = 0
        self._lock = threading.Lock()
        self._flights: dict[Hashable, asyncio.Lock] = {}  # event-loop only: one computation per key at a time
        self._heavy: asyncio.Semaphore | None = None
        self._recompute: dict[Hashable, Callable[[], Any]] = {}  # how each kept answer was computed
        self._hits: dict[Hashable, int] = {}  # answers given from each entry since it was computed

    def stamp(self) -> Hashable:
        """What a cached answer must have been computed at to be current."""
        return (self._generation, self._version())

    def get(self, key: Hashable, stamp: Hashable) -> Any | None:
        """The answer under ``key`` if it was computed at ``stamp``, else None."""
        hit = self._entries.get(key)
        if hit is None or hit[0] != stamp:
            return None
        self._hits[key] = self._hits.get(key, 0) + 1  # no lock: a lost count only skips one warming
        return hit[1]

    def put(self, key: Hashable, stamp: Hashable, value: Any, recompute: Callable[[], Any] | None = None) -> None:
        """Keep ``value`` under ``key``, computed at ``stamp`` (by ``recompute``, which may be called
        again to warm it: :meth:`recompute_asked`)."""
        size = _size(value)
        if size > self._max_bytes // 4:  # one answer may not push out everything else
            return
        with self._lock:
            if len(self._entries) >= self._max or self._bytes + size > self._max_bytes:
                self._clear()
            old = self._entries.get(key)
            if old is not None:
                self._bytes -= _size(old[1])
            self._entries[key] = (stamp, value)
            self._bytes += size
            self._hits[key] = 0
            if recompute is not None:
                self._recompute[key] = recompute
            else:
                self._recompute.pop(key, None)

    def _clear(self) -> None:
        """Forget every entry (``_lock`` held)."""
        self._entries.clear()
        self._recompute.clear()
        self._hits.clear()
        self._bytes = 0

    def recompute_asked(self, limit: int = 8, budget_s: float = 0.1) -> Warmed:
        """Recompute now, in the caller's thread, the answers asked again since they were computed
        (most asked first, at most ``limit``, stopping once ``budget_s`` is spent), for
        :meth:`adopt` to keep once the caller's write is published.

        Parameters
        ----------
        limit : int, optional
            How many answers at most (0: none).
        budget_s : float, optional
            Wall-clock time after which no further answer is started.

        Returns
        -------
        Warmed
            The stamp before the write is published, and the answers computed.

        Notes
        -----
        O(k) recomputations for k answers, plus O(e log e) to rank the e entries. An answer whose
        computation raises or gives None is left out (its URL is recomputed when asked, as before).
        """
        stamp = self.stamp()
        with self._lock:
            asked = sorted((k for k, n in self._hits.items() if n > 0 and k in self._recompute),
                           key=lambda k: -self._hits[k])[:max(0, limit)]
            jobs = [(k, self._recompute[k]) for k in asked]
        out = Warmed(stamp)
        deadline = time.monotonic() + budget_s
        for key, compute in jobs:
            if time.monotonic() > deadline:
                break
            try:
                value = compute()
            except Exception:  # noqa: BLE001 - a 404/409 answer is not cached: the route computes it
                continue
            if value is not None:
                out.answers.append((key, value, compute))
        return out

    def adopt(self, warmed: Warmed) -> int:
        """Keep the answers of :meth:`recompute_asked` as current if the only write since its stamp
        was the caller's one (the write counter moved by exactly one, no write of this process's
        routes): otherwise another write may be missing from them and they are dropped.

        Returns
        -------
        int
            How many answers were kept.
        """
        before, now = warmed.stamp, self.stamp()
        generation, version = before  # type: ignore[misc]
        if not (isinstance(version, int) and now == (generation, version + 1)):
            return 0
        for key, value, compute in warmed.answers:
            self.put(key, now, value, compute)
        return len(warmed.answers)

    async def once(self, key: Hashable, compute: Callable[[], Any], *, heavy: bool = False) -> Any | None:
        """The current answer under ``key``, or ``compute()`` (in a worker thread) kept under it.

        Concurrent askers of one key share one computation; ``heavy`` computations (relearning a task
        model) run one at a time across all keys, so a burst of distinct values cannot take every
        thread. None (not kept) when ``compute`` returns None.
        """
        hit = self.get(key, self.stamp())
        if hit is not None:
            return hit
        lock = self._flights.setdefault(key, asyncio.Lock())
        try:
            async with lock:
                stamp = self.stamp()
                hit = self.get(key, stamp)
                if hit is None:
                    if heavy:
                        self._heavy = self._heavy or asyncio.Semaphore(1)
                        async with self._heavy:
                            hit = await run_in_threadpool(compute)
                    else:
                        hit = await run_in_threadpool(compute)
                    if hit is not None:
                        self.put(key, stamp, hit, None if heavy else compute)
        finally:
            if not lock.locked():
                self._flights.pop(key, None)
        return hit

    def invalidate(self) -> None:
        """Forget every answer (a write went through this server)."""
        with self._lock:
            self._generation += 1
            self._clear()
        if self._on_invalidate is not None:
            self._on_invalidate()


@dataclass
class Warmed:
    """Answers recomputed ahead of a write's publication (:meth:`ResponseCache.recompute_asked`)."""

    stamp: Hashable  #: the cache's stamp when they were computed, before the write is published
    answers: list[tuple[Hashable, Any, Callable[[], Any]]] = field(default_factory=list)


def warm_around(cache: ResponseCache, limit: int) -> Callable[[Callable[[], T]], T]:
    """What the ingest writer calls its publication through (``WorkerPool.publish``): the answers
    readers keep asking are recomputed against the written store first and become current together
    with it, so no reader waits for a recomputation after an upload.

    Parameters
    ----------
    cache : ResponseCache
        This process's cache.
    limit : int
        Answers recomputed per publication at most (setting ``cache_warm_answers``; 0: none).

    Returns
    -------
    callable
        ``publish(finish)``: runs ``finish()`` (marking the jobs done) between the two steps.
    """

    def publish(finish: Callable[[], T]) -> T:
        warmed = cache.recompute_asked(limit) if limit else None
        out = finish()
        if warmed is not None:
            cache.adopt(warmed)
        return out

    return publish


class _Answer(bytes):
    """A cached JSON answer: its body bytes, with the route that computed it (for the metrics of a
    request :class:`CachedAnswers` answers without routing)."""

    route: Any = None


def _url_key(scope: MutableMapping[str, Any]) -> tuple[str, str, bytes]:
    """The cache key of a whole answer: the request's path and raw query string, as the server got them."""
    return ("url", scope["path"], scope.get("query_string", b""))


async def cached_json(cache: ResponseCache, request: Request, compute: Callable[[], Any]) -> Response | None:
    """The JSON answer of ``compute()`` (a pydantic model, list of models or plain data) for this URL,
    from the cache when nothing was written since; computed in a worker thread otherwise (so a slow
    store never blocks the event loop). ``compute`` returning None means 404: None, for the caller.

    The answer is kept as its encoded bytes under the URL: a later GET of the same URL is answered
    by :class:`CachedAnswers` before routing, so it must depend on the URL alone (no header).
    Concurrent askers of one URL share one computation (after a write every reader misses at once),
    and the encoding runs in the worker thread too, not on the event loop."""
    route = request.scope.get("route")

    def encoded() -> _Answer | None:
        value = compute()
        if value is None:
            return None
        body = _Answer(json.dumps(jsonable_encoder(value), ensure_ascii=False, separators=(",", ":")).encode())
        body.route = route
        return body

    body = await cache.once(_url_key(request.scope), encoded)
    return None if body is None else Response(body, media_type="application/json")


Scope = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[MutableMapping[str, Any]]]
Send = Callable[[MutableMapping[str, Any]], Awaitable[None]]


class CachedAnswers:
    """Pure ASGI: a ``GET`` whose URL has a current answer kept by :func:`cached_json` is answered
    with those bytes at once, without routing, parameter validation, dependencies or encoding (a
    planner's repeated lookup costs the HTTP parsing and one version check). Anything else, and a
    URL with no current answer, goes on to ``app``.

    The answer is the same as the route's: status 200, ``content-type: application/json``, the body
    it encoded at the same store version; the request is counted under the route's template
    (``scope["route"]``, read by the metrics middleware outside this one).
    """

    def __init__(self, app: Callable[[Scope, Receive, Send], Awaitable[None]], cache: ResponseCache):
        self.app = app
        self.cache = cache

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http" and scope["method"] == "GET":
            body = self.cache.get(_url_key(scope), self.cache.stamp())
            if body is not None:
                if body.route is not None:
                    scope["route"] = body.route
                await send({"type": "http.response.start", "status": 200,
                            "headers": [(b"content-length", str(len(body)).encode()),
                                        (b"content-type", b"application/json")]})
                await send({"type": "http.response.body", "body": bytes(body)})
                return
        await self.app(scope, receive, send)
