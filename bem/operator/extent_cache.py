"""A thread-safe cache of read-only influence tables by key and extent: a table of extent ``(mx, my)``
(shape ``(2 mx + 1, 2 my + 1)``, centred on entry ``[mx, my]``) serves every smaller extent of its key as
a centred slice, so a grid that shrinks or a coarser request costs no new build."""

from __future__ import annotations

import threading
from collections.abc import Callable, Hashable

import numpy as np


class ExtentCache:
    """Tables by ``key`` and extent, at most ``keys`` keys (the oldest key dropped first). Cases may run in
    threads (elastowear sweeps), so lookups and insertions hold a lock; a build runs outside it."""

    def __init__(self, keys: int) -> None:
        self._keys = int(keys)
        self._tables: dict[Hashable, dict[tuple[int, int], np.ndarray]] = {}
        self._lock = threading.Lock()

    def get(self, key: Hashable, mx: int, my: int, build: Callable[[], np.ndarray]) -> np.ndarray:
        """The table ``key`` of extent ``(mx, my)``: cached, a centred slice of a cached larger one, or
        ``build()`` (made read-only and cached)."""
        with self._lock:
            tables = self._tables.get(key)
            if tables is None:
                if len(self._tables) >= self._keys:
                    del self._tables[next(iter(self._tables))]
                tables = self._tables[key] = {}
            hit = tables.get((mx, my))
            known = list(tables.items())
        if hit is not None:
            return hit
        for (bx, by), big in known:
            if bx >= mx and by >= my:
                arr = big[bx - mx : bx + mx + 1, by - my : by + my + 1]
                break
        else:
            arr = build()
            arr.flags.writeable = False
        with self._lock:
            tables[(mx, my)] = arr
        return arr

    def keys(self) -> list[Hashable]:
        """The cached keys, oldest first."""
        with self._lock:
            return list(self._tables)

    def clear(self) -> None:
        """Drop every cached table."""
        with self._lock:
            self._tables.clear()
