"""One BLAS thread while IPOPT runs (the OpenBLAS copies this process has loaded: MUMPS's, scipy-openblas32 or
CasADi's (solver/mumps_blas.py), and numpy's); elsewhere, or without OpenBLAS, a no-op.

The solve already keeps both cores busy: CasADi evaluates the node functions on two threads. OpenBLAS's own
threads, on MUMPS's small dense fronts and after numpy's batched products, spun against them: with one BLAS
thread the ground stage's search directions took 10.4 s instead of 13.8 s (91 iterations) and the whole
straight-stride solve 58.4 s instead of 61.5 s (bench/solve_stride.py, docs/formulation.md "Speed"). The thread
counts in use before are restored afterwards.
"""
from __future__ import annotations

import ctypes
import os

from .process_setting import ProcessSetting

# (setter, getter) of the OpenBLAS builds on PyPI: the reference name (CasADi's bundled copy) and numpy's
# scipy-openblas with its symbol prefix and 64-bit integer suffix
_API = (("openblas_set_num_threads", "openblas_get_num_threads"),
        ("scipy_openblas_set_num_threads64_", "scipy_openblas_get_num_threads64_"),
        ("scipy_openblas_set_num_threads", "scipy_openblas_get_num_threads"))


def _loaded_openblas() -> list[tuple[ctypes._CFuncPtr, ctypes._CFuncPtr]]:
    """The thread setters and getters of every OpenBLAS mapped into this process."""
    try:
        with open("/proc/self/maps") as fh:
            paths = sorted({line.split()[-1] for line in fh
                            if "openblas" in line.rsplit("/", 1)[-1] and ".so" in line})
    except OSError:
        return []
    found = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)  # the copy already loaded, no new one
        except OSError:
            continue
        for set_name, get_name in _API:
            if hasattr(lib, set_name) and hasattr(lib, get_name):
                found.append((getattr(lib, set_name), getattr(lib, get_name)))
                break
    return found


_restore: list[tuple[ctypes._CFuncPtr, int]] = []


def _one_thread() -> None:
    _restore.clear()
    for setter, getter in _loaded_openblas():
        _restore.append((setter, int(getter())))
        setter(1)


def _restore_threads() -> None:
    for setter, count in _restore:
        setter(count)
    _restore.clear()


_SETTING = ProcessSetting(_one_thread, _restore_threads)


def single_blas_thread():
    """Context: one OpenBLAS thread while any solve runs. Enter it after IPOPT's plugin is loaded
    (casadi.load_nlpsol), so that MUMPS's OpenBLAS is among the loaded ones."""
    return _SETTING.held()
