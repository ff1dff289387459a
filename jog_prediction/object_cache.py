"""Results computed from an object, kept for the next call with the same object (by identity, not equality).

The node functions of a model, their derivatives and their digests are each built once per object and asked for
again by every later problem of that model; these caches keep the last few. The key object is held (so its id
cannot be reused by another one while its entry exists), and so is the result.
"""
from __future__ import annotations

import threading
from collections import OrderedDict
from typing import Any, Callable, Generic, Hashable, TypeVar

T = TypeVar("T")


class ObjectCache(Generic[T]):
    def __init__(self, kept: int) -> None:
        self.kept = kept
        self._entries: OrderedDict[tuple[int, Hashable], tuple[Any, T]] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, obj: Any, build: Callable[[], T], extra: Hashable = None) -> T:
        """``build()``'s result for ``obj`` (and ``extra``: what else the result depends on), built on the first
        call and kept while among the last ``kept`` used."""
        key = (id(obj), extra)
        with self._lock:
            entry = self._entries.get(key)
            if entry is not None and entry[0] is obj:
                self._entries.move_to_end(key)
                return entry[1]
        value = build()  # outside the lock: a build may take seconds, and another thread's may run meanwhile
        with self._lock:
            self._entries[key] = (obj, value)
            self._entries.move_to_end(key)
            while len(self._entries) > self.kept:
                self._entries.popitem(last=False)
        return value

    def __len__(self) -> int:
        return len(self._entries)
