"""A small thread-safe LRU cache bounded by entries and by the bytes its values actually hold
(`held_bytes`: every numpy array counted by the buffer it keeps alive, not by its length)."""

from __future__ import annotations

import dataclasses
import sys
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any, Generic, TypeVar

import numpy as np

V = TypeVar("V")


def _root(a: np.ndarray) -> Any:
    """The object that owns a view's memory (the array a chain of views ends in)."""
    while isinstance(a.base, np.ndarray):
        a = a.base
    return a if a.base is None else a.base


def held_bytes(value: Any) -> int:
    """Bytes `value` keeps alive: each distinct buffer behind its numpy arrays in full (a view of
    a 600 s buffer holds all of it), plus its Python objects (dataclasses, tuples, lists, dicts,
    strings, bytes) shallowly sized. Walks dataclass fields and containers recursively."""
    seen: set[int] = set()
    total = 0
    stack = [value]
    while stack:
        obj = stack.pop()
        if obj is None or isinstance(obj, bool | int | float):
            continue
        if isinstance(obj, np.ndarray):
            root = _root(obj)
            if id(root) not in seen:
                seen.add(id(root))
                total += root.nbytes if isinstance(root, np.ndarray) else sys.getsizeof(root)
            continue
        if id(obj) in seen:
            continue
        seen.add(id(obj))
        total += sys.getsizeof(obj)
        if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
            stack.extend(getattr(obj, f.name) for f in dataclasses.fields(obj))
        elif isinstance(obj, tuple | list | set | frozenset):
            stack.extend(obj)
        elif isinstance(obj, dict):
            stack.extend(obj.keys())
            stack.extend(obj.values())
    return total


class LRUCache(Generic[V]):
    """Least-recently-used cache; `size(value)` is each value's weight in bytes (`held_bytes`
    by default). A value heavier than `max_bytes` is not kept."""

    def __init__(
        self, max_entries: int, max_bytes: int, size: Callable[[V], int] = held_bytes
    ) -> None:
        self.max_entries = max_entries
        self.max_bytes = max_bytes
        self._size = size
        self._items: OrderedDict[Hashable, tuple[V, int]] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def get(self, key: Hashable) -> V | None:
        with self._lock:
            item = self._items.get(key)
            if item is None:
                self.misses += 1
                return None
            self._items.move_to_end(key)
            self.hits += 1
            return item[0]

    def put(self, key: Hashable, value: V) -> None:
        weight = self._size(value)
        with self._lock:
            old = self._items.pop(key, None)
            if old is not None:
                self._bytes -= old[1]
            if weight > self.max_bytes:
                return
            self._items[key] = (value, weight)
            self._bytes += weight
            while len(self._items) > self.max_entries or self._bytes > self.max_bytes:
                _, (_, w) = self._items.popitem(last=False)
                self._bytes -= w

    def pop(self, key: Hashable) -> V | None:
        with self._lock:
            item = self._items.pop(key, None)
            if item is None:
                return None
            self._bytes -= item[1]
            return item[0]

    def values(self) -> list[V]:
        with self._lock:
            return [v for v, _ in self._items.values()]

    def __len__(self) -> int:
        return len(self._items)

    @property
    def nbytes(self) -> int:
        """Total weight held, bytes."""
        return self._bytes
