"""``jog-analyze BAG... [--plots DIR] [--json]``: the physics audit, metrics, a comparison table and
thesis-style figures of one or several bags (e.g. no load / 40 lb / 80 lb, or straight / CW / CCW).

Every bag is read first (an unreadable one stops everything: one line on stderr, exit 2), then audited: the
audit recomputes the physics from the bag alone (URDF, trajectory samples, wrenches) with pinocchio, and a
bag that fails it (torques inconsistent with the motion and the wrenches, a residual force, feet in the
ground, ...) is flagged in the text, the JSON and the figures' legends, and the exit status is 1.

Text output (default): per bag its audit table, then the comparison table (one column per bag), then the
verdict. ``--json``: one JSON document on stdout instead (see ``docs/analysis.md``)::

    {"bags": [labels in order], "passed": bool, "flagged": [labels whose audit failed],
     "comparison": {"columns": [...], "rows": [{"key", "group", "label", "unit", "format", "values"}]},
     "<label>": {"label", "path", "body_weight_source", "metrics": {...}, "audit": {...}}, ...}

A bag's label is its directory name, made unique with its parent directory's name (then a number) where two
bags share one or a name is one of the document's own keys; ``--label`` sets them instead.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Any, Sequence

RESERVED_KEYS = ("bags", "passed", "flagged", "comparison")  # the JSON document's own keys: no bag label
# what a failed check means, for the one-line flag (the audit table gives the numbers)
CHECK_MEANING = {
    "torque_consistency": "joint torques inconsistent with the motion and the ground wrenches",
    "residual_reported": "reported root residual inconsistent with the motion and the ground wrenches",
    "residual_force": "the ground wrenches do not balance the motion (residual force)",
    "residual_moment": "the ground wrenches do not balance the motion (residual moment)",
    "contact_penetration": "a foot goes into the ground",
    "loaded_foot_on_ground": "a loaded foot is off the ground",
    "loaded_foot_sliding": "a loaded foot slides",
    "cop_in_foot": "a centre of pressure lies outside its foot",
    "normal_force": "the ground pulls on a foot",
    "friction": "a ground reaction outside the friction cone",
    "joint_limits": "a joint beyond its limits",
    "effort_limits": "a torque beyond its effort limit",
    "periodicity": "the motion's ends do not match",
    "zmp": "the reported ZMP does not match the wrenches",
}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="jog-analyze", description="Audit, compare and plot predicted-motion bags. Exit status: 0 all "
        "bags pass the physics audit, 1 a bag fails it, 2 a bag cannot be read (or bad arguments).")
    p.add_argument("bags", nargs="+", help="bag directories (bags/<task id>/) or their .mcap files")
    p.add_argument("--plots", metavar="DIR", help="write the figures (PNG, 300 dpi) to this directory")
    p.add_argument("--json", action="store_true",
                   help="print one JSON document (per-bag metrics and audits, the comparison table) instead of text")
    p.add_argument("--label", action="append", metavar="NAME",
                   help="name of a bag in the table, the JSON and the legends; once per bag, in order")
    p.add_argument("--per-kg", action="store_true",
                   help="also plot the joint torques in N*m per kg of body mass (joint_torques_per_kg.png)")
    p.add_argument("--periodicity", choices=("stride", "step", "none"), default="stride",
                   help="what the audit expects of the motion's ends (default: stride)")
    return p


def _finite(x):
    """JSON has no NaN/inf: a check with no sample to judge (e.g. no loaded foot) reports null."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def bag_labels(paths: Sequence[Path]) -> list[str]:
    """Unique labels of the bag directories: the name, else parent/name, else name #k."""
    names = [p.name or str(p) for p in paths]
    out = list(names)
    for i, name in enumerate(names):
        if names.count(name) > 1 or name in RESERVED_KEYS:
            out[i] = f"{paths[i].parent.name}/{name}" if paths[i].parent.name else name
    seen: dict[str, int] = {}
    first = list(out)
    for i, lab in enumerate(first):
        if first.count(lab) > 1 or lab in RESERVED_KEYS:
            seen[lab] = seen.get(lab, 0) + 1
            out[i] = f"{lab} #{seen[lab]}"
    return out


def _audit_entry(audit) -> dict[str, Any]:
    return {"passed": bool(audit.passed), "failed": list(audit.failed), "error": None,
            "checks": [{"name": c.name, "passed": bool(c.passed), "value": _finite(float(c.value)),
                        "sense": c.sense, "limit": _finite(float(c.limit)), "unit": c.unit,
                        "where_s": _finite(float(c.where)), "detail": c.detail} for c in audit.checks]}


def _why(entry: dict[str, Any]) -> str:
    a = entry["audit"]
    if a["error"]:
        return f"the audit could not run: {a['error']}"
    return "; ".join(f"{n} ({CHECK_MEANING.get(n, 'failed')})" for n in a["failed"])


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.label is not None:
        if len(args.label) != len(args.bags):
            parser.error(f"--label given {len(args.label)} times for {len(args.bags)} bags")
        if len(set(args.label)) != len(args.label) or set(args.label) & set(RESERVED_KEYS):
            parser.error(f"--label names must be distinct and none of {', '.join(RESERVED_KEYS)}")

    from ..analysis import audit_motion, motion_metrics
    from ..analysis.metrics import comparison_table, format_table, subject_weight_n
    from ..bag import read_motion

    recs = []
    for path in args.bags:  # read them all before any work: a typo'd path fails at once
        try:
            recs.append(read_motion(path))
        except Exception as exc:  # BagFormatError, OSError, or whatever a broken bag makes the decoders raise
            print(f"jog-analyze: unreadable bag {path}: {_one_line(exc)}", file=sys.stderr)
            return 2
    labels = list(args.label) if args.label else bag_labels([Path(r.path) for r in recs])

    entries: dict[str, dict[str, Any]] = {}
    tables: dict[str, str] = {}  # the audit tables, for the text output
    for i, (rec, label) in enumerate(zip(recs, labels)):
        source = "bag"
        if rec.body_weight_n is None:  # an older bag: the subject's weight from its URDF
            rec = dataclasses.replace(rec, body_weight_n=subject_weight_n(rec))
            recs[i] = rec
            source = "urdf"
        try:
            report = audit_motion(rec, periodicity=args.periodicity)
            audit = _audit_entry(report)
            tables[label] = report.text()
        except Exception as exc:  # e.g. a URDF that does not match the trajectory's DOFs: not consistent
            audit = {"passed": False, "failed": [], "error": _one_line(exc), "checks": []}
        entries[label] = {"label": label, "path": str(rec.path), "body_weight_source": source,
                          "metrics": motion_metrics(rec), "audit": audit}
    flagged = [lab for lab in labels if not entries[lab]["audit"]["passed"]]
    table = comparison_table([entries[lab]["metrics"] for lab in labels], labels,
                             audits=[entries[lab]["audit"]["passed"] for lab in labels])

    if not args.json:
        for label in labels:
            e = entries[label]
            a = e["audit"]
            if a["passed"]:
                print(f"== {label} ({e['path']}): audit passed ({len(a['checks'])}/{len(a['checks'])} checks)")
            else:
                print(f"== {label} ({e['path']}): AUDIT FAILED: physics inconsistent: {_why(e)}")
            if label in tables:
                print(tables[label])
            print()
        print(f"== comparison of {len(labels)} bag{'s' * (len(labels) > 1)}")
        print(format_table(table))
        print()
        if flagged:
            print(f"AUDIT FAILED for {len(flagged)} of {len(labels)} bags: {', '.join(flagged)}")
        else:
            print(f"all {len(labels)} bag{'s' * (len(labels) > 1)} passed the physics audit")
    for label in flagged:
        print(f"jog-analyze: {label}: AUDIT FAILED: {_why(entries[label])}", file=sys.stderr)

    if args.plots:
        from ..analysis import save_figures

        try:
            paths = save_figures(recs, labels, args.plots, torque_per_kg=args.per_kg,
                                 flagged=[lab in flagged for lab in labels])
        except OSError as exc:
            print(f"jog-analyze: cannot write the figures to {args.plots}: {_one_line(exc)}", file=sys.stderr)
            return 2
        for p in paths:
            print(f"wrote {p}", file=sys.stderr)

    if args.json:
        doc: dict[str, Any] = {"bags": labels, "passed": not flagged, "flagged": flagged, "comparison": table}
        for label in labels:
            doc[label] = entries[label]
        print(json.dumps(doc, allow_nan=False, default=lambda x: None))
    return 1 if flagged else 0


if __name__ == "__main__":
    sys.exit(main())
