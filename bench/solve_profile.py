"""Where the straight stride's solve spends its time: per stage, per IPOPT iteration, per factorisation.

    .venv/bin/python bench/solve_profile.py [--max-time-s 600] [--keep-journal PATH]

One staged solve of the thesis stride (bench/solve_stride.py's problem) with IPOPT's journal written to a file at
print level 7 and its timing statistics on, and MUMPS's own statistics (``mumps_print_level`` 2, which MUMPS writes
to the process's standard output: redirected to a file meanwhile). Per stage (one IPOPT run each): the KKT system's
size, the iterations, MUMPS's numerical factorisations (more than one an iteration where IPOPT corrected the
inertia: it factorises first without a perturbation, then with growing ones), the iterations whose accepted Hessian
perturbation was not zero and its median, the largest count of surplus negative eigenvalues MUMPS reported, and
IPOPT's wall time split into the search directions (the factorisations and solves), the Hessian and the other
evaluations. A second table says where a stage's iterations go: how many at each barrier parameter, how many took a
primal step cut to under 0.1 % / 10 % of their direction (the fraction-to-the-boundary rule or the line search), the
cut steps a stage opens with (from a start whose multipliers are far from its barrier parameter: session 28 found
the first direction ~10^4 long, cut to ~1e-9), its longest direction, the iterations whose Hessian perturbation was
1 or more (steps damped towards the gradient's), and MUMPS's solves per factorisation (IPOPT's iterative
refinement), its matrix reformatting and a solve's time. The file output costs little at this level, but it is not
the benched solve: bench/solve_stride.py times that.
MUMPS's columns: the median operations of a factorisation's elimination, its largest front (the size of the
densest block it eliminates), its own time for a factorisation (what IPOPT's search-direction time adds to it is
IPOPT's assembly and back-solves) and its one analysis (the ordering) per IPOPT run.
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

# MUMPS writes through the Fortran runtime, which buffers a redirected standard output unless told before it loads
# (with the IPOPT plugin): unbuffered, its lines reach the file while the solve runs (_stdout_to)
os.environ.setdefault("GFORTRAN_UNBUFFERED_PRECONNECTED", "y")
sys.path.insert(0, str(Path(__file__).resolve().parent))
from solve_stride import _machine_probe, thesis_problem  # noqa: E402  (the bench scripts are not a package)

from jog_prediction.solver.ipopt import load_ipopt_plugin, solve_stride  # noqa: E402

_TIMERS = {"overall": "OverallAlgorithm", "search": "ComputeSearchDirection", "hessian": " Lagrangian Hessian",
           "evaluations": "Function Evaluations"}


@dataclasses.dataclass
class RunProfile:
    """What one IPOPT run's journal says (parse_journal)."""

    variables: int = 0
    equalities: int = 0
    inequalities: int = 0
    iterations: int = 0
    factorisations: int = 0
    perturbed: list[float] = dataclasses.field(default_factory=list)  # accepted delta_x > 0, one per such iteration
    surplus_negative: int = 0  # the most negative eigenvalues MUMPS found beyond the rows' count
    factor_doubles: int = 0
    wall_s: dict[str, float] = dataclasses.field(default_factory=dict)
    steps: list["Step"] = dataclasses.field(default_factory=list)  # the iteration summaries, iteration 0 first


@dataclasses.dataclass(frozen=True)
class Step:
    """One line of IPOPT's iteration summary."""

    lg_mu: float
    direction_norm: float  # ||d||, the search direction's largest entry
    lg_rg: float | None  # log10 of the accepted Hessian perturbation; None: none
    alpha_pr: float


# an iteration's summary line, under its header: iter, objective, inf_pr, inf_du, lg(mu), ||d||, lg(rg), alpha_du,
# alpha_pr with the line search's letter, ls
_STEP = re.compile(r"^iter\s+objective\s+inf_pr[^\n]*\n\s*\d+r?\s+\S+\s+\S+\s+\S+\s+(\S+)\s+(\S+)\s+(\S+)\s+\S+"
                   r"\s+([0-9.e+-]+)[a-zA-Z]?\s+\d+", re.M)


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def _count(text: str, label: str) -> int:
    m = re.search(re.escape(label) + r"[.: ]*(\d+)", text)
    return int(m.group(1)) if m else 0


def parse_journal(text: str) -> list[RunProfile]:
    """The IPOPT runs of a journal (print level >= 7, timing statistics on), in order."""
    runs = []
    for part in text.split("This is Ipopt version")[1:]:
        r = RunProfile(variables=_count(part, "Total number of variables"),
                       equalities=_count(part, "Total number of equality constraints"),
                       inequalities=_count(part, "Total number of inequality constraints"),
                       iterations=_count(part, "Number of Iterations"),
                       factorisations=part.count("Calling MUMPS-2 for numerical factorization"))
        r.perturbed = [float(v) for v in re.findall(r"Perturbation parameters: delta_x=(\S+)", part) if float(v) > 0]
        surplus = [int(a) - int(b) for a, b in re.findall(r"negevals_ = (\d+), but numberOfNegEVals = (\d+)", part)]
        r.surplus_negative = max([s for s in surplus if s > 0], default=0)
        doubles = re.findall(r"INFO\(9\)\) = (\d+)", part)
        r.factor_doubles = int(doubles[-1]) if doubles else 0
        r.steps = [Step(float(mu), float(d), None if rg == "-" else float(rg), float(a))
                   for mu, d, rg, a in _STEP.findall(part)]
        for key, label in _TIMERS.items():
            m = re.search(re.escape(label) + r"\.*:\s*\S+ \(sys:\s*\S+ wall:\s*(\S+)\)", part)
            if m:
                r.wall_s[key] = float(m.group(1))
        runs.append(r)
    return runs


@dataclasses.dataclass
class MumpsProfile:
    """What MUMPS printed for one IPOPT run (one analysis, then its factorisations; parse_mumps)."""

    analysis_s: float = 0.0
    operations: list[float] = dataclasses.field(default_factory=list)  # per factorisation, its elimination's
    largest_front: int = 0
    factorisation_s: list[float] = dataclasses.field(default_factory=list)  # MUMPS's factorisation driver's
    reformat_s: list[float] = dataclasses.field(default_factory=list)  # reformatting the matrix, per factorisation
    solve_s: list[float] = dataclasses.field(default_factory=list)  # per solve (IPOPT's back-solves and refinements)


def _floats(pattern: str, text: str) -> list[float]:
    return [float(v.replace("D", "e")) for v in re.findall(pattern, text)]


def parse_mumps(text: str) -> list[MumpsProfile]:
    """MUMPS's output at its print level 2, per IPOPT run in order (each run analyses its matrix once, first)."""
    runs = []
    for part in text.split("Elapsed time in analysis driver")[1:]:
        analysis = _floats(r"^\s*=\s*(\S+)", part)
        fronts = [int(v) for v in re.findall(r"INFOG \(11\) Maximum front size\s*=\s*(\d+)", part)]
        runs.append(MumpsProfile(analysis[0] if analysis else 0.0,
                                 _floats(r"\(3\) Operations in node elimination\s*=\s*(\S+)", part),
                                 max(fronts, default=0),
                                 _floats(r"Elapsed time in factorization driver\s*=\s*(\S+)", part),
                                 _floats(r"Elapsed time to reformat/distribute matrix\s*=\s*(\S+)", part),
                                 _floats(r"Elapsed time in solve driver=\s*(\S+)", part)))
    return runs


@contextlib.contextmanager
def _stdout_to(path: Path):
    """The process's standard output (file descriptor 1, where MUMPS writes) into ``path`` meanwhile."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(path, "w") as f:
        os.dup2(f.fileno(), 1)
        try:
            yield
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)


def _print_iterations(runs: list[RunProfile], mumps: list[MumpsProfile], names: list[str]) -> None:
    """Where each stage's iterations go (the second table: see the module's docstring)."""
    print(f"{'stage':<56} {'iterations at each lg(mu)':<34} {'cut<1e-3':>8} {'cut<0.1':>7} {'opening':>7} "
          f"{'max |d|':>8} {'rg>=0':>5} {'solves/fact':>11} {'reformat ms':>11} {'solve ms':>8}")
    for name, r, m in zip(names, runs, mumps):
        steps = r.steps[1:]  # iteration 0 is the start: no step
        phases: dict[float, int] = {}
        for st in steps:
            phases[st.lg_mu] = phases.get(st.lg_mu, 0) + 1
        opening = next((i for i, st in enumerate(steps) if st.alpha_pr >= 1e-2), len(steps))
        print(f"{name[:56]:<56} {', '.join(f'{mu:g}: {n}' for mu, n in phases.items()):<34} "
              f"{sum(st.alpha_pr < 1e-3 for st in steps):8d} {sum(st.alpha_pr < 0.1 for st in steps):7d} "
              f"{opening:7d} {max((st.direction_norm for st in steps), default=float('nan')):8.1e} "
              f"{sum(st.lg_rg is not None and st.lg_rg >= 0.0 for st in steps):5d} "
              f"{len(m.solve_s) / max(len(m.factorisation_s), 1):11.2f} {1e3 * _median(m.reformat_s):11.1f} "
              f"{1e3 * _median(m.solve_s):8.1f}")
    print("columns: lg(mu): the barrier parameter's log10 and the iterations at it; cut<1e-3, cut<0.1: iterations "
          "whose primal step was under that fraction of their direction; opening: the cut steps (under 1e-2) a stage "
          "starts with; max |d|: its longest search direction (largest entry); rg>=0: iterations whose Hessian "
          "perturbation was 1 or more; solves/fact, reformat ms, solve ms: MUMPS's solves per factorisation, its "
          "median time to reformat the matrix for a factorisation and a solve's")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-time-s", type=float, default=600.0)
    ap.add_argument("--keep-journal", type=Path, default=None, help="where to keep IPOPT's journal (default: a temp file)")
    args = ap.parse_args()

    load_ipopt_plugin()
    print(_machine_probe())
    problem, _ = thesis_problem()
    journal = args.keep_journal or Path(tempfile.mkdtemp()) / "ipopt_journal.txt"
    journal.unlink(missing_ok=True)
    ipopt = dict(problem.settings.ipopt)
    ipopt.update(output_file=str(journal), file_print_level=7, file_append="yes", print_timing_statistics="yes",
                 mumps_print_level=2)
    problem = dataclasses.replace(problem, settings=dataclasses.replace(problem.settings, ipopt=tuple(ipopt.items())))
    mumps_log = journal.with_name("mumps.txt")
    t = time.perf_counter()
    with _stdout_to(mumps_log):
        sol = solve_stride(problem, max_wall_time_s=args.max_time_s)
    wall = time.perf_counter() - t
    runs = parse_journal(journal.read_text())
    mumps = parse_mumps(mumps_log.read_text())
    if len(mumps) != len(runs):
        print(f"MUMPS analysed {len(mumps)} times for {len(runs)} IPOPT runs: its columns left out")
        mumps = [MumpsProfile() for _ in runs]
    stages = sol.summary.stages
    if len(runs) != len(stages):
        print(f"the journal holds {len(runs)} IPOPT runs for {len(stages)} stages: unlabelled")
    print(f"{'stage':<56} {'KKT rows':>9} {'it':>4} {'fact':>5} {'/it':>5} {'perturbed':>9} {'med dx':>8} "
          f"{'surplus':>7} {'MB':>5} {'IPOPT s':>8} {'search':>7} {'ms/fact':>7} {'Hessian':>7} {'eval':>6} "
          f"{'Mflop':>6} {'front':>5} {'MUMPS ms':>8} {'analysis':>8}")
    tot = {"it": 0, "fact": 0, "overall": 0.0, "search": 0.0, "hessian": 0.0}
    names = [stages[k].name if len(runs) == len(stages) else f"run {k + 1}" for k in range(len(runs))]
    for name, r, m in zip(names, runs, mumps):
        w = r.wall_s
        per_fact = 1e3 * w.get("search", float("nan")) / r.factorisations if r.factorisations else float("nan")
        med = f"{statistics.median(r.perturbed):.1e}" if r.perturbed else "-"
        print(f"{name[:56]:<56} {r.variables + r.equalities + r.inequalities:9d} {r.iterations:4d} "
              f"{r.factorisations:5d} {r.factorisations / max(r.iterations, 1):5.2f} {len(r.perturbed):9d} {med:>8} "
              f"{r.surplus_negative:7d} {8 * r.factor_doubles / 1e6:5.1f} {w.get('overall', 0):8.1f} "
              f"{w.get('search', 0):7.1f} {per_fact:7.0f} {w.get('hessian', 0):7.1f} {w.get('evaluations', 0):6.1f} "
              f"{_median(m.operations) / 1e6:6.0f} {m.largest_front:5d} "
              f"{1e3 * _median(m.factorisation_s):8.0f} {m.analysis_s:8.2f}")
        tot["it"] += r.iterations
        tot["fact"] += r.factorisations
        for key in ("overall", "search", "hessian"):
            tot[key] += w.get(key, 0.0)
    print(f"all stages: {tot['it']} iterations, {tot['fact']} factorisations ({tot['fact'] / max(tot['it'], 1):.2f} an "
          f"iteration), IPOPT {tot['overall']:.1f} s of which search directions {tot['search']:.1f} s and the Hessian "
          f"{tot['hessian']:.1f} s; the solve {wall:.1f} s (set-up included), success {sol.summary.success}")
    print("columns: fact = MUMPS numerical factorisations; perturbed = iterations whose accepted Hessian "
          "perturbation delta_x > 0 (med dx its median); surplus = the most negative eigenvalues beyond the rows' "
          "count in a rejected factorisation; MB = the factors' doubles; seconds are IPOPT's wall timers; Mflop, "
          "front, MUMPS ms: MUMPS's median operations and its own time per factorisation, its largest front; "
          "analysis: its ordering's seconds")
    _print_iterations(runs, mumps, names)
    print(f"journal: {journal}, MUMPS's output: {mumps_log}")
    print(_machine_probe())


if __name__ == "__main__":
    main()
