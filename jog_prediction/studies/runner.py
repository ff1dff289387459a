"""Run a study: its cases as ``jog-predict solve`` processes, then its audit, figures and table.

Each case is one child process, ``python -m jog_prediction.cli.predict solve BASE --set id=CASE --set ...
--out DIR/<study>/ --overwrite`` (the program behind ``jog-predict``, found through this interpreter so that
the same code runs in a venv and in a colcon install). A process per case, not a thread: a solve holds the
interpreter for minutes, a crash or a time-out ends only its own case, and the child is the command a user
can rerun by hand (it is written into summary.json). At most ``jobs`` run at a time; each solve itself uses
two threads (solver/nlp.py), so ``jobs`` = cores / 2 keeps the machine busy without oversubscribing it.

Each child's stderr (its progress, one line per IPOPT iteration) is streamed to ``echo`` as it comes, each
line prefixed ``[<case>] ``; its stdout's last line is its JSON summary (cli/predict.py). A case ends as

=========== ============================================================== =================================
status      when                                                           reason
=========== ============================================================== =================================
succeeded   exit 0 and a bag                                               ""
failed      exit 1: the solve failed (not implemented, IPOPT, audit)       the summary's message
invalid     exit 2: the task did not validate                              the validation error (its field)
timed_out   still running after its time limit: stopped (SIGTERM, SIGKILL) the limit
crashed     any other exit, or no summary                                  exit status and stderr's last line
=========== ============================================================== =================================

and the others go on. A case with ``expected_failure`` (a negative result, e.g. the walk at jogging speed) is
as expected when it ends ``failed`` or ``timed_out``; when it succeeds, the study does not pass (its result
changed: someone should look). Then every succeeded bag is read back and audited from its contents alone (the same
audit as ``jog-analyze``), the figures overlay the succeeded cases (analysis/figures.py), and summary.md /
summary.json tabulate every case (report.py).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from .study import Case, Study

STATUSES = ("succeeded", "failed", "invalid", "timed_out", "crashed")
EXPECTED_FAILURE_STATUSES = ("failed", "timed_out")  # what a case with expected_failure may end as
PREDICT_MODULE = "jog_prediction.cli.predict"
# The case's own limit on top of its task's solver.max_time_s: the problem's set-up before the solver's clock
# starts, then sampling, the audit and the bag after it (a few minutes on 2 cores; assumption, generous).
TIMEOUT_MARGIN_S = 900.0
KILL_GRACE_S = 10.0  # between SIGTERM and SIGKILL of a case that ran out of time
STDERR_TAIL = 40  # stderr lines kept per case for the reason of a crash
THREADS_PER_SOLVE = 2  # solver/nlp.py StrideNLP(threads=2)

Echo = Callable[[str], None]


@dataclass(frozen=True)
class CaseRun:
    """What one case's process did."""

    case: Case
    status: str  # one of STATUSES
    reason: str  # "" when succeeded
    returncode: int | None
    wall_time_s: float  # the process, start to end (set-up, solve, audit, bag)
    command: tuple[str, ...]  # as a user would type it (jog-predict solve ...)
    summary: dict[str, Any] | None = None  # jog-predict's JSON summary (last stdout line)
    bag: Path | None = None  # this run's bag (succeeded cases only)
    field: str | None = None  # the task field an invalid case failed on
    stderr_tail: tuple[str, ...] = ()

    @property
    def succeeded(self) -> bool:
        return self.status == "succeeded"

    @property
    def failed_as_expected(self) -> bool:
        """A case expected to have no solution whose solve failed or ran out of time (not one that was invalid
        or crashed: those say nothing about the problem)."""
        return bool(self.case.expected_failure) and self.status in EXPECTED_FAILURE_STATUSES


@dataclass(frozen=True)
class RunOptions:
    jobs: int = 1
    cache: bool = True
    timeout_s: float | None = None  # per case; None: the task's solver.max_time_s + TIMEOUT_MARGIN_S
    command: tuple[str, ...] | None = None  # what runs jog-predict (default: this Python -m the module)
    env: dict[str, str] | None = None  # the children's environment (default: ours)


def default_echo() -> Echo:
    lock = threading.Lock()

    def echo(line: str) -> None:
        with lock:  # lines of parallel cases interleave, never mix
            print(line, file=sys.stderr, flush=True)

    return echo


def case_timeout_s(study: Study, case: Case, options: RunOptions) -> float:
    if options.timeout_s is not None:
        return float(options.timeout_s)
    try:
        return study.case_task(case).solver.max_time_s + TIMEOUT_MARGIN_S
    except Exception:  # an invalid task: jog-predict rejects it in seconds, the margin is plenty
        return TIMEOUT_MARGIN_S


def case_argv(study: Study, case: Case, out_dir: Path, options: RunOptions) -> tuple[list[str], tuple[str, ...]]:
    """(the argv run, the same command as ``jog-predict solve ...`` for people)."""
    args = ["solve", str(study.base_task)]
    for item in study.set_arguments(case):
        args += ["--set", item]
    args += ["--out", str(out_dir), "--overwrite"]  # the study's directory is its own: a rerun replaces
    if not options.cache:
        args.append("--no-cache")
    prefix = list(options.command) if options.command else [sys.executable, "-m", PREDICT_MODULE]
    return prefix + args, ("jog-predict", *args)


class _Stopper:
    """Ends a case's process group: SIGTERM, then SIGKILL if it is still there after the grace."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.proc = proc
        self.fired = threading.Event()

    def stop(self) -> None:
        self.fired.set()
        self._signal(signal.SIGTERM)
        try:
            self.proc.wait(KILL_GRACE_S)
        except subprocess.TimeoutExpired:
            self._signal(signal.SIGKILL)

    def _signal(self, sig: int) -> None:
        try:
            os.killpg(self.proc.pid, sig)  # the child leads its own session: this reaches only its group
        except (ProcessLookupError, PermissionError):
            pass


class _Running:
    """The processes of the cases now running, so that an interrupted study can end them (they are in
    their own sessions: a Ctrl-C at the terminal does not reach them)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.procs: dict[int, subprocess.Popen] = {}
        self.stopping = False

    def stop_all(self) -> None:
        with self.lock:
            self.stopping = True
            procs = list(self.procs.values())
        for p in procs:
            _Stopper(p).stop()


def run_case(study: Study, case: Case, out_dir: Path, options: RunOptions, echo: Echo,
             running: _Running | None = None) -> CaseRun:
    argv, shown = case_argv(study, case, out_dir, options)
    limit = case_timeout_s(study, case, options)
    prefix = f"[{case.name}] "
    env = dict(options.env if options.env is not None else os.environ)
    env["PYTHONUNBUFFERED"] = "1"  # progress lines reach us as they are printed
    t0 = time.perf_counter()
    if running is not None:
        with running.lock:
            if running.stopping:
                return CaseRun(case, "crashed", "not started: the study was interrupted", None, 0.0, shown)
    try:
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1,
                                env=env, start_new_session=True)
    except OSError as e:
        return CaseRun(case, "crashed", f"could not start jog-predict: {e}", None, 0.0, shown)
    if running is not None:
        with running.lock:
            running.procs[proc.pid] = proc
    stopper = _Stopper(proc)
    timer = threading.Timer(limit, stopper.stop)
    timer.daemon = True
    timer.start()
    stdout: list[str] = []
    reader = threading.Thread(target=lambda: stdout.extend(proc.stdout), daemon=True)
    reader.start()
    tail: deque[str] = deque(maxlen=STDERR_TAIL)
    try:
        for line in proc.stderr:
            line = line.rstrip("\n")
            tail.append(line)
            echo(prefix + line)
        proc.wait()
        reader.join()
    finally:
        timer.cancel()
        if running is not None:
            with running.lock:
                running.procs.pop(proc.pid, None)
    wall = time.perf_counter() - t0
    rc = proc.returncode
    summary = _last_json(stdout)
    base = dict(case=case, returncode=rc, wall_time_s=wall, command=shown, summary=summary,
                stderr_tail=tuple(tail))
    interrupted = running is not None and running.stopping
    if stopper.fired.is_set() or interrupted:
        return CaseRun(status="crashed" if interrupted else "timed_out",
                       reason="stopped: the study was interrupted" if interrupted else
                       f"timed out: still running after its limit of {limit:.0f} s (jog-study --timeout)", **base)
    if summary is None:
        last = next((x for x in reversed(tail) if x.strip()), "")
        return CaseRun(status="crashed", reason=f"jog-predict exited with status {rc} without a JSON summary"
                                                + (f"; stderr: {last.strip()}" if last else ""), **base)
    message = str(summary.get("message") or "")
    if rc == 0 and summary.get("success") is True:
        bag = Path(str(summary.get("bag_path") or out_dir / case.name))
        if not bag.is_absolute():
            bag = Path(os.getcwd()) / bag
        if not bag.is_dir():
            return CaseRun(status="crashed", reason=f"jog-predict reported success but wrote no bag at {bag}",
                           **base)
        return CaseRun(status="succeeded", reason="", bag=bag, **base)
    if rc == 2:
        return CaseRun(status="invalid", reason=message or "invalid task", field=summary.get("field"), **base)
    if rc == 1:
        return CaseRun(status="failed", reason=message or "the solve failed (no message)", **base)
    return CaseRun(status="crashed", reason=f"jog-predict exited with status {rc}"
                                            + (f": {message}" if message else ""), **base)


def _last_json(lines: Sequence[str]) -> dict[str, Any] | None:
    for line in reversed(lines):
        if line.strip():
            try:
                obj = json.loads(line)
            except ValueError:
                return None
            return obj if isinstance(obj, dict) else None
    return None


def run_cases(study: Study, out_dir: str | os.PathLike[str], options: RunOptions = RunOptions(),
              echo: Echo | None = None) -> tuple[CaseRun, ...]:
    """Solve every case of ``study`` into ``out_dir`` (the study's own directory), at most ``options.jobs``
    at a time; the runs in the study's order. An interrupt (Ctrl-C) stops the running cases and is re-raised."""
    if options.jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {options.jobs}")
    echo = echo if echo is not None else default_echo()
    out = Path(out_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    running = _Running()
    n = len(study.cases)

    def one(i: int, case: Case) -> CaseRun:
        echo(f"[{case.name}] case {i + 1}/{n} ({case.label}): starting")
        r = run_case(study, case, out, options, echo, running)
        done = f"{r.status} in {r.wall_time_s:.1f} s"
        echo(f"[{case.name}] case {i + 1}/{n}: {done}" + (f": {r.reason}" if r.reason else ""))
        return r

    pool = ThreadPoolExecutor(max_workers=min(options.jobs, n), thread_name_prefix="case")
    futures = [pool.submit(one, i, c) for i, c in enumerate(study.cases)]
    try:
        results = tuple(f.result() for f in futures)
    except BaseException:  # KeyboardInterrupt: the children are in their own sessions, end them here
        pool.shutdown(wait=False, cancel_futures=True)
        running.stop_all()
        raise
    pool.shutdown()
    return results


# ---- after the solves ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AuditOutcome:
    passed: bool
    failed: tuple[str, ...] = ()  # names of the failed checks
    error: str | None = None  # the bag could not be read or audited


@dataclass(frozen=True)
class StudyResult:
    study: Study
    out_dir: Path  # DIR/<study name>/
    runs: tuple[CaseRun, ...]
    audits: dict[str, AuditOutcome]  # per succeeded case
    figures: tuple[Path, ...]
    metrics: dict[str, dict[str, Any]] = field(default_factory=dict)  # per succeeded case (analysis/metrics.py)
    figure_error: str | None = None
    wall_time_s: float = 0.0
    options: RunOptions = RunOptions()
    started_unix_s: float = 0.0

    def case_passed(self, run: CaseRun) -> bool:
        """The case's outcome is the expected one: solved with a bag that passes the audit, or, for a case with
        ``expected_failure``, a solve that failed or timed out."""
        if run.case.expected_failure:
            return run.failed_as_expected
        return run.succeeded and self.audits.get(run.case.name, AuditOutcome(False)).passed

    @property
    def passed(self) -> bool:
        """Every case ended as expected (case_passed) and the figures were drawn."""
        return all(self.case_passed(r) for r in self.runs) and self.figure_error is None


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def analyse(study: Study, runs: Sequence[CaseRun], out_dir: Path, echo: Echo
            ) -> tuple[dict[str, AuditOutcome], dict[str, dict[str, Any]], tuple[Path, ...], str | None]:
    """Audit each succeeded bag from its contents, compute its metrics, draw the figures of them all."""
    from ..analysis import audit_motion, motion_metrics
    from ..bag import read_motion

    audits: dict[str, AuditOutcome] = {}
    metrics: dict[str, dict[str, Any]] = {}
    recs, labels, flagged = [], [], []
    for r in runs:
        if not r.succeeded:
            continue
        try:
            rec = read_motion(r.bag)
            # a stride returns to its start; so does a one-step case's bag, its two steps joined into one stride
            report = audit_motion(rec, periodicity="stride")
            audits[r.case.name] = AuditOutcome(bool(report.passed), tuple(report.failed))
            metrics[r.case.name] = motion_metrics(rec)
        except Exception as exc:  # an unreadable bag or a URDF that does not fit: not a consistent result
            audits[r.case.name] = AuditOutcome(False, (), _one_line(exc))
            echo(f"[{r.case.name}] AUDIT could not run: {_one_line(exc)}")
            continue
        a = audits[r.case.name]
        echo(f"[{r.case.name}] audit " + ("passed" if a.passed else "FAILED: " + ", ".join(a.failed)))
        recs.append(rec)
        labels.append(r.case.label)
        flagged.append(not a.passed)
    _remove_old_figures(out_dir)
    if not recs:
        return audits, metrics, (), None
    from ..analysis import save_figures

    try:
        paths = tuple(save_figures(recs, labels, out_dir, flagged=flagged))
    except Exception as exc:  # a full disk, a broken matplotlib: the table is still written
        return audits, metrics, (), f"the figures could not be drawn: {_one_line(exc)}"
    return audits, metrics, paths, None


def _remove_old_figures(out_dir: Path) -> None:
    """An earlier run's figures would pass for this run's (a case that failed now keeps its old slices)."""
    from ..analysis.figures import FIGURE_NAMES, PER_KG_NAME

    for p in [out_dir / n for n in (*FIGURE_NAMES, PER_KG_NAME)] + sorted(out_dir.glob("slices_*.png")):
        if p.is_file():
            p.unlink()


def run_study(study: Study, out_root: str | os.PathLike[str], options: RunOptions = RunOptions(),
              echo: Echo | None = None) -> StudyResult:
    """Everything ``jog-study run`` does: solves, audits, figures, then summary.md and summary.json in
    ``out_root/<study name>/``."""
    from .report import write_report

    echo = echo if echo is not None else default_echo()
    out = (Path(out_root) / study.name).resolve()
    started = time.time()
    t0 = time.perf_counter()
    cores = os.cpu_count() or 1
    if options.jobs * THREADS_PER_SOLVE > cores and len(study.cases) > 1:
        echo(f"jog-study: note: {options.jobs} jobs x {THREADS_PER_SOLVE} solver threads on {cores} cores: the "
             "solves share the cores and each takes longer")
    runs = run_cases(study, out, options, echo)
    audits, metrics, figures, fig_error = analyse(study, runs, out, echo)
    result = StudyResult(study=study, out_dir=out, runs=runs, audits=audits, figures=figures, metrics=metrics,
                         figure_error=fig_error, wall_time_s=time.perf_counter() - t0, options=options,
                         started_unix_s=started)
    write_report(result)
    return result
