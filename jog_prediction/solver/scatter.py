"""The scatter-adds that assemble the NLP's constraint Jacobian and Hessian from its node functions' outputs
(solver/nlp.py), compiled.

numpy makes each of them several passes over arrays of up to 2 M entries (a gather, a product, then np.bincount or
a fancy-indexed add): on the last stage's grid ~7 ms of the constraint Jacobian's ~8 ms of assembly and ~10 ms of
the Hessian's ~22 ms a call (docs/formulation.md, "Speed (session 29)"). Compiled, each is one pass.

Each kernel gives numpy's result to the bit, so that the solver's path stays where it was: the sums run in
np.bincount's order (its weights added in index order, onto the array as it is), the products are rounded before
they are added (no fused multiply-add: ``-ffp-contract=off``), and a fancy-indexed add to distinct indices adds
once each, as here. The library is compiled once into the cache with the system C compiler (as the node functions
are: dynamics/codegen.py); without a compiler, or if the compile fails, numpy does the same sums, with a line on
standard error. $JOG_PREDICTION_SCATTER=numpy keeps numpy's (the tests compare the two).
"""
from __future__ import annotations

import ctypes
import os
import sys
import threading

import numpy as np

ENV = "JOG_PREDICTION_SCATTER"
FLAGS = ("-O2", "-ffp-contract=off")

_SOURCE = r"""
#include <stdint.h>

/* out[target[i]] += a[k * lda + e] * w[i], i = (k * m + e) * c + j, in the order of i; a negative target: no
   entry (a row the NLP leaves out) */
void bincount_rows(int64_t n_rows, int64_t m, int64_t c, const double *a, int64_t lda, const double *w,
                   const int64_t *target, double *out) {
    int64_t i = 0;
    for (int64_t k = 0; k < n_rows; ++k) {
        const double *ak = a + k * lda;
        for (int64_t e = 0; e < m; ++e) {
            const double v = ak[e];
            for (int64_t j = 0; j < c; ++j, ++i) {
                const int64_t t = target[i];
                if (t < 0) continue;
                const double p = v * w[i];
                out[t] += p;
            }
        }
    }
}

/* out[target[i]] += a[source[i]] * w[i], in the order of i */
void bincount_gather(int64_t n, const double *a, const int64_t *source, const double *w, const int64_t *target,
                     double *out) {
    for (int64_t i = 0; i < n; ++i) {
        const double p = a[source[i]] * w[i];
        out[target[i]] += p;
    }
}

/* dst[k * ldd + dst_index[e]] (+)= src[k * lds + src_index[e]] for every row k and entry e */
void rows_scatter(int64_t n_rows, int64_t m, const double *src, int64_t lds, const int64_t *src_index, double *dst,
                  int64_t ldd, const int64_t *dst_index, int64_t add) {
    for (int64_t k = 0; k < n_rows; ++k) {
        const double *s = src + k * lds;
        double *d = dst + k * ldd;
        if (add) {
            for (int64_t e = 0; e < m; ++e) d[dst_index[e]] += s[src_index[e]];
        } else {
            for (int64_t e = 0; e < m; ++e) d[dst_index[e]] = s[src_index[e]];
        }
    }
}
"""

_lock = threading.Lock()
_state: dict[str, object] = {}
_D = ctypes.POINTER(ctypes.c_double)
_I = ctypes.POINTER(ctypes.c_int64)
_N = ctypes.c_int64


def _library() -> ctypes.CDLL | None:
    """The compiled kernels (built into the cache on first use), or None where numpy does them."""
    with _lock:
        if "lib" in _state:
            return _state["lib"]  # type: ignore[return-value]
        _state["lib"] = None
        if os.environ.get(ENV, "").strip().lower() == "numpy":
            return None
        from ..dynamics.codegen import cached_c_library

        try:
            lib = ctypes.CDLL(str(cached_c_library("scatter", _SOURCE, FLAGS)))
        except (OSError, RuntimeError) as exc:  # RuntimeError: no compiler, or the compile failed
            print(f"jog_prediction: the NLP's derivatives are assembled by numpy (slower): {exc}", file=sys.stderr,
                  flush=True)
            return None
        lib.bincount_rows.argtypes = [_N, _N, _N, _D, _N, _D, _I, _D]
        lib.bincount_gather.argtypes = [_N, _D, _I, _D, _I, _D]
        lib.rows_scatter.argtypes = [_N, _N, _D, _N, _I, _D, _N, _I, _N]
        for fn in (lib.bincount_rows, lib.bincount_gather, lib.rows_scatter):
            fn.restype = None
        _state["lib"] = lib
        return lib


def compiled() -> bool:
    """Whether the compiled kernels run (else numpy's)."""
    return _library() is not None


def _ptr(a: np.ndarray, kind):
    return a.ctypes.data_as(kind)


def _check(a: np.ndarray, dtype, name: str) -> None:
    if a.dtype != dtype or not a.flags.c_contiguous:
        raise ValueError(f"{name}: a C-contiguous {np.dtype(dtype).name} array is needed, got {a.dtype} "
                         f"{'contiguous' if a.flags.c_contiguous else 'strided'}")


def bincount_rows(out: np.ndarray, target: np.ndarray, a: np.ndarray, w: np.ndarray) -> None:
    """``out += np.bincount(target, (a[:, :m, None] * w).ravel(), out.size)`` without the temporaries, for ``a``
    (rows, >= m) and ``w`` (rows, m, c), in np.bincount's order onto ``out`` (whose entries at ``target`` no
    other sum has touched yet: then the two agree to the bit). A term whose target is negative is left out."""
    rows, m, c = w.shape
    if a.ndim != 2 or a.shape[0] != rows or a.shape[1] < m or target.size != w.size:
        raise ValueError("bincount_rows: a is (rows, >= m), w (rows, m, c) and target w's size")
    lib = _library()
    if lib is None or a.strides[1] != a.itemsize:
        terms = (a[:, :m, None] * w).reshape(-1)
        kept = target >= 0
        if not kept.all():
            target, terms = target[kept], terms[kept]
        out += np.bincount(target, weights=terms, minlength=out.size)
        return
    for arr, dt, name in ((w, np.float64, "w"), (target, np.int64, "target"), (out, np.float64, "out")):
        _check(arr, dt, name)
    lib.bincount_rows(rows, m, c, _ptr(a, _D), a.strides[0] // a.itemsize, _ptr(w, _D), _ptr(target, _I),
                      _ptr(out, _D))


def bincount_gather(out: np.ndarray, target: np.ndarray, a: np.ndarray, source: np.ndarray, w: np.ndarray) -> None:
    """``out += np.bincount(target, a[source] * w, out.size)`` in one pass (as bincount_rows: onto entries of
    ``out`` that no other sum has touched)."""
    if not (target.size == source.size == w.size):
        raise ValueError("bincount_gather: target, source and w must have one entry each per term")
    lib = _library()
    if lib is None:
        out += np.bincount(target, weights=a[source] * w, minlength=out.size)
        return
    for arr, dt, name in ((a, np.float64, "a"), (source, np.int64, "source"), (w, np.float64, "w"),
                          (target, np.int64, "target"), (out, np.float64, "out")):
        _check(arr, dt, name)
    lib.bincount_gather(target.size, _ptr(a, _D), _ptr(source, _I), _ptr(w, _D), _ptr(target, _I), _ptr(out, _D))


def rows_scatter(dst: np.ndarray, dst_index: np.ndarray, src: np.ndarray, src_index: np.ndarray,
                 add: bool = True) -> None:
    """``dst[:, dst_index] += src[:, src_index]`` (``add``) or ``=``, for 2-D ``dst`` and ``src`` with the same
    rows and distinct ``dst_index``."""
    if dst.ndim != 2 or src.ndim != 2 or dst.shape[0] != src.shape[0] or dst_index.size != src_index.size:
        raise ValueError("rows_scatter: dst and src are 2-D with the same rows, one source index per target")
    lib = _library()
    if lib is None or src.strides[1] != src.itemsize or dst.strides[1] != dst.itemsize:
        if add:
            dst[:, dst_index] += src[:, src_index]
        else:
            dst[:, dst_index] = src[:, src_index]
        return
    for arr, dt, name in ((src_index, np.int64, "src_index"), (dst_index, np.int64, "dst_index")):
        _check(arr, dt, name)
    if src.dtype != np.float64 or dst.dtype != np.float64:
        raise ValueError("rows_scatter: float64 arrays are needed")
    lib.rows_scatter(dst.shape[0], dst_index.size, _ptr(src, _D), src.strides[0] // src.itemsize,
                     _ptr(src_index, _I), _ptr(dst, _D), dst.strides[0] // dst.itemsize, _ptr(dst_index, _I),
                     1 if add else 0)
