"""In-process cache of canned answers, invalidated on every write.

A write through this server calls :meth:`invalidate`; writes by the ingest workers (other processes)
are seen through ``version``, a cheap callable (the count of finished jobs) checked on each lookup.
Bounded: past ``max_entries`` the cache is cleared rather than tracking recency (answers are small
and recomputed in milliseconds).
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable, Hashable
from typing import Any

from fastapi import Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.encoders import jsonable_encoder


class ResponseCache:
    """Answers by key, each stamped with the write generation and ``version()`` it was computed at."""

    def __init__(self, version: Callable[[], Hashable] | None = None, max_entries: int = 4096):
        self._version = version or (lambda: 0)
        self._generation = 0
        self._entries: dict[Hashable, tuple[Hashable, Any]] = {}
        self._max = max_entries
        self._lock = threading.Lock()

    def stamp(self) -> Hashable:
        """What a cached answer must have been computed at to be current."""
        return (self._generation, self._version())

    def get(self, key: Hashable, stamp: Hashable) -> Any | None:
        """The answer under ``key`` if it was computed at ``stamp``, else None."""
        hit = self._entries.get(key)
        return hit[1] if hit is not None and hit[0] == stamp else None

    def put(self, key: Hashable, stamp: Hashable, value: Any) -> None:
        """Keep ``value`` under ``key``, computed at ``stamp``."""
        with self._lock:
            if len(self._entries) >= self._max:
                self._entries.clear()
            self._entries[key] = (stamp, value)

    def invalidate(self) -> None:
        """Forget every answer (a write went through this server)."""
        with self._lock:
            self._generation += 1
            self._entries.clear()


async def cached_json(cache: ResponseCache, request: Request, compute: Callable[[], Any],
                      status_code: int = 200) -> Response | None:
    """The JSON answer of ``compute()`` (a pydantic model, list of models or plain data) for this URL,
    from the cache when nothing was written since; computed in a worker thread otherwise (so a slow
    store never blocks the event loop). ``compute`` returning None means 404: None, for the caller."""
    key = (request.url.path, request.url.query)
    stamp = cache.stamp()
    body = cache.get(key, stamp)
    if body is None:
        value = await run_in_threadpool(compute)
        if value is None:
            return None
        body = json.dumps(jsonable_encoder(value), ensure_ascii=False, separators=(",", ":")).encode()
        cache.put(key, stamp, body)
    return Response(body, status_code=status_code, media_type="application/json")
