"""What a task with a new subject costs before its solve starts: the set-up (``pipeline.warm_up``: the model, the
node functions, their derivatives and, where config/solver.yaml compiles them, their compiled libraries).

    .venv/bin/python bench/subject_setup.py [--subjects 3]

Prints the default task's warm-up first (the one-time compile on a new machine, or the libraries loaded from
$JOG_PREDICTION_CACHE/codegen), then one line per subject that this process (and, for the compile, this machine)
has not seen: its warm-up's seconds, the seconds of it that compiled, and whether its node functions are the
default subject's. The subject's numbers are parameters of the node functions (formulation/stride.py), so a new
subject should build and compile nothing; before, each one compiled the dynamic node's derivatives anew (~2.5 min
with -O1).
"""
from __future__ import annotations

import argparse
import dataclasses
import time

from jog_msgs_py.task import load_task, thesis_task_path
from jog_prediction.dynamics.codegen import compile_seconds
from jog_prediction.pipeline import _problem_for, warm_up
from jog_prediction.solver.nlp import node_compile_flags

# Subjects unlike the default (1.80 m, 83.26 kg, male): shorter and lighter, taller and heavier, stronger.
SUBJECTS = (
    {"stature_m": 1.62, "mass_kg": 58.0, "sex": "female"},
    {"stature_m": 1.90, "mass_kg": 100.0, "sex": "male"},
    {"stature_m": 1.74, "mass_kg": 70.0, "sex": "female", "strength_scale": 1.3},
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subjects", type=int, default=len(SUBJECTS), help=f"how many of the {len(SUBJECTS)} subjects")
    args = ap.parse_args()
    task = load_task(thesis_task_path("straight_stride"))
    t0, c0 = time.perf_counter(), compile_seconds()
    warm_up(task, cache=False)
    _, _, default_problem = _problem_for(task)
    print(f"default subject: warm-up {time.perf_counter() - t0:.2f} s, of it compiling {compile_seconds() - c0:.1f} s"
          f" (node functions compiled with {node_compile_flags(default_problem) or 'nothing: SX'})", flush=True)
    for spec in SUBJECTS[:args.subjects]:
        other = dataclasses.replace(task, subject=dataclasses.replace(task.subject, **spec))
        t0, c0 = time.perf_counter(), compile_seconds()
        warm_up(other, cache=False)
        took, compiled = time.perf_counter() - t0, compile_seconds() - c0
        _, _, problem = _problem_for(other)
        shared = all(a.function is b.function for a, b in zip(problem.groups, default_problem.groups))
        print(f"subject {spec}: warm-up {took:.2f} s, of it compiling {compiled:.1f} s; node functions "
              f"{'shared with the default subject' if shared else 'its own'}", flush=True)


if __name__ == "__main__":
    main()
