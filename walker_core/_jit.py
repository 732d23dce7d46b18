"""The numba decorator every walker_core kernel uses: `numba.njit` with the on-disk cache on and
the GIL released (`nogil=True`), so a run in one thread of the server never stalls another
thread (the event loop, another tab's run) for the length of the run."""

from __future__ import annotations

from numba import njit as _numba_njit

__all__ = ["njit"]


def njit(*args, **options):
    """`numba.njit` with `cache=True, nogil=True` unless given otherwise."""
    options.setdefault("cache", True)
    options.setdefault("nogil", True)
    return _numba_njit(*args, **options)
