"""What a problem build keeps in-process for the next one (parsed config files, the node functions, their
derivatives) is reused only while its inputs are the same: an edited file or other settings get their own (every
subject and load shares the node functions: the subject's numbers and the loads are their parameters)."""
from __future__ import annotations

import dataclasses
import gc

import pytest
import yaml

from jog_prediction.formulation.settings import FormulationSettings
from jog_prediction.formulation.stride import build_stride_problem, plan_reference
from jog_prediction.gait.feet import FootLayout
from jog_prediction.gait.plan import make_gait_plan
from jog_prediction.model import Loads, build_human_model
from jog_prediction.reference import load_reference_stride
from jog_prediction.resources import read_parsed
from jog_prediction.solver import nlp as nlp_module
from jog_prediction.solver.nlp import StrideNLP


def test_a_parsed_file_is_a_fresh_copy_each_time_and_an_edit_is_read(tmp_path):
    path = tmp_path / "table.yaml"
    path.write_text("a: {b: 1}\n")
    first = read_parsed(path, yaml.safe_load, "yaml")
    first["a"]["b"] = 99  # a reader changing its copy
    assert read_parsed(path, yaml.safe_load, "yaml") == {"a": {"b": 1}}
    path.write_text("a: {b: 22}\n")  # another size: a new key
    assert read_parsed(path, yaml.safe_load, "yaml") == {"a": {"b": 22}}


def _problem(human, settings):
    plan = make_gait_plan(foot_layout=FootLayout.from_model(human))
    ref = load_reference_stride(human)
    return build_stride_problem(human, plan, plan_reference(ref, plan, settings), ref.tracked, settings)


def test_node_functions_are_shared_by_every_subject_and_load_and_differ_by_settings():
    """The subject's numbers and the loads are parameters of the node functions (formulation/stride.py): every
    subject and load shares them, and its rows differ through those parameters."""
    from jog_prediction.model import Subject

    settings = FormulationSettings.load(overrides={"nodes": 4, "control_points": 9, "kinematic_rate_hz": 50.0})
    human = build_human_model()
    a = _problem(human, settings)
    b = _problem(human, dataclasses.replace(settings, nodes=5))  # another grid: the same functions
    assert a.groups[0].function is b.groups[0].function and a.groups[1].function is b.groups[1].function
    capped = _problem(human, dataclasses.replace(settings, strength_effort_cap=not settings.strength_effort_cap))
    assert capped.groups[0].function is not a.groups[0].function
    loaded = _problem(build_human_model(loads=Loads(backpack_kg=18.14)), settings)
    assert loaded.groups[0].function is a.groups[0].function
    # the loaded model's dynamics differ: its rows at the same point are not the unloaded ones
    x = StrideNLP(a).lift(a.x0)
    assert abs(StrideNLP(loaded).g_value(x)[:6] - StrideNLP(a).g_value(x)[:6]).max() > 1e-3
    # the same subject's model built again shares them, and so does another subject, whose rows are its own
    again = _problem(build_human_model(), settings)
    assert again.groups[0].function is a.groups[0].function
    other = _problem(build_human_model(Subject(stature_m=1.7, mass_kg=human.subject.mass_kg + 5.0)), settings)
    assert other.groups[0].function is a.groups[0].function and other.groups[1].function is a.groups[1].function
    assert abs(StrideNLP(other).g_value(x)[:6] - StrideNLP(a).g_value(x)[:6]).max() > 1e-3


def test_derivatives_are_built_once_per_group_function():
    settings = FormulationSettings.load(overrides={"nodes": 4, "control_points": 9, "kinematic_rate_hz": 50.0})
    problem = _problem(build_human_model(), settings)
    first = StrideNLP(problem)
    second = StrideNLP(problem)
    assert all(g1.node_functions is g2.node_functions for g1, g2 in zip(first.groups, second.groups))
    del first, second
    gc.collect()
    # bounded: at most two settings' groups are kept
    assert len(nlp_module._BUILT) <= nlp_module._BUILT.kept


def test_the_pipelines_reference_is_kept_per_model_and_cannot_be_changed():
    from jog_prediction.model.builder import Subject
    from jog_prediction.pipeline import _human_model, _reference_stride

    subject = Subject(1.8, 83.26, "male", 1.0)
    first = _reference_stride(subject, Loads())
    assert _reference_stride(subject, Loads()) is first
    other = _reference_stride(dataclasses.replace(subject, stature_m=1.7), Loads())
    assert other is not first and not (other.q == first.q).all()  # mapped onto the shorter model's segments
    fresh = load_reference_stride(_human_model(subject, Loads()))
    assert (fresh.q == first.q).all() and (fresh.phase == first.phase).all()
    for name in ("q", "phase", "tracked", "drift_removed"):
        assert not getattr(first, name).flags.writeable, name


def test_a_models_urdf_is_written_once():
    human = build_human_model()
    text = human.to_urdf()
    assert human.to_urdf() is text and "<robot" in text


@pytest.mark.parametrize("other", ["loads", "body mass and strength"])
def test_an_nlp_rebound_to_another_load_or_subject_mass_is_that_tasks_nlp_to_the_bit(other):
    """A solve keeps its last NLP for the next one of the same structure (solver/ipopt.py: a task with other loads,
    or a subject of another body mass and strength, which reach the node functions as parameters): rebound, its
    values and derivatives are those of an NLP built for that task, and one of another structure is not reused."""
    import numpy as np

    from jog_prediction.model import Subject
    from jog_prediction.solver import ipopt

    settings = FormulationSettings.load(overrides={"nodes": 4, "control_points": 9, "kinematic_rate_hz": 50.0})
    a = _problem(build_human_model(), settings)
    b = _problem(build_human_model(loads=Loads(backpack_kg=18.14, left_hand_kg=3.4)) if other == "loads" else
                 build_human_model(Subject(mass_kg=95.0, strength_scale=1.3)), settings)
    rows = StrideNLP.bounded_rows(b, "all")
    fresh = StrideNLP(b, rows=rows)
    ipopt._keep_nlp(StrideNLP(a, rows=rows))
    reused = ipopt._kept_nlp(b, rows)
    assert reused is not None and reused.problem is b and not ipopt._KEPT_NLP  # taken out while in use
    rng = np.random.default_rng(2)
    p = np.array([0.5, 0.5, 0.0])
    for _ in range(2):
        x = fresh.lift(b.x0 + rng.normal(scale=0.05, size=b.x0.size))
        lam = rng.normal(size=fresh.ng)
        outs = []
        for nlp in (fresh, reused):
            f, gf = np.zeros(1), np.zeros(nlp.nx)
            g, jac = np.zeros(nlp.ng), np.zeros(nlp.jac_sp.nnz())
            h = np.zeros(nlp.hess_sp.nnz())
            nlp.grad_f(x, p, f, gf)
            nlp.jac_g(x, p, g, jac)
            nlp.hess_lag(x, p, np.ones(1), lam, h)
            outs.append((f, gf, g, jac, h, nlp.g_value(x), nlp.lift(b.x0)))
        for u, v in zip(*outs):
            np.testing.assert_array_equal(u, v)
    assert abs(StrideNLP(a, rows=rows).g_value(x) - reused.g_value(x)).max() > 1e-3  # the parameters count
    # another structure (another grid) is not served by the kept NLP, which goes
    ipopt._keep_nlp(reused)
    other = _problem(build_human_model(), dataclasses.replace(settings, nodes=5))
    assert ipopt._kept_nlp(other, StrideNLP.bounded_rows(other, "all")) is None and not ipopt._KEPT_NLP
    # nor is a step (its boundary rows move with the loads), and rebind refuses one outright
    ipopt._keep_nlp(reused)
    assert ipopt._kept_nlp(dataclasses.replace(b, boundary=object()), rows) is None
    with pytest.raises(ValueError, match="another structure"):
        reused.rebind(other)


def test_an_nlp_with_other_rows_selected_is_the_nlp_built_with_them_to_the_bit():
    """The kinematic and ground stages share a time grid and differ in their rows: the ground stage takes the kept
    NLP with its rows selected (StrideNLP.select_rows) instead of building its own."""
    import numpy as np

    from jog_prediction.solver import ipopt

    settings = FormulationSettings.load(overrides={"nodes": 4, "control_points": 9, "kinematic_rate_hz": 50.0})
    problem = _problem(build_human_model(), settings)
    first = StrideNLP.bounded_rows(problem, "contact_height,contact_velocity,contact_position,contact_roll")
    rows = StrideNLP.bounded_rows(problem, "contact_height,contact_velocity,unilateral,friction,zmp,flight_wrench")
    assert not np.array_equal(first, rows)
    fresh = StrideNLP(problem, rows=rows)
    ipopt._keep_nlp(StrideNLP(problem, rows=first))
    reused = ipopt._kept_nlp(problem, rows)
    assert reused is not None and not ipopt._KEPT_NLP
    assert np.array_equal(reused.kept, fresh.kept) and reused.ng == fresh.ng
    assert reused.jac_sp == fresh.jac_sp
    assert [g.any_kept for g in reused.groups] == [g.any_kept for g in fresh.groups]
    for a, b in zip(reused.groups, fresh.groups):
        np.testing.assert_array_equal(a.lift_free, b.lift_free)
    assert not all(np.all(g.lift_free) for g in fresh.groups if g.nw)  # rows that leave a lifted block fixed
    x0 = fresh.lift(problem.x0)
    for u, v in zip((*reused.variable_bounds(problem.lbx, problem.ubx, x0), *reused.bounds()),
                    (*fresh.variable_bounds(problem.lbx, problem.ubx, x0), *fresh.bounds())):
        np.testing.assert_array_equal(u, v)
    rng = np.random.default_rng(4)
    p = np.array([0.5, 0.5, 0.0])
    x = fresh.lift(problem.x0 + rng.normal(scale=0.05, size=problem.x0.size))
    lam = rng.normal(size=fresh.ng)
    outs = []
    for nlp in (fresh, reused):
        g, jac, h = np.zeros(nlp.ng), np.zeros(nlp.jac_sp.nnz()), np.zeros(nlp.hess_sp.nnz())
        nlp.jac_g(x, p, g, jac)
        nlp.hess_lag(x, p, np.ones(1), lam, h)
        outs.append((g, jac, h, nlp.g_value(x)))
    for u, v in zip(*outs):
        np.testing.assert_array_equal(u, v)
    # every row again
    ipopt._keep_nlp(reused)
    assert ipopt._kept_nlp(problem, None).ng == StrideNLP(problem).ng
