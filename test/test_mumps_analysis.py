"""MUMPS's analysis is kept for the next IPOPT run of the same KKT pattern (solver/mumps_analysis.py)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

# Each case runs in its own process: the library must be loaded before IPOPT's plugin, once per process.
_PROBE = """
import json, sys
import casadi as ca
import numpy as np
from jog_prediction.solver.ipopt import load_ipopt_plugin
from jog_prediction.solver.mumps_analysis import analysis_counts, keep_analyses
load_ipopt_plugin()

def problem(n, coupled):
    # a small banded NLP with inequality rows, so that IPOPT's KKT matrix has a pattern of its own per (n, coupled)
    x = ca.SX.sym("x", n)
    p = ca.SX.sym("p")
    f = ca.sumsqr(x - p) + ca.sum1(ca.cos(x)) + (x[0] * x[n - 1] if coupled else 0)
    g = ca.vertcat(*[x[i] ** 2 + x[i + 1] for i in range(n - 1)])
    opts = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "linear_solver": "mumps",
                                           "mumps_permuting_scaling": 0, "mumps_scaling": 0, "mumps_pivot_order": 0}}
    return ca.nlpsol("s", "ipopt", {"x": x, "p": p, "f": f, "g": g}, opts)

def run(n, coupled, p):
    s = problem(n, coupled)
    r = s(x0=np.zeros(n), p=p, lbg=-1.0, ubg=1.0, lbx=-2.0, ubx=2.0)
    out = {"x": np.asarray(r["x"]).ravel().tolist(), "status": s.stats()["return_status"],
           "iterations": s.stats()["iter_count"]}
    del s
    return out

cases = json.loads(sys.argv[1])
runs = [run(*c) for c in cases]
print(json.dumps({"mode": keep_analyses(), "counts": analysis_counts(), "runs": runs}))
"""


def _probe(tmp_path, cases, **env) -> dict:
    proc = subprocess.run([sys.executable, "-c", _PROBE, json.dumps(cases)], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "JOG_PREDICTION_CACHE": str(tmp_path), **env})
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Entering DMUMPS" not in proc.stdout + proc.stderr  # MUMPS stays as quiet as IPOPT asked
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_a_second_run_of_the_same_pattern_takes_the_first_runs_analysis_and_gives_the_same_numbers(tmp_path):
    kept = _probe(tmp_path, [[40, False, 0.3], [40, False, 0.3], [40, False, 0.7]])
    fresh = _probe(tmp_path, [[40, False, 0.3], [40, False, 0.3], [40, False, 0.7]],
                   JOG_PREDICTION_MUMPS_ANALYSIS="fresh")
    assert kept["mode"].startswith("analyses kept")
    assert kept["counts"] == {"analyses": 1, "reused": 2, "idle": 1}
    assert fresh["counts"] is None and fresh["mode"] == "a fresh analysis every IPOPT run"
    for k, f in zip(kept["runs"], fresh["runs"]):
        assert k["status"] == f["status"] == "Solve_Succeeded"
        assert k == f  # the same iterations and solution, to the bit
    assert kept["runs"][0] == kept["runs"][1] and kept["runs"][2]["x"] != kept["runs"][0]["x"]


def test_another_pattern_is_analysed_anew_and_each_pattern_keeps_its_own_instance(tmp_path):
    seen = _probe(tmp_path, [[40, False, 0.3], [41, False, 0.3], [40, True, 0.3], [40, False, 0.3], [41, False, 0.3]])
    fresh = _probe(tmp_path, [[40, False, 0.3], [41, False, 0.3], [40, True, 0.3], [40, False, 0.3], [41, False, 0.3]],
                   JOG_PREDICTION_MUMPS_ANALYSIS="fresh")
    # three patterns (another size, another coupling: the same size but other nonzeros), the first two again
    assert seen["counts"] == {"analyses": 3, "reused": 2, "idle": 3}
    assert seen["runs"] == fresh["runs"]


def test_at_most_max_idle_instances_are_kept(tmp_path):
    from jog_prediction.solver import mumps_analysis

    sizes = [[20 + k, False, 0.3] for k in range(mumps_analysis.MAX_IDLE + 2)]
    seen = _probe(tmp_path, sizes + [[20, False, 0.3]])
    # the longest idle (size 20, 21) were ended: size 20 is analysed again
    assert seen["counts"] == {"analyses": len(sizes) + 1, "reused": 0, "idle": mumps_analysis.MAX_IDLE}


def test_where_casadis_mumps_is_loaded_first_every_run_analyses_anew_and_says_why(tmp_path):
    import casadi

    first = f"import ctypes; ctypes.CDLL({str(os.path.join(os.path.dirname(casadi.__file__), 'libcoinmumps.so.3'))!r})\n"
    proc = subprocess.run([sys.executable, "-c", first + _PROBE, json.dumps([[30, False, 0.3], [30, False, 0.3]])],
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "JOG_PREDICTION_CACHE": str(tmp_path)})
    assert proc.returncode == 0, proc.stderr[-2000:]
    seen = json.loads(proc.stdout.strip().splitlines()[-1])
    assert seen["mode"] == "a fresh analysis every IPOPT run" and seen["counts"] is None
    assert "MUMPS analyses every IPOPT run anew: CasADi's MUMPS is loaded already" in proc.stderr
    assert [r["status"] for r in seen["runs"]] == ["Solve_Succeeded"] * 2
