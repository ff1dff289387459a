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

from jog_msgs_py.task import JogTask

from .analysis.audit import AuditReport, audit_motion
from .formulation.settings import FormulationSettings
from .formulation.stride import StrideProblem, build_stride_problem, plan_reference
from .gait.feet import FootLayout
from .gait.plan import GaitPlan, make_gait_plan
from .model.builder import HumanModel, Loads, Subject, build_human_model
from .motion import Motion, SolveSummary
from .reference import load_reference_stride
from .solver.ipopt import ProgressFn, load_ipopt_plugin, sample_motion, solve_stride
from .solver.nlp import prepare_derivatives
from .solver.solution_cache import SolutionCache

SUPPORTED = {"formulation": ("stride",), "path": ("straight", "cw", "ccw")}


@dataclass(frozen=True)
class Prediction:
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
    """The model of a subject with loads, kept for the next tasks (0.07 s a build; the node functions built
    from it are kept by the same object: formulation/stride.py)."""
    return build_human_model(subject, loads)


def _problem_for(task: JogTask) -> tuple[HumanModel, GaitPlan, StrideProblem]:
    human = _human_model(Subject(task.subject.stature_m, task.subject.mass_kg, task.subject.sex),
                         Loads(backpack_kg=task.loads.backpack_kg, left_hand_kg=task.loads.left_hand_kg))
    plan = make_gait_plan(**task.gait_plan_kwargs(), foot_layout=FootLayout.from_model(human))
    reference = load_reference_stride(human)
    settings = FormulationSettings.load(overrides={"control_points": task.solver.control_points,
                                                   "nodes": task.solver.nodes})
    ipopt = dict(settings.ipopt)
    ipopt["tol"] = task.solver.tolerance
    ipopt["constr_viol_tol"] = min(float(ipopt.get("constr_viol_tol", task.solver.tolerance)), task.solver.tolerance)
    settings = dataclasses.replace(settings, ipopt=tuple(sorted(ipopt.items())), max_wall_time_s=task.solver.max_time_s)
    problem = build_stride_problem(human, plan, plan_reference(reference, plan, settings), reference.tracked, settings)
    return human, plan, problem


def warm_up(task: JogTask) -> float:
    """Prepare, without solving, what a solve of ``task`` and of tasks with its subject and loads first builds:
    IPOPT's plugin, the model, the node functions and their derivatives (the same for every stage's grid).
    Returns the seconds it took. The node calls it at start-up, so that its first request pays for the solve
    alone."""
    started = time.perf_counter()
    load_ipopt_plugin()
    _, _, problem = _problem_for(task)
    prepare_derivatives(problem)
    return time.perf_counter() - started


def predict(task: JogTask, progress: ProgressFn | None = None, sample_rate_hz: float | None = None,
            cache: SolutionCache | None | bool = True) -> Prediction:
    """Plan, solve, sample at ``sample_rate_hz`` (default config/solver.yaml) and audit those samples.

    ``cache``: where earlier solutions are kept (True: the default place, ``solver/solution_cache.py``;
    False/None: none). A task solved before starts its last stage from that solution; a solution that
    passes the audit is stored."""
    if cache is True:
        cache = SolutionCache()
    elif cache is False:
        cache = None
    started = time.perf_counter()
    for field_name, allowed in SUPPORTED.items():
        value = getattr(task, field_name)
        if value not in allowed:
            return _failure(task, f"{field_name} {value!r} is not implemented yet (supported: {', '.join(allowed)})",
                            started)
    human, plan, problem = _problem_for(task)
    warm = None
    if cache is not None:
        warm = cache.load(problem) or cache.load_nearest(problem)
    solution = solve_stride(problem, progress, max_wall_time_s=task.solver.max_time_s, warm=warm)
    summary = dataclasses.replace(solution.summary, task_id=task.id,
                                  extra={**solution.summary.extra, "step_length_m": plan.step_length_m,
                                         "stride_time_s": plan.stride_time_s, "speed_mps": plan.speed_mps})
    if not summary.success:
        return Prediction(task=task, summary=summary, plan=plan)
    motion = sample_motion(problem, solution.x, summary, task.id, rate_hz=sample_rate_hz)
    report = audit_motion(motion, periodicity="stride")
    if not report.passed:
        summary = dataclasses.replace(summary, success=False, message="IPOPT converged but the physics audit fails: " + report.failure_reason())
        return Prediction(task=task, summary=summary, plan=plan, audit=report)
    motion = dataclasses.replace(motion, summary=summary)
    if cache is not None and solution.final is not None:
        try:
            cache.store(problem, solution.final)
        except OSError:
            pass  # a read-only or full disk costs the next solve its head start, not this result
    return Prediction(task=task, summary=summary, motion=motion, plan=plan, audit=report)
