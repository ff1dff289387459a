"""Keeping freed memory in the process while IPOPT runs (glibc's malloc only; elsewhere a no-op).

Every IPOPT iteration allocates and frees the same large blocks: MUMPS's factor storage and the node Jacobians
and Hessians (tens of MB). glibc serves blocks above its mmap threshold with fresh mappings and hands them back
on free, so each iteration paid for zero-filled page faults again. The last stage (83 dynamic nodes, 54
iterations, from the same start) took 29.4 s wall and 17.1 s system time by default, 26.2 s and 11.4 s with the
heap kept (glibc's MALLOC_* variables set alike; docs/formulation.md, "Speed"). During a solve, ``retained_heap`` serves all blocks from the heap and
does not trim it; afterwards glibc's defaults come back and the unused memory is returned to the system, so a
long-running node does not keep its peak.
"""
from __future__ import annotations

import ctypes
import ctypes.util

from .process_setting import ProcessSetting

# mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_THRESHOLD, _M_MMAP_MAX = -1, -2, -3, -4
# glibc's defaults (mallopt(3)), restored after a solve
_DEFAULTS = {_M_TRIM_THRESHOLD: 128 * 1024, _M_TOP_PAD: 128 * 1024, _M_MMAP_THRESHOLD: 128 * 1024,
             _M_MMAP_MAX: 65536}
_RETAINED = {_M_MMAP_MAX: 0, _M_TRIM_THRESHOLD: 2 ** 31 - 1, _M_TOP_PAD: 64 * 1024 * 1024}


def _glibc():
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name) if name else None
    except OSError:
        return None
    if libc is None or not hasattr(libc, "mallopt") or not hasattr(libc, "malloc_trim"):
        return None  # not glibc (e.g. musl, macOS): nothing to tune
    return libc


_LIBC = _glibc()


def _retain() -> None:
    if _LIBC is not None:
        for param, value in _RETAINED.items():
            _LIBC.mallopt(param, value)


def _release() -> None:
    if _LIBC is not None:
        for param, value in _DEFAULTS.items():
            _LIBC.mallopt(param, value)
        _LIBC.malloc_trim(0)


_SETTING = ProcessSetting(_retain, _release)


def retained_heap():
    """Context: the heap kept while any solve runs (see the module's docstring)."""
    return _SETTING.held()
