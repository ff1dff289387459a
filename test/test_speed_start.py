"""A straight stride at another speed starts from the stored solution at the nearest speed, mapped at the same
stride phase (solver/speed_start.py, solution_cache.load_nearest_speed, solver/ipopt.py MappedStart)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from jog_prediction.formulation.settings import FormulationSettings
from jog_prediction.formulation.step import StepBoundary
from jog_prediction.formulation.stride import build_stride_problem, plan_reference
from jog_prediction.gait.feet import FootLayout
from jog_prediction.gait.plan import make_gait_plan
from jog_prediction.model import Loads, build_human_model
from jog_prediction.model.joints import DOF_INDEX, NDOF
from jog_prediction.reference import load_reference_stride
from jog_prediction.solver.ipopt import EXACT_CONTINUATION, MappedStart, solve_stride
from jog_prediction.solver.solution_cache import SolutionCache, WarmStart, speed_family_key
from jog_prediction.solver.speed_start import mapped_guess, reference_deviation

SMALL = {"nodes": 4, "control_points": 9, "kinematic_rate_hz": 50.0}
KNEE = DOF_INDEX["LeftKnee_ExtensionFlexion"]


def _problem(speed_mps: float = 2.0, backpack_kg: float = 0.0, path: str = "straight", **overrides):
    human = build_human_model(loads=Loads(backpack_kg=backpack_kg))
    plan = make_gait_plan(speed_mps=speed_mps, path=path, foot_layout=FootLayout.from_model(human))
    ref = load_reference_stride(human)
    settings = FormulationSettings.load(overrides=SMALL | overrides)
    if path != "straight":
        settings = settings.on_curve()
    return build_stride_problem(human, plan, plan_reference(ref, plan, settings), ref.tracked, settings)


@pytest.fixture(scope="module")
def base():
    return _problem()


@pytest.fixture(scope="module")
def fast():
    return _problem(speed_mps=2.2)


def _bent_knee(problem, radians: float) -> np.ndarray:
    """The problem's initial guess with the left knee's control points moved by ``radians``."""
    x = problem.x0.copy()
    n = problem.basis.n_ctrl
    x[KNEE * n:(KNEE + 1) * n] += radians
    return x


def test_the_deviation_from_the_reference_carries_over_at_the_same_phase(base, fast):
    # the spline's partition of unity: control points moved by c move q by c at every time
    dev = reference_deviation(base, _bent_knee(base, 0.1))
    assert dev.shape == (base.tracking_times.size, NDOF)
    own = reference_deviation(base, base.x0)  # the guess's own fit error
    np.testing.assert_allclose(dev[:, KNEE] - own[:, KNEE], 0.1, atol=1e-9)
    np.testing.assert_allclose(np.delete(dev - own, KNEE, axis=1), 0.0, atol=1e-9)
    # the same phases at the other speed: its reference plus that deviation, fitted again
    np.testing.assert_allclose(fast.tracking_times / fast.basis.duration_s, base.tracking_times / base.basis.duration_s,
                               rtol=0, atol=1e-12)
    moved = mapped_guess(fast, dev) - fast.x0
    n = fast.basis.n_ctrl
    knee = moved[KNEE * n:(KNEE + 1) * n]
    assert knee.mean() == pytest.approx(0.1, abs=0.02) and np.ptp(knee) < 0.05
    others = np.delete(moved.reshape(NDOF, n), KNEE, axis=0)
    assert np.abs(others.mean(axis=1)).max() < 0.02  # only the guess's fit error moves them
    # another spline (other phases) has no such start
    assert mapped_guess(_problem(speed_mps=2.2, control_points=10), dev) is None


def test_a_stride_at_another_speed_finds_the_stored_solution_at_the_nearest_speed(base, fast, tmp_path):
    cache = SolutionCache(tmp_path)
    assert cache.load_nearest_speed(fast) is None
    slow_x, quick_x = _bent_knee(base, 0.05), None
    cache.store(base, WarmStart(slow_x, np.zeros(3), np.zeros(5)))
    quick = _problem(speed_mps=2.6)
    quick_x = _bent_knee(quick, -0.05)
    cache.store(quick, WarmStart(quick_x, np.zeros(3), np.zeros(5)))
    assert speed_family_key(fast) == speed_family_key(base) == speed_family_key(quick)
    assert cache.load(fast) is None and cache.load_nearest(fast) is None  # another NLP: no primal-dual start
    got = cache.load_nearest_speed(fast)  # 2.0 is nearer than 2.6
    assert got.speed_mps == 2.0 and got.origin == f"2 m/s, step length {base.plan.step_length_m:.4g} m"
    np.testing.assert_array_equal(got.deviation, reference_deviation(base, slow_x))
    assert cache.load_nearest_speed(_problem(speed_mps=2.5)).speed_mps == 2.6
    # other loads, another spline, a curve: no start from these
    assert cache.load_nearest_speed(_problem(speed_mps=2.2, backpack_kg=18.14)) is None
    assert cache.load_nearest_speed(_problem(speed_mps=2.2, control_points=10)) is None
    assert cache.load_nearest_speed(_problem(speed_mps=2.2, path="cw")) is None
    # a file stored before speed starts existed is skipped, not an error
    np.savez(tmp_path / "stride_old.npz", x=slow_x, lam_x=np.zeros(3), lam_g=np.zeros(5))
    assert cache.load_nearest_speed(fast).speed_mps == 2.0


def test_a_step_has_no_start_from_another_speed(tmp_path):
    human = build_human_model()
    plan = make_gait_plan(formulation="step", step="left", foot_layout=FootLayout.from_model(human))
    ref = load_reference_stride(human)
    settings = FormulationSettings.load(overrides=SMALL)
    step = build_stride_problem(human, plan, plan_reference(ref, plan, settings), ref.tracked, settings,
                                StepBoundary("left"))
    assert mapped_guess(step, np.zeros_like(step.tracking_reference)) is None
    assert SolutionCache(tmp_path).load_nearest_speed(step) is None


def _first_stage_only(problem):
    """The small problem solved by its first stage alone (kinematic rows, tracking; ~10 s of IPOPT): its full
    staged solve takes minutes here. What a mapped start does is the same for any last stage; the full stride's
    is measured, and audited, by bench/replan.py."""
    return dataclasses.replace(problem, settings=dataclasses.replace(problem.settings,
                                                                     stages=problem.settings.stages[:1]))


def test_the_mapped_start_runs_the_last_stage_alone_with_ipopt(base, fast):
    """Real IPOPT on a small stride: the 2 m/s solve, then 2.2 m/s from its mapped solution."""
    base, fast = _first_stage_only(base), _first_stage_only(fast)
    first = solve_stride(base)
    assert first.summary.success, first.summary.message
    x = mapped_guess(fast, reference_deviation(base, first.x))
    sol = solve_stride(fast, mapped=MappedStart(x, "2 m/s, step length 0.6974 m"))
    assert sol.summary.success, sol.summary.message
    last = fast.settings.stages[-1].name
    names = [st.name for st in sol.summary.stages]
    assert names[0] == last + " (from the cached solution at 2 m/s, step length 0.6974 m, mapped)"
    assert names[1:] in ([], [names[0] + EXACT_CONTINUATION])  # a Gauss-Newton stall goes on with the exact one
    assert sol.summary.extra["cached_start"] == "used"
    assert sol.summary.extra["cached_start_mapped_from"] == "2 m/s, step length 0.6974 m"
    assert sol.final is not None and sol.summary.constraint_violation <= 1e-3
    with pytest.raises(ValueError, match="control point values"):
        solve_stride(fast, mapped=MappedStart(x[:-1], "2 m/s"))


def test_a_mapped_start_that_does_not_converge_gives_way_to_the_staged_solve(base, fast):
    fast = _first_stage_only(fast)
    ipopt = dict(fast.settings.ipopt) | {"max_iter": 2}
    capped = dataclasses.replace(fast, settings=dataclasses.replace(
        fast.settings, ipopt=tuple(sorted(ipopt.items())), cached_start_max_iter=1, gauss_newton_stall_window=0))
    sol = solve_stride(capped, mapped=MappedStart(fast.x0.copy(), "2 m/s"))
    names = [st.name for st in sol.summary.stages]
    mapped = fast.settings.stages[-1].name + " (from the cached solution at 2 m/s, mapped)"
    # the mapped stage at max_iter, its exact continuation at its limit, then the staged solve (here: the same
    # stage from the reference)
    assert names[:3] == [mapped, mapped + EXACT_CONTINUATION, fast.settings.stages[0].name]
    assert sol.summary.extra["cached_start"] == "failed (Maximum_Iterations_Exceeded); solved from the reference"
    assert sol.summary.iterations == sum(st.iterations for st in sol.summary.stages)
    assert not sol.summary.success  # the staged solve has the same two iterations a stage


def test_the_pipeline_starts_a_new_speed_from_the_nearest_one_and_solves_again_when_the_audit_fails(monkeypatch,
                                                                                                   tmp_path):
    """pipeline.predict at 2.2 m/s with the 2 m/s task stored: the mapped start first; its motion failing the audit,
    the solve from the reference (as after a cached start). IPOPT is replaced by a stand-in that returns the start
    it was given (the reference's fit, or the mapped one: both fail the real audit, which runs on its samples)."""
    from jog_msgs_py.task import load_task, thesis_task_path
    from jog_prediction import pipeline
    from jog_prediction.motion import SolveStage, SolveSummary
    from jog_prediction.solver.ipopt import StrideSolution

    _, _, slow = pipeline._problem_for(load_task(str(thesis_task_path()), ["id=slow"]))
    cache = SolutionCache(tmp_path)
    cache.store(slow, WarmStart(slow.x0.copy(), np.zeros(1), np.zeros(1)))
    calls = []

    def stand_in(problem, progress=None, max_wall_time_s=None, warm=None, refine=None, mapped=None):
        stage = SolveStage("stand-in", {"tracking": 0.5, "effort": 0.5}, True, "Solve_Succeeded", 1, 1.0, 0.0, 0.0)
        if refine is not None:  # the between-node refinement: the same point again
            return StrideSolution(refine.x.copy(), SolveSummary("", True, "", {}, 0.0, 1, 1.0, (stage,), extra={}))
        assert warm is None  # another speed: no primal-dual start
        calls.append((problem, mapped))
        summary = SolveSummary("", True, "", {"tracking": 0.0, "effort": 0.0}, 0.0, 1, 1.0, (stage,),
                               extra={"cached_start": "none" if mapped is None else "used"})
        return StrideSolution((problem.x0 if mapped is None else mapped.x).copy(), summary)

    monkeypatch.setattr(pipeline, "solve_stride", stand_in)
    task = load_task(str(thesis_task_path()), ["id=fast", "speed_mps=2.2"])
    result = pipeline.predict(task, cache=cache)
    assert [m is None for _, m in calls] == [False, True]
    fast, mapped = calls[0]
    assert mapped.origin == f"2 m/s, step length {slow.plan.step_length_m:.4g} m"
    np.testing.assert_array_equal(mapped.x, mapped_guess(fast, reference_deviation(slow, slow.x0)))
    assert fast.plan.speed_mps == 2.2 and not np.array_equal(mapped.x, fast.x0)
    assert not result.success and "the physics audit fails" in result.summary.message
    assert result.summary.extra["cached_start"].startswith("its solution failed the audit (")
    assert len(list(tmp_path.glob("stride_*.npz"))) == 1  # a failed task stores nothing
