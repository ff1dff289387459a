"""MUMPS runs on scipy-openblas32 through a library with CasADi's OpenBLAS soname (solver/mumps_blas.py)."""
from __future__ import annotations

import ctypes
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import casadi
import numpy as np

from jog_prediction.solver import mumps_blas

CASADI_DIR = Path(casadi.__file__).parent

_PROBE = """
import json
from jog_prediction.solver.ipopt import load_ipopt_plugin
from jog_prediction.solver.mumps_blas import use_fast_blas
load_ipopt_plugin()
maps = sorted({line.split()[-1] for line in open("/proc/self/maps") if ".so" in line})
print(json.dumps({"blas": use_fast_blas(), "maps": maps}))
"""


def _probe(tmp_path, **env) -> dict:
    proc = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "JOG_PREDICTION_CACHE": str(tmp_path), **env})
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_ipopts_plugin_loads_with_mumps_on_scipy_openblas_and_not_casadis_copy(tmp_path):
    seen = _probe(tmp_path)
    assert seen["blas"].startswith("scipy-openblas32")
    assert not any(p.startswith(str(CASADI_DIR)) and p.endswith(mumps_blas.SONAME) for p in seen["maps"])
    assert any(Path(p).name.startswith("mumps_blas_") for p in seen["maps"])
    assert any(Path(p).name == "libscipy_openblas.so" for p in seen["maps"])
    assert any(p.endswith("libcoinmumps.so.3") for p in seen["maps"])  # IPOPT's plugin is loaded, with MUMPS
    # the compiled library is kept: a second process finds it and compiles nothing
    built = sorted(tmp_path.glob("codegen/mumps_blas_*.so"))
    assert len(built) == 1
    mtime = built[0].stat().st_mtime_ns
    _probe(tmp_path)
    assert built[0].stat().st_mtime_ns == mtime


def test_casadis_openblas_on_request(tmp_path):
    seen = _probe(tmp_path, JOG_PREDICTION_MUMPS_BLAS="casadi")
    assert seen["blas"] == "CasADi's OpenBLAS"
    assert any(p == str(CASADI_DIR / mumps_blas.SONAME) for p in seen["maps"])
    assert not list(tmp_path.glob("codegen/mumps_blas_*.so"))


def test_the_routines_are_every_one_ipopt_and_mumps_take_from_casadis_openblas():
    nm = shutil.which("nm")
    assert nm, "binutils' nm is needed to read the libraries' symbol tables"

    def symbols(path: Path, *flags: str) -> set[str]:
        out = subprocess.run([nm, "-D", *flags, str(path)], capture_output=True, text=True, check=True).stdout
        return {line.split()[-1].split("@")[0] for line in out.splitlines() if line.strip()}

    provided = symbols(CASADI_DIR / mumps_blas.SONAME, "--defined-only")
    taken = set()
    for lib in ("libipopt.so", "libcoinmumps.so.3"):
        taken |= symbols(CASADI_DIR / lib, "-u") & provided
    assert taken, "no BLAS routines found: the libraries' layout changed"
    assert taken <= set(mumps_blas.ROUTINES), sorted(taken - set(mumps_blas.ROUTINES))


def test_a_routine_through_the_library_is_scipy_openblass(tmp_path, monkeypatch):
    monkeypatch.setenv("JOG_PREDICTION_CACHE", str(tmp_path))
    shim = ctypes.CDLL(str(mumps_blas._build(mumps_blas._scipy_openblas())))
    rng = np.random.default_rng(1)
    m, k, n = 7, 5, 3
    a, b = np.asfortranarray(rng.normal(size=(m, k))), np.asfortranarray(rng.normal(size=(k, n)))
    c = np.asfortranarray(np.full((m, n), 2.0))
    ints = [ctypes.c_int(v) for v in (m, n, k)]
    alpha, beta = ctypes.c_double(1.5), ctypes.c_double(-0.5)
    trans = ctypes.c_char(b"N")
    ref = ctypes.byref
    shim.dgemm_(ref(trans), ref(trans), ref(ints[0]), ref(ints[1]), ref(ints[2]), ref(alpha),
                a.ctypes.data_as(ctypes.c_void_p), ref(ints[0]), b.ctypes.data_as(ctypes.c_void_p), ref(ints[2]),
                ref(beta), c.ctypes.data_as(ctypes.c_void_p), ref(ints[0]))
    np.testing.assert_allclose(c, 1.5 * a @ b - 1.0, rtol=1e-13, atol=1e-13)
    x = np.array([0.5, -3.0, 2.0])
    assert shim.idamax_(ref(ctypes.c_int(3)), x.ctypes.data_as(ctypes.c_void_p), ref(ctypes.c_int(1))) == 2
