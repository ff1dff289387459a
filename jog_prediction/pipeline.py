"""Task -> motion, without ROS: the one function the node, the command line and notebooks call.

    from jog_msgs_py.task import load_task
    from jog_prediction.pipeline import predict
    result = predict(load_task("config/tasks/straight_stride.yaml"))

A motion is returned only when IPOPT converged AND the independent physics audit (pinocchio recomputation
at every published sample) passes; otherwise ``result.motion`` is None and ``result.summary.message`` says why.
"""
from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass

import numpy as np

from jog_msgs_py.task import JogTask, LoadsSpec

from .analysis.audit import AuditReport, audit_motion
from .formulation.settings import FormulationSettings
from .formulation.step import StepBoundary, end_states, mirror_posture, step_settings, symmetry_dofs
from .formulation.stride import StrideProblem, build_stride_problem, plan_reference
from .gait.feet import FootLayout
from .gait.plan import GaitPlan, make_gait_plan
from .model.builder import HumanModel, Loads, Subject, build_human_model
from .model.joints import DOF_NAMES
from .motion import Motion, SolveSummary
from .reference import ReferenceStride, load_reference_stride
from .solver.ipopt import (MappedStart, ProgressFn, Refinement, StrideSolution, join_steps, load_ipopt_plugin,
                           sample_motion, solve_stride)
from .solver.nlp import prepare_derivatives
from .solver.solution_cache import SolutionCache, problem_key
from .solver.speed_start import mapped_guess

SUPPORTED = {"formulation": ("stride", "step"), "path": ("straight", "cw", "ccw")}
# the one-step formulation is the thesis's straight jog (ch. 3); its curved paths are strides (ch. 5)
STEP_PATHS = ("straight",)


@dataclass(frozen=True)
class Prediction:
    """A task's outcome. ``motion`` is set when it succeeded, and also when IPOPT converged but the motion failed
    the physics audit (``audit`` says how; ``success`` False), so that it can be looked at: never published."""

    task: JogTask
    summary: SolveSummary
    motion: Motion | None = None
    plan: GaitPlan | None = None
    audit: AuditReport | None = None

    @property
    def success(self) -> bool:
        return self.summary.success and self.motion is not None


def _failure(task: JogTask, message: str, started: float, **extra) -> Prediction:
    summary = SolveSummary(task_id=task.id, success=False, message=message, objective_terms={},
                           constraint_violation=float("nan"), iterations=0,
                           wall_time_s=time.perf_counter() - started)
    return Prediction(task=task, summary=summary, **extra)


@functools.lru_cache(maxsize=4)
def _human_model(subject: Subject, loads: Loads) -> HumanModel:
    """The model of a subject with loads, kept for the next tasks (0.07 s a build; the node functions are built
    once, with the subject and the loads as their parameters: formulation/stride.py)."""
    return build_human_model(subject, loads)


@functools.lru_cache(maxsize=4)
def _reference_stride(subject: Subject, loads: Loads) -> ReferenceStride:
    """The tracking reference mapped onto that model, kept like it (0.04 s a build: the trial is read, mapped and
    normalised). Its arrays are made read-only, so that no problem build can change the next task's reference."""
    reference = load_reference_stride(_human_model(subject, loads))
    for value in vars(reference).values():
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
    return reference


def _problem_for(task: JogTask, boundary: StepBoundary | None = None,
                 initial_motion=None) -> tuple[HumanModel, GaitPlan, StrideProblem]:
    """The task's stride problem, or (formulation "step") the problem of the step ``boundary`` names;
    ``initial_motion``: what its initial guess fits (build_stride_problem)."""
    subject = Subject(task.subject.stature_m, task.subject.mass_kg, task.subject.sex, task.subject.strength_scale)
    loads = Loads(backpack_kg=task.loads.backpack_kg, left_hand_kg=task.loads.left_hand_kg)
    human = _human_model(subject, loads)
    if (task.formulation == "step") != (boundary is not None):
        raise ValueError("a step task's problems are built per step (StepBoundary), a stride's without one")
    step = {} if boundary is None else {"step": boundary.step}
    plan = make_gait_plan(**task.gait_plan_kwargs(), foot_layout=FootLayout.from_model(human), **step)
    reference = _reference_stride(subject, loads)
    settings = FormulationSettings.load(overrides={"control_points": task.solver.control_points,
                                                   "nodes": task.solver.nodes})
    ipopt = dict(settings.ipopt)
    ipopt["tol"] = task.solver.tolerance
    ipopt["constr_viol_tol"] = min(float(ipopt.get("constr_viol_tol", task.solver.tolerance)), task.solver.tolerance)
    settings = dataclasses.replace(settings, ipopt=tuple(sorted(ipopt.items())), max_wall_time_s=task.solver.max_time_s)
    settings = settings.for_gait(task.gait)
    if boundary is not None:
        settings = step_settings(settings, boundary.step)
    elif task.path != "straight":
        settings = settings.on_curve()
    problem = build_stride_problem(human, plan, plan_reference(reference, plan, settings), reference.tracked, settings,
                                   boundary, initial_motion)
    return human, plan, problem


def _cache_of(cache: SolutionCache | None | bool) -> SolutionCache | None:
    """True: the default place; False or None: no cache."""
    if cache is True:
        return SolutionCache()
    return None if cache is False else cache


def warm_up(task: JogTask, cache: SolutionCache | None | bool = True) -> float:
    """Prepare, without solving, what a solve of ``task`` and of tasks with its subject first builds: IPOPT's plugin,
    the model, the node functions, their derivatives (the same for every stage's grid and every load; compiled once
    per machine and settings where config/solver.yaml says so, for every subject, minutes on a new machine) and their digests; and the
    index of the solution cache's files (``cache`` as in ``predict``).
    Returns the seconds it took. The node calls it at start-up, so that its first request pays for the solve
    alone."""
    started = time.perf_counter()
    load_ipopt_plugin()
    _, _, problem = _problem_for(task, StepBoundary("left") if task.formulation == "step" else None)
    prepare_derivatives(problem)
    problem_key(problem)  # the node functions' digests, which the solution cache's keys hash (~0.07 s)
    cache = _cache_of(cache)
    if cache is not None:
        cache.index()  # ~0.5 ms a stored file, once per process
    return time.perf_counter() - started


def predict(task: JogTask, progress: ProgressFn | None = None, sample_rate_hz: float | None = None,
            cache: SolutionCache | None | bool = True, unloaded_first: bool = True) -> Prediction:
    """Plan, solve, sample at ``sample_rate_hz`` (default config/solver.yaml) and audit those samples.

    ``cache``: where earlier solutions are kept (True: the default place, ``solver/solution_cache.py``;
    False/None: none). A task solved before starts its last stage from that solution; a solution that
    passes the audit is stored. ``unloaded_first``: a loaded stride with nothing in the cache to start from
    solves the same task without its loads first and starts from that (``_solve_unloaded_first``); False: from
    the reference."""
    cache = _cache_of(cache)
    started = time.perf_counter()
    for field_name, allowed in SUPPORTED.items():
        value = getattr(task, field_name)
        if value not in allowed:
            return _failure(task, f"{field_name} {value!r} is not implemented yet (supported: {', '.join(allowed)})",
                            started)
    if task.formulation == "step":
        if task.path not in STEP_PATHS:
            return _failure(task, f"path {task.path!r} is not implemented for the one-step formulation (supported: "
                                  f"{', '.join(STEP_PATHS)}; the thesis's curved paths use formulation 'stride')",
                            started)
        return _predict_steps(task, progress, sample_rate_hz, cache, started)
    human, plan, problem = _problem_for(task)
    loaded = task.loads.backpack_kg > 0.0 or task.loads.left_hand_kg > 0.0
    solution = _solve(problem, progress, task.solver.max_time_s, cache,
                      dataclasses.replace(task, loads=LoadsSpec()) if loaded and unloaded_first else None)
    summary = dataclasses.replace(solution.summary, task_id=task.id, extra={**solution.summary.extra, **_plan_extra(plan)})
    if not summary.success:
        return Prediction(task=task, summary=summary, plan=plan)
    motion = sample_motion(problem, solution.x, summary, task.id, rate_hz=sample_rate_hz)
    report = audit_motion(motion, periodicity="stride")

    def refinements(solution, summary, motion, report):
        """The between-node refinements of a converged stride (config/solver.yaml, between_node_refinements): the
        rows hold at the nodes, and a limit the audit finds exceeded between them gets a node there, the last stage
        again from this solution. Returns the last solution, summary, motion and audit, the nodes added, and
        whether a refinement's solve failed (the summary then is that failure's, the rest the solution before it)."""
        added: list[float] = []
        for _ in range(problem.settings.between_node_refinements):
            step = _refine(problem, solution, report, added,
                           task.solver.max_time_s - (time.perf_counter() - started), progress)
            if step is None:
                break
            refined, added = step
            rs = refined.summary
            why = report.failure_reason()
            summary = _after(
                summary, rs, task_id=task.id,
                extra={**summary.extra, **rs.extra, "cached_start": summary.extra.get("cached_start", "none"),
                       "refined": f"the audit failed ({why}); dynamic nodes added at t = "
                                  + ", ".join(f"{t:.3f}" for t in added) + " s"})
            if not summary.success:
                return solution, summary, motion, report, added, True
            solution = refined
            motion = sample_motion(problem, solution.x, summary, task.id, rate_hz=sample_rate_hz)
            report = audit_motion(motion, periodicity="stride")
        return solution, summary, motion, report, added, False

    from_cache = solution.summary.extra.get("cached_start") == "used"
    solution, summary, motion, report, added, failed = refinements(solution, summary, motion, report)
    if failed and not from_cache:
        return Prediction(task=task, summary=summary, plan=plan)
    if (failed or not report.passed) and from_cache:
        # A cached start can converge to another local solution than the staged solve from the reference, and
        # one whose torques or centre of pressure leave their limits between the nodes (config/solver.yaml,
        # cached_start_near_violation). Where the refinements above (nodes where the limits fail: ~10 iterations)
        # do not mend it, the full solve decides, in the time that is left; before, it decided at once (a +10 %
        # speed whose mapped start's solution put a centre of pressure 0.8 mm past its limit: 190.8 s from the
        # reference, docs/formulation.md "Speed (session 24)").
        left = task.solver.max_time_s - (time.perf_counter() - started)
        if failed and left <= 0.0:
            return Prediction(task=task, summary=summary, plan=plan)
        if left > 0.0:
            why = (f"its refinement failed ({summary.message}); solved from the reference" if failed else
                   f"its solution failed the audit ({report.failure_reason()}); solved from the reference")
            cached = summary
            solution = solve_stride(problem, progress, max_wall_time_s=left)
            summary = _after(cached, solution.summary, task_id=task.id,
                             extra={**solution.summary.extra, **_plan_extra(plan), "cached_start": why})
            if not summary.success:
                return Prediction(task=task, summary=summary, plan=plan)
            motion = sample_motion(problem, solution.x, summary, task.id, rate_hz=sample_rate_hz)
            report = audit_motion(motion, periodicity="stride")
            solution, summary, motion, report, added, failed = refinements(solution, summary, motion, report)
            if failed:
                return Prediction(task=task, summary=summary, plan=plan)
    if not report.passed:
        summary = dataclasses.replace(summary, success=False, message="IPOPT converged but the physics audit fails: " + report.failure_reason())
        return Prediction(task=task, summary=summary, plan=plan, audit=report,
                          motion=dataclasses.replace(motion, summary=summary))
    motion = dataclasses.replace(motion, summary=summary)
    if not added:  # a refined solution lies on another grid than the problem's: no start for the cache
        _store(cache, problem, solution)
    return Prediction(task=task, summary=summary, motion=motion, plan=plan, audit=report)


def _after(before: SolveSummary, then: SolveSummary, **changes) -> SolveSummary:
    """``then``, the summary of a solve that followed ``before`` in the same request, counting both: their
    stages, iterations and time."""
    return dataclasses.replace(then, stages=before.stages + then.stages, iterations=before.iterations + then.iterations,
                               wall_time_s=before.wall_time_s + then.wall_time_s, **changes)


def _refine(problem: StrideProblem, solution: StrideSolution, report: AuditReport, added: list[float],
            remaining_s: float, progress: ProgressFn | None,
            start_s: float = 0.0) -> tuple[StrideSolution, list[float]] | None:
    """One between-node refinement of ``problem``'s last stage from ``solution`` (config/solver.yaml,
    between_node_refinements): a dynamic node at the worst sample of each failed check that has one, after
    ``start_s`` (where ``problem``'s time begins in the audited motion) and not in ``added`` (the nodes its grid
    has already). Returns (the refined solution, every added node), or None where there is nothing to add or no
    time left."""
    where = sorted({round(float(c.where) - start_s, 4) for c in report.checks
                    if not c.passed and np.isfinite(c.where) and c.where > start_s + 1e-9})
    new = [t for t in where if all(abs(t - a) > 1e-4 for a in added)]
    if report.passed or remaining_s <= 0.0 or not new:
        return None
    nodes = sorted(added + new)
    refined = solve_stride(problem, progress, max_wall_time_s=remaining_s,
                           refine=Refinement(solution.x, tuple(nodes), solution.final, tuple(added)))
    return refined, nodes


def _joined_terms(ls: SolveSummary, rs: SolveSummary) -> dict[str, float]:
    """The joined stride's objective terms from its steps': f1 and f2 are integrals over time, so the two steps' sum
    is the stride's; f3 is the left step's alone."""
    return {k: ls.objective_terms.get(k, 0.0) + rs.objective_terms.get(k, 0.0)
            for k in ("tracking", "effort")} | {"symmetry": ls.objective_terms.get("symmetry", 0.0)}


def _plan_extra(plan: GaitPlan) -> dict[str, float]:
    """The plan's numbers a stride's summary carries."""
    return {"step_length_m": plan.step_length_m, "stride_time_s": plan.stride_time_s, "speed_mps": plan.speed_mps}


def _solve(problem: StrideProblem, progress: ProgressFn | None, max_time_s: float,
           cache: SolutionCache | None, unloaded: JogTask | None = None) -> StrideSolution:
    """From this task's stored solution, or that of the same task with the nearest loads, or (a straight stride)
    one mapped from the same task at the nearest speed (solver/speed_start.py); else, for a loaded task,
    from its ``unloaded`` task's solution (``_solve_unloaded_first``); else from the reference."""
    if cache is not None:
        warm = cache.load(problem) or cache.load_nearest(problem)
        if warm is not None:
            return solve_stride(problem, progress, max_wall_time_s=max_time_s, warm=warm)
        neighbour = cache.load_nearest_speed(problem)
        x = None if neighbour is None else mapped_guess(problem, neighbour.deviation)
        if x is not None:
            return solve_stride(problem, progress, max_wall_time_s=max_time_s,
                                mapped=MappedStart(x, neighbour.origin))
    if unloaded is not None:
        return _solve_unloaded_first(problem, unloaded, progress, max_time_s, cache)
    return solve_stride(problem, progress, max_wall_time_s=max_time_s)


UNLOADED = "without loads: "  # the stage names of the task without its loads


def _solve_unloaded_first(problem: StrideProblem, unloaded: JogTask, progress: ProgressFn | None,
                          max_time_s: float, cache: SolutionCache | None) -> StrideSolution:
    """A loaded stride with nothing stored to start from: the same task without its loads first (its own
    look-ups apply; its solution is stored where it passes the audit), then the loaded task from that solution
    as from a cached one (its last stage, the exact effort Hessian; where that motion fails the audit,
    ``predict`` solves from the reference). The load studies have always gone this way through the cache.
    From the reference the loaded stride's ground stage restores its rows from the kinematic solution (the
    same motion with or without the loads: tracking alone), whose effort the backpack doubles: the straight 40 lb
    stride took 606 iterations, its ground stage 444 (unloaded: 229 and 71; docs/formulation.md "Speed
    (session 22)"). Counted as one solve: both tasks' stages, iterations and time, within ``max_time_s``."""
    started = time.perf_counter()
    _, _, base_problem = _problem_for(unloaded)
    stopped: list[bool] = []

    def tell(p):  # the progress of the task without its loads, under its own stage names; a cancel stops both
        stop = bool(progress(dataclasses.replace(p, stage=UNLOADED + p.stage)))
        if stop:
            stopped.append(True)
        return stop

    base = _solve(base_problem, None if progress is None else tell, max_time_s, cache)
    left = max_time_s - (time.perf_counter() - started)
    bs = base.summary
    first = dataclasses.replace(bs, stages=tuple(dataclasses.replace(st, name=UNLOADED + st.name)
                                                 for st in bs.stages))
    if stopped or left <= 0.0:
        why = bs.message if not bs.success else f"time limit of {max_time_s:.0f} s reached"
        return dataclasses.replace(base, final=None, summary=dataclasses.replace(
            first, success=False, message=f"the task without its loads (solved first): {why}",
            extra={**bs.extra, "unloaded_first": "stopped"}))
    if bs.success and base.final is not None:
        motion = sample_motion(base_problem, base.x, bs, unloaded.id)
        if audit_motion(motion, periodicity="stride").passed:
            _store(cache, base_problem, base)
        origin = f"backpack 0 kg, left hand 0 kg: {bs.iterations} iterations, {bs.wall_time_s:.1f} s"
        solution = solve_stride(problem, progress, max_wall_time_s=left,
                                warm=dataclasses.replace(base.final, origin=origin, stored=False))
    else:  # the task without its loads did not solve: the loaded one from the reference in the time left
        solution = solve_stride(problem, progress, max_wall_time_s=max(left, 1e-3))
    s = solution.summary
    why = "solved first" if bs.success else f"failed ({bs.message}); solved from the reference"
    return dataclasses.replace(solution, summary=_after(
        first, s, extra={**s.extra, "unloaded_first": f"{why}: {bs.iterations} iterations, {bs.wall_time_s:.1f} s"}))


def _steps_cached_start(left: str | None, right: str | None) -> str:
    """One word when both steps agree ("used", "none": what the CLI and the node report on), else both."""
    return left if left == right and left in ("used", "none") else f"left {left}, right {right}"


def _store(cache: SolutionCache | None, problem: StrideProblem, solution: StrideSolution) -> None:
    if cache is not None and solution.final is not None:
        try:
            cache.store(problem, solution.final)
        except OSError:
            pass  # a read-only or full disk costs the next solve its head start, not this result


def _predict_steps(task: JogTask, progress: ProgressFn | None, sample_rate_hz: float | None,
                   cache: SolutionCache | None, started: float) -> Prediction:
    """The one-step formulation (thesis ch. 3): the left step, then the right step joined to its ends
    (formulation/step.py), published as one stride. The task's time limit covers both."""
    _, plan, left = _problem_for(task, StepBoundary("left"))
    left_solution = _solve(left, progress, task.solver.max_time_s, cache)
    if not left_solution.summary.success:
        summary = dataclasses.replace(left_solution.summary, task_id=task.id,
                                      message="left step: " + left_solution.summary.message)
        return Prediction(task=task, summary=summary, plan=plan)
    start, end = end_states(left.basis, left.control_points(left_solution.x))
    P_left = left.control_points(left_solution.x)
    _, _, right = _problem_for(task, StepBoundary("right", start[0], end[0]), lambda t: mirror_posture(
        left.basis.evaluate(P_left, t)[0], plan.heading_rad, plan.step_length_m))
    remaining = max(task.solver.max_time_s - (time.perf_counter() - started), 1e-3)
    right_solution = _solve(right, progress, remaining, cache)
    ls, rs = left_solution.summary, right_solution.summary
    summary = SolveSummary(
        task_id=task.id, success=rs.success,
        message="" if rs.success else "right step: " + rs.message,
        objective_terms=_joined_terms(ls, rs),
        constraint_violation=max(ls.constraint_violation, rs.constraint_violation),
        iterations=ls.iterations + rs.iterations, wall_time_s=ls.wall_time_s + rs.wall_time_s,
        stages=ls.stages + rs.stages, n_variables=ls.n_variables + rs.n_variables,
        n_constraints=ls.n_constraints + rs.n_constraints,
        extra={"setup_s": ls.extra.get("setup_s", 0.0) + rs.extra.get("setup_s", 0.0),
               "nodes": ls.extra.get("nodes"), "nlp_variables": ls.extra.get("nlp_variables"),
               "cached_start": _steps_cached_start(ls.extra.get("cached_start"), rs.extra.get("cached_start")),
               "formulation": "step", "control_points_per_step": int(left.basis.n_ctrl),
               "left_step": {"objective_terms": ls.objective_terms, "iterations": ls.iterations,
                             "wall_time_s": ls.wall_time_s, "n_constraints": ls.n_constraints},
               "right_step": {"objective_terms": rs.objective_terms, "iterations": rs.iterations,
                              "wall_time_s": rs.wall_time_s, "n_constraints": rs.n_constraints},
               "step_length_m": plan.step_length_m, "step_time_s": plan.duration_s,
               "stride_time_s": plan.stride_time_s, "speed_mps": plan.speed_mps,
               # thesis sec. 3.1.1: the step formulation reaches a marker in an odd number of steps
               "steps_to_marker": plan.n_steps_to_marker})
    if not rs.success:
        return Prediction(task=task, summary=summary, plan=plan)
    # eq. 3.16 joins positions only: how much the velocities change where the steps meet
    left_motion = sample_motion(left, left_solution.x, summary, task.id, rate_hz=sample_rate_hz)

    def joined(right_x: np.ndarray) -> tuple[Motion, AuditReport]:
        motion = join_steps(left_motion, sample_motion(right, right_x, summary, task.id, rate_hz=sample_rate_hz),
                            summary, task.id)
        return motion, audit_motion(motion, periodicity="stride")

    motion, report = joined(right_solution.x)
    added: list[float] = []
    for _ in range(right.settings.between_node_refinements):
        # as predict's for a stride, for the right step's samples (its start is joined to the left step's end,
        # which a refinement of the left step would move: a failure there is left as it is)
        step = _refine(right, right_solution, report, added,
                       task.solver.max_time_s - (time.perf_counter() - started), progress, start_s=left.basis.duration_s)
        if step is None:
            break
        refined, added = step
        rs = refined.summary
        summary = dataclasses.replace(
            summary, success=rs.success, message="" if rs.success else "right step: " + rs.message,
            objective_terms=_joined_terms(ls, rs),
            constraint_violation=max(ls.constraint_violation, rs.constraint_violation),
            iterations=summary.iterations + rs.iterations, wall_time_s=summary.wall_time_s + rs.wall_time_s,
            stages=summary.stages + rs.stages,
            extra={**summary.extra, "refined": f"the audit failed ({report.failure_reason()}); dynamic nodes added to "
                   "the right step at t = " + ", ".join(f"{t:.3f}" for t in added) + " s of it"})
        if not rs.success:
            return Prediction(task=task, summary=summary, plan=plan)
        right_solution = refined
        motion, report = joined(right_solution.x)
    r_start, r_end = end_states(right.basis, right.control_points(right_solution.x))
    jumps = np.abs(np.stack([r_start[1] - end[1], start[1] - r_end[1]])).max(axis=0)
    body = np.array(symmetry_dofs())
    summary.extra["junction_velocity_jump"] = {
        "largest_rad_s": float(jumps.max()), "dof": DOF_NAMES[int(jumps.argmax())],
        "largest_without_arms_rad_s": float(jumps[body].max()), "dof_without_arms": DOF_NAMES[int(body[jumps[body].argmax()])]}
    if not report.passed:
        summary = dataclasses.replace(summary, success=False,
                                      message="IPOPT converged but the physics audit fails: " + report.failure_reason())
        return Prediction(task=task, summary=summary, plan=plan, audit=report,
                          motion=dataclasses.replace(motion, summary=summary))
    _store(cache, left, left_solution)
    if not added:  # a refined step lies on another grid than its problem's
        _store(cache, right, right_solution)
    return Prediction(task=task, summary=summary, motion=motion, plan=plan, audit=report)
