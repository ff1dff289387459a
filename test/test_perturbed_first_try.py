"""A stage with perturbed_first_try solves an NLP with one more, free variable that nothing depends on, so that
IPOPT classifies its Hessian as degenerate and starts each iteration's inertia correction from its last
perturbation (solver/ipopt.py _with_free_variable, config/solver.yaml): real IPOPT runs of a small problem's
kinematic stage (~5-8 s each without compiled node functions, as the suite runs)."""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from jog_prediction.formulation.settings import FormulationSettings, StageSettings
from jog_prediction.formulation.stride import build_stride_problem, plan_reference
from jog_prediction.gait.feet import FootLayout
from jog_prediction.gait.plan import make_gait_plan
from jog_prediction.model import build_human_model
from jog_prediction.reference import load_reference_stride
from jog_prediction.solver.ipopt import _with_free_variable, solve_stride
from jog_prediction.solver.nlp import StrideNLP

KINEMATIC = "contact_height,contact_velocity,contact_position,contact_roll"


def _problem(perturbed_first_try: bool, journal=None):
    human = build_human_model()
    plan = make_gait_plan(foot_layout=FootLayout.from_model(human))
    ref = load_reference_stride(human)
    settings = FormulationSettings.load(overrides={"nodes": 4, "control_points": 9, "kinematic_rate_hz": 50.0})
    ipopt = dict(settings.ipopt)
    if journal is not None:  # IPOPT's iteration lines with their info strings ("Dh": the Hessian found degenerate)
        ipopt |= {"output_file": str(journal), "file_print_level": 5, "print_info_string": "yes"}
    settings = dataclasses.replace(
        settings, stages=(StageSettings("kinematic", 1.0, 0.0, KINEMATIC, perturbed_first_try=perturbed_first_try),),
        ipopt=tuple(sorted(ipopt.items())))
    return build_stride_problem(human, plan, plan_reference(ref, plan, settings), ref.tracked, settings)


@pytest.fixture(scope="module")
def solves(tmp_path_factory):
    out = {}
    for flag in (False, True):
        journal = tmp_path_factory.mktemp("journal") / "ipopt.txt"
        problem = _problem(flag, journal)
        out[flag] = (problem, solve_stride(problem), journal.read_text())
    return out


def test_with_the_free_variable_ipopt_finds_the_hessian_degenerate_and_perturbs_every_factorisation(solves):
    for flag, (_, sol, journal) in solves.items():
        iterations = [line for line in journal.splitlines() if line[:5].strip().isdigit()]
        assert iterations, "no iteration lines in IPOPT's journal"
        degenerate = [line for line in iterations if " Dh" in line]
        if not flag:
            assert not degenerate
            continue
        # IPOPT's test: three iterations in a row whose unperturbed matrix was singular and a perturbation cured
        assert len(degenerate) == 1, "\n".join(iterations[:8])
        assert iterations.index(degenerate[0]) <= 4
        # from then on every iteration's accepted perturbation is positive (the column lg(rg) is a number)
        after = iterations[iterations.index(degenerate[0]) + 1:]
        assert after and all(line.split()[6] != "-" for line in after)


def test_a_solve_with_the_free_variable_answers_for_the_nlps_own_variables(solves):
    for flag, (problem, sol, _) in solves.items():
        assert sol.summary.success, sol.summary.message
        nlp = StrideNLP(problem, rows=StrideNLP.bounded_rows(problem, KINEMATIC))
        assert sol.final is not None
        assert sol.final.x.size == sol.final.lam_x.size == nlp.nx
        assert sol.final.lam_g.size == nlp.ng_full
        # the motion it returns holds the stage's rows (IPOPT's constr_viol_tol 1e-4)
        assert sol.summary.stages[-1].constraint_violation <= 1e-4
    # the same problem, both ways, along other paths (262 iterations against 152 here): the same solution
    plain, free = (solves[flag][1].summary.objective_terms["tracking"] for flag in (False, True))
    assert free == pytest.approx(plain, rel=1e-4)


def test_the_free_variables_derivatives_are_the_nlps_with_an_empty_row_and_column(solves):
    problem = solves[True][0]
    nlp = StrideNLP(problem, rows=StrideNLP.bounded_rows(problem, KINEMATIC))
    X, w, f, g = nlp.expressions()
    functions = nlp.casadi_functions()
    Xe, fe, ge, (grad_f, jac_g, hess_lag) = _with_free_variable(X, w, f, g, nlp)
    assert Xe.shape[0] == nlp.nx + 1
    x = nlp.lift(problem.x0)
    xe = np.append(x, 3.0)  # the free variable's value changes nothing
    p = [0.5, 0.5, 0.0]
    lam = np.linspace(-1.0, 1.0, nlp.ng)
    f0, gf0 = (np.array(v) for v in functions[0](x, p))
    f1, gf1 = (np.array(v) for v in grad_f(xe, p))
    assert f1.item() == pytest.approx(f0.item(), rel=1e-14)
    # dense, with the free variable's entry an explicit 0: a structural zero there was read from a stale buffer
    assert grad_f.sparsity_out(1).is_dense() and gf1.size == nlp.nx + 1
    np.testing.assert_array_equal(gf1.ravel(), np.append(gf0.ravel(), 0.0))
    g0, J0 = functions[1](x, p)
    g1, J1 = jac_g(xe, p)
    np.testing.assert_array_equal(np.array(g1), np.array(g0))
    assert J1.shape == (nlp.ng, nlp.nx + 1) and J1.nnz() == J0.nnz()
    np.testing.assert_array_equal(np.array(J1[:, :nlp.nx].full()), np.array(J0.full()))
    H0 = functions[2](x, p, 1.0, lam)
    H1 = hess_lag(xe, p, 1.0, lam)
    assert H1.shape == (nlp.nx + 1, nlp.nx + 1) and H1.nnz() == H0.nnz()  # the variable has no entry: singular
    np.testing.assert_array_equal(np.array(H1[:nlp.nx, :nlp.nx].full()), np.array(H0.full()))
    # and the objective and rows IPOPT's line search evaluates are the NLP's
    fg = ca.Function("fg", [Xe, w], [fe, ge])
    fv, gv = fg(xe, p)
    np.testing.assert_allclose(np.array(gv).ravel(), np.array(g0).ravel(), rtol=1e-12, atol=1e-12)
    assert float(fv) == pytest.approx(f0.item(), rel=1e-12)


def test_perturbed_first_try_must_be_a_boolean(tmp_path):
    import yaml
    from jog_prediction.resources import config_path
    cfg = yaml.safe_load(config_path("solver.yaml").read_text())
    cfg["stages"][-1]["perturbed_first_try"] = "yes please"
    path = tmp_path / "solver.yaml"
    path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match=r"stage tracking\+effort: perturbed_first_try must be true or false"):
        FormulationSettings.load(str(path))
    cfg["stages"][-1]["perturbed_first_try"] = False
    path.write_text(yaml.safe_dump(cfg))
    assert not FormulationSettings.load(str(path)).stages[-1].perturbed_first_try
    assert FormulationSettings.load().stages[-1].perturbed_first_try  # the default settings' last stage
