"""Compiled (C code-generated) inverse dynamics equals the interpreted one and is cached by content."""
from __future__ import annotations

import numpy as np

from jog_prediction.dynamics import codegen
from jog_prediction.dynamics.symbolic import SymbolicModel
from jog_prediction.model import Loads, build_human_model


def test_compiled_inverse_dynamics_matches_and_is_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("JOG_PREDICTION_CACHE", str(tmp_path))
    sym = SymbolicModel(build_human_model(loads=Loads(backpack_kg=18.14)).model)
    f = sym.inverse_dynamics_world_function(["l_sole", "r_sole"])
    fc = codegen.compiled(f)
    libs = list((tmp_path / "codegen").glob("*.so"))
    assert len(libs) == 1
    rng = np.random.default_rng(11)
    for _ in range(5):
        q, v, a = rng.uniform(-1, 1, 55), rng.uniform(-3, 3, 55), rng.uniform(-10, 10, 55)
        W = rng.normal(size=(6, 2)) * 100
        for x, y in zip(f(q, v, a, W), fc(q, v, a, W)):
            assert np.max(np.abs(np.array(x) - np.array(y))) < 1e-9
    mtime = libs[0].stat().st_mtime_ns
    codegen.compiled(f)  # same expression: reuses the library
    assert libs[0].stat().st_mtime_ns == mtime and len(list((tmp_path / "codegen").glob("*.so"))) == 1
    # a different model is a different expression graph: a new library
    other = SymbolicModel(build_human_model().model).inverse_dynamics_world_function(["l_sole", "r_sole"])
    codegen.compiled(other)
    assert len(list((tmp_path / "codegen").glob("*.so"))) == 2


def test_the_compiled_node_functions_equal_the_sx_ones(tmp_path, monkeypatch):
    """config/solver.yaml compile_node_functions: a node group's Jacobian and Hessian functions as compiled C
    give the SX functions' values (the kinematic group here: the dynamic group's take minutes to compile, and
    the same code path builds them), and the compiled set is kept apart from the SX one."""
    monkeypatch.setenv("JOG_PREDICTION_CACHE", str(tmp_path))
    from jog_prediction.formulation.settings import FormulationSettings
    from jog_prediction.formulation.stride import build_stride_problem, plan_reference
    from jog_prediction.gait.feet import FootLayout
    from jog_prediction.gait.plan import make_gait_plan
    from jog_prediction.reference import load_reference_stride
    from jog_prediction.solver.nlp import _NodeFunctions, _node_functions_of

    human = build_human_model()
    plan = make_gait_plan(foot_layout=FootLayout.from_model(human))
    ref = load_reference_stride(human)
    settings = FormulationSettings.load(overrides={"nodes": 4, "control_points": 9, "kinematic_rate_hz": 50.0})
    kin = build_stride_problem(human, plan, plan_reference(ref, plan, settings), ref.tracked, settings).groups[1]
    sx = _node_functions_of(kin)
    before = codegen.compile_seconds()
    cc = _NodeFunctions(kin, ("-O1",))
    assert codegen.compile_seconds() > before and len(list((tmp_path / "codegen").glob("*.so"))) == 2
    # the Jacobian and the Hessian; the value function stays SX (IPOPT's interface differentiates f and g)
    assert [f.class_name() for f in cc.functions] == ["SXFunction", "External", "External"]
    assert {f.class_name() for f in sx.functions} == {"SXFunction"}
    rng = np.random.default_rng(4)
    for k in range(kin.times.size):
        z, p = rng.normal(scale=0.5, size=165), kin.params[:, k]
        lam, mu = rng.normal(size=sx.R), np.zeros(0)
        for f_sx, f_cc, extra in zip(sx.functions, cc.functions, ([], [], [lam, mu])):
            for x, y in zip(f_sx.call([z, p, *extra]), f_cc.call([z, p, *extra])):
                np.testing.assert_array_equal(np.array(x), np.array(y))
    assert _node_functions_of(kin, ("-O1",)) is not sx  # kept apart from the SX set

    # A later process finds the compiled functions by what derives them, before it builds any derivative: the
    # same libraries, the same values and patterns, nothing compiled.
    import casadi as ca

    def not_built(*args, **kwargs):
        raise AssertionError("a derivative was built although its compiled library is on disk")

    with monkeypatch.context() as m:
        m.setattr(ca, "jacobian", not_built)
        m.setattr(ca, "hessian", not_built)
        again = _NodeFunctions(kin, ("-O1",))
    assert [f.class_name() for f in again.functions] == ["SXFunction", "External", "External"]
    assert again.jac_sp_node == cc.jac_sp_node and again.hess_sp_node == cc.hess_sp_node
    z, p = rng.normal(scale=0.5, size=165), kin.params[:, 0]
    lam = rng.normal(size=sx.R)
    for f_cc, f_again, extra in zip(cc.functions, again.functions, ([], [], [lam, np.zeros(0)])):
        for x, y in zip(f_cc.call([z, p, *extra]), f_again.call([z, p, *extra])):
            np.testing.assert_array_equal(np.array(x), np.array(y))
    # a library gone from the cache: built and compiled again
    for lib in (tmp_path / "codegen").glob("*_hess_*.so"):
        lib.unlink()
    before = codegen.compile_seconds()
    rebuilt = _NodeFunctions(kin, ("-O1",))
    assert codegen.compile_seconds() > before and [f.class_name() for f in rebuilt.functions][1:] == ["External"] * 2


def test_the_compile_setting_and_its_environment_override(monkeypatch):
    monkeypatch.delenv(codegen.ENV, raising=False)
    assert codegen.compile_flags("-O1") == ("-O1",) and codegen.compile_flags("") == ()
    for value, flags in (("0", ()), ("off", ()), ("", ()), ("1", ("-O1",)),
                         ("-O2 -march=native", ("-O2", "-march=native"))):
        monkeypatch.setenv(codegen.ENV, value)
        assert codegen.compile_flags("-O1") == flags


def test_without_a_compiler_the_node_functions_run_uncompiled_and_say_why(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("JOG_PREDICTION_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    from jog_prediction.formulation.settings import FormulationSettings
    from jog_prediction.formulation.stride import build_stride_problem, plan_reference
    from jog_prediction.gait.feet import FootLayout
    from jog_prediction.gait.plan import make_gait_plan
    from jog_prediction.reference import load_reference_stride
    from jog_prediction.solver.nlp import _NodeFunctions

    human = build_human_model()
    plan = make_gait_plan(foot_layout=FootLayout.from_model(human))
    ref = load_reference_stride(human)
    settings = FormulationSettings.load(overrides={"nodes": 4, "control_points": 9, "kinematic_rate_hz": 50.0})
    kin = build_stride_problem(human, plan, plan_reference(ref, plan, settings), ref.tracked, settings).groups[1]
    built = _NodeFunctions(kin, ("-O1",))
    assert [f.class_name() for f in built.functions] == ["SXFunction"] * 3
    assert "run uncompiled" in capsys.readouterr().err


def test_a_compile_setting_that_is_not_text_is_refused_at_load(tmp_path):
    import pytest
    import yaml

    from jog_prediction.formulation.settings import FormulationSettings
    from jog_prediction.resources import config_path

    cfg = yaml.safe_load(open(config_path("solver.yaml")))
    assert FormulationSettings.load().compile_node_functions == cfg["formulation"]["compile_node_functions"]
    cfg["formulation"]["compile_node_functions"] = True
    path = tmp_path / "solver.yaml"
    path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match="compile_node_functions must be the compiler flags as text"):
        FormulationSettings.load(str(path))
