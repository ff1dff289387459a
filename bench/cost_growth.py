"""How the straight stride's solve grows with the time nodes and the control points.

    .venv/bin/python bench/cost_growth.py [--last-nodes 21 41 51 81] [--control-points 6 9 15] [--max-time-s 900]

One full staged solve (from the reference, nothing cached) per setting, each varying one thing from
config/solver.yaml: the last stage's uniform time nodes (where the solve spends most of its time; the event
refinements add the same nodes to every grid), or the control points per DOF (at the default grids). Each
line: the last stage's dynamic and kinematic nodes and variables (control points and lifted wrenches), the
iterations per stage, the last stage's time per iteration, the total wall time (set-up included) and the
physics audit of the result (pinocchio; a run that does not converge is reported with IPOPT's reason). A
machine probe before and after (bench/solve_stride.py's) says how fast the machine was meanwhile.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from solve_stride import _machine_probe, thesis_problem  # noqa: E402  (the bench scripts are not a package)

from jog_prediction.analysis import audit_motion  # noqa: E402
from jog_prediction.formulation.settings import FormulationSettings  # noqa: E402
from jog_prediction.formulation.stride import with_nodes  # noqa: E402
from jog_prediction.solver.ipopt import load_ipopt_plugin, sample_motion, solve_stride  # noqa: E402


def _run(label: str, settings: FormulationSettings, max_time_s: float) -> None:
    problem, _ = thesis_problem(settings=settings)
    last = settings.stages[-1]
    last_grid = with_nodes(problem, last.nodes) if last.nodes else problem
    sol = solve_stride(problem, max_wall_time_s=max_time_s)
    s = sol.summary
    per_stage = " / ".join(str(st.iterations) for st in s.stages)
    st = s.stages[-1] if s.stages else None
    # the last stage that ran (a run that failed early: that stage's)
    per_it = f"{st.name} {st.wall_time_s / st.iterations * 1e3:.0f} ms" if st and st.iterations else "-"
    if s.success:
        report = audit_motion(sample_motion(problem, sol.x, s, "bench"), periodicity="stride")
        audit = f"{sum(c.passed for c in report.checks)}/{len(report.checks)}" + (
            "" if report.passed else f" ({report.failure_reason()})")
    else:
        audit = f"no solution: {s.message}"
    print(f"{label:<24} last stage {len(last_grid.node_times):3d} dynamic / {len(last_grid.groups[1].times):3d} "
          f"kinematic nodes, {last_grid.n_lifted_variables} variables; iterations {per_stage}; {per_it}/iteration; "
          f"total {s.wall_time_s:.1f} s; audit {audit}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--last-nodes", type=int, nargs="*", default=[21, 41, 51, 81],
                    help="uniform nodes of the last stage (config/solver.yaml: 51)")
    ap.add_argument("--control-points", type=int, nargs="*", default=[6, 9, 15],
                    help="control points per DOF (config/solver.yaml: 15)")
    ap.add_argument("--max-time-s", type=float, default=900.0)
    args = ap.parse_args()

    load_ipopt_plugin()
    print(_machine_probe())
    base = FormulationSettings.load()
    for n in args.last_nodes:
        stages = base.stages[:-1] + (dataclasses.replace(base.stages[-1], nodes=n),)
        _run(f"last-stage nodes {n}", dataclasses.replace(base, stages=stages), args.max_time_s)
    for c in args.control_points:
        _run(f"control points {c}", dataclasses.replace(base, control_points=c), args.max_time_s)
    print(_machine_probe())


if __name__ == "__main__":
    main()
