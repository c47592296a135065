"""A dict that keeps only its most recently used entries: the bound of every in-memory cache of the
ingest writer and of its learner (what they forget they read or are sent again)."""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

__all__ = ["Lru"]


class Lru(OrderedDict):  # type: ignore[type-arg]
    """A dict of at most ``limit`` entries: setting one past it drops the least recently used (read
    with ``[]`` / ``get`` or set). What it forgets its owner reads again, so eviction changes no answer.

    >>> c = Lru(2); c["a"] = 1; c["b"] = 2; c.get("a"); c["c"] = 3
    1
    >>> list(c)
    ['a', 'c']
    """

    def __init__(self, limit: int):
        super().__init__()
        self.limit = max(1, limit)

    def __getitem__(self, key: Any) -> Any:
        value = super().__getitem__(key)
        self.move_to_end(key)
        return value

    def get(self, key: Any, default: Any = None) -> Any:
        return self[key] if key in self else default

    def __setitem__(self, key: Any, value: Any) -> None:
        super().__setitem__(key, value)
        self.move_to_end(key)
        while len(self) > self.limit:
            self.popitem(last=False)

    def setdefault(self, key: Any, default: Any = None) -> Any:
        if key in self:
            return self[key]
        self[key] = default
        return default
