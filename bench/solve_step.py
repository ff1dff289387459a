"""One solve of the thesis task in the one-step formulation (thesis ch. 3): stage table, objective terms, the
junction velocity jump and the audit of the joined stride.

    .venv/bin/python bench/solve_step.py [--backpack KG]
"""
from __future__ import annotations

import argparse
import dataclasses
import time

from jog_msgs_py.task import load_task, thesis_task_path
from jog_prediction import pipeline


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--backpack", type=float, default=0.0, help="backpack mass in kg")
    args = ap.parse_args()
    task = load_task(thesis_task_path())
    task = dataclasses.replace(task, formulation="step", loads=dataclasses.replace(task.loads, backpack_kg=args.backpack))
    state = {"stage": None}

    def progress(p):
        if p.stage != state["stage"]:
            print(f"stage {p.stage}", flush=True)
            state["stage"] = p.stage

    t0 = time.perf_counter()
    result = pipeline.predict(task, progress=progress, cache=False)
    s = result.summary
    print(f"wall {time.perf_counter() - t0:.1f} s; success {s.success}; {s.message}")
    for st in s.stages:
        print(f"  {st.name}: {st.return_status}, {st.iterations} iterations, {st.wall_time_s:.1f} s")
    print(f"objective terms {s.objective_terms}; rows {s.n_constraints}; variables {s.n_variables}")
    print(f"junction velocity jump {s.extra.get('junction_velocity_jump')}")
    if result.audit is not None:
        for c in result.audit.checks:
            print(f"  audit {c.name}: {c.value:.4g} (limit {c.limit:g}) {'ok' if c.passed else 'FAILED'}")


if __name__ == "__main__":
    main()
