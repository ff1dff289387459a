"""The process settings a solve runs under (solver/blas_threads.py, solver/heap.py)."""
from __future__ import annotations

import subprocess
import sys
import threading

import numpy as np

from jog_prediction.solver.blas_threads import _loaded_openblas, single_blas_thread
from jog_prediction.solver.heap import retained_heap
from jog_prediction.solver.ipopt import load_ipopt_plugin


def test_single_blas_thread_sets_one_thread_in_every_loaded_openblas_and_restores_the_counts():
    load_ipopt_plugin()  # MUMPS's OpenBLAS (CasADi's copy) and numpy's are both loaded now
    libs = _loaded_openblas()
    assert len(libs) >= 2, "expected CasADi's and numpy's OpenBLAS (the pinned wheels bundle one each)"
    before = [int(get()) for _, get in libs]
    with single_blas_thread():
        assert [int(get()) for _, get in libs] == [1] * len(libs)
        with single_blas_thread():  # nested (a cached start falling back to the full solve)
            assert [int(get()) for _, get in libs] == [1] * len(libs)
        assert [int(get()) for _, get in libs] == [1] * len(libs)
    assert [int(get()) for _, get in libs] == before


_HEAP_PROBE = r"""
import numpy as np
from jog_prediction.solver.heap import retained_heap


def in_heap(a):
    # whether the array's memory lies in the process's brk heap, not in a mapping of its own
    addr = a.ctypes.data
    with open("/proc/self/maps") as fh:
        for line in fh:
            if line.rstrip().endswith("[heap]"):
                start, end = (int(v, 16) for v in line.split()[0].split("-"))
                if start <= addr < end:
                    return True
    return False


size = 64 * 1024 * 1024 // 8  # 64 MB: glibc maps a block this large on its own by default
a = np.ones(size); outside = in_heap(a); del a
with retained_heap():
    a = np.ones(size); inside = in_heap(a); del a
    b = np.ones(2 * size); inside_larger = in_heap(b); del b
c = np.ones(size); after = in_heap(c); del c  # the defaults again, the heap trimmed
print(outside, inside, inside_larger, after)
"""


def test_retained_heap_serves_large_blocks_from_the_heap():
    """In a fresh process (a long test session's heap may already hold a free block this large)."""
    out = subprocess.run([sys.executable, "-c", _HEAP_PROBE], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "True", "True", "False"]


def test_retained_heap_is_reentrant_and_numpy_still_computes_inside_it():
    results = []

    def work():
        with retained_heap():
            a = np.ones((2000, 2000))  # 32 MB: above glibc's largest mmap threshold
            results.append(float((a @ a)[0, 0]))

    with retained_heap():
        threads = [threading.Thread(target=work) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    assert results == [2000.0, 2000.0]
