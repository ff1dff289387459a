"""The one-step formulation (thesis ch. 3): the right step's plan, the boundary rows and the symmetry objective
on small problems, and one real solve of the straight step task, checked from its bag with pinocchio."""
from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from jog_msgs_py.task import load_task, thesis_task_path
from jog_prediction import pipeline
from jog_prediction.analysis.audit import audit_motion, dof_permutation, load_urdf_model
from jog_prediction.bag import read_motion
from jog_prediction.formulation.bspline import BSplineBasis
from jog_prediction.formulation.settings import FormulationSettings
from jog_prediction.formulation.step import (StepBoundary, boundary_rows, constrained_fit, end_states, mirror_rows,
                                             per_step, step_settings, symmetry_dofs)
from jog_prediction.formulation.stride import linear_rows
from jog_prediction.gait.plan import make_gait_plan
from jog_prediction.model.joints import DOF_INDEX, DOF_NAMES, NDOF, mirror_matrix
from jog_prediction.solver.ipopt import join_steps
from jog_prediction.solver.nlp import StrideNLP
from inverse_dynamics import rnea_with_foot_wrenches
from solves import solve_thesis_task


def _step_task(**changes):
    return dataclasses.replace(load_task(thesis_task_path()), formulation="step", **changes)


def test_the_right_step_starts_at_the_right_strike_on_the_strides_footholds():
    stride = make_gait_plan()
    left = make_gait_plan(formulation="step")
    right = make_gait_plan(formulation="step", step="right")
    T = stride.stride_time_s
    assert left.duration_s == pytest.approx(T / 2) and right.duration_s == pytest.approx(T / 2)
    assert right.start_s == pytest.approx(T / 2) and left.start_s == 0.0
    for t in np.linspace(0.0, T / 2, 37):  # the right step's clock is the stride's, half a stride on
        assert right.stance_feet(t) == stride.stance_feet(t + T / 2)
        a, b = right.contact_positions(t), stride.contact_positions(t + T / 2)
        assert set(a) == set(b) and all(np.allclose(a[f], b[f]) for f in a)
        assert left.stance_feet(t) == stride.stance_feet(t)
    assert right.stance_footholds(0.1)[0].side == "right"
    assert right.foothold(1).strike_time_s == pytest.approx(0.0)
    with pytest.raises(ValueError, match="step='right'"):
        make_gait_plan(step="right")


def test_symmetry_applies_to_every_dof_but_gt1_and_the_arms_and_shoulders():
    names = [DOF_NAMES[i] for i in symmetry_dofs()]
    assert "GT1" not in names and "GT2" in names and "RightHip_FlexionExtension" in names
    assert not [n for n in names if any(p in n for p in ("Clavicle", "Shoulder", "Elbow", "Wrist"))]
    assert len(names) == NDOF - 1 - 18  # Table 3.1 less GT1 and nine arm and shoulder DOFs per side


@pytest.mark.parametrize("heading", [0.0, 0.4])
def test_mirror_rows_vanish_for_a_mirrored_posture(heading):
    """q(T) = mirror(q(0)) about the path's line (Table 3.1; at a heading h the pelvis is reflected about the
    line and the yaw about h changes sign) makes every position row zero; a change of one end breaks it."""
    basis = BSplineBasis.clamped_uniform(9, 0.35)
    P = np.random.default_rng(3).normal(size=(9, NDOF))
    i1, i2, iy = DOF_INDEX["GT1"], DOF_INDEX["GT2"], DOF_INDEX["GR1"]
    c, s = np.cos(2 * heading), np.sin(2 * heading)
    P[8] = mirror_matrix() @ P[0]  # a clamped spline's end control points are its end positions
    P[8, [i1, i2]] = np.array([[c, s], [s, -c]]) @ P[0, [i1, i2]]  # the reflection about the heading line
    P[8, iy] = 2 * heading - P[0, iy]
    A, b = mirror_rows(basis, heading, 0, symmetry_dofs())
    x = P.T.reshape(-1)
    assert np.max(np.abs(A @ x - b)) < 1e-12
    x[DOF_INDEX["RightKnee_ExtensionFlexion"] * 9 + 8] += 0.1
    assert np.max(np.abs(A @ x - b)) == pytest.approx(0.1)


def test_steps_count_control_points_and_nodes_at_the_strides_spacing():
    assert per_step(15, spans=True) == 9 and per_step(9, spans=True) == 6  # the thesis: 9 per stride, 6 per step
    assert per_step(21) == 11 and per_step(51) == 26
    s = step_settings(FormulationSettings.load(overrides={"control_points": 15, "nodes": 21}), "left")
    assert (s.control_points, s.nodes) == (9, 11)
    assert [st.name for st in s.stages][0] == "left step kinematic"
    assert [st.symmetry for st in s.stages] == [0.0, 0.2, 0.2]  # eq. 3.5: w3 = 0.2 after the kinematic stage
    assert [(st.tracking, st.effort) for st in s.stages][1:] == [(0.4, 0.4), (0.4, 0.4)]
    r = step_settings(FormulationSettings.load(), "right")
    assert [(st.tracking, st.effort, st.symmetry) for st in r.stages][1:] == [(0.5, 0.5, 0.0)] * 2  # sec. 3.1.6


@pytest.fixture(scope="module")
def small_steps():
    """A small left step and the right step joined to its initial guess (the mathematics does not depend on the
    size)."""
    task = _step_task()
    task = dataclasses.replace(task, solver=dataclasses.replace(task.solver, control_points=9, nodes=5))
    _, _, left = pipeline._problem_for(task, StepBoundary("left"))
    start, end = end_states(left.basis, left.control_points(left.x0))
    _, _, right = pipeline._problem_for(task, StepBoundary("right", start[0], end[0]))
    return left, right


def test_the_initial_guesses_meet_the_steps_boundary_rows(small_steps):
    """The initial guess's fit meets them, and the guess is that fit clipped into the joint limits."""
    left, right = small_steps
    A, lb, ub = boundary_rows(left.basis, left.plan.heading_rad, left.boundary, left.settings)
    full = linear_rows(left)[0]
    assert np.array_equal(full[:A.shape[0], :left.n_variables], A)  # the NLP's linear rows start with them
    Af, bf = left.symmetry_objective()
    t = np.linspace(0.0, left.basis.duration_s, 40)
    y = np.sin(np.outer(t, np.arange(1, NDOF + 1)) * 7.0 + np.arange(NDOF))  # any motion
    P = constrained_fit(left.basis, t, y, np.vstack([A, Af]), np.concatenate([0.5 * (lb + ub), bf]))
    x = P.T.reshape(-1)
    g = A @ x
    assert np.all(g >= lb - 1e-9) and np.all(g <= ub + 1e-9)
    assert float(np.sum((Af @ x - bf) ** 2)) < 1e-12  # the fit starts symmetric
    assert np.array_equal(left.x0, np.clip(left.x0, left.lbx, left.ubx))
    assert right.symmetry_objective() is None
    # the right step starts exactly where the left one ends (eq. 3.16)
    q0 = right.basis.evaluate(right.control_points(right.x0), np.array([0.0]))[0][0]
    qT = left.basis.evaluate(left.control_points(left.x0), np.array([left.basis.duration_s]))[0][0]
    assert np.max(np.abs(q0 - qT)) < 1e-9


def test_the_right_steps_rows_pin_its_ends_to_the_left_step():
    basis = BSplineBasis.clamped_uniform(9, 0.35)
    rng = np.random.default_rng(5)
    start, end = rng.normal(size=(3, NDOF)), rng.normal(size=(3, NDOF))
    settings = FormulationSettings.load()
    A, lb, ub = boundary_rows(basis, 0.0, StepBoundary("right", start[0], end[0]), settings)
    assert A.shape[0] == 2 * NDOF - 1  # q at 0 (55) and at T but GT1 (54)
    assert np.all(lb[:NDOF] == ub[:NDOF]) and np.allclose(lb[:NDOF], end[0])  # the start: exact
    tol = settings.step_end_tolerance
    assert 0.0 <= tol < 1e-3  # within the audit's periodicity tolerance
    assert np.allclose(ub[NDOF:] - lb[NDOF:], 2 * tol)
    with pytest.raises(ValueError, match="left_start"):
        StepBoundary("right")


def test_a_steps_ends_hold_the_loaded_points_closer_than_its_stance(small_steps):
    left, _ = small_steps
    kin = left.groups[1]
    ps = kin.rows.slice("contact_position")
    width = kin.ubg[ps] - kin.lbg[ps]
    finite = np.isfinite(width)
    ends = (kin.times <= 1e-9) | (kin.times >= left.plan.duration_s - 1e-9)
    assert np.allclose(width[:, ends][finite[:, ends]], 2 * left.settings.step_junction_position_band_m)
    middle = np.abs(kin.times - 0.5 * left.plan.duration_s) < 0.02
    assert np.allclose(width[:, middle][finite[:, middle]], 2 * left.settings.contact_position_band_m)


def test_w3_weighs_the_symmetry_term_alone(small_steps):
    """f = w1 f1 + w2 f2 + w3 f3: the third weight adds w3 times f3 (eq. 3.5) and nothing else. (Its gradient and
    Hessian against CasADi's AD: test_formulation.py, the left_step variant.)"""
    left, _ = small_steps
    nlp = StrideNLP(left)
    x = nlp.lift(left.x0) + 0.01
    grad_f = nlp.casadi_functions()[0]
    f_with = float(grad_f(x, np.array([0.4, 0.4, 0.2]))[0])
    f_without = float(grad_f(x, np.array([0.4, 0.4, 0.0]))[0])
    assert nlp.symmetry_term(x) > 0.0
    assert f_with - f_without == pytest.approx(0.2 * nlp.symmetry_term(x), rel=1e-9)


def test_join_steps_puts_the_right_step_after_the_left_without_repeating_the_junction():
    def motion(t0, n, value):
        from jog_prediction.motion import Motion, SolveSummary

        t = np.linspace(0.0, 0.1, n)
        z = np.full((n, NDOF), value)
        w = np.zeros((n, 6))
        return Motion(task_id="x", dof_names=DOF_NAMES, time_s=t, q=z, qd=z, qdd=z, tau=z, grf_left=w, grf_right=w,
                      zmp=np.zeros((n, 3)), urdf="", body_weight_n=1.0,
                      summary=SolveSummary("x", True, "", {}, 0.0, 0, 0.0))

    left, right = motion(0, 21, 1.0), motion(0, 21, 2.0)
    joined = join_steps(left, right, left.summary, "x")
    assert len(joined.time_s) == 41 and joined.time_s[-1] == pytest.approx(0.2)
    assert np.allclose(np.diff(joined.time_s), 0.005)
    assert joined.q[20, 0] == 1.0 and joined.q[21, 0] == 2.0
    with pytest.raises(ValueError, match="same time step"):
        join_steps(left, motion(0, 11, 2.0), left.summary, "x")


def test_the_step_formulation_on_a_curve_fails_with_a_reason():
    result = pipeline.predict(_step_task(path="ccw"), cache=False)
    assert not result.success
    assert "path 'ccw'" in result.summary.message and "formulation 'stride'" in result.summary.message


@pytest.mark.parametrize("heading", [0.0, 0.4])
def test_mirror_posture_puts_each_foot_where_the_other_was_reflected_and_moved_on(heading):
    """The right step's initial guess: the left step mirrored about the path's line and moved one step on. With
    pinocchio's forward kinematics, the mirrored posture's right foot points are the left foot's reflected about
    the line and moved by the step, and mirroring back restores the posture."""
    from jog_prediction.formulation.step import mirror_posture
    from jog_prediction.model import build_human_model
    from jog_prediction.reference import load_reference_stride

    human = build_human_model()
    model, data = human.model, human.model.createData()
    q = np.nan_to_num(load_reference_stride(human).at_time(np.array([0.1]), 0.7, 2.0)[0])
    q = np.clip(q, model.lowerPositionLimit, model.upperPositionLimit)
    q[DOF_INDEX["GR1"]] += heading
    L = 0.7
    qm = mirror_posture(q, heading, L)
    np.testing.assert_allclose(mirror_posture(qm, heading, -L), q, atol=1e-12)
    e = np.array([np.cos(heading), np.sin(heading)])
    n = np.array([-e[1], e[0]])

    def points(x, side):
        pin.framesForwardKinematics(model, data, x)
        return np.array([data.oMf[model.getFrameId(f"{side}_{p}")].translation for p in ("heel", "midfoot", "toe")])

    left, right = points(q, "l"), points(qm, "r")
    xy = left[:, :2]
    expected = xy - 2.0 * np.outer(xy @ n, n) + L * e  # reflected about the line through 0 along e, moved on
    np.testing.assert_allclose(right[:, :2], expected, atol=1e-9)
    np.testing.assert_allclose(right[:, 2], left[:, 2], atol=1e-9)


# ---- one real solve ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def step_solved(tmp_path_factory):
    """(the JSON summary, the recorded motion) of `jog-predict solve` of the thesis task with formulation step."""
    out = tmp_path_factory.mktemp("step")
    summary, stderr = solve_thesis_task(out, "formulation=step", "id=straight_step")
    return summary, read_motion(out / "straight_step"), stderr


def test_the_step_solve_runs_both_steps_stages_and_joins_them_into_one_stride(step_solved):
    summary, rec, stderr = step_solved
    for stage in ("left step kinematic", "left step ground", "left step tracking+effort+symmetry",
                  "right step kinematic", "right step ground", "right step tracking+effort"):
        assert f"[{stage}] iteration" in stderr  # the progress of every stage, both steps
    # the suite's store is empty: a cold step says nothing about cached solutions (it once reported that
    # "the cached solution of this task did not converge: left none, right none")
    assert "cached solution" not in stderr
    plan = make_gait_plan()
    assert rec.time_s[-1] == pytest.approx(plan.stride_time_s, abs=1e-9)  # one stride: two steps
    assert summary["n_variables"] == 2 * NDOF * per_step(load_task(thesis_task_path()).solver.control_points,
                                                         spans=True)
    assert summary["objective_terms"]["symmetry"] >= 0.0 and summary["constraint_violation"] <= 1e-3


def test_the_joined_stride_passes_the_audit_and_its_torques_are_inverse_dynamics(step_solved):
    _, rec, _ = step_solved
    report = audit_motion(rec, periodicity="stride")
    assert report.passed, report.failure_reason()
    # the key one again, in a few lines: the published torques are RNEA with the published foot wrenches
    model = load_urdf_model(rec.urdf)
    data = model.createData()
    perm = dof_permutation(model, rec.dof_names)
    Q, V, A, TAU = (np.asarray(x)[:, perm] for x in (rec.q, rec.qd, rec.qdd, rec.tau))
    worst = 0.0
    for k in range(0, len(rec.time_s), 7):
        tau = rnea_with_foot_wrenches(model, data, Q[k], V[k], A[k], rec.grf_left[k], rec.grf_right[k])
        worst = max(worst, float(np.max(np.abs(tau[6:] - TAU[k, 6:]))))
    assert worst < 0.01 * float(np.max(np.abs(TAU[:, 6:])))


def test_the_steps_meet_in_position_and_the_stride_returns_to_its_start(step_solved):
    _, rec, _ = step_solved
    q, qd, qdd = (np.asarray(x) for x in (rec.q, rec.qd, rec.qdd))
    t = np.asarray(rec.time_s)
    mid = int(np.argmin(np.abs(t - 0.5 * t[-1])))
    assert t[mid] == pytest.approx(0.5 * t[-1], abs=1e-9)  # the junction is a sample: the left step's last
    # No jump in position at the junction (eq. 3.16), though the velocities may change there (the arms' and the
    # untracked DOFs' by tens of rad/s: docs/formulation.md). Within a knot span each DOF is one cubic, so the
    # right step's first sample, extrapolated back with its q, q', q'' and the span's constant third derivative,
    # lands on the junction's q exactly if the positions meet. A sample-to-sample difference cannot tell a jump
    # from a fast wrist: this test once failed on 0.39 rad in one 5 ms sample, continuous, on one machine's path.
    dt = t[mid + 1] - t[mid]
    jerk = (qdd[mid + 2] - qdd[mid + 1]) / dt
    from_right = q[mid + 1] - qd[mid + 1] * dt + 0.5 * qdd[mid + 1] * dt ** 2 - jerk * dt ** 3 / 6
    assert np.max(np.abs(from_right - q[mid])) < 1e-5
    # the same extrapolation within the left step, where nothing is joined: what the check reads as no jump
    jerk = (qdd[mid - 1] - qdd[mid - 2]) / dt
    inside = q[mid - 2] + qd[mid - 2] * dt + 0.5 * qdd[mid - 2] * dt ** 2 + jerk * dt ** 3 / 6
    assert np.max(np.abs(inside - q[mid - 1])) < 1e-5
    gt1 = DOF_INDEX["GT1"]
    keep = np.arange(NDOF) != gt1
    assert np.max(np.abs(q[-1, keep] - q[0, keep])) < 1e-3


def test_the_steps_formulation_settings_must_be_formulation_settings(tmp_path):
    import yaml

    from jog_prediction.resources import config_path

    cfg = yaml.safe_load(open(config_path("solver.yaml")))
    assert dict(FormulationSettings.load().step_formulation) == cfg["step"]["formulation"]
    cfg["step"]["formulation"]["torque_margn"] = 0.05
    path = tmp_path / "solver.yaml"
    path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match="step.formulation: unknown formulation settings \\['torque_margn'\\]"):
        FormulationSettings.load(str(path))
