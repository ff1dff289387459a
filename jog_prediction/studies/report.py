"""A study's table: summary.md for people, summary.json for programs, in DIR/<study name>/.

One row per case, in the study's order, whatever became of it: status and reason, the physics audit of its
bag, the objective terms of the last stage, the problem's size (design variables, constraint rows of the
last stage's NLP), iterations, the solve's time (all stages, jog-predict's ``solve_time_s``) and the case's
wall time (the whole process: set-up, solve, audit, bag), and the peak vertical GRF of each foot in body
weights. Then the figures with the thesis figures they reproduce, the metrics of the solved cases side by
side (analysis/metrics.py comparison_table, as jog-analyze prints it) and each case's command.

summary.json (``FORMAT`` below; docs/studies.md lists the keys) holds the same and the full JSON summaries.
"""
from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..bag import is_motion_bag

if TYPE_CHECKING:
    from .runner import CaseRun, StudyResult

FORMAT = 1  # summary.json's layout; bump when a key changes meaning
FIGURE_TEXT = {  # what each of our figures shows, for the table of figures
    "joint_torques.png": ("joint_torques", "hip, knee and ankle sagittal torques (N·m), left and right"),
    "joint_angles.png": ("joint_angles", "hip, knee and ankle sagittal angles (deg), left and right"),
    "grf.png": ("grf", "vertical, fore-aft and lateral GRF of each foot (BW)"),
}
NA = "–"


def _finite(v: Any) -> Any:
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _clean(obj: Any) -> Any:
    """JSON has no NaN/inf; paths become strings."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    return _finite(obj)


def _stale_bag(result: "StudyResult", run: "CaseRun") -> Path | None:
    """An earlier run's bag of a case that did not succeed now: left in place, but not this run's result."""
    p = result.out_dir / run.case.name
    return p if not run.succeeded and is_motion_bag(p) else None


def case_entry(result: "StudyResult", run: "CaseRun") -> dict[str, Any]:
    s = run.summary or {}
    audit = result.audits.get(run.case.name)
    peak = s.get("peak_grf_bw") if isinstance(s.get("peak_grf_bw"), dict) else {}
    stale = _stale_bag(result, run)
    return _clean({
        "name": run.case.name,
        "label": run.case.label,
        "status": run.status,
        "reason": run.reason,
        "expected_failure": run.case.expected_failure or None,
        "as_expected": result.case_passed(run),
        "field": run.field,
        "overrides": dict(result.study.case_overrides(run.case)),
        "bag": run.bag,
        "stale_bag": stale,
        "audit": None if audit is None else {"passed": audit.passed, "failed": list(audit.failed),
                                             "error": audit.error},
        "objective_terms": s.get("objective_terms") or {},
        "n_variables": s.get("n_variables"),
        "n_constraints": s.get("n_constraints"),
        "iterations": s.get("iterations"),
        "constraint_violation": s.get("constraint_violation"),
        "solve_time_s": s.get("solve_time_s"),
        "wall_time_s": run.wall_time_s,
        "peak_vertical_grf_bw": {"left": peak.get("left"), "right": peak.get("right")},
        "returncode": run.returncode,
        "command": list(run.command),
        "summary": run.summary,
    })


def study_document(result: "StudyResult") -> dict[str, Any]:
    from ..analysis.metrics import comparison_table

    st = result.study
    solved = [r for r in result.runs if r.succeeded and r.case.name in result.metrics]
    table = comparison_table([result.metrics[r.case.name] for r in solved], [r.case.label for r in solved],
                             audits=[result.audits[r.case.name].passed for r in solved]) if solved else None
    return _clean({
        "format": FORMAT,
        "study": st.name,
        "description": st.description,
        "file": st.path.resolve(),
        "base_task": st.base_task,
        "thesis_figures": dict(st.thesis_figures),
        "out_dir": result.out_dir,
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z", time.localtime(result.started_unix_s)),
        "wall_time_s": result.wall_time_s,
        "jobs": result.options.jobs,
        "cache": result.options.cache,
        "passed": result.passed,
        "counts": {s: sum(r.status == s for r in result.runs) for s in _statuses()},
        "figures": [p.name for p in result.figures],
        "figure_error": result.figure_error,
        "cases": [case_entry(result, r) for r in result.runs],
        "comparison": table,
    })


def _statuses() -> tuple[str, ...]:
    from .runner import STATUSES

    return STATUSES


# ---- markdown ------------------------------------------------------------------------------------------
def _md(text: Any) -> str:
    """A table cell: one line, pipes escaped."""
    return " ".join(str(text).split()).replace("|", "\\|") or NA


def _num(v: Any, fmt: str) -> str:
    if v is None or isinstance(v, bool) or not isinstance(v, (int, float)):
        return NA
    return format(v, fmt)


def _audit_cell(entry: dict[str, Any]) -> str:
    a = entry["audit"]
    if a is None:
        return NA
    if a["passed"]:
        return "passed"
    if a["error"]:
        return f"FAILED (could not run: {a['error']})"
    return "FAILED: " + ", ".join(a["failed"])


def _audit_verdict(cases: list[dict[str, Any]]) -> str:
    audited = [c for c in cases if c["audit"]]
    if not audited:
        return ""
    bad = [c["name"] for c in audited if not c["audit"]["passed"]]
    return "; every solved bag passes the physics audit" if not bad else \
        f"; **AUDIT FAILED** for {', '.join(bad)}"


def _expected_text(cases: list[dict[str, Any]]) -> str:
    expected = [c for c in cases if c.get("expected_failure")]
    if not expected:
        return ""
    ok = sum(bool(c["as_expected"]) for c in expected)
    return f"; {ok} of {len(expected)} case(s) expected to have no solution ended without one"


def markdown(doc: dict[str, Any]) -> str:
    from ..analysis.metrics import format_table

    cases = doc["cases"]
    terms = list(dict.fromkeys(t for c in cases for t in c["objective_terms"]))
    n_ok = doc["counts"]["succeeded"]
    lines = [f"# Study `{doc['study']}`", "", doc["description"], "",
             f"- study file: `{doc['file']}`; base task: `{doc['base_task']}`",
             f"- run {doc['started']}, {doc['jobs']} job(s), solution cache {'on' if doc['cache'] else 'off'}, "
             f"{doc['wall_time_s']:.1f} s in all",
             f"- {n_ok} of {len(cases)} case(s) solved" + _expected_text(cases) + _audit_verdict(cases)
             + ("" if doc["passed"] else " — **the study did not pass** (exit status 1)"),
             "", "## Cases", ""]
    head = (["case", "label", "status", "audit"] + [f"objective: {t}" for t in terms]
            + ["constraint rows", "design variables", "iterations", "solve time (s)", "case wall time (s)",
               "peak vertical GRF left / right (BW)", "reason"])
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "|".join("---" if i < 4 or i == len(head) - 1 else "---:" for i in range(len(head))) + "|")
    for c in cases:
        peak = c["peak_vertical_grf_bw"]
        peak_text = NA if peak["left"] is None and peak["right"] is None else \
            f"{_num(peak['left'], '.3f')} / {_num(peak['right'], '.3f')}"
        reason = c["reason"]
        status = c["status"]
        if c.get("expected_failure"):
            if c["as_expected"]:
                status += " (as expected)"
                reason = f"expected: {c['expected_failure']}" + (f"; {reason}" if reason else "")
            else:
                reason = (f"expected to fail ({c['expected_failure']}) but it ended {c['status']}"
                          + (f"; {reason}" if reason else ""))
        if c["stale_bag"]:
            reason = (reason + "; " if reason else "") + f"an earlier run's bag is left at {c['stale_bag']} (not " \
                                                         "this run's result)"
        rows = c["n_constraints"] if c["n_constraints"] else None  # 0: no problem was built
        nvar = c["n_variables"] if c["n_variables"] else None
        solved_something = rows is not None  # no rows: the case ended before a problem was built
        cells = ([f"`{c['name']}`", c["label"], status, _audit_cell(c)]
                 + [_num(c["objective_terms"].get(t), ".5g") for t in terms]
                 + [_num(rows, "d"), _num(nvar, "d"), _num(c["iterations"] if solved_something else None, "d"),
                    _num(c["solve_time_s"] if solved_something else None, ".1f"),
                    _num(c["wall_time_s"], ".1f"), peak_text, reason])
        lines.append("| " + " | ".join(_md(x) for x in cells) + " |")
    lines += ["", "Constraint rows: the rows of the last stage's NLP (what IPOPT held at the end); design "
              "variables: the B-spline control points. Solve time: all stages; case wall time: the whole "
              "`jog-predict` process (set-up, solve, audit, bag).", ""]

    lines += ["## Figures", ""]
    figs = doc["figures"]
    if doc["figure_error"]:
        lines.append(f"**{doc['figure_error']}**")
    elif not figs:
        lines.append("No case solved: no figures.")
    else:
        ref = doc["thesis_figures"]
        lines += ["| file | shows | thesis figure(s) |", "|---|---|---|"]
        for name in figs:
            key, what = FIGURE_TEXT.get(name, ("slices", "stick figures at 0, 25, 50, 75, 100 % T"))
            lines.append(f"| [`{name}`]({name}) | {_md(what)} | {_md(ref.get(key, NA))} |")
        lines += ["", "Each line figure overlays the solved cases (legend: their labels; a bag that fails the "
                      "audit is marked AUDIT FAILED)."]
    lines.append("")
    if doc["comparison"]:
        lines += ["## Metrics of the solved cases", "", "```text", format_table(doc["comparison"]), "```", ""]
    lines += ["## Commands", "", "Each case is this command (rerun one by hand with it):", "", "```bash"]
    lines += [" ".join(_shell(a) for a in c["command"]) for c in cases]
    lines += ["```", ""]
    return "\n".join(lines)


def _shell(arg: str) -> str:
    import shlex

    return shlex.quote(arg)


def write_report(result: "StudyResult") -> tuple[Path, Path]:
    """summary.json and summary.md in the study's directory (each written whole, then renamed)."""
    doc = study_document(result)
    result.out_dir.mkdir(parents=True, exist_ok=True)
    out = []
    for name, text in (("summary.json", json.dumps(doc, indent=1, allow_nan=False) + "\n"),
                       ("summary.md", markdown(doc))):
        p = result.out_dir / name
        tmp = p.with_name(f".{name}.{os.getpid()}.tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, p)
        out.append(p)
    return out[0], out[1]
