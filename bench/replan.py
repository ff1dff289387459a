"""Warm re-plans: the stride re-solved after the backpack load or the speed changed by 10 %.

    .venv/bin/python bench/replan.py [--base-backpack-kg 18.14] [--repeat 3] [--max-time-s 900]

What a planner in a ROS graph meets when a task changes a little: the thesis stride with a backpack (default
40 lb, so that "10 % more load" is a load) is solved and stored, as the load studies solve it: the unloaded
stride first from the reference (the cold solve, cache empty), then the loaded one from that solution. Then, each from a copy of that cache holding only the base solution, as
``pipeline.predict`` runs them (the solution cache's nearest stored task, ``solver/solution_cache.py``):

- load +10 %: the loaded task with a backpack 10 % heavier;
- speed +10 %: the unloaded task 10 % faster (its step length, left null, follows from thesis eq. 4.1 again).
  Its problem has another time grid, so it starts from the unloaded solution mapped onto its speed at the same
  stride phase (solver/speed_start.py): its last stage alone.
- body mass +10 %, strength +10 % (not the issue's cases): the unloaded task for a heavier or a stronger subject,
  whose numbers are parameters of the node functions like the loads: from the unloaded solution, as a load.

Each line: the wall time of the solve (``solve_time_s``: set-up included; what the node reports), IPOPT's
iterations, whether the cached start was used, the objective and whether the physics audit passed (the
pipeline audits every solution with pinocchio), then its stages' iterations (a between-node refinement is a stage
of its own). Then the median per case. A machine probe before and after
(bench/solve_stride.py's) says how fast the machine was meanwhile. The issue's target for a warm re-plan: 1 s.
"""
from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from solve_stride import _machine_probe  # noqa: E402  (the bench scripts are not a package)

from jog_msgs_py.task import load_task, thesis_task_path  # noqa: E402
from jog_prediction.pipeline import predict  # noqa: E402
from jog_prediction.solver.ipopt import load_ipopt_plugin  # noqa: E402
from jog_prediction.solver.mumps_analysis import analysis_counts, keep_analyses  # noqa: E402
from jog_prediction.solver.solution_cache import SolutionCache  # noqa: E402


def _line(label: str, pred) -> str:
    s = pred.summary
    audit = ("passed" if pred.audit.passed else "FAILED") if pred.audit is not None else "not run"
    terms = " / ".join(f"{k} {v:.5g}" for k, v in s.objective_terms.items())
    return (f"{label:<28} {s.wall_time_s:7.1f} s  {s.iterations:4d} iterations  cached start "
            f"{s.extra.get('cached_start', '?'):<8} success {s.success}  {terms}  audit {audit}"
            + ("" if s.success else f"  ({s.message})")
            + "\n    stages: " + ", ".join(f"{st.name} {st.iterations}" for st in s.stages))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--base-backpack-kg", type=float, default=18.14, help="the base task's backpack (40 lb)")
    ap.add_argument("--repeat", type=int, default=3, help="re-plans per case (the median is reported)")
    ap.add_argument("--max-time-s", type=float, default=900.0)
    args = ap.parse_args()

    load_ipopt_plugin()
    print(_machine_probe())
    print(f"MUMPS: {keep_analyses()} ($JOG_PREDICTION_MUMPS_ANALYSIS=fresh: every IPOPT run analyses anew)")
    work = Path(tempfile.mkdtemp(prefix="jog_replan_"))
    base_cache = work / "base"
    limit = f"solver.max_time_s={args.max_time_s}"
    cases = {  # each from its base: the loaded stride, and the unloaded one
        "load +10 %": [f"loads.backpack_kg={args.base_backpack_kg * 1.1:.4f}", limit],
        "speed +10 %": ["loads.backpack_kg=0", f"speed_mps={load_task(str(thesis_task_path())).speed_mps * 1.1:.4f}",
                        limit],
        # not the cases: the subject's body mass and strength are parameters of the node functions like
        # the loads, so these start from the unloaded stride's solution (solution_cache.load_nearest)
        "body mass +10 %": ["loads.backpack_kg=0",
                            f"subject.mass_kg={load_task(str(thesis_task_path())).subject.mass_kg * 1.1:.4f}", limit],
        "strength +10 %": ["loads.backpack_kg=0", "subject.strength_scale=1.1", limit],
    }
    times: dict[str, list[float]] = {}
    try:
        # the unloaded stride from the reference first, then the base load from it (as the load studies run)
        for kg in dict.fromkeys((0.0, args.base_backpack_kg)):
            base = load_task(str(thesis_task_path()), [f"loads.backpack_kg={kg}", limit])
            pred = predict(base, cache=SolutionCache(base_cache))
            print(_line(f"base, backpack {kg:g} kg", pred), flush=True)
            if not pred.summary.success:
                raise SystemExit("a base task did not solve: no re-plan to measure")
        for name, overrides in cases.items():
            task = load_task(str(thesis_task_path()), overrides)
            for run in range(args.repeat):
                cache_dir = work / f"run_{name.split()[0]}_{run}"
                shutil.copytree(base_cache, cache_dir)  # the base solutions only, every time
                pred = predict(task, cache=SolutionCache(cache_dir))
                print(_line(f"{name} run {run + 1}", pred), flush=True)
                times.setdefault(name, []).append(pred.summary.wall_time_s)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(_machine_probe())
    for name, ts in times.items():
        print(f"{name}: median {statistics.median(ts):.1f} s over {len(ts)} run(s) (min {min(ts):.1f}, max "
              f"{max(ts):.1f}); target 1 s")
    print(f"MUMPS's analyses: {analysis_counts()} (reused: taken from an earlier IPOPT run of the same pattern)")


if __name__ == "__main__":
    main()
