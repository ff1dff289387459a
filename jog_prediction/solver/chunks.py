"""Runs a loop body over contiguous chunks of a range on both cores: the NLP's numpy products and compiled scatters
between its node function calls (solver/nlp.py hess_lag).

The node functions run on both cores (CasADi's mapped "thread" evaluation), but the products and scatter-adds that
assemble the Hessian from them ran on one: on the last stage's grid ~18 of hess_lag's ~31 ms, which on both cores
took ~25 ms (docs/formulation.md, "Speed (session 34)"). numpy's matrix products and the ctypes calls of
solver/scatter.py release the GIL, so two Python threads run them side by side. Each chunk computes exactly what
the loop did for its indices (the same products, the same order of the sums within an entry), so the results are
the same to the bit: a body must write only its own indices' entries.
"""
from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

_lock = threading.Lock()
_pools: dict[int, ThreadPoolExecutor] = {}


def _pool(workers: int) -> ThreadPoolExecutor:
    with _lock:
        pool = _pools.get(workers)
        if pool is None:
            pool = _pools[workers] = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="jog-chunks")
        return pool


def _forget_pools() -> None:
    """In a forked child: none of the pools' threads are there (nor a thread that held the lock), so its first
    chunks start a pool of its own."""
    global _lock
    _lock = threading.Lock()
    _pools.clear()


os.register_at_fork(after_in_child=_forget_pools)


def bounds(n: int, parts: int) -> list[tuple[int, int]]:
    """``parts`` contiguous (start, stop) chunks of range(n), as equal as they can be (no empty one)."""
    if n <= 0:
        return []
    parts = max(1, min(int(parts), n))
    edges = [n * k // parts for k in range(parts + 1)]
    return [(a, b) for a, b in zip(edges[:-1], edges[1:])]


def run_chunks(body: Callable[[int, int], None], n: int, threads: int) -> None:
    """``body(start, stop)`` for ``threads`` contiguous chunks of range(n): the first in this thread, the others on
    a pool's threads, all finished (an exception re-raised) before it returns."""
    chunks = bounds(n, threads)
    if len(chunks) <= 1:
        for a, b in chunks:
            body(a, b)
        return
    futures = [_pool(len(chunks) - 1).submit(body, a, b) for a, b in chunks[1:]]
    error: BaseException | None = None
    try:
        body(*chunks[0])
    except BaseException as exc:  # noqa: BLE001  (the others are waited for first: they write the same arrays)
        error = exc
    for f in futures:
        try:
            f.result()
        except BaseException as exc:  # noqa: BLE001
            error = error or exc
    if error is not None:
        raise error
