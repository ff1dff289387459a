"""``jog-predict solve TASK [--set key=value ...] --out DIR``: the planner's solve without a ROS graph.

Progress goes to stderr; the last stdout line is the JSON result summary (the fields of /jog_planner/result).
Exit status: 0 solved (bag written to DIR/<id>/), 1 the solve failed (reason in the summary), 2 invalid task.
With ``--keep-failed`` a motion that IPOPT converged to but that fails the physics audit is written as well, to
DIR/audit_failed/<id>/, its result saying success false and why (exit status still 1): for whoever diagnoses it
with ``jog-analyze``.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from jog_msgs_py.events import ResultSummary
from jog_msgs_py.task import TaskValidationError, load_task


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="jog-predict", description="Predict a jogging motion and record it as a bag.")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("solve", help="solve one task")
    s.add_argument("task", help="task file (YAML/JSON) or inline JSON, e.g. config/tasks/straight_stride.yaml")
    s.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a task field (dotted keys, e.g. loads.backpack_kg=18.14); repeatable")
    s.add_argument("--out", required=True, help="bag directory (the bag lands in OUT/<task id>/)")
    s.add_argument("--overwrite", action="store_true", help="replace an existing bag of the same id")
    s.add_argument("--no-cache", action="store_true",
                   help="solve from the reference even if this task was solved before (and store nothing; a "
                        "loaded stride still solves the same task without its loads first and starts from that)")
    s.add_argument("--keep-failed", action="store_true",
                   help="write a converged motion that fails the physics audit to OUT/audit_failed/<task id>/ "
                        "(exit status still 1)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        task = load_task(args.task, args.overrides)
    except TaskValidationError as exc:
        print(f"jog-predict: invalid task: {exc}", file=sys.stderr)
        # no ResultSummary: its id must be a valid one, and an invalid task may have none
        print(json.dumps({"id": getattr(exc, "task_id", None), "success": False, "message": f"invalid task: {exc}",
                          "field": exc.field}))
        return 2
    from ..bag import write_motion_bag
    from ..pipeline import predict

    def progress(p) -> bool:
        print(f"[{p.stage}] iteration {p.iteration:4d}  objective {p.objective:.5g}  "
              f"infeasibility {p.infeasibility:.3g}  {p.elapsed_s:.1f} s", file=sys.stderr, flush=True)
        return False

    print(f"jog-predict: solving {task.id} ({task.gait}, {task.formulation}, {task.path}, {task.speed_mps} m/s)",
          file=sys.stderr, flush=True)
    result = predict(task, progress, cache=not args.no_cache)
    cached = result.summary.extra.get("cached_start", "none")
    if result.summary.extra.get("compile_s", 0.0) > 0.0:  # the one-time cost, within the solve time reported
        print(f"jog-predict: {result.summary.extra['compile_s']:.0f} s of the solve compiled the node functions (once "
              "per machine and settings, every subject and load alike; later solves load them)", file=sys.stderr)
    if "unloaded_first" in result.summary.extra:
        print(f"jog-predict: nothing stored to start from: the task without its loads "
              f"{result.summary.extra['unloaded_first']}, then this one from its solution" +
              (f" ({cached})" if cached != "used" else ""), file=sys.stderr)
    elif cached == "used":
        # of this task, of the same problem with other loads (the stage's name says which), or of the same task at
        # another speed (mapped: solver/speed_start.py)
        extra = result.summary.extra
        near = (f": its largest row violation on this task {extra['cached_start_violation']:.3g}, IPOPT's mu_init "
                f"{extra['cached_start_mu_init']:g}" if "cached_start_violation" in extra else "")
        what = (f"the cached solution at {extra['cached_start_mapped_from']}, mapped onto {task.speed_mps:g} m/s"
                if "cached_start_mapped_from" in extra else "a cached solution")
        print(f"jog-predict: started from {what}{near} (--no-cache solves from the reference)", file=sys.stderr)
    elif "failed the audit" in cached:
        print(f"jog-predict: started from a cached solution, but {cached}", file=sys.stderr)
    elif "failed" in cached:
        print(f"jog-predict: the cached solution of this task did not converge: {cached}", file=sys.stderr)
    elif cached != "none":
        print(f"jog-predict: cached solutions: {cached} (--no-cache solves from the reference)", file=sys.stderr)
    if "refined" in result.summary.extra:
        print(f"jog-predict: {result.summary.extra['refined']} (config/solver.yaml, between_node_refinements)",
              file=sys.stderr)
    start_ns = time.time_ns()

    def write(out: Path):
        """The motion's bag in out/<id>/, its recorded result (success as the prediction says) printed."""
        summary = ResultSummary.from_motion(result.motion, start_stamp_ns=start_ns, bag_path=str(out / task.id))
        bag = write_motion_bag(result.motion, out, start_ns, result_json=summary.to_dict(), overwrite=args.overwrite)
        print(summary.to_json())
        return bag

    if not result.success:
        print(f"jog-predict: failed: {result.summary.message}", file=sys.stderr)
        if args.keep_failed and result.motion is not None:  # converged, audit failed (pipeline.Prediction)
            bag = write(Path(args.out) / "audit_failed")
            print(f"jog-predict: wrote the motion that fails the audit to {bag} (jog-analyze {bag})", file=sys.stderr)
            return 1
        print(ResultSummary.from_solve_summary(result.summary).to_json())
        return 1
    bag = write(Path(args.out))
    print(f"jog-predict: wrote {bag}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
