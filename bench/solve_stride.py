"""The straight-stride solve: wall time per stage, IPOPT iterations, evaluation costs, peak memory.

    .venv/bin/python bench/solve_stride.py [--nodes 21] [--max-time-s 600] [--repeat 1]

Prints one line per stage and run, the cost of one evaluation of each derivative the solver calls, and the
peak resident memory. It reports what happened, converged or not (the solve is work in progress:
docs/formulation.md).
"""
from __future__ import annotations

import argparse
import resource
import statistics
import time

import numpy as np

from jog_msgs_py.task import load_task, thesis_task_path
from jog_prediction.formulation.settings import FormulationSettings
from jog_prediction.formulation.stride import build_stride_problem, plan_reference
from jog_prediction.gait.feet import FootLayout
from jog_prediction.gait.plan import make_gait_plan
from jog_prediction.model import Loads, Subject, build_human_model
from jog_prediction.reference import load_reference_stride
from jog_prediction.solver.ipopt import solve_stride
from jog_prediction.solver.nlp import StrideNLP


def _ms(f, n: int = 5) -> float:
    times = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        times.append((time.perf_counter() - t) * 1e3)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--nodes", type=int, default=None, help="time nodes (default: config/solver.yaml)")
    ap.add_argument("--max-time-s", type=float, default=600.0)
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()

    task = load_task(str(thesis_task_path()))
    t0 = time.perf_counter()
    human = build_human_model(Subject(task.subject.stature_m, task.subject.mass_kg, task.subject.sex),
                              Loads(task.loads.backpack_kg, task.loads.left_hand_kg))
    plan = make_gait_plan(**task.gait_plan_kwargs(), foot_layout=FootLayout.from_model(human))
    ref = load_reference_stride(human)
    overrides = {"nodes": args.nodes} if args.nodes else {}
    settings = FormulationSettings.load(overrides=overrides)
    T, v = plan.stride_time_s, plan.speed_mps
    problem = build_stride_problem(human, plan, plan_reference(ref, plan, settings), ref.tracked, settings)
    build_s = time.perf_counter() - t0
    nlp = StrideNLP(problem)
    print(f"stride: L = {plan.step_length_m:.4f} m, T = {T:.4f} s, {len(problem.node_times)} nodes, "
          f"{nlp.nx} variables ({nlp.n_ctrl_vars} control points + lifted ground wrenches), {nlp.ng} constraints "
          f"(every row; each stage keeps the rows it bounds), J_g nnz {nlp.jac_sp.nnz()}, "
          f"Hessian nnz {nlp.hess_sp.nnz()}; problem built in {build_s:.2f} s")

    x, p = nlp.lift(problem.x0), np.array([0.5, 0.5])
    lam = np.random.default_rng(0).normal(size=nlp.ng)
    grad_f, jac_g, hess_lag = nlp.casadi_functions()
    print(f"one evaluation: g {_ms(lambda: nlp.g_value(x)):.1f} ms, grad_f {_ms(lambda: grad_f(x, p)):.1f} ms, "
          f"jac_g {_ms(lambda: jac_g(x, p)):.1f} ms, hess_lag {_ms(lambda: hess_lag(x, p, 1.0, lam)):.1f} ms")

    for run in range(args.repeat):
        sol = solve_stride(problem, max_wall_time_s=args.max_time_s)
        s = sol.summary
        for st in s.stages:
            per_it = st.wall_time_s / st.iterations if st.iterations else float("nan")
            print(f"run {run + 1} stage {st.name:<16} {st.return_status:<28} {st.iterations:5d} iterations "
                  f"{st.wall_time_s:8.1f} s ({per_it * 1e3:.0f} ms/iteration)  objective {st.objective:.4g}  "
                  f"violation {st.constraint_violation:.3g}")
        print(f"run {run + 1}: success {s.success}, total {s.wall_time_s:.1f} s (set-up {s.extra['setup_s']:.1f} s), "
              f"{s.iterations} iterations, objective terms {s.objective_terms}; {s.message}")
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"peak RSS {rss_mb:.0f} MB")


if __name__ == "__main__":
    main()
