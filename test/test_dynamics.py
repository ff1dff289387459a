"""CasADi inverse dynamics and kinematics against pinocchio, on random states of the loaded model."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from jog_prediction.dynamics.symbolic import SymbolicModel, zero_moment_point
from jog_prediction.model import Loads, build_human_model

FEET = ["l_sole", "r_toe"]


@pytest.fixture(scope="module")
def human():
    return build_human_model(loads=Loads(backpack_kg=18.14, left_hand_kg=3.4))


@pytest.fixture(scope="module")
def sym(human):
    return SymbolicModel(human.model)


def _states(n, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-1.2, 1.2, 55), rng.uniform(-5, 5, 55), rng.uniform(-30, 30, 55), rng.normal(size=(6, 55)) * 80


def test_inverse_dynamics_equals_pinocchio_rnea_with_fext(human, sym):
    f = sym.inverse_dynamics_function()
    m = human.model
    d = m.createData()
    for q, v, a, F in _states(20):
        fext = [pin.Force.Zero()] + [pin.Force(F[:, i]) for i in range(55)]
        ref = pin.rnea(m, d, q, v, a, fext)
        got = np.array(f(q, v, a, F)).ravel()
        assert np.max(np.abs(ref - got)) < 1e-9
        ref0 = pin.rnea(m, d, q, v, a)
        got0 = np.array(f(q, v, a, np.zeros((6, 55)))).ravel()
        assert np.max(np.abs(ref0 - got0)) < 1e-9


def test_world_wrenches_on_feet_equal_pinocchio(human, sym):
    f = sym.inverse_dynamics_world_function(FEET)
    m = human.model
    d = m.createData()
    for q, v, a, F in _states(10, seed=1):
        W = F[:, :2]
        pin.forwardKinematics(m, d, q)
        fext = [pin.Force.Zero() for _ in range(m.njoints)]
        for k, frame in enumerate(FEET):
            jid = m.frames[m.getFrameId(frame)].parentJoint
            fext[jid] += d.oMi[jid].actInv(pin.Force(W[:, k]))  # world wrench about the origin -> local
        ref = pin.rnea(m, d, q, v, a, fext)
        tau, residual = f(q, v, a, W)
        assert np.max(np.abs(ref - np.array(tau).ravel())) < 1e-9


def test_ground_wrench_balances_the_root(human, sym):
    """Applying the wrench the motion needs makes the root chain's forces vanish (all six GT/GR)."""
    gw = sym.ground_wrench_function()
    idw = sym.inverse_dynamics_world_function(["l_sole"])
    for q, v, a, _ in _states(10, seed=2):
        W = np.array(gw(q, v, a))
        tau, residual = idw(q, v, a, W)
        assert np.max(np.abs(np.array(tau).ravel()[:6])) < 1e-8
        assert np.max(np.abs(np.array(residual))) < 1e-8
    # and the residual of no wrench is the needed wrench itself
    tau, residual = idw(q, v, a, np.zeros((6, 1)))
    assert np.allclose(np.array(residual), np.array(gw(q, v, a)), atol=1e-9)


def test_standing_base_wrench_is_body_weight(human, sym):
    m = human.model
    q = human.standing_configuration()
    tau = pin.rnea(m, m.createData(), q, np.zeros(55), np.zeros(55))
    weight = human.total_mass_kg * 9.81
    assert tau[2] == pytest.approx(weight, rel=1e-12)  # GT3 carries the whole weight
    assert np.allclose(tau[[0, 1]], 0.0, atol=1e-9)
    W = np.array(sym.ground_wrench_function()(q, np.zeros(55), np.zeros(55))).ravel()
    assert W[:3] == pytest.approx([0.0, 0.0, weight], abs=1e-9)


def test_static_zmp_is_the_com_ground_projection(human, sym):
    gw = sym.ground_wrench_function()
    com = sym.center_of_mass_function()
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = human.standing_configuration() + rng.uniform(-0.4, 0.4, 55)
        W = np.array(gw(q, np.zeros(55), np.zeros(55))).ravel()
        px, py = zero_moment_point(W)
        c = np.array(com(q)).ravel()
        assert (px, py) == pytest.approx((c[0], c[1]), abs=1e-9)
    # dynamic case: the ZMP of pinocchio's own momentum rate (dh/dt - m g) agrees
    m = human.model
    d = m.createData()
    q, v, a = q, rng.uniform(-2, 2, 55), rng.uniform(-10, 10, 55)
    pin.computeCentroidalMomentumTimeVariation(m, d, q, v, a)
    c = d.com[0]
    dh = d.dhg  # about the CoM, world axes
    f = dh.linear + human.total_mass_kg * np.array([0, 0, 9.81])
    n_origin = dh.angular + np.cross(c, f)  # gravity exerts no moment about the CoM
    W = np.array(gw(q, v, a)).ravel()
    assert np.allclose(W, np.concatenate([f, n_origin]), atol=1e-8)


def test_frame_kinematics_and_com_equal_pinocchio(human, sym):
    frames = ["l_heel", "l_midfoot", "l_toe", "r_heel", "r_midfoot", "r_toe", "l_sole", "r_sole", "backpack"]
    fk = sym.frame_kinematics_function(frames)
    com = sym.center_of_mass_function()
    m = human.model
    d = m.createData()
    for q, v, _, _ in _states(10, seed=4):
        pin.forwardKinematics(m, d, q, v)
        pin.updateFramePlacements(m, d)
        P, V = (np.array(x) for x in fk(q, v))
        for k, name in enumerate(frames):
            fid = m.getFrameId(name)
            assert np.allclose(P[:, k], d.oMf[fid].translation, atol=1e-12)
            vel = pin.getFrameVelocity(m, d, fid, pin.LOCAL_WORLD_ALIGNED).linear
            assert np.allclose(V[:, k], vel, atol=1e-10)
        assert np.allclose(np.array(com(q)).ravel(), pin.centerOfMass(m, d, q), atol=1e-12)


def test_the_loads_as_added_inertias_of_the_unloaded_model_equal_the_loaded_model(human):
    """The formulation builds its node functions from the unloaded model with the loads' inertias as inputs
    (formulation/stride.py): with the loaded model's load parameters they are pinocchio's RNEA of that model."""
    import casadi as ca

    from jog_prediction.model.builder import LOAD_BODIES

    base = build_human_model(human.subject)
    P = ca.SX.sym("P", 10 * len(LOAD_BODIES))
    sym_p = SymbolicModel(base.model, {base.load_joints[n]: P[10 * k:10 * k + 10] for k, n in enumerate(LOAD_BODIES)})
    q_, v_, a_ = (ca.SX.sym(n, 55) for n in "qva")
    tau, kin, f = sym_p.rnea(q_, v_, a_)
    fn = ca.Function("tau", [q_, v_, a_, P], [tau, sym_p.root_wrench(kin, f)])
    loads = human.load_dynamic_parameters()
    assert loads[0] == pytest.approx(18.14) and loads[10] == pytest.approx(3.4)
    assert not base.load_dynamic_parameters().any()
    for q, v, a, _ in _states(10, seed=4):
        ref = pin.rnea(human.model, human.model.createData(), q, v, a)
        got = np.array(fn(q, v, a, loads)[0]).ravel()
        assert np.max(np.abs(ref - got)) < 1e-9 * max(1.0, np.max(np.abs(ref)))
        unloaded = pin.rnea(base.model, base.model.createData(), q, v, a)
        assert np.max(np.abs(unloaded - ref)) > 1.0  # the loads matter at this state
        assert np.max(np.abs(np.array(fn(q, v, a, np.zeros(P.numel()))[0]).ravel() - unloaded)) < 1e-9 * max(
            1.0, np.max(np.abs(unloaded)))
    with pytest.raises(ValueError, match="10 dynamic parameters"):
        SymbolicModel(base.model, {base.load_joints["backpack"]: P[:9]})
    with pytest.raises(ValueError, match="centre of mass"):
        sym_p.center_of_mass_function()


def test_one_parametric_model_is_every_subjects_model():
    """The subject's numbers as inputs (ModelConstants): the expressions built once from the default subject's
    model, fed another subject's numbers (shorter, lighter, female; taller, heavier), are pinocchio's RNEA and
    frame positions of that subject's own model."""
    import casadi as ca

    from jog_prediction.dynamics.symbolic import ModelConstants
    from jog_prediction.model import Subject

    base = build_human_model()
    layout = ModelConstants.of(base.model)
    C = ca.SX.sym("C", layout.size)
    sym_c = SymbolicModel(base.model, constants=(layout, C))
    f = sym_c.inverse_dynamics_function()
    kin = sym_c.frame_kinematics_function(FEET)
    assert f.name_in()[-1] == "constants"
    for subject in (Subject(stature_m=1.62, mass_kg=58.0, sex="female"), Subject(stature_m=1.92, mass_kg=104.0)):
        other = build_human_model(subject)
        values = layout.values(other.model)
        assert not np.allclose(values, layout.values(base.model))
        m, d = other.model, other.model.createData()
        for q, v, a, F in _states(5, seed=7):
            fext = [pin.Force.Zero()] + [pin.Force(F[:, i]) for i in range(55)]
            ref = pin.rnea(m, d, q, v, a, fext)
            got = np.array(f(q, v, a, F, values)).ravel()
            assert np.max(np.abs(ref - got)) < 1e-9 * max(1.0, np.max(np.abs(ref)))
            pin.framesForwardKinematics(m, d, q)
            pos = np.array(kin(q, v, values)[0])
            for k, name in enumerate(FEET):
                np.testing.assert_allclose(pos[:, k], d.oMf[m.getFrameId(name)].translation, atol=1e-12)
    with pytest.raises(ValueError, match="centre of mass"):
        sym_c.center_of_mass_function()


def test_a_model_that_does_not_fit_a_layout_is_refused_and_round_off_zeros_fit():
    from jog_prediction.dynamics.symbolic import ModelConstants

    base = build_human_model()
    layout = ModelConstants.of(base.model)
    with pytest.raises(ValueError, match="tree, joints or frames"):  # a load adds a frame
        layout.values(build_human_model(loads=Loads(backpack_kg=10.0)).model)
    moved = base.model.copy()
    jid = moved.getJointId("RightKnee_ExtensionFlexion")  # its placement is straight down the thigh: x is zero
    assert moved.jointPlacements[jid].translation[0] == 0.0
    placement = moved.jointPlacements[jid].copy()
    placement.translation = placement.translation + np.array([1e-17, 0.0, 0.0])
    moved.jointPlacements[jid] = placement
    np.testing.assert_array_equal(layout.values(moved), layout.values(base.model))  # round-off: a zero
    placement.translation = placement.translation + np.array([0.01, 0.0, 0.0])
    moved.jointPlacements[jid] = placement
    with pytest.raises(ValueError, match="where the layout has zeros"):
        layout.values(moved)
