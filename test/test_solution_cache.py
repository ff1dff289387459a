"""The solution cache: keys that change with the problem and only with it, atomic round trips."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from jog_prediction.formulation.settings import FormulationSettings
from jog_prediction.formulation.stride import build_stride_problem, plan_reference
from jog_prediction.gait.feet import FootLayout
from jog_prediction.gait.plan import make_gait_plan
from jog_prediction.model import Loads, build_human_model
from jog_prediction.reference import load_reference_stride
from jog_prediction.solver.solution_cache import SolutionCache, WarmStart, cache_root, problem_key, structure_key


def _problem(backpack_kg: float = 0.0, speed_mps: float = 2.0, subject=None, **overrides):
    human = build_human_model(subject, loads=Loads(backpack_kg=backpack_kg))
    plan = make_gait_plan(speed_mps=speed_mps, foot_layout=FootLayout.from_model(human))
    ref = load_reference_stride(human)
    settings = FormulationSettings.load(overrides={"nodes": 4, "control_points": 9, "kinematic_rate_hz": 50.0,
                                                   **overrides})
    return build_stride_problem(human, plan, plan_reference(ref, plan, settings), ref.tracked, settings)


@pytest.fixture(scope="module")
def base():
    return _problem()


def test_the_key_follows_the_problem_not_the_time_limit(base):
    assert problem_key(_problem()) == problem_key(base)
    assert problem_key(dataclasses.replace(base, settings=dataclasses.replace(base.settings,
                                                                              max_wall_time_s=5.0))) == problem_key(base)
    # nor the options of a start from the cache (solver/ipopt.py _for_cached_start): the same NLP
    assert problem_key(dataclasses.replace(base, settings=dataclasses.replace(
        base.settings, cached_start_max_iter=7, cached_start_effort_hessian="gauss_newton", cached_start_mu_init=1e-2,
        cached_start_near_violation=0.5, cached_start_perturb_dec_fact=0.5))) == problem_key(base)
    others = [_problem(backpack_kg=18.14), _problem(speed_mps=2.2), _problem(nodes=5),
              dataclasses.replace(base, settings=dataclasses.replace(base.settings,
                                                                     torque_margin=base.settings.torque_margin + 0.02))]
    keys = {problem_key(p) for p in others}
    assert problem_key(base) not in keys and len(keys) == len(others)


def test_store_then_load_returns_the_same_point_and_bad_files_are_ignored(base, tmp_path):
    cache = SolutionCache(tmp_path)
    assert cache.load(base) is None
    rng = np.random.default_rng(0)
    warm = WarmStart(rng.normal(size=12), rng.normal(size=12), rng.normal(size=30))
    path = cache.store(base, warm)
    assert path.parent == tmp_path and not list(tmp_path.glob("*.tmp"))
    got = cache.load(base)
    for a, b in ((got.x, warm.x), (got.lam_x, warm.lam_x), (got.lam_g, warm.lam_g)):
        np.testing.assert_array_equal(a, b)
    assert cache.load(_problem(backpack_kg=18.14)) is None
    path.write_bytes(b"not a zip file")
    assert cache.load(base) is None


def test_the_default_place_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("JOG_PREDICTION_CACHE", str(tmp_path))
    assert cache_root() == tmp_path / "solutions"
    assert SolutionCache().root == tmp_path / "solutions"


def test_a_task_with_other_loads_starts_from_the_nearest_stored_loads(base, tmp_path):
    cache = SolutionCache(tmp_path)
    rng = np.random.default_rng(2)
    unloaded = WarmStart(rng.normal(size=12), rng.normal(size=12), rng.normal(size=30))
    heavy = WarmStart(rng.normal(size=12), rng.normal(size=12), rng.normal(size=30))
    cache.store(base, unloaded)
    cache.store(_problem(backpack_kg=36.29), heavy)
    target = _problem(backpack_kg=10.0)
    assert structure_key(target) == structure_key(base) and problem_key(target) != problem_key(base)
    assert cache.load(target) is None  # not solved before ...
    got = cache.load_nearest(target)  # ... but 0 kg is nearer than 36.29 kg
    np.testing.assert_array_equal(got.x, unloaded.x)
    assert got.origin == "backpack 0 kg, left hand 0 kg"
    got = cache.load_nearest(_problem(backpack_kg=30.0))
    np.testing.assert_array_equal(got.lam_g, heavy.lam_g)
    assert "36.29" in got.origin
    # another speed or grid is another problem layout: no start from these
    assert structure_key(_problem(speed_mps=2.2)) != structure_key(base)
    assert cache.load_nearest(_problem(speed_mps=2.2)) is None
    assert cache.load_nearest(_problem(nodes=5)) is None
    # a file of the old format (no structure) is skipped, not an error
    np.savez(tmp_path / "stride_old.npz", x=unloaded.x, lam_x=unloaded.lam_x, lam_g=unloaded.lam_g)
    assert cache.load_nearest(target) is not None



def test_a_subject_of_another_body_mass_or_strength_starts_from_the_nearest_stored_masses(base, tmp_path):
    """The subject's mass and strength are parameters of the node functions like the loads: the same variables,
    rows and grid, so a stored solution of another body mass or strength (the same stature and sex) is a start,
    the nearest in loads plus body mass first, then in strength; another stature is another problem."""
    from jog_prediction.model import Subject

    cache = SolutionCache(tmp_path)
    rng = np.random.default_rng(4)
    points = [WarmStart(rng.normal(size=12), rng.normal(size=12), rng.normal(size=30)) for _ in range(3)]
    cache.store(base, points[0])  # 83.26 kg, strength 1
    cache.store(_problem(subject=Subject(mass_kg=100.0)), points[1])
    cache.store(_problem(subject=Subject(strength_scale=1.5)), points[2])
    heavier = _problem(subject=Subject(mass_kg=91.6))
    assert structure_key(heavier) == structure_key(base) and problem_key(heavier) != problem_key(base)
    got = cache.load_nearest(heavier)  # 8.3 kg from the stored 83.26 kg subjects, 8.4 kg from the 100 kg one
    np.testing.assert_array_equal(got.x, points[0].x)
    assert got.origin == "backpack 0 kg, left hand 0 kg, body mass 83.26 kg"
    got = cache.load_nearest(_problem(subject=Subject(mass_kg=95.0)))
    np.testing.assert_array_equal(got.x, points[1].x)
    got = cache.load_nearest(_problem(subject=Subject(strength_scale=1.4)))  # the same mass: the nearest strength
    np.testing.assert_array_equal(got.x, points[2].x)
    assert got.origin == "backpack 0 kg, left hand 0 kg, strength x 1.5"
    # a 10 kg backpack on the 83.26 kg subject is nearer the stored subject without it than a 100 kg subject
    got = cache.load_nearest(_problem(backpack_kg=10.0, subject=Subject(mass_kg=85.0)))
    np.testing.assert_array_equal(got.x, points[0].x)
    assert structure_key(_problem(subject=Subject(stature_m=1.7))) != structure_key(base)
    assert structure_key(_problem(subject=Subject(sex="female"))) != structure_key(base)
    assert cache.load_nearest(_problem(subject=Subject(stature_m=1.7))) is None


def test_the_look_ups_read_each_stored_file_once_and_follow_its_changes(base, tmp_path, monkeypatch):
    from jog_prediction.solver import solution_cache

    read = []
    real = solution_cache._read_header
    monkeypatch.setattr(solution_cache, "_read_header", lambda path: read.append(path) or real(path))
    cache = SolutionCache(tmp_path)
    rng = np.random.default_rng(3)
    first, second = (WarmStart(rng.normal(size=12), rng.normal(size=12), rng.normal(size=30)) for _ in range(2))
    cache.store(base, first)
    heavy_path = cache.store(_problem(backpack_kg=36.29), first)
    target = _problem(backpack_kg=30.0)
    assert SolutionCache(tmp_path).index() == 2 and len(read) == 2  # what the node's warm-up reads
    assert "36.29" in cache.load_nearest(target).origin and len(read) == 2
    for _ in range(3):  # later look-ups, of either kind and by other instances, list and stat only
        SolutionCache(tmp_path).load_nearest(target)
        SolutionCache(tmp_path).load_nearest_speed(_problem(speed_mps=2.2))
    assert len(read) == 2
    heavy_path.unlink()  # a removed file is no longer a start
    assert cache.load_nearest(target).origin == "backpack 0 kg, left hand 0 kg" and len(read) == 2
    cache.store(base, second)  # stored again: read again, and its new point is the one returned
    np.testing.assert_array_equal(cache.load_nearest(target).x, second.x)
    assert len(read) == 3
    # a file gone after its header was read gives way to the next nearest
    listed = cache._headers()
    gone = dataclasses.replace(listed[0][1], loads_kg=(30.0, 0.0))
    monkeypatch.setattr(SolutionCache, "_headers", lambda self: listed + [(tmp_path / "stride_gone.npz", gone)])
    np.testing.assert_array_equal(cache.load_nearest(target).x, second.x)

@pytest.mark.parametrize("first_start", ["used", "none"])
def test_a_cached_start_whose_motion_fails_the_audit_is_solved_again_from_the_reference(monkeypatch, tmp_path,
                                                                                      first_start):
    """pipeline.predict: a start from a cached solution can converge to a local solution whose torques or centre of
    pressure leave their limits between the nodes; the staged solve from the reference then decides. A solve from
    the reference whose motion fails is not repeated. IPOPT is replaced by a stand-in that returns the problem's
    initial guess (the reference fit: it fails the real audit, which runs on its samples) and says how it started."""
    from jog_msgs_py.task import load_task, thesis_task_path
    from jog_prediction import pipeline
    from jog_prediction.motion import SolveStage, SolveSummary
    from jog_prediction.solver.ipopt import StrideSolution

    calls = []

    def stand_in(problem, progress=None, max_wall_time_s=None, warm=None, refine=None):
        if refine is not None:  # the between-node refinement (its own test below): the same point again
            return StrideSolution(refine.x.copy(), SolveSummary("", True, "", {}, 0.0, 0, 0.0, (), extra={}))
        calls.append({"warm": warm is not None, "time": max_wall_time_s})
        how = first_start if len(calls) == 1 else "none"
        stage = SolveStage(f"stand-in {len(calls)}", {"tracking": 0.5, "effort": 0.5}, True, "Solve_Succeeded",
                           10 * len(calls), 1.0, 0.0, 0.0)
        summary = SolveSummary("", True, "", {"tracking": 0.0, "effort": 0.0}, 0.0, stage.iterations, 1.0, (stage,),
                               extra={"cached_start": how})
        return StrideSolution(problem.x0.copy(), summary)

    monkeypatch.setattr(pipeline, "solve_stride", stand_in)
    task = load_task(str(thesis_task_path()), ["id=fallback"])
    result = pipeline.predict(task, cache=SolutionCache(tmp_path))
    assert not result.success and "the physics audit fails" in result.summary.message
    if first_start == "none":
        assert len(calls) == 1
        return
    assert len(calls) == 2 and calls[1]["warm"] is False and 0.0 < calls[1]["time"] <= task.solver.max_time_s
    s = result.summary
    assert s.extra["cached_start"].startswith("its solution failed the audit (")
    assert s.extra["cached_start"].endswith("; solved from the reference")
    assert [st.name for st in s.stages] == ["stand-in 1", "stand-in 2"] and s.iterations == 30
    assert s.wall_time_s == pytest.approx(2.0)


@pytest.mark.parametrize("refinement", ["passes", "fails its audit", "does not solve"])
def test_a_cached_start_whose_limits_fail_between_the_nodes_is_refined_before_it_is_solved_from_the_reference(
        monkeypatch, tmp_path, refinement):
    """pipeline.predict: a cached start's solution that fails the audit between the nodes gets the between-node
    refinements first, from that solution (a node where the limit fails, ~10 iterations); only where they do not
    mend it (its audit still fails, or its solve fails) is the task solved from the reference, which gets its own
    refinements. IPOPT is replaced by a stand-in that returns the reference fit, and the audit by the real one
    except after the refinement of the cached solution, where it passes (``refinement`` "passes")."""
    from jog_msgs_py.task import load_task, thesis_task_path
    from jog_prediction import pipeline
    from jog_prediction.analysis import audit_motion
    from jog_prediction.motion import SolveStage, SolveSummary
    from jog_prediction.solver.ipopt import StrideSolution

    calls = []

    def stand_in(problem, progress=None, max_wall_time_s=None, warm=None, refine=None):
        calls.append("refine" if refine is not None else "warm" if warm is not None else "reference")
        ok = not (refinement == "does not solve" and calls == ["warm", "refine"])
        stage = SolveStage(f"stand-in {len(calls)}", {"tracking": 0.5, "effort": 0.5}, ok,
                           "Solve_Succeeded" if ok else "Infeasible_Problem_Detected", 10, 1.0, 0.0, 0.0)
        summary = SolveSummary("", ok, "" if ok else "Infeasible_Problem_Detected", {"tracking": 0.0, "effort": 0.0},
                               0.0, 10, 1.0, (stage,), extra={"cached_start": "used" if calls == ["warm"] else "none"})
        return StrideSolution((problem.x0 if refine is None else refine.x).copy(), summary)

    class Passed:
        passed, checks = True, ()

    def audit(motion, periodicity):
        if refinement == "passes" and calls == ["warm", "refine"]:
            return Passed()
        return audit_motion(motion, periodicity=periodicity)

    monkeypatch.setattr(pipeline, "solve_stride", stand_in)
    monkeypatch.setattr(pipeline, "audit_motion", audit)
    monkeypatch.setattr(pipeline, "_solve", lambda problem, progress, max_time_s, cache, unloaded=None: stand_in(
        problem, progress, max_time_s, warm=True))
    task = load_task(str(thesis_task_path()), ["id=cached_refined"])
    result = pipeline.predict(task, cache=SolutionCache(tmp_path))
    s = result.summary
    if refinement == "passes":
        assert result.success and calls == ["warm", "refine"]
        assert s.extra["cached_start"] == "used" and s.extra["refined"].startswith("the audit failed (")
        assert s.iterations == 20 and [st.name for st in s.stages] == ["stand-in 1", "stand-in 2"]
        assert not list(tmp_path.glob("stride_*.npz"))  # a refined solution lies on another grid: not stored
        return
    # the cached solution refined (its nodes), then the solve from the reference and its own refinements
    # (the stand-in's refinement returns its start, which fails at the same times: no second refinement)
    assert calls[:3] == ["warm", "refine", "reference"] and set(calls[3:]) <= {"refine"}
    assert not result.success and "the physics audit fails" in s.message
    why = "its refinement failed (Infeasible_Problem_Detected)" if refinement == "does not solve" else \
        "its solution failed the audit ("
    assert s.extra["cached_start"].startswith(why) and s.extra["cached_start"].endswith("; solved from the reference")
    assert s.iterations == 10 * len(calls)


def test_a_stride_whose_limits_fail_between_the_nodes_is_solved_again_with_nodes_there(monkeypatch, tmp_path):
    """pipeline.predict: where the audit of a converged stride finds a limit exceeded between the nodes, the last
    stage runs again from that solution with a dynamic node at each failing check's worst sample, at most
    between_node_refinements times, while new times come up; the summary counts every run. IPOPT is replaced by a
    stand-in: the first solve returns the reference fit (which fails the real audit), each refinement a point
    that fails elsewhere, the last the first solve's point again."""
    from jog_msgs_py.task import load_task, thesis_task_path
    from jog_prediction import pipeline
    from jog_prediction.analysis import audit_motion
    from jog_prediction.motion import SolveStage, SolveSummary
    from jog_prediction.solver.ipopt import StrideSolution, sample_motion

    calls = []

    def stand_in(problem, progress=None, max_wall_time_s=None, warm=None, refine=None):
        calls.append(refine)
        stage = SolveStage(f"stand-in {len(calls)}", {"tracking": 0.5, "effort": 0.5}, True, "Solve_Succeeded",
                           10, 1.0, 0.0, 0.0)
        summary = SolveSummary("", True, "", {"tracking": 0.0, "effort": 0.0}, 0.0, 10, 1.0, (stage,),
                               extra={"cached_start": "none"})
        x = problem.x0.copy()
        if len(calls) == 2:  # another point, whose audit fails elsewhere
            x[:problem.basis.n_ctrl] += 0.05  # the first DOF (GT1): forward position
            x = x * 1.02
        return StrideSolution(x, summary)

    monkeypatch.setattr(pipeline, "solve_stride", stand_in)
    task = load_task(str(thesis_task_path()), ["id=refine"])
    _, _, problem = pipeline._problem_for(task)
    assert problem.settings.between_node_refinements == 2

    def worst(x):
        rep = audit_motion(sample_motion(problem, x, SolveSummary("", True, "", {}, 0.0, 0, 0.0, ()), "x"),
                           periodicity="stride")
        return sorted({round(float(c.where), 4) for c in rep.checks if not c.passed and np.isfinite(c.where)})

    first = worst(problem.x0)
    x2 = problem.x0.copy()
    x2[:problem.basis.n_ctrl] += 0.05
    second = worst(x2 * 1.02)
    assert first and set(second) - set(first), "the stand-in's points must fail at other times"
    result = pipeline.predict(task, cache=SolutionCache(tmp_path))
    assert not result.success and "the physics audit fails" in result.summary.message
    assert calls[0] is None and len(calls) == 3
    assert np.array_equal(calls[1].x, problem.x0) and list(calls[1].times_s) == first
    assert list(calls[2].times_s) == sorted(set(first) | set(second)) and np.array_equal(calls[2].x, x2 * 1.02)
    s = result.summary
    assert [st.name for st in s.stages] == ["stand-in 1", "stand-in 2", "stand-in 3"] and s.iterations == 30
    assert s.wall_time_s == pytest.approx(3.0)
    assert s.extra["refined"].startswith("the audit failed (") and s.extra["cached_start"] == "none"


@pytest.mark.parametrize("unloaded", ["solves", "fails", "is cancelled"])
def test_a_loaded_stride_with_nothing_stored_solves_its_task_without_loads_first(monkeypatch, tmp_path, unloaded):
    """pipeline._solve_unloaded_first: a loaded stride whose cache holds nothing to start from solves the same task
    without its loads first, stores that where its motion passes the audit, and starts from it as from a cached
    solution; where the unloaded task does not solve, the loaded one solves from the reference; a cancel during the
    first ends both. One summary counts both. IPOPT is replaced by a stand-in (the control points of the problem's
    initial guess) and the audit by one that passes: this is the order of the solves, not their physics
    (test_loads.py solves)."""
    from jog_msgs_py.task import load_task, thesis_task_path
    from jog_prediction import pipeline
    from jog_prediction.motion import SolveStage, SolveSummary
    from jog_prediction.solver.ipopt import Progress, StrideSolution

    calls, seen = [], []

    def stand_in(problem, progress=None, max_wall_time_s=None, warm=None, refine=None, mapped=None):
        calls.append({"loads": tuple(problem.human.loads.__dict__.values()), "warm": warm, "time": max_wall_time_s})
        stop = progress is not None and progress(Progress("last", 0, 1.0, 0.0, 0.0))
        ok = not stop and (unloaded == "solves" or len(calls) > 1)
        status = "Solve_Succeeded" if ok else "cancelled (User_Requested_Stop)" if stop else "Infeasible_Problem_Detected"
        stage = SolveStage(f"stand-in {len(calls)}", {"tracking": 0.5, "effort": 0.5}, ok, status, 10 * len(calls),
                           1.0, 0.0, 0.0)
        summary = SolveSummary("", ok, "" if ok else status, {"tracking": 0.0, "effort": 0.0}, 0.0, stage.iterations,
                               1.0, (stage,), extra={"cached_start": "used" if warm else "none"})
        x = problem.x0.copy()
        final = WarmStart(np.concatenate([x, np.zeros(3)]), np.zeros(x.size + 3), np.zeros(5)) if ok else None
        return StrideSolution(x, summary, final=final)

    class Passed:
        passed, checks = True, ()

    def progress(p):
        seen.append(p.stage)
        return unloaded == "is cancelled"

    monkeypatch.setattr(pipeline, "solve_stride", stand_in)
    monkeypatch.setattr(pipeline, "audit_motion", lambda motion, periodicity: Passed())
    cache = SolutionCache(tmp_path)
    task = load_task(str(thesis_task_path()), ["id=loaded_first", "loads.backpack_kg=18.14"])
    result = pipeline.predict(task, progress, cache=cache)
    assert seen[0] == pipeline.UNLOADED + "last"
    s = result.summary
    if unloaded == "is cancelled":
        assert not result.success and len(calls) == 1 and cache.index() == 0
        assert s.message == "the task without its loads (solved first): cancelled (User_Requested_Stop)"
        return
    assert result.success and seen == [pipeline.UNLOADED + "last", "last"]
    assert [c["loads"] for c in calls] == [(0.0, 0.0), (18.14, 0.0)]
    assert calls[0]["warm"] is None and 0.0 < calls[1]["time"] <= task.solver.max_time_s
    assert [st.name for st in s.stages] == [pipeline.UNLOADED + "stand-in 1", "stand-in 2"]
    assert s.iterations == 30 and s.wall_time_s == pytest.approx(2.0)
    if unloaded == "solves":
        warm = calls[1]["warm"]
        assert warm is not None and not warm.stored and warm.origin.startswith("backpack 0 kg, left hand 0 kg: 10 it")
        assert s.extra["unloaded_first"] == "solved first: 10 iterations, 1.0 s"
        assert cache.index() == 2  # both tasks' solutions stored
    else:
        assert calls[1]["warm"] is None
        assert s.extra["unloaded_first"].startswith("failed (Infeasible_Problem_Detected); solved from the reference")
        assert cache.index() == 1  # the loaded one
    # the next loaded task starts from what is stored, and without the option nothing else runs before it
    calls.clear()
    pipeline.predict(load_task(str(thesis_task_path()), ["id=loaded_next", "loads.backpack_kg=20"]), cache=cache)
    assert [c["loads"] for c in calls] == [(20.0, 0.0)] and calls[0]["warm"] is not None
    calls.clear()
    pipeline.predict(task, cache=None, unloaded_first=False)
    assert [c["loads"] for c in calls] == [(18.14, 0.0)] and calls[0]["warm"] is None
