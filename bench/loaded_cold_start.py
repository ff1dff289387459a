"""A loaded stride with nothing stored to start from: its task without the loads first, or from the reference.

    .venv/bin/python bench/loaded_cold_start.py [--backpack-kg 18.14] [--path straight] [--direct-only | --first-only]

What a planner meets on its first loaded request (an empty solution cache, or ``jog-predict --no-cache``).
``pipeline.predict`` solves the same task without its loads first and starts the loaded task's last stage from that
solution (``pipeline._solve_unloaded_first``); ``unloaded_first=False`` solves the loaded stride from the reference,
as before session 22. Each line: the solve's wall time (set-up included), IPOPT's iterations per stage, the
objective and the physics audit. A machine probe before and after (bench/solve_stride.py's).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from replan import _line  # noqa: E402  (the bench scripts are not a package)
from solve_stride import _machine_probe  # noqa: E402

from jog_msgs_py.task import load_task, thesis_task_path  # noqa: E402
from jog_prediction.pipeline import predict  # noqa: E402
from jog_prediction.solver.ipopt import load_ipopt_plugin  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--backpack-kg", type=float, default=18.14, help="the task's backpack (40 lb)")
    ap.add_argument("--path", default="straight", choices=("straight", "cw", "ccw"))
    which = ap.add_mutually_exclusive_group()
    which.add_argument("--direct-only", action="store_true", help="only the solve from the reference")
    which.add_argument("--first-only", action="store_true", help="only the solve with the unloaded task first")
    args = ap.parse_args()

    load_ipopt_plugin()
    print(_machine_probe())
    task = load_task(str(thesis_task_path()), [f"loads.backpack_kg={args.backpack_kg}", f"path={args.path}",
                                               "id=loaded_cold_start"])
    runs = [("unloaded task first", True), ("from the reference", False)]
    for label, first in runs:
        if (first and args.direct_only) or (not first and args.first_only):
            continue
        pred = predict(task, cache=None, unloaded_first=first)
        print(_line(f"{args.path}, {args.backpack_kg:g} kg, {label}", pred), flush=True)
    print(_machine_probe())


if __name__ == "__main__":
    main()
