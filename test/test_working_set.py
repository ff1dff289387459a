"""A stage's working set (solver/working_set.py): the torque rows far inside their bounds at a cached start are left
out of IPOPT's problem, checked at its solution and put back where broken. The rules on made-up rows, then real
IPOPT runs of the thesis stride from the session's stored solution, each checked against every row it bounds."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from jog_msgs_py.task import load_task, thesis_task_path
from jog_prediction import pipeline
from jog_prediction.formulation.settings import FormulationSettings
from jog_prediction.formulation.stride import with_nodes
from jog_prediction.solver import working_set as ws_module
from jog_prediction.solver.ipopt import solve_stride
from jog_prediction.solver.nlp import StrideNLP
from jog_prediction.solver.solution_cache import SolutionCache
from jog_prediction.solver.working_set import MAX_ROUNDS, WorkingSet, slack

BLOCKS = np.array(["torque_static", "torque_static", "torque_static", "strength_upper", "torque_static", "linear"])
LB = np.array([-0.95, -0.95, -0.95, -np.inf, -0.95, 0.0])
UB = np.array([0.95, 0.95, 0.95, -0.05, 0.95, 0.0])


def test_slack_is_the_distance_to_the_nearer_bound_and_negative_outside():
    np.testing.assert_allclose(slack(np.array([0.0, 0.9, -1.0, -0.5, 2.0, 0.0]), LB, UB),
                               [0.95, 0.05, -0.05, 0.45, -1.05, 0.0])
    assert slack(np.array([3.0]), np.array([-np.inf]), np.array([np.inf]))[0] == np.inf


def test_the_screen_leaves_out_only_torque_rows_farther_than_the_margin():
    g = np.array([0.0, 0.5, -0.9, -5.0, 0.1, 0.0])  # slacks 0.95, 0.45, 0.05, 4.95, 0.85, 0
    ws = WorkingSet.screen(np.arange(6), BLOCKS, g, LB, UB, margin=0.6)
    np.testing.assert_array_equal(ws.left_out, [0, 4])  # the strength row is far as well, but stays
    np.testing.assert_array_equal(ws.kept, [1, 2, 3, 5])
    # only the stage's rows are screened: a row it does not bound is neither kept nor left out
    ws = WorkingSet.screen(np.array([1, 2, 3, 4]), BLOCKS, g, LB, UB, margin=0.6)
    np.testing.assert_array_equal(ws.left_out, [4])
    np.testing.assert_array_equal(ws.kept, [1, 2, 3])


def test_broken_rows_are_those_left_out_beyond_the_tolerance_and_put_back_brings_the_near_ones():
    ws = WorkingSet(np.arange(6), np.array([0, 1, 4]))
    at_solution = np.array([0.95 + 2e-5, 0.96, 0.0, 0.0, 0.5, 0.0])  # row 0 within the tolerance, row 1 broken
    np.testing.assert_array_equal(ws.broken(at_solution, LB, UB, tol=1e-4), [1])
    back = ws.put_back(at_solution, LB, UB, margin=0.3)
    # rows 0 and 1 lie within the margin (0 at its bound): back; row 4 (0.45 inside) stays out
    np.testing.assert_array_equal(back.left_out, [4])
    assert back.rounds == 1
    # after MAX_ROUNDS rounds every row is back, however far
    last = back
    for _ in range(MAX_ROUNDS - 1):
        last = last.put_back(at_solution, LB, UB, margin=0.3)
    assert last.left_out.size == 0 and last.rounds == MAX_ROUNDS
    np.testing.assert_array_equal(last.kept, np.arange(6))


def test_the_working_set_margin_is_read_from_the_stages_and_must_not_be_negative(tmp_path):
    import yaml
    from jog_prediction.resources import config_path

    settings = FormulationSettings.load()
    assert settings.stages[-1].working_set_margin > 0.0  # the last stage's (config/solver.yaml)
    assert all(st.working_set_margin == 0.0 for st in settings.stages[:-1])
    cfg = yaml.safe_load(open(config_path("solver.yaml")))
    cfg["stages"][-1]["working_set_margin"] = -0.1
    path = tmp_path / "solver.yaml"
    path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match=r"stage tracking\+effort: working_set_margin must be >= 0"):
        FormulationSettings.load(str(path))
    cfg["stages"][-1]["working_set_margin"] = "wide"
    path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match=r"stage tracking\+effort: working_set_margin must be a number, got 'wide'"):
        FormulationSettings.load(str(path))
    # how a stage runs, not what it solves: a stored solution serves either way (the cache's keys hash the repr)
    assert "working_set_margin" not in repr(settings.stages[-1])


@pytest.fixture(scope="module")
def thesis_start(solved):
    """The thesis problem and the session solve's stored primal-dual solution (conftest.py: the suite's cache)."""
    task = load_task(str(thesis_task_path()))
    _, _, problem = pipeline._problem_for(task)
    start = SolutionCache().load_nearest(problem)
    assert start is not None, "the session's solve stored no solution"
    return problem, start


def _violations(problem, sol) -> np.ndarray:
    """Each row the last stage bounds, recomputed at the solution by an NLP of every row: how far outside."""
    st = problem.settings.stages[-1]
    last = with_nodes(problem, st.nodes)
    nlp = StrideNLP(last)
    lb, ub = StrideNLP.full_bounds(last, st.constraints, st.torque_limit_scale)
    rows = StrideNLP.bounded_rows(last, st.constraints, st.torque_limit_scale)
    return np.maximum(0.0, -slack(nlp.g_full(sol.final.x)[rows], lb[rows], ub[rows]))


def test_a_cached_start_leaves_out_the_far_torque_rows_and_its_solution_holds_every_row(thesis_start):
    problem, start = thesis_start
    sol = solve_stride(problem, warm=start)
    s = sol.summary
    assert s.success, s.message
    assert s.extra["working_set_left_out"] > 500  # ~1,600 of the 2,407 torque rows at the unloaded solution
    tol = dict(problem.settings.ipopt)["constr_viol_tol"]
    assert _violations(problem, sol).max() <= tol
    st = problem.settings.stages[-1]
    assert s.n_constraints == StrideNLP.bounded_rows(with_nodes(problem, st.nodes), st.constraints).size


def test_a_broken_row_left_out_is_put_back_and_the_stage_goes_on_from_its_solution(thesis_start, monkeypatch):
    """The torque limits tightened (a 15 % margin instead of 5 %: some rows of the stored solution lie outside) and
    the screen made to leave out every torque row: IPOPT's problem then lacks the rows that must move, its solution
    breaks some, and they come back for a second run from that point."""
    problem, start = thesis_start
    problem = dataclasses.replace(problem, settings=dataclasses.replace(problem.settings, torque_margin=0.15))
    st = problem.settings.stages[-1]
    last = with_nodes(problem, st.nodes)
    lb, ub = StrideNLP.full_bounds(last, st.constraints, st.torque_limit_scale)
    nlp = StrideNLP(last)
    torque = np.flatnonzero(nlp.row_blocks() == "torque_static")
    assert np.any(slack(nlp.g_full(start.x)[torque], lb[torque], ub[torque]) < 0.0), "the test needs a row outside"
    nlp = None

    def every_torque_row(cls, rows, blocks, g, lb, ub, margin):
        return cls(rows, rows[blocks[rows] == "torque_static"])

    monkeypatch.setattr(ws_module.WorkingSet, "screen", classmethod(every_torque_row))
    sol = solve_stride(problem, warm=start)
    s = sol.summary
    names = [x.name for x in s.stages]
    assert len(names) >= 2 and "rows put back" in names[-1], names
    assert s.success and s.stages[-1].success, s.message
    tol = dict(problem.settings.ipopt)["constr_viol_tol"]
    assert _violations(problem, sol).max() <= tol
    # the run before reported the rows it broke in its violation, though IPOPT's own rows held
    assert s.stages[-2].constraint_violation > tol
