"""In-process cache of canned answers, invalidated on every write.

A write through this server calls :meth:`invalidate`; writes by the ingest workers (other processes)
are seen through ``version``, a cheap callable (the count of finished jobs) checked on each lookup.
Bounded: past ``max_entries`` the cache is cleared rather than tracking recency (answers are small
and recomputed in milliseconds).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Hashable
from typing import Any


class ResponseCache:
    def __init__(self, version: Callable[[], Hashable] | None = None, max_entries: int = 4096):
        self._version = version or (lambda: 0)
        self._generation = 0
        self._entries: dict[Hashable, tuple[Hashable, Any]] = {}
        self._max = max_entries
        self._lock = threading.Lock()

    def stamp(self) -> Hashable:
        return (self._generation, self._version())

    def get(self, key: Hashable, stamp: Hashable) -> Any | None:
        hit = self._entries.get(key)
        return hit[1] if hit is not None and hit[0] == stamp else None

    def put(self, key: Hashable, stamp: Hashable, value: Any) -> None:
        with self._lock:
            if len(self._entries) >= self._max:
                self._entries.clear()
            self._entries[key] = (stamp, value)

    def invalidate(self) -> None:
        with self._lock:
            self._generation += 1
            self._entries.clear()
