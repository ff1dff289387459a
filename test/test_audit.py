"""The physical audit, tested on SYNTHETIC motions made with pinocchio (this tests the checker, not the solver).

The reference motion stands still on both flat feet and swings only the arms; the ground wrench it needs is
computed with pinocchio on the Table 3.1-ordered model and split between the feet so that each foot's COP lies
on its own sole. The audit then reads the URDF (whose q order pinocchio permutes), so a passing reference also
proves the by-name joint mapping. Each corruption keeps everything else consistent (tau recomputed with rnea
where the corruption changes the dynamics) so that exactly one check must fail.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from jog_prediction.analysis.audit import (
    AuditReport, AuditTolerances, audit_motion, distance_to_hull, dof_permutation, load_urdf_model, zmp_of_wrench,
)
from jog_prediction.model import build_human_model
from jog_prediction.model.joints import DOF_INDEX, DOF_NAMES
from jog_prediction.motion import Motion, SolveSummary

ALL_CHECKS = {"torque_consistency", "residual_reported", "residual_force", "residual_moment",
              "contact_penetration", "loaded_foot_on_ground", "loaded_foot_sliding", "cop_in_foot",
              "normal_force", "friction", "joint_limits", "effort_limits", "zmp"}


@pytest.fixture(scope="module")
def human():
    return build_human_model()


@pytest.fixture(scope="module")
def urdf(human):
    return human.to_urdf()


def _root_world_wrench(m, d, jid):
    w = d.oMi[jid].act(d.f[jid])
    return np.concatenate([w.linear, w.angular])


def _fext(m, d, wrenches):
    fext = [pin.Force.Zero() for _ in range(m.njoints)]
    for frame, w in wrenches:
        jid = m.frames[m.getFrameId(frame)].parentJoint
        fext[jid] += d.oMi[jid].actInv(pin.Force(w[:3], w[3:]))
    return fext


def assemble(human, urdf, t, q, qd, qdd, gl, gr) -> Motion:
    """A Motion whose tau is rnea(q, qd, qdd, foot wrenches on the sole bodies): consistent by construction."""
    m = human.model
    d = m.createData()
    tau = np.zeros_like(q)
    for k in range(len(t)):
        pin.forwardKinematics(m, d, q[k])
        tau[k] = pin.rnea(m, d, q[k], qd[k], qdd[k], _fext(m, d, [("l_sole", gl[k]), ("r_sole", gr[k])]))
    total = gl + gr
    zmp = zmp_of_wrench(total)
    summary = SolveSummary("synthetic", True, "", {"tracking": 1.0}, 0.0, 0, 0.0)
    return Motion("synthetic", DOF_NAMES, t, q, qd, qdd, tau, gl.copy(), gr.copy(), zmp, urdf,
                  human.body_weight_n, summary)


def arm_swing(human, urdf, *, offsets=None, n=101, duration=1.0, period=1.0, amp=0.3, phase=0.0) -> Motion:
    """Standing still, arms swinging in opposition; the needed ground wrench split between the two feet."""
    m = human.model
    d = m.createData()
    t = np.linspace(0.0, duration, n)
    w = 2 * np.pi / period
    q0 = human.standing_configuration()
    q0[DOF_INDEX["RightElbow_FlexionExtension"]] = q0[DOF_INDEX["LeftElbow_FlexionExtension"]] = 0.5  # bent: inside the limits
    for name, val in (offsets or {}).items():
        q0[DOF_INDEX[name]] = val
    q = np.tile(q0, (n, 1))
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    for name, sign, a in (("RightShoulder_ExtensionForwardFlexion", 1, amp), ("LeftShoulder_ExtensionForwardFlexion", -1, amp),
                          ("RightElbow_FlexionExtension", 1, 0.5 * amp), ("LeftElbow_FlexionExtension", -1, 0.5 * amp)):
        i = DOF_INDEX[name]
        q[:, i] += sign * a * np.sin(w * t + phase)
        qd[:, i] = sign * a * w * np.cos(w * t + phase)
        qdd[:, i] = -sign * a * w * w * np.sin(w * t + phase)
    root = m.getJointId("GR3")
    heel, toe = {}, {}
    gl, gr = np.zeros((n, 6)), np.zeros((n, 6))
    for k in range(n):
        pin.rnea(m, d, q[k], qd[k], qdd[k])
        W = _root_world_wrench(m, d, root)
        pin.framesForwardKinematics(m, d, q[k])
        for s in ("l", "r"):
            heel[s] = d.oMf[m.getFrameId(f"{s}_heel")].translation[:2].copy()
            toe[s] = d.oMf[m.getFrameId(f"{s}_toe")].translation[:2].copy()
        c = {s: 0.5 * (heel[s] + toe[s]) for s in ("l", "r")}
        z = zmp_of_wrench(W)[:2]
        # share of the load by where the ZMP lies between the two foot centres; the rest of the ZMP offset
        # moves both COPs alike, so the two COPs average (weighted) to the ZMP and the moments add up
        axis = c["l"] - c["r"]
        al = float(np.clip((z - c["r"]) @ axis / (axis @ axis), 0.2, 0.8))
        shift = z - (al * c["l"] + (1 - al) * c["r"])
        for s, alpha, out in (("l", al, gl), ("r", 1 - al, gr)):
            f = alpha * W[:3]
            p = np.array([*(c[s] + shift), 0.0])
            out[k] = np.concatenate([f, np.cross(p, f) + [0.0, 0.0, 0.5 * (W[5] - np.cross(z.tolist() + [0.0], W[:3])[2])]])
    return assemble(human, urdf, t, q, qd, qdd, gl, gr)


@pytest.fixture(scope="module")
def reference(human, urdf) -> Motion:
    return arm_swing(human, urdf)


def _failed(report: AuditReport) -> set[str]:
    return set(report.failed)


def test_reference_motion_passes_every_check(reference):
    rep = audit_motion(reference, periodicity="stride")
    assert rep.passed, rep.text()
    assert {c.name for c in rep.checks} == ALL_CHECKS | {"periodicity"}
    assert rep.check("residual_force").value < 1e-6
    # a reasonable reference: both feet loaded all along, the COP on the foot line
    assert np.all(reference.grf_left[:, 2] > 0.2 * reference.body_weight_n)
    assert np.all(reference.grf_right[:, 2] > 0.2 * reference.body_weight_n)
    assert rep.check("cop_in_foot").value < 1e-9
    txt = rep.text()
    assert "torque_consistency" in txt and "PASSED" in txt


def test_urdf_order_differs_and_mapping_is_by_name(human, urdf, reference):
    model = load_urdf_model(urdf)
    assert list(model.names[1:]) != list(DOF_NAMES), "pinocchio no longer permutes: the test lost its point"
    perm = dof_permutation(model, DOF_NAMES)
    assert [DOF_NAMES[k] for k in perm] == list(model.names[1:])
    # shuffling the motion's columns (with its names) changes nothing
    rng = np.random.default_rng(3)
    order = rng.permutation(len(DOF_NAMES))
    shuffled = dataclasses.replace(
        reference, dof_names=tuple(DOF_NAMES[i] for i in order),
        q=reference.q[:, order], qd=reference.qd[:, order], qdd=reference.qdd[:, order], tau=reference.tau[:, order])
    assert audit_motion(shuffled).passed
    # while the same columns with Table 3.1 names claimed are inconsistent
    wrong = dataclasses.replace(shuffled, dof_names=DOF_NAMES)
    assert not audit_motion(wrong).passed
    with pytest.raises(ValueError):
        audit_motion(dataclasses.replace(reference, dof_names=("x",) + DOF_NAMES[1:]))


def test_torque_perturbed_by_one_percent_of_peak(reference):
    tau = reference.tau.copy()
    act = np.arange(6, 55)
    peak = np.max(np.abs(tau[:, act]))
    tau[50, DOF_INDEX["LeftKnee_ExtensionFlexion"]] += 0.01 * peak
    rep = audit_motion(dataclasses.replace(reference, tau=tau))
    assert _failed(rep) == {"torque_consistency"}, rep.text()
    assert rep.check("torque_consistency").where == pytest.approx(reference.time_s[50])


def test_wrench_scaled_by_0_9_leaves_a_residual(human, urdf, reference):
    r = reference
    m = assemble(human, urdf, r.time_s, r.q, r.qd, r.qdd, 0.9 * r.grf_left, 0.9 * r.grf_right)
    rep = audit_motion(m)
    assert _failed(rep) == {"residual_force"}, rep.text()
    assert rep.check("residual_force").value == pytest.approx(0.1 * human.total_mass_kg * 9.81, rel=0.05)


def test_pelvis_lowered_1cm_penetrates(human, urdf, reference):
    r = reference
    q = r.q.copy()
    q[:, DOF_INDEX["GT3"]] -= 0.01
    rep = audit_motion(assemble(human, urdf, r.time_s, q, r.qd, r.qdd, r.grf_left, r.grf_right))
    assert _failed(rep) == {"contact_penetration"}, rep.text()
    assert rep.check("contact_penetration").value == pytest.approx(-0.01, abs=1e-6)


def test_loaded_foot_lifted_or_sliding(human, urdf, reference):
    r = reference
    q = r.q.copy()
    q[:, DOF_INDEX["GT3"]] += 0.01
    rep = audit_motion(assemble(human, urdf, r.time_s, q, r.qd, r.qdd, r.grf_left, r.grf_right))
    assert _failed(rep) == {"loaded_foot_on_ground"}, rep.text()
    qd = r.qd.copy()
    qd[:, DOF_INDEX["GT1"]] = 0.1  # the whole body drifts forward with the feet loaded
    rep = audit_motion(assemble(human, urdf, r.time_s, r.q, qd, r.qdd, r.grf_left, r.grf_right))
    assert _failed(rep) == {"loaded_foot_sliding"}, rep.text()


def _internal_push(reference, F):
    """Equal and opposite lateral forces on the two feet, at their COPs: the sum, COPs and ZMP are unchanged
    (the forces are collinear with the line between the COPs, so they add no couple either)."""
    gl, gr = reference.grf_left.copy(), reference.grf_right.copy()
    for g, sign in ((gl, 1.0), (gr, -1.0)):
        p = np.column_stack([zmp_of_wrench(g)[:, :2], np.zeros(len(g))])
        f = np.tile([0.0, sign * F, 0.0], (len(g), 1))
        g[:, :3] += f
        g[:, 3:] += np.cross(p, f)
    return gl, gr


def test_tangential_force_beyond_friction(human, urdf, reference):
    r = reference
    fz = min(r.grf_left[:, 2].min(), r.grf_right[:, 2].min())
    rep = audit_motion(assemble(human, urdf, r.time_s, r.q, r.qd, r.qdd, *_internal_push(r, 1.2 * fz)))
    # a 1.2 * Fz (~490 N) side push also needs hip abduction torques beyond a human's strength
    assert "friction" in _failed(rep) and _failed(rep) <= {"friction", "effort_limits"}, rep.text()
    assert "|F_t|/Fz = 1.2" in rep.check("friction").detail
    # the friction check alone, with a force the legs can hold against a lower friction coefficient
    m = assemble(human, urdf, r.time_s, r.q, r.qd, r.qdd, *_internal_push(r, 0.25 * fz))
    assert audit_motion(m).passed
    assert _failed(audit_motion(m, AuditTolerances(friction_mu=0.2))) == {"friction"}


def test_cop_10cm_outside_the_foot(human, urdf, reference):
    r = reference
    W = r.grf_left + r.grf_right
    z = zmp_of_wrench(W)[:, :2]
    pr = zmp_of_wrench(r.grf_right)[:, :2]  # the right COP stays where it was
    pl = zmp_of_wrench(r.grf_left)[:, :2] + [0.0, 0.10]  # the left one 10 cm outward (its foot line is at y_l)
    # the load share that keeps the total ZMP, then the left COP's x that keeps it exactly
    al = (z[:, 1] - pr[:, 1]) / (pl[:, 1] - pr[:, 1])
    pl[:, 0] = (z[:, 0] - (1 - al) * pr[:, 0]) / al
    gl, gr = np.zeros_like(W), np.zeros_like(W)
    for g, share, p in ((gl, al, pl), (gr, 1 - al, pr)):
        g[:, :3] = share[:, None] * W[:, :3]
        g[:, 3:] = np.cross(np.column_stack([p, np.zeros(len(p))]), g[:, :3])
    gr[:, 5] += W[:, 5] - gl[:, 5] - gr[:, 5]  # the free moment on the right foot
    assert np.allclose(gl + gr, W, atol=1e-9)
    rep = audit_motion(assemble(human, urdf, r.time_s, r.q, r.qd, r.qdd, gl, gr))
    assert _failed(rep) == {"cop_in_foot"}, rep.text()
    assert rep.check("cop_in_foot").value == pytest.approx(0.10, abs=1e-6)
    assert rep.check("cop_in_foot").detail.startswith("left")


def test_pulling_on_the_ground(human, urdf, reference):
    r = reference
    gl, gr = r.grf_left.copy(), r.grf_right.copy()
    # move load from the right foot to the left beyond all of it (right foot pulls), same COPs
    k = 40
    extra = 1.2 * gr[k]
    gl[k] += extra
    gr[k] -= extra
    rep = audit_motion(assemble(human, urdf, r.time_s, r.q, r.qd, r.qdd, gl, gr))
    assert "normal_force" in _failed(rep), rep.text()
    assert rep.check("normal_force").where == pytest.approx(r.time_s[k])


def test_q_beyond_a_urdf_limit(human, urdf):
    name = "LeftWrist_ExtensionFlexion"
    hi = human.model.upperPositionLimit[DOF_INDEX[name]]
    rep = audit_motion(arm_swing(human, urdf, offsets={name: hi + 0.01}))
    assert _failed(rep) == {"joint_limits"}, rep.text()
    assert name in rep.check("joint_limits").detail


def test_effort_limit(reference):
    tol = AuditTolerances()
    eff = load_urdf_model(reference.urdf).effortLimit
    assert audit_motion(reference, tol).check("effort_limits").value < 1.0
    tau = reference.tau.copy()
    i = DOF_INDEX["RightElbow_FlexionExtension"]
    model = load_urdf_model(reference.urdf)
    tau[10, i] = 1.01 * eff[model.idx_qs[model.getJointId(DOF_NAMES[i])]]
    rep = audit_motion(dataclasses.replace(reference, tau=tau))
    assert "effort_limits" in _failed(rep)


def test_periodicity_only_when_asked(human, urdf):
    part = arm_swing(human, urdf, duration=0.75, n=76)  # three quarters of the arm period
    assert audit_motion(part).passed
    rep = audit_motion(part, periodicity="stride")
    assert _failed(rep) == {"periodicity"}, rep.text()
    assert "Shoulder" in rep.check("periodicity").detail or "Elbow" in rep.check("periodicity").detail


def test_step_periodicity_is_mirrored(human, urdf):
    # from one arm extreme to the other: the end posture is the mirror image of the start, a "step", not a "stride"
    half = arm_swing(human, urdf, duration=0.5, n=51, phase=np.pi / 2)
    assert audit_motion(half, periodicity="step").check("periodicity").passed
    assert not audit_motion(half, periodicity="stride").check("periodicity").passed
    with pytest.raises(ValueError):
        audit_motion(half, periodicity="sideways")


def test_zmp_reported_wrong(reference):
    zmp = reference.zmp.copy()
    zmp[20, 0] += 0.01
    rep = audit_motion(dataclasses.replace(reference, zmp=zmp))
    assert _failed(rep) == {"zmp"}, rep.text()
    zmp[20] = np.nan
    assert _failed(audit_motion(dataclasses.replace(reference, zmp=zmp))) == {"zmp"}


def test_wrench_body_is_a_parameter(reference):
    # the same wrenches on the toes: every check but the torques (mid-foot joint) still holds
    rep = audit_motion(reference, wrench_frames={"left": "l_toe", "right": "r_toe"})
    assert _failed(rep) == {"torque_consistency"}, rep.text()
    assert "MidFoot" in rep.check("torque_consistency").detail


def test_hull_distance():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]], dtype=float)
    assert distance_to_hull(np.array([0.5, 0.5]), square) == 0.0
    assert distance_to_hull(np.array([2.0, 0.5]), square) == pytest.approx(1.0)
    line = np.array([[0, 0], [1, 0], [0.4, 0]], dtype=float)  # the contact points are collinear
    assert distance_to_hull(np.array([0.5, 0.3]), line) == pytest.approx(0.3)
    assert distance_to_hull(np.array([-0.3, -0.4]), line) == pytest.approx(0.5)


def test_a_failed_audit_becomes_a_failure_message_naming_each_failed_check():
    """pipeline.predict's reason when IPOPT converged but the samples fail the audit (this path crashed once:
    it read the failed checks' names as checks)."""
    from jog_prediction.analysis.audit import AuditCheck, AuditReport

    report = AuditReport((
        AuditCheck("cop_in_foot", False, 0.0517, 0.05, "m", 0.0151, detail="left foot"),
        AuditCheck("friction", True, 0.0, 1e-6, "N", 0.1),
        AuditCheck("normal_force", False, -3.0, -1.0, "N", float("nan"), sense=">="),
    ), False)
    msg = report.failure_reason()
    assert "cop_in_foot (0.0517 m, limit <= 0.05 at t = 0.015 s, left foot)" in msg
    assert "normal_force (-3 N, limit >= -1)" in msg
    assert "friction" not in msg


def _rotated_end(motion: Motion, turn) -> Motion:
    """The motion with its last sample's pelvis put where a curved stride ends: the start rotated by the
    heading change about the turn centre (the rest of the posture as at the start)."""
    q = motion.q.copy()
    i1, i2, iy = DOF_INDEX["GT1"], DOF_INDEX["GT2"], DOF_INDEX["GR1"]
    q[-1] = q[0]
    q[-1, [i1, i2]] = turn.end_point(q[0, [i1, i2]])
    q[-1, iy] = q[0, iy] + turn.heading_change_rad
    return dataclasses.replace(motion, q=q, stride_turn=turn)


def test_curved_periodicity_compares_the_end_with_the_start_rotated(reference):
    from jog_prediction.motion import StrideTurn

    turn = StrideTurn(0.9384522534690698, (0.0, 1.5))  # ccw, R = 1.5 m: 2 theta of the default plan
    rotated = _rotated_end(reference, turn)
    check = audit_motion(rotated, periodicity="stride").check("periodicity")
    assert check.passed and check.value < 1e-9, check
    # the same motion read as straight: its end is 0.94 rad and ~1.3 m away from its start
    assert not audit_motion(dataclasses.replace(rotated, stride_turn=None), periodicity="stride").check(
        "periodicity").passed
    # an unrotated (straight-periodic) end on a curve fails by the rotation's displacement of the pelvis
    unrotated = audit_motion(dataclasses.replace(reference, stride_turn=turn), periodicity="stride")
    assert not unrotated.check("periodicity").passed
    start = reference.q[0, [DOF_INDEX["GT1"], DOF_INDEX["GT2"]]]
    shift = np.abs(turn.end_point(start) - start)
    assert unrotated.check("periodicity").value == pytest.approx(max(*shift, turn.heading_change_rad))
    # GT1 is checked on a curve (the end position is rotated onto the start in full): 1 cm along x fails
    q = rotated.q.copy()
    q[-1, DOF_INDEX["GT1"]] += 0.01
    rep = audit_motion(dataclasses.replace(rotated, q=q), periodicity="stride")
    assert not rep.check("periodicity").passed and "GT1" in rep.check("periodicity").detail
    with pytest.raises(ValueError, match="curved"):
        audit_motion(rotated, periodicity="step")
