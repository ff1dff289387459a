"""MUMPS on an OpenBLAS with kernels for this CPU instead of CasADi's bundled copy.

CasADi's wheel ships its own OpenBLAS (``libcasadi-tp-openblas.so.0``, which MUMPS and IPOPT link to), built for
the CORE2 target alone: SSE kernels, ~15 GFlop/s for a 400 x 400 product on one core here, where the
scipy-openblas wheels (PyPI's OpenBLAS of numpy and scipy, one build for every x86-64 CPU that picks its kernels
at run time) reach ~45. scipy-openblas32 has the same 32-bit integer interface, under names with a ``scipy_``
prefix. So a small library with the bundled copy's soname and one jump per routine that MUMPS and IPOPT call, to
scipy-openblas32's, is compiled once (the system C compiler, as for the node functions: dynamics/codegen.py) and
loaded before IPOPT's plugin: the dynamic loader then finds a library of that soname in the process already and
binds MUMPS to it. CasADi loads its plugins with their own dependencies first (RTLD_DEEPBIND), so loading
scipy-openblas's names globally would not reach MUMPS. The straight stride's MUMPS factorisations took 18 / 18 /
58 ms instead of 22 / 24 / 68 ms in its three stages (docs/formulation.md, "Speed (session 27)").

$JOG_PREDICTION_MUMPS_BLAS=casadi keeps CasADi's copy. Where the compiler, scipy-openblas32 or one of its routines is
missing, or CasADi's copy is loaded already, MUMPS runs on CasADi's copy, with a line on standard error.
"""
from __future__ import annotations

import ctypes
import os
import sys
import threading
from pathlib import Path

ENV = "JOG_PREDICTION_MUMPS_BLAS"
SONAME = "libcasadi-tp-openblas.so.0"

# What CasADi 3.8.2's libipopt.so and libcoinmumps.so.3 take from its OpenBLAS (`nm -D -u` of them against
# `nm -D --defined-only` of the OpenBLAS; test_mumps_blas.py checks the list against the installed CasADi), and the
# thread count functions that solver/blas_threads.py calls in every loaded OpenBLAS
ROUTINES = ("dasum_", "daxpy_", "dcopy_", "ddot_", "dgemm_", "dgemmt_", "dgemv_", "dgesvd_", "dgetrf_", "dgetrs_",
            "dlamch_", "dlarfg_", "dnrm2_", "dorgqr_", "dormqr_", "dpotrf_", "dpotrs_", "dppsv_", "dscal_", "dswap_",
            "dsyev_", "dsymv_", "dsyrk_", "dsytrf_", "dtrsm_", "dtrsv_", "dtrtrs_", "idamax_", "ilaenv_",
            "openblas_set_num_threads", "openblas_get_num_threads")

_lock = threading.Lock()
_state: dict[str, str] = {}


def _scipy_openblas() -> Path:
    import scipy_openblas32  # PyPI's LP64 OpenBLAS (requirements.txt)

    return Path(scipy_openblas32.get_lib_dir()) / f"lib{scipy_openblas32.get_library()}.so"


def _source() -> str:
    # a jump, not a call: each routine keeps its caller's arguments and returns to it
    return "".join(f'__asm__(".globl {name}\\n.type {name}, @function\\n{name}:\\n\\tjmp scipy_{name}@PLT\\n");\n'
                   for name in ROUTINES)


def casadi_library_loaded(soname: str) -> bool:
    """Whether CasADi's own library of this soname is mapped into this process (then nothing can stand in for it)."""
    try:
        with open("/proc/self/maps") as fh:
            return any(line.rstrip().endswith("/" + soname) and "/casadi/" in line for line in fh)
    except OSError:
        return False


def _build(lib: Path) -> Path:
    from ..dynamics.codegen import cached_c_library

    return cached_c_library("mumps_blas", _source(), link=(f"-Wl,-soname,{SONAME}", f"-L{lib.parent}",
                                                           f"-l:{lib.name}", f"-Wl,-rpath,{lib.parent}"))


def use_fast_blas() -> str:
    """Load the library that binds MUMPS to scipy-openblas32 (once per process, before IPOPT's plugin); returns
    which OpenBLAS MUMPS will use, in words."""
    with _lock:
        if "blas" in _state:
            return _state["blas"]
        _state["blas"] = "CasADi's OpenBLAS"
        if os.environ.get(ENV, "").strip().lower() == "casadi":
            return _state["blas"]
        why = ""
        try:
            if casadi_library_loaded(SONAME):
                raise RuntimeError("CasADi's OpenBLAS is loaded already")
            lib = _scipy_openblas()
            handle = ctypes.CDLL(str(lib))
            missing = [name for name in ROUTINES if not hasattr(handle, "scipy_" + name)]
            if missing:
                raise RuntimeError(f"{lib.name} lacks {', '.join(missing)}")
            ctypes.CDLL(str(_build(lib)))
            _state["blas"] = f"scipy-openblas32 ({lib})"
        except (ImportError, OSError, RuntimeError) as exc:  # RuntimeError: no compiler, or the compile failed
            why = str(exc)
        if why:
            print(f"jog_prediction: MUMPS runs on CasADi's OpenBLAS (slower): {why}", file=sys.stderr, flush=True)
        return _state["blas"]
