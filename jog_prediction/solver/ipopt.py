"""Solving a stride problem with IPOPT (exact Hessian, MUMPS) in the thesis's two stages, and sampling the
solution into a :class:`~jog_prediction.motion.Motion`.

Progress: an IPOPT iteration callback reports (stage, iteration, objective, infeasibility) to a caller's
function, which may return True to stop the solve (cancel). Failures carry IPOPT's own return status.
"""
from __future__ import annotations

import dataclasses
import gc
import threading
import time
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from ..formulation.stride import StrideProblem, node_parameter_matrix, stride_turn, with_extra_nodes, with_nodes
from ..model.joints import DOF_NAMES, NDOF
from ..motion import Motion, SolveStage, SolveSummary
from ..dynamics.codegen import compile_seconds
from .blas_threads import single_blas_thread
from .grid_transfer import carry_to_grid
from .heap import retained_heap
from .mumps_analysis import keep_analyses
from .mumps_blas import use_fast_blas
from .nlp import StrideNLP, node_compile_flags
from .solution_cache import WarmStart, structure_key


@dataclass(frozen=True)
class Progress:
    stage: str
    iteration: int
    objective: float
    infeasibility: float
    elapsed_s: float


ProgressFn = Callable[[Progress], bool | None]  # return True to stop (cancel)

_SUCCESS = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}


class _IterationCallback(ca.Callback):
    def __init__(self, nx: int, ng: int, npar: int, lbg: np.ndarray, ubg: np.ndarray, report):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.npar = nx, ng, npar
        self.lbg, self.ubg = lbg, ubg
        self.report = report
        self.iteration = 0
        self.construct("jog_progress", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        if name in ("p", "lam_p"):
            return ca.Sparsity.dense(self.npar)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        g = np.array(arg[ca.nlpsol_out().index("g")]).ravel()
        viol = float(np.max(np.concatenate([[0.0], self.lbg - g, g - self.ubg]))) if g.size else 0.0
        f = float(arg[ca.nlpsol_out().index("f")])
        stop = self.report(self.iteration, f, viol)
        self.iteration += 1
        return [1 if stop else 0]


@dataclass
class StrideSolution:
    x: np.ndarray
    summary: SolveSummary
    stage_x: tuple[np.ndarray, ...] = ()  # the solution after each stage that ran (warm starts, diagnosis)
    final: WarmStart | None = None  # the last stage's primal-dual point, for a solution cache


@dataclass
class _Instance:
    """One IPOPT set-up for one time grid: the problem on that grid, its NLP callbacks and its solvers."""

    problem: StrideProblem
    nlp: StrideNLP
    callback: "_IterationCallback"
    ng: int
    # how to build each IPOPT solver ("cold"; "warm": the warm-start options; "near": those with
    # cached_start_mu_init, for a cached start near feasibility), built on first use: a stage runs one or two of
    # them, and each took ~0.13 s to build (a cached start's set-up: 2.4 s, of which 0.40 s for the three)
    builders: dict[str, Callable[[], ca.Function | _FreeVariableSolver]]
    built: dict[str, ca.Function | _FreeVariableSolver] = dataclasses.field(default_factory=dict)

    def solver(self, kind: str) -> ca.Function | _FreeVariableSolver:
        if kind not in self.built:
            self.built[kind] = self.builders[kind]()
        return self.built[kind]

    @property
    def cold(self) -> ca.Function:
        return self.solver("cold")

    @property
    def warm(self) -> ca.Function:
        return self.solver("warm") if "warm" in self.builders else self.cold

    @property
    def has_near(self) -> bool:
        return "near" in self.builders

    @property
    def near(self) -> ca.Function:
        """The near start's solver (a cached start's instance has one; others run the warm one)."""
        return self.solver("near") if self.has_near else self.warm


# The last solve's last NLP, for the next solve of the same structure: a task that differs only in its loads (the
# node functions take them as parameters) has the same index maps and patterns, whose build was ~0.8 s of a load
# re-plan's set-up. Only the NLP is kept (its IPOPT solvers are built anew: their f and g embed the node
# parameters). One at most, taken out while a solve uses it; a solve of another structure drops it before it builds
# its own (the peak stays one NLP's).
_KEPT_NLP: list = []  # [(key, StrideNLP)]
_KEPT_LOCK = threading.Lock()


def _nlp_key(problem: StrideProblem, rows: np.ndarray | None) -> tuple | None:
    """What an NLP serves alike: the problem without its loads and its subject's body mass and strength
    (structure_key), its node functions and the rows IPOPT sees; None for a step (its boundary rows move with the
    loads)."""
    if problem.boundary is not None:
        return None
    # how IPOPT runs is not the NLP's: its options, and the effort Hessian, which rebind sets (a stage's exact
    # continuation and a cached start serve the Gauss-Newton stage's NLP)
    how = dataclasses.replace(problem.settings, effort_hessian="", ipopt=())
    return (structure_key(dataclasses.replace(problem, settings=how)), node_compile_flags(problem),
            tuple((id(g.function), g.times.tobytes()) for g in problem.groups),
            None if rows is None else np.asarray(rows, dtype=np.int64).tobytes())


def _kept_nlp(problem: StrideProblem, rows: np.ndarray | None) -> StrideNLP | None:
    """The kept NLP rebound to ``problem`` if it has the same key, or one that differs in its rows only (the
    kinematic stage's for the ground stage: the same grid) with ``rows`` selected; else None (and the kept one
    dropped)."""
    key = _nlp_key(problem, rows)
    with _KEPT_LOCK:
        kept = _KEPT_NLP[:]
        _KEPT_NLP.clear()
    if kept and key is not None and kept[0][0][:-1] == key[:-1]:
        nlp = kept[0][1]
        nlp.rebind(problem)
        if kept[0][0][-1] != key[-1]:
            nlp.select_rows(rows)
        return nlp
    return None


def _keep_nlp(nlp: StrideNLP) -> None:
    key = _nlp_key(nlp.problem, None if nlp.all_rows else nlp.kept)
    if key is not None:
        with _KEPT_LOCK:
            _KEPT_NLP[:] = [(key, nlp)]


class _FreeVariableSolver:
    """An IPOPT solver of an NLP with one more variable than ``nx``, last, that no function depends on
    (_with_free_variable): called and answering as the NLP's own solver (the variable 0, free, and left out)."""

    def __init__(self, solver: ca.Function, nx: int):
        self._solver, self._nx = solver, nx

    def __call__(self, **args):
        args = dict(args)
        for key, value in (("x0", 0.0), ("lbx", -np.inf), ("ubx", np.inf), ("lam_x0", 0.0)):
            if key in args:
                args[key] = np.append(np.asarray(args[key], dtype=float).ravel(), value)
        sol = dict(self._solver(**args))
        sol["x"], sol["lam_x"] = sol["x"][:self._nx], sol["lam_x"][:self._nx]
        return sol

    def stats(self) -> dict:
        return self._solver.stats()


def _with_free_variable(X, w, f, g, nlp: StrideNLP):
    """x, f, g and the derivative functions (grad_f, jac_g, hess_lag) of an NLP with one free variable appended
    that nothing depends on.

    Why: IPOPT corrects a wrong inertia of the KKT matrix by a multiple of the identity on the Hessian, and where
    it has classified the Hessian as not degenerate it first factorises each iteration's matrix without one, then
    with its last perturbation decreased, then increased until the inertia is right (IpPDPerturbationHandler). In
    the straight stride's last stage most iterations needed one, so half of its factorisations were the first,
    wasted try (docs/formulation.md, "Speed (session 25)"). The free variable makes the unperturbed matrix exactly
    singular (an empty row and column): IPOPT's degeneracy test then finds, after three iterations, a Hessian that
    only a perturbation makes regular, and from then on starts each iteration from its last perturbation times
    perturb_dec_fact (1/3). The variable's step is 0 (its right-hand side is exactly 0), so the iterates are the
    NLP's. Every derivative output keeps its nonzeros; the gradient has to be dense (a structural zero there was
    read as whatever its buffer held: the variable drifted and IPOPT's dual infeasibility with it)."""
    nx = X.shape[0]
    Xe = ca.MX.sym("x", nx + 1)
    fe, ge = ca.Function("fg", [X, w], [f, g])(Xe[:nx], w)
    return Xe, fe, ge, nlp.casadi_functions(free_variable=True)


def _instance(problem: StrideProblem, budget: float, report, rows: np.ndarray | None = None,
              near_mu_init: float = 0.0, perturbed_first_try: bool = False,
              effort_weighed: bool = True) -> _Instance:
    nlp = _kept_nlp(problem, rows) or StrideNLP(problem, rows=rows)
    X, w, f, g = nlp.expressions(effort_weighed)
    lbg, ubg = nlp.bounds()
    opts = {f"ipopt.{k}": v for k, v in problem.settings.ipopt}
    if perturbed_first_try:
        X, f, g, functions = _with_free_variable(X, w, f, g, nlp)
    else:
        functions = nlp.casadi_functions()
    cb = _IterationCallback(X.shape[0], g.shape[0], 3, lbg, ubg, report)
    grad_f, jac_g, hess_lag = functions
    opts.update({"iteration_callback": cb, "print_time": False, "ipopt.sb": "yes", "ipopt.max_wall_time": budget,
                 "grad_f": grad_f, "jac_g": jac_g, "hess_lag": hess_lag,
                 "calc_lam_p": False, "calc_lam_x": False})
    name = f"stride_{len(problem.node_times)}"

    def solver(suffix: str, extra: dict) -> ca.Function | _FreeVariableSolver:
        built = ca.nlpsol(name + suffix, "ipopt", {"x": X, "p": w, "f": f, "g": g}, {**opts, **extra})
        return _FreeVariableSolver(built, nlp.nx) if perturbed_first_try else built

    # Later stages start from the previous stage's primal-dual solution. IPOPT's default start pushes every
    # variable away from its bounds (control points sit on joint limits), which broke the velocity
    # continuity rows by ~4 rad/s at each stage's first iterate; the warm-start options keep the point.
    warm_opts = {f"ipopt.{k}": v for k, v in problem.settings.ipopt_warm_start}
    builders = {"cold": lambda: solver("", {})}
    if warm_opts:
        builders["warm"] = lambda: solver("_warm", warm_opts)
    if near_mu_init > 0.0:
        builders["near"] = lambda: solver("_near", {**warm_opts, "ipopt.mu_init": near_mu_init})
    return _Instance(problem, nlp, cb, int(g.shape[0]), builders)


FROM_CACHE = " (from a cached solution)"
EXACT_CONTINUATION = " (exact Hessian, from its last iterate)"
STALLED = "Gauss_Newton_Stalled"


def _stalled(history: list[tuple[float, float]], settings) -> bool:
    """Whether the (objective, row violation) of a stage's iterations so far end in a stall: over the last
    ``gauss_newton_stall_window`` iterations the objective moved by at most ``gauss_newton_stall_objective_change``
    of itself, and every iterate held its rows within ``gauss_newton_stall_violation`` (config/solver.yaml)."""
    window = settings.gauss_newton_stall_window
    if window <= 0 or len(history) <= window:
        return False
    f = np.array([h[0] for h in history[-window - 1:]])
    v = np.array([h[1] for h in history[-window - 1:]])
    return bool(np.all(np.isfinite(f)) and v.max() <= settings.gauss_newton_stall_violation
                and f.max() - f.min() <= settings.gauss_newton_stall_objective_change * max(abs(f[-1]), 1e-12))


@dataclass(frozen=True)
class Refinement:
    """A re-solve of the last stage from a solution's control points ``x`` on its grid with dynamic nodes added
    at ``times_s``: where the audit found a limit exceeded between the nodes (pipeline.predict). ``start``: that
    solution's final primal-dual point (StrideSolution.final), on the last stage's grid with the extra nodes
    ``start_times_s`` (a refinement's); the refinement resumes from it (solver/grid_transfer.py). Without one it
    starts from ``x`` with the warm options and no multipliers."""

    x: np.ndarray
    times_s: tuple[float, ...]
    start: WarmStart | None = None
    start_times_s: tuple[float, ...] = ()

    def stage_suffix(self) -> str:
        return " (dynamic nodes added at t = " + ", ".join(f"{t:.3f}" for t in self.times_s) + " s)"


@dataclass(frozen=True)
class MappedStart:
    """Control points ``x`` for the problem mapped from a stored solution of another task (solver/speed_start.py:
    another speed), and what that was (``origin``). Only the last stage runs, from ``x`` with the warm options
    and no multipliers, as a refinement without a start does; if it does not converge, the full staged solve
    follows."""

    x: np.ndarray
    origin: str

    def stage_suffix(self) -> str:
        return f" (from the cached solution at {self.origin}, mapped)"


def _for_cached_start(problem: StrideProblem) -> StrideProblem:
    """``problem`` as its last stage solves it from a cached solution. The Gauss-Newton effort Hessian that
    carries the staged solve from the reference lost its way there: the cw stride with a 40 lb backpack from the
    unloaded one's solution was feasible at iteration ~170 and then cycled (dual infeasibility 1e-3 to 0.6) until
    IPOPT's max_iter of 1,000 (928 s); with the exact Hessian, from the same start, it converged in 125
    iterations (config/solver.yaml, cached_start_effort_hessian). A start that does not converge within
    ``cached_start_max_iter`` (config/solver.yaml) gives way to the full staged solve. IPOPT's Hessian perturbation
    decreases by ``cached_start_perturb_dec_fact`` from one iteration to the next."""
    s = problem.settings
    ipopt = dict(s.ipopt)
    ipopt["max_iter"] = min(int(ipopt.get("max_iter", 3000)), int(s.cached_start_max_iter))
    if s.cached_start_perturb_dec_fact > 0.0:
        # near a solution the Hessian's perturbation is needed at most iterations, at a size that varies little: the
        # default factor (1/3) made IPOPT's first try with it fail and increase it again (config/solver.yaml)
        ipopt["perturb_dec_fact"] = s.cached_start_perturb_dec_fact
    return dataclasses.replace(problem, settings=dataclasses.replace(
        s, effort_hessian=s.cached_start_effort_hessian, ipopt=tuple(sorted(ipopt.items()))))


_ipopt_loaded = False


def load_ipopt_plugin() -> None:
    """Load IPOPT's plugin, and with it MUMPS's OpenBLAS (scipy-openblas32 where it can: solver/mumps_blas.py), so
    that single_blas_thread finds it, and MUMPS through the library that keeps its analyses between IPOPT runs
    (solver/mumps_analysis.py); once: CasADi warns about a second load."""
    global _ipopt_loaded
    if not _ipopt_loaded:
        use_fast_blas()  # before the plugin brings CasADi's own OpenBLAS
        keep_analyses()  # after the BLAS (CasADi's MUMPS binds to it), before the plugin brings CasADi's MUMPS
        ca.load_nlpsol("ipopt")
        _ipopt_loaded = True


def solve_stride(problem: StrideProblem, progress: ProgressFn | None = None,
                 max_wall_time_s: float | None = None, warm: WarmStart | None = None,
                 refine: Refinement | None = None, mapped: MappedStart | None = None) -> StrideSolution:
    """Run the stages of ``problem.settings`` (see :func:`_solve_stride`) with the heap kept (solver/heap.py)
    and one BLAS thread (solver/blas_threads.py)."""
    load_ipopt_plugin()
    with retained_heap(), single_blas_thread():
        return _solve_stride(problem, progress, max_wall_time_s, warm, refine, mapped)


def _solve_stride(problem: StrideProblem, progress: ProgressFn | None = None,
                  max_wall_time_s: float | None = None, warm: WarmStart | None = None,
                  refine: Refinement | None = None, mapped: MappedStart | None = None) -> StrideSolution:
    """Run the stages of ``problem.settings``, each warm-started from the one before.

    A stage with its own ``nodes`` runs on that time grid (the same control points): the first stages
    converge on a coarse grid, the last one holds the dynamic constraints densely between them.

    ``warm``: the final primal-dual point of an earlier solve of the same problem, or of one with other loads
    (``solution_cache``): only the last stage runs, from there; if it does not converge, the full staged solve
    follows.

    ``refine``: only the last stage runs, on its grid with the extra dynamic nodes, from the refinement's
    solution (as from a cached one: solver/grid_transfer.py). Its ``final`` is on that grid: a start for the next
    refinement, not for the solution cache.

    ``mapped``: only the last stage runs, from its control points (``MappedStart``); if it does not converge, the
    full staged solve follows.
    """
    if sum(s is not None for s in (warm, refine, mapped)) > 1:
        raise ValueError("a solve starts from one of a cached solution, a refinement and a mapped start")
    t_setup = time.perf_counter()
    compiled_before = compile_seconds()
    budget = float(max_wall_time_s or problem.settings.max_wall_time_s)
    t_start = time.perf_counter()  # reset below: the limit counts from the first solver's set-up on
    state = {"stage": "", "t0": t_start}

    def report(it, obj, viol):
        if time.perf_counter() - t_start > budget:
            state["timed_out"] = True
            return True
        stop = False
        if progress is not None:
            stop = bool(progress(Progress(state["stage"], it, obj, viol, time.perf_counter() - state["t0"])))
            state["cancelled"] = state.get("cancelled", False) or stop
        history = state.get("watch")
        if history is not None and not stop:
            history.append((obj, viol))
            if _stalled(history, problem.settings):
                state["stalled"] = True
                return True
        return stop

    variants: dict[tuple[int, bool], StrideProblem] = {}
    # The one instance a stage needs (key, instance): another stage's goes before it is built (the straight
    # stride peaked at 1.58 GB with the exact continuations' instances beside the stages', 0.98 GB without them)
    held: list = []

    def instance_for(st, cached: bool = False) -> _Instance:
        """The solver for a stage: its time grid, and only the rows it bounds; ``cached``: for a start from a
        cached solution (its own effort Hessian and iteration limit)."""
        n = int(st.nodes or problem.settings.nodes)
        if (n, cached) not in variants:
            variant = problem if n == problem.settings.nodes else with_nodes(problem, n)
            if refine is not None:
                variant = with_extra_nodes(variant, refine.times_s)
            if cached:
                variant = _for_cached_start(variant)
            variants[n, cached] = variant
        rows = StrideNLP.bounded_rows(variants[n, cached], st.constraints, st.torque_limit_scale)
        # a stage whose effort weight is 0 evaluates no node group that it neither bounds nor weighs
        effort_weighed = st.effort != 0.0
        key = (n, cached, rows.tobytes(), st.perturbed_first_try, effort_weighed)
        if not held or held[0] != key:  # the caller holds no other instance when it asks
            if held:
                # its NLP serves the next instance if that has the same grid and rows (an exact continuation:
                # building it again took 0.45-0.61 s of the stride's set-up); _instance drops it otherwise
                _keep_nlp(held[1].nlp)
                held.clear()
                gc.collect()  # anything of the old one's in a reference cycle
            held[:] = [key, _instance(variants[n, cached], budget, report, rows,
                                      problem.settings.cached_start_mu_init if cached else 0.0,
                                      st.perturbed_first_try, effort_weighed)]
        return held[1]

    if not problem.settings.stages:
        raise ValueError("the solver settings list no stages")
    stage_list = tuple(problem.settings.stages)
    start: WarmStart | None = None
    if warm is not None:
        last = instance_for(stage_list[-1], cached=True)
        if (warm.x.size, warm.lam_x.size, warm.lam_g.size) == (last.nlp.nx, last.nlp.nx, last.nlp.ng_full):
            suffix = (FROM_CACHE if not warm.origin else f" (from the cached solution with {warm.origin})" if warm.stored
                      else f" (from the solution with {warm.origin}, solved first)")
            stage_list = (dataclasses.replace(stage_list[-1], name=stage_list[-1].name + suffix),)
            start = warm
    if mapped is not None:
        if mapped.x.size != problem.n_variables:
            raise ValueError(f"a mapped start has {problem.n_variables} control point values, got {mapped.x.size}")
        stage_list = (dataclasses.replace(stage_list[-1], name=stage_list[-1].name + mapped.stage_suffix()),)
    if refine is not None:
        stage_list = (dataclasses.replace(stage_list[-1], name=stage_list[-1].name + refine.stage_suffix()),)
        if refine.start is not None:
            n_last = int(stage_list[-1].nodes or problem.settings.nodes)
            src = problem if n_last == problem.settings.nodes else with_nodes(problem, n_last)
            start = carry_to_grid(with_extra_nodes(src, refine.start_times_s), refine.start,
                                  instance_for(stage_list[-1], cached=True).nlp)
    inst = instance_for(stage_list[0], cached=start is not None)
    # a stage at max_iter or stalled goes on with the cached start's Hessian (below); a cached start has it already
    can_continue = start is None and problem.settings.effort_hessian != problem.settings.cached_start_effort_hessian
    setup_s = time.perf_counter() - t_setup
    # The time limit counts the solve, as before per-grid set-ups existed: building the first problem's
    # derivatives is set-up (reported as setup_s); later grids' set-ups count toward the limit.
    t_start = time.perf_counter()
    state["t0"] = t_start

    x = problem.x0.copy()
    if refine is not None or mapped is not None:
        x = np.asarray((refine or mapped).x, dtype=float).copy()
    start_violation, start_mu = float("nan"), 0.0
    lam_x = np.zeros_like(x)
    lam_g_full = np.zeros(0)
    previous_problem: StrideProblem | None = None
    previous_weights: tuple[float, float, float] | None = None
    stages: list[SolveStage] = []
    stage_x: list[np.ndarray] = []
    completed = 0  # stages that converged (a stage continued with the exact Hessian counts once)
    message = ""
    for k, st in enumerate(stage_list):
        remaining = budget - (time.perf_counter() - t_start)
        if remaining <= 0:
            message = f"time limit of {budget:.0f} s reached before stage {st.name}"
            break
        state["stage"] = st.name
        t_inst = time.perf_counter()
        inst = nlp = run = cb = None  # the previous stage's instance goes (instance_for)
        inst = instance_for(st, cached=start is not None)
        setup_s += time.perf_counter() - t_inst
        cb = inst.callback
        cb.iteration = 0
        t0 = time.perf_counter()
        lbg_s, ubg_s = inst.nlp.bounds(st.constraints, st.torque_limit_scale)
        cb.lbg, cb.ubg = lbg_s, ubg_s
        nlp = inst.nlp
        x_full = nlp.lift(x) if start is None else start.x  # the lifted ground wrenches where the motion puts them
        lbx, ubx = nlp.variable_bounds(problem.lbx, problem.ubx, x_full)
        weights = (st.tracking, st.effort, st.symmetry)
        args = dict(x0=x_full, p=list(weights), lbx=lbx, ubx=ubx, lbg=lbg_s, ubg=ubg_s)
        run = inst.cold
        if start is not None:
            args.update(lam_x0=start.lam_x, lam_g0=start.lam_g[nlp.kept])
            run = inst.warm
            # A start that nearly holds the new task's rows (a small change of the task) keeps its barrier
            # parameter small: from mu_init 1e-3 IPOPT first moved away from the solution it started at and
            # converged anew (config/solver.yaml, cached_start_near_violation).
            g0 = nlp.g_value(start.x)
            start_violation = float(np.max(np.concatenate([[0.0], lbg_s - g0, g0 - ubg_s])))
            if inst.has_near and start_violation <= problem.settings.cached_start_near_violation:
                run = inst.near
                start_mu = problem.settings.cached_start_mu_init
        elif previous_problem is not None and previous_problem is inst.problem:
            # same time grid: the previous multipliers belong to the same rows (0 for rows it did not bound);
            # the lifted variables' bound multipliers are dropped (held fixed before, free now, or free both).
            # They are the previous objective's: after a change of the weights (kinematic -> ground) they
            # misled IPOPT (the ground stage took 561 iterations with them, 91 from zero multipliers), so
            # they are carried only between stages with the same objective. (Session 32, the ground rows in both
            # stages: carried, the 2 m/s stride took 204 iterations to a solution 2.5 % higher, 2.1 m/s 305 against 300.)
            if weights == previous_weights:
                lam_x[nlp.n_ctrl_vars:] = 0.0
                args.update(lam_x0=lam_x, lam_g0=lam_g_full[nlp.kept])
            run = inst.warm
        elif previous_problem is not None or refine is not None or mapped is not None:
            # another time grid: no multipliers to carry, but the warm options keep IPOPT at the previous
            # solution (the cold start's bound push put the first iterate 25.6 off the new grid's rows, and
            # the final stage on 71 nodes took 107 iterations from there, 85 from the kept point)
            run = inst.warm
        previous_problem, previous_weights = inst.problem, weights
        # only a stage that the exact Hessian can continue is watched for a stall, and one whose effort is
        # weighed (without it the two Hessians are the same)
        state["watch"] = [] if (can_continue and st.effort > 0.0
                                and problem.settings.gauss_newton_stall_window > 0) else None
        state["stalled"] = False
        sol = run(**args)
        state["watch"] = None
        stats = run.stats()
        x_full = np.array(sol["x"]).ravel()
        x = x_full[:nlp.n_ctrl_vars].copy()
        lam_x = np.array(sol["lam_x"]).ravel()
        lam_g_full = nlp.full_multipliers(np.array(sol["lam_g"]).ravel())
        stage_x.append(x.copy())
        gval = np.array(sol["g"]).ravel()
        viol = float(np.max(np.concatenate([[0.0], lbg_s - gval, gval - ubg_s])))
        status = str(stats.get("return_status", "unknown"))
        stalled = bool(state["stalled"]) and status == "User_Requested_Stop"
        if stalled:
            status = STALLED
        ok = status in _SUCCESS
        stage_weights = {"tracking": st.tracking, "effort": st.effort}
        if st.symmetry:
            stage_weights["symmetry"] = st.symmetry
        stages.append(SolveStage(st.name, stage_weights, ok, status,
                                 int(stats.get("iter_count", 0)), time.perf_counter() - t0,
                                 float(sol["f"]), viol))
        if ((status == "Maximum_Iterations_Exceeded" or stalled) and can_continue
                and not (state.get("timed_out") or state.get("cancelled"))):
            # The Gauss-Newton Hessian can cycle near a solution (dual infeasibility up and down for hundreds of
            # iterations, feasible) or creep to it: go on from the last primal-dual iterate as a cached start does,
            # with the exact Hessian (config/solver.yaml, cached_start_effort_hessian), at most
            # cached_start_max_iter. The stall test (gauss_newton_stall_window) ends such a stage early. It
            # starts with a cached start's barrier parameter (cached_start_mu_init, 1e-5): from the warm options'
            # 1e-3 the straight stride's last stage stopped at 10^-4.5 (tolerance met), 2.2 % above the objective
            # it reached with 1e-5 in 14 more iterations, and the re-solve from the stored solution, which starts
            # at 1e-5, would then move on from it.
            inst = nlp = run = cb = None
            inst = instance_for(st, cached=True)
            nlp = inst.nlp
            name = st.name + EXACT_CONTINUATION
            state["stage"] = name
            inst.callback.iteration = 0
            inst.callback.lbg, inst.callback.ubg = lbg_s, ubg_s
            t1 = time.perf_counter()
            run = inst.near
            sol = run(x0=x_full, p=list(weights), lbx=lbx, ubx=ubx, lbg=lbg_s, ubg=ubg_s, lam_x0=lam_x,
                      lam_g0=lam_g_full[nlp.kept])
            stats = run.stats()
            x_full = np.array(sol["x"]).ravel()
            x = x_full[:nlp.n_ctrl_vars].copy()
            lam_x = np.array(sol["lam_x"]).ravel()
            lam_g_full = nlp.full_multipliers(np.array(sol["lam_g"]).ravel())
            stage_x[-1] = x.copy()
            gval = np.array(sol["g"]).ravel()
            viol = float(np.max(np.concatenate([[0.0], lbg_s - gval, gval - ubg_s])))
            status = str(stats.get("return_status", "unknown"))
            ok = status in _SUCCESS
            stages.append(SolveStage(name, stage_weights, ok, status, int(stats.get("iter_count", 0)),
                                     time.perf_counter() - t1, float(sol["f"]), viol))
        if ok:
            completed += 1
        if (not ok and (start is not None or mapped is not None) and refine is None
                and not (state.get("timed_out") or state.get("cancelled"))):
            # the cached or mapped start did not converge here: solve from the beginning in the time that is left
            left = budget - (time.perf_counter() - t_start)
            inst = nlp = run = cb = None
            held.clear()  # the full solve builds its own
            full = solve_stride(problem, progress, max_wall_time_s=max(left, 1e-3))
            extra = {**full.summary.extra, "cached_start": f"failed ({status}); solved from the reference"}
            return dataclasses.replace(full, summary=dataclasses.replace(
                full.summary, stages=(*stages, *full.summary.stages), extra=extra,  # a mapped start's continuation too
                iterations=full.summary.iterations + sum(st.iterations for st in stages),
                wall_time_s=time.perf_counter() - t_setup))
        if not ok:
            if state.get("timed_out") or status == "Maximum_WallTime_Exceeded":
                status = f"time limit of {budget:.0f} s reached ({status})"
            elif state.get("cancelled"):
                status = f"cancelled ({status})"
            message = f"stage {stages[-1].name}: IPOPT {status} after {stages[-1].iterations} iterations " \
                      f"(constraint violation {viol:.3g})"
            break
    f1, f2 = inst.nlp.objective_terms(inst.nlp.lift(x))
    terms = {"tracking": f1, "effort": f2}
    f3 = inst.nlp.symmetry_term(x)
    if f3 is not None:
        terms["symmetry"] = f3
    success = completed == len(stage_list)
    summary = SolveSummary(
        task_id="",
        success=success,
        message=message,
        objective_terms=terms,
        constraint_violation=stages[-1].constraint_violation if stages else float("nan"),
        iterations=sum(s.iterations for s in stages),
        wall_time_s=time.perf_counter() - t_setup,
        stages=tuple(stages),
        n_variables=int(problem.n_variables),
        n_constraints=inst.ng,
        # compile_s: the one-time compile of node functions not on disk yet, within setup_s (solver/nlp.py)
        extra={"setup_s": setup_s, "compile_s": compile_seconds() - compiled_before,
               "nodes": int(len(inst.problem.node_times)), "nlp_variables": int(inst.nlp.nx),
               "cached_start": "used" if start is not None or mapped is not None else "none",
               **({"cached_start_mapped_from": mapped.origin} if mapped is not None else {}),
               **({"cached_start_violation": start_violation,
                   "cached_start_mu_init": start_mu or dict(problem.settings.ipopt_warm_start).get("mu_init", 0.1)}
                  if start is not None else {})},
    )
    if refine is not None:
        summary.extra["refined_nodes_s"] = list(refine.times_s)
        summary.extra["cached_start"] = "none"
        for key in ("cached_start_violation", "cached_start_mu_init"):  # the refinement's start's, not a cache's
            if key in summary.extra:
                summary.extra[key.replace("cached_start", "refined_start")] = summary.extra.pop(key)
    final = WarmStart(x_full, lam_x, lam_g_full) if success else None
    _keep_nlp(inst.nlp)
    return StrideSolution(x, summary, tuple(stage_x), final)


def sample_motion(problem: StrideProblem, x: np.ndarray, summary: SolveSummary, task_id: str,
                  rate_hz: float | None = None) -> Motion:
    """The solution at a fixed rate: q, q', q'' from the spline; wrenches and torques from the same
    functions the constraints used (the audit recomputes them independently with pinocchio)."""
    rate = float(rate_hz or problem.settings.sample_rate_hz)
    T = problem.basis.duration_s
    n = int(round(T * rate)) + 1
    t = np.linspace(0.0, T, n)
    P = problem.control_points(x)
    q, qd, qdd = problem.basis.evaluate(P, t)
    params = node_parameter_matrix(problem.human, problem.plan, t, problem.settings)
    tau, WL, WR, W = (np.array(v) for v in problem.sample_function.map(n)(q.T, qd.T, qdd.T, params))
    bw = problem.human.body_weight_n
    zmp = np.full((n, 3), np.nan)
    fz = W[2]
    ok = fz > 0.05 * bw
    zmp[ok, 0] = -W[4, ok] / fz[ok]
    zmp[ok, 1] = W[3, ok] / fz[ok]
    zmp[ok, 2] = 0.0
    tau = tau.T.copy()
    # the root entries are the residual generalised forces: zero up to round-off by construction
    return Motion(
        task_id=task_id, dof_names=DOF_NAMES, time_s=t, q=q, qd=qd, qdd=qdd, tau=tau,
        grf_left=WL.T.copy(), grf_right=WR.T.copy(), zmp=zmp, urdf=problem.human.to_urdf(),
        body_weight_n=bw, summary=summary, stride_turn=stride_turn(problem.plan),
    )


def join_steps(left: Motion, right: Motion, summary: SolveSummary, task_id: str) -> Motion:
    """The one-step formulation's two steps as one stride (thesis sec. 3.1.7: the right step starts where the left
    one ends): the right step's samples follow the left step's, shifted by its duration, without its first sample
    (the junction, which the left step's last one already is). Both were sampled at the same rate."""
    T = float(left.time_s[-1])
    if abs((right.time_s[1] - right.time_s[0]) - (left.time_s[1] - left.time_s[0])) > 1e-12:
        raise ValueError("the two steps must be sampled on the same time step")

    def cat(a, b):
        return np.concatenate([np.asarray(a), np.asarray(b)[1:]], axis=0)

    return Motion(
        task_id=task_id, dof_names=left.dof_names, time_s=cat(left.time_s, T + right.time_s),
        q=cat(left.q, right.q), qd=cat(left.qd, right.qd), qdd=cat(left.qdd, right.qdd), tau=cat(left.tau, right.tau),
        grf_left=cat(left.grf_left, right.grf_left), grf_right=cat(left.grf_right, right.grf_right),
        zmp=cat(left.zmp, right.zmp), urdf=left.urdf, body_weight_n=left.body_weight_n, summary=summary,
        stride_turn=None,
    )
