"""In-process cache of canned answers, invalidated on every write, and the ASGI layer that answers a
GET from it before routing (:class:`CachedAnswers`).

A write through this server calls :meth:`invalidate`, which also bumps the store version the job
queue keeps (``on_invalidate``); writes by the ingest workers and by other API processes are seen
through ``version``, a cheap callable (the queue's write counter, shared by every process on the
same queue) checked on each lookup.
Bounded by count (``max_entries``) and size (``max_bytes`` of answer bodies; an answer above a
quarter of it is not kept): past either the cache is cleared rather than tracking recency.
"""

from __future__ import annotations

import asyncio
import json
import threading
from collections.abc import Awaitable, Callable, Hashable, MutableMapping
from typing import Any

from fastapi import Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.encoders import jsonable_encoder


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

    def stamp(self) -> Hashable:
        """What a cached answer must have been computed at to be current."""
        return (self._generation, self._version())

    def get(self, key: Hashable, stamp: Hashable) -> Any | None:
        """The answer under ``key`` if it was computed at ``stamp``, else None."""
        hit = self._entries.get(key)
        return hit[1] if hit is not None and hit[0] == stamp else None

    def put(self, key: Hashable, stamp: Hashable, value: Any) -> None:
        """Keep ``value`` under ``key``, computed at ``stamp``."""
        size = _size(value)
        if size > self._max_bytes // 4:  # one answer may not push out everything else
            return
        with self._lock:
            if len(self._entries) >= self._max or self._bytes + size > self._max_bytes:
                self._entries.clear()
                self._bytes = 0
            old = self._entries.get(key)
            if old is not None:
                self._bytes -= _size(old[1])
            self._entries[key] = (stamp, value)
            self._bytes += size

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
                        self.put(key, stamp, hit)
        finally:
            if not lock.locked():
                self._flights.pop(key, None)
        return hit

    def invalidate(self) -> None:
        """Forget every answer (a write went through this server)."""
        with self._lock:
            self._generation += 1
            self._entries.clear()
            self._bytes = 0
        if self._on_invalidate is not None:
            self._on_invalidate()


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
