"""``jog-study run STUDY --out DIR [--jobs N] [--no-cache] [--timeout S]`` and ``jog-study list``.

``run`` solves every case of a study (config/studies/*.yaml, or any study file) as ``jog-predict solve``
processes, at most N at a time, streaming each one's progress to stderr prefixed ``[<case>]``; then audits
the bags and writes DIR/<study name>/: the bags (one directory per case), the figures overlaying the solved
cases, summary.md and summary.json (docs/studies.md). The table is printed on stdout at the end.

Exit status: 0 every case solved and passed the audit (a case with ``expected_failure``: failed or timed
out instead); 1 a case failed, was invalid, timed out or crashed, a case expected to fail solved,
or a bag failed the audit (after everything was written); 2 the study file is invalid (the file and the
field on stderr, nothing run) or the arguments are wrong; 130 interrupted (Ctrl-C, SIGTERM: the running
solves are stopped).
"""
from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from ..studies.study import StudyError, load_study, shipped_studies


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="jog-study", description="Run the thesis's result sets (studies): "
                                "several tasks solved, audited, tabulated and plotted together.")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run one study")
    r.add_argument("study", help="study file, or the name of a shipped study (jog-study list)")
    r.add_argument("--out", required=True, help="output directory (the study's files land in OUT/<study name>/)")
    r.add_argument("--jobs", type=int, default=1,
                   help="solves run at the same time (default 1; each solve uses 2 threads)")
    r.add_argument("--no-cache", action="store_true", help="solve every case from the reference (jog-predict "
                   "--no-cache)")
    r.add_argument("--timeout", type=float, metavar="S",
                   help="wall-clock limit of each case in s (default: its task's solver.max_time_s + 900 s)")
    sub.add_parser("list", help="list the shipped studies (config/studies/) and their cases")
    return p


def _list() -> int:
    bad = 0
    files = shipped_studies()
    if not files:
        print("no studies in config/studies/")
        return 0
    try:  # what the solver can do today, to mark the cases that will fail for it (imports the solver)
        from ..pipeline import SUPPORTED
    except Exception:  # pragma: no cover - a broken install still lists
        SUPPORTED = None
    for f in files:
        try:
            st = load_study(f)
        except StudyError as e:
            print(f"{f.stem}: INVALID: {e}")
            bad += 1
            continue
        figs = "; ".join(f"{k}: {v}" for k, v in st.thesis_figures)
        print(f"{st.name}  ({len(st.cases)} cases, {f})")
        print(f"    {st.description}")
        if figs:
            print(f"    thesis figures: {figs}")
        for c in st.cases:
            sets = " ".join(st.set_arguments(c)[1:])  # without the id: the case's name
            note = ""
            try:
                task = st.case_task(c)
                if SUPPORTED is not None:
                    missing = [f"{k} {getattr(task, k)!r}" for k, allowed in SUPPORTED.items()
                               if getattr(task, k) not in allowed]
                    if missing:
                        note = "  [not implemented yet: " + ", ".join(missing) + "]"
            except Exception as e:  # an invalid case: it will fail when run
                note = f"  [invalid: {e}]"
            if c.expected_failure:
                note += f"  [expected to have no solution: {c.expected_failure}]"
            print(f"    - {c.name:<20} {c.label:<22} {sets or '(the base task)'}{note}")
        print()
    return 1 if bad else 0


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command == "list":
        return _list()
    if args.jobs < 1:
        parser.error(f"--jobs must be >= 1, got {args.jobs}")
    if args.timeout is not None and not args.timeout > 0:
        parser.error(f"--timeout must be > 0 s, got {args.timeout}")
    try:
        study = load_study(args.study)
    except StudyError as e:
        print(f"jog-study: invalid study: {e}", file=sys.stderr)
        return 2
    from ..studies.runner import RunOptions, run_study

    options = RunOptions(jobs=args.jobs, cache=not args.no_cache, timeout_s=args.timeout)
    print(f"jog-study: {study.name}: {len(study.cases)} case(s), {args.jobs} at a time, into "
          f"{Path(args.out) / study.name}", file=sys.stderr, flush=True)
    # the solves run in their own sessions (so that a timed-out one can be ended with its group): a SIGTERM
    # to this process must end them too, as Ctrl-C does
    try:
        previous = signal.signal(signal.SIGTERM, _interrupt)
    except ValueError:  # not the main thread: no handler can be set, Ctrl-C still works
        previous = None
    try:
        result = run_study(study, args.out, options)
    except KeyboardInterrupt:
        print("jog-study: interrupted: the running solves were stopped; no table written", file=sys.stderr)
        return 130
    except OSError as e:
        print(f"jog-study: cannot write into {args.out}: {e}", file=sys.stderr)
        return 2
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    print((result.out_dir / "summary.md").read_text(encoding="utf-8"))
    for r in result.runs:
        if r.failed_as_expected:
            print(f"jog-study: {r.case.name}: {r.status}, as expected ({r.case.expected_failure}): {r.reason}",
                  file=sys.stderr)
        elif r.case.expected_failure:
            print(f"jog-study: {r.case.name}: expected to fail ({r.case.expected_failure}) but it ended "
                  f"{r.status}{': ' + r.reason if r.reason else ''}", file=sys.stderr)
        elif not r.succeeded:
            print(f"jog-study: {r.case.name}: {r.status}: {r.reason}", file=sys.stderr)
    for name, a in result.audits.items():
        if not a.passed:
            print(f"jog-study: {name}: AUDIT FAILED: {a.error or ', '.join(a.failed)}", file=sys.stderr)
    print(f"jog-study: wrote {result.out_dir / 'summary.md'} and summary.json"
          + (f", {len(result.figures)} figures" if result.figures else ""), file=sys.stderr)
    return 0 if result.passed else 1


if __name__ == "__main__":
    sys.exit(main())
