"""The straight-stride solve: wall time per stage, IPOPT iterations, evaluation costs, peak memory.

    .venv/bin/python bench/solve_stride.py [--nodes 21] [--max-time-s 600] [--repeat 3]

Prints the cost of one evaluation of the derivatives IPOPT calls on each stage's grid, then per run one line
per stage, the total (the summary's wall time: set-up included) and the audit of the result (the tests'
physics checks, recomputed with pinocchio), then the median total and the peak resident memory. A machine probe
before and after (a fixed Python loop and matrix product) says how fast the machine was meanwhile. It reports what
happened, converged or not. Where the node functions are compiled (config/solver.yaml compile_node_functions), the
one-time compile is done and reported before the runs; JOG_PREDICTION_COMPILE=0 times the SX virtual machine.
"""
from __future__ import annotations

import argparse
import resource
import statistics
import time

import numpy as np

from jog_msgs_py.task import load_task, thesis_task_path
from jog_prediction.formulation.settings import FormulationSettings
from jog_prediction.formulation.stride import build_stride_problem, plan_reference, with_nodes
from jog_prediction.gait.feet import FootLayout
from jog_prediction.gait.plan import make_gait_plan
from jog_prediction.model import Loads, Subject, build_human_model
from jog_prediction.reference import load_reference_stride
from jog_prediction.analysis import audit_motion
from jog_prediction.solver.blas_threads import single_blas_thread
from jog_prediction.solver.heap import retained_heap
from jog_prediction.solver.ipopt import load_ipopt_plugin, sample_motion, solve_stride
from jog_prediction.solver.mumps_analysis import analysis_counts, keep_analyses
from jog_prediction.dynamics.codegen import compile_seconds
from jog_prediction.solver.nlp import StrideNLP, node_compile_flags


def _ms(f, n: int = 5) -> float:
    times = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        times.append((time.perf_counter() - t) * 1e3)
    return statistics.median(times)


def _evaluations(problem, settings, n: int) -> None:
    """The evaluations of one IPOPT iteration on the grid of ``n`` nodes, each at a new point (the objective
    gradient and the constraint Jacobian share one node-Jacobian call per point)."""
    prob_n = problem if n == settings.nodes else with_nodes(problem, n)
    nlp = StrideNLP(prob_n)
    x0, p = nlp.lift(problem.x0), np.array([0.5, 0.5, 0.0])
    lam = np.random.default_rng(0).normal(size=nlp.ng)
    grad_f, jac_g, hess_lag = nlp.casadi_functions()
    points = iter([x0 * (1.0 + 1e-9 * i) for i in range(100)])
    print(f"grid of {n} nodes ({len(prob_n.node_times)} dynamic, {len(prob_n.groups[1].times)} kinematic): "
          f"{nlp.ng} rows (every row; each stage keeps the rows it bounds), J_g nnz {nlp.jac_sp.nnz()}, Hessian "
          f"nnz {nlp.hess_sp.nnz()}; one evaluation at a new point: g {_ms(lambda: nlp.g_value(next(points))):.1f}"
          f" ms, grad_f + jac_g {_ms(lambda: (x := next(points), grad_f(x, p), jac_g(x, p))):.1f} ms, "
          f"hess_lag {_ms(lambda: hess_lag(next(points), p, 1.0, lam)):.1f} ms")


def _machine_probe() -> str:
    """A fixed pure-Python loop and a one-thread matrix product: this machine's speed drifts (the same solve
    took 45 s one hour and 100 s another), so each run says how fast the machine was while it ran."""
    t = time.perf_counter()
    total = 0
    for i in range(3_000_000):
        total += i
    loop_s = time.perf_counter() - t
    a = np.random.default_rng(0).random((400, 400))
    with single_blas_thread():
        t = time.perf_counter()
        for _ in range(50):
            a @ a
        mat_s = time.perf_counter() - t
    return f"machine probe: Python loop {loop_s:.3f} s, 50 products 400x400 on one BLAS thread {mat_s:.3f} s"


def thesis_problem(nodes: int | None = None, settings: FormulationSettings | None = None):
    """The thesis's straight stride (its task file) as the benches solve it: (problem, gait plan); ``settings``
    default to config/solver.yaml's (with ``nodes`` if given)."""
    task = load_task(str(thesis_task_path()))
    human = build_human_model(Subject(task.subject.stature_m, task.subject.mass_kg, task.subject.sex,
                                       task.subject.strength_scale),
                              Loads(task.loads.backpack_kg, task.loads.left_hand_kg))
    plan = make_gait_plan(**task.gait_plan_kwargs(), foot_layout=FootLayout.from_model(human))
    ref = load_reference_stride(human)
    if settings is None:
        settings = FormulationSettings.load(overrides={"nodes": nodes} if nodes else {})
    return build_stride_problem(human, plan, plan_reference(ref, plan, settings), ref.tracked, settings), plan


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--nodes", type=int, default=None, help="time nodes (default: config/solver.yaml)")
    ap.add_argument("--max-time-s", type=float, default=600.0)
    ap.add_argument("--repeat", type=int, default=3, help="solves of the same problem (the median is reported)")
    args = ap.parse_args()

    load_ipopt_plugin()
    print(_machine_probe())
    t0 = time.perf_counter()
    problem, plan = thesis_problem(args.nodes)
    settings = problem.settings
    T = plan.stride_time_s
    build_s = time.perf_counter() - t0
    nlp = StrideNLP(problem)  # compiles the node functions where config/solver.yaml says so, once (then on disk)
    flags = node_compile_flags(problem)
    print(f"node functions: {'compiled, ' + ' '.join(flags) if flags else 'SX virtual machine'}; compiled in this "
          f"process: {compile_seconds():.1f} s (the one-time cost; 0 when loaded from $JOG_PREDICTION_CACHE/codegen)")
    print(f"MUMPS: {keep_analyses()} ($JOG_PREDICTION_MUMPS_ANALYSIS=fresh: every IPOPT run analyses anew)")
    print(f"stride: L = {plan.step_length_m:.4f} m, T = {T:.4f} s, {nlp.nx} variables ({nlp.n_ctrl_vars} control "
          f"points + lifted ground wrenches and strength torques); problem built in {build_s:.2f} s")
    grids = {int(st.nodes or settings.nodes) for st in settings.stages}
    load_ipopt_plugin()
    with retained_heap(), single_blas_thread():  # as solve_stride runs them
        for n in sorted(grids):
            _evaluations(problem, settings, n)

    totals = []
    for run in range(args.repeat):
        sol = solve_stride(problem, max_wall_time_s=args.max_time_s)
        s = sol.summary
        totals.append(s.wall_time_s)
        for st in s.stages:
            per_it = st.wall_time_s / st.iterations if st.iterations else float("nan")
            print(f"run {run + 1} stage {st.name:<16} {st.return_status:<28} {st.iterations:5d} iterations "
                  f"{st.wall_time_s:8.1f} s ({per_it * 1e3:.0f} ms/iteration)  objective {st.objective:.4g}  "
                  f"violation {st.constraint_violation:.3g}")
        print(f"run {run + 1}: success {s.success}, total {s.wall_time_s:.1f} s (set-up {s.extra['setup_s']:.1f} s), "
              f"{s.iterations} iterations, objective terms {s.objective_terms}; {s.message}")
        # the physics of each result, recomputed with pinocchio (the checks the tests apply)
        report = audit_motion(sample_motion(problem, sol.x, s, "bench"), periodicity="stride")
        print(f"run {run + 1}: audit {'passed' if report.passed else 'FAILED'} "
              f"({sum(c.passed for c in report.checks)}/{len(report.checks)} checks)")
    print(_machine_probe())
    print(f"median total over {len(totals)} run(s): {statistics.median(totals):.1f} s "
          f"(min {min(totals):.1f}, max {max(totals):.1f})")
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"peak RSS {rss_mb:.0f} MB")
    print(f"MUMPS's analyses: {analysis_counts()} (reused: taken from an earlier IPOPT run of the same pattern)")


if __name__ == "__main__":
    main()
