"""The thesis's straight stride, solved once for the whole session (conftest.py), checked from its bag with
pinocchio alone.

One real IPOPT solve (`jog-predict solve config/tasks/straight_stride.yaml`, the README's main job) writes a
bag; every check below reads that bag back (URDF, trajectory, wrenches) and recomputes the physics at every
published sample (200 Hz), not at the optimisation nodes. The limits are those of the issue "one-stride
straight jogging"; ``jog_prediction.analysis.audit`` implements the same checks for `jog-analyze`, and the
tests here recompute the key ones again in a few lines each so that a bug in the audit cannot hide one.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from jog_prediction.analysis.audit import audit_motion, dof_permutation, load_urdf_model
from jog_prediction.analysis.metrics import vertical_force_peaks
from inverse_dynamics import rnea_with_foot_wrenches

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
CONTACTS = {"left": ("l_heel", "l_midfoot", "l_toe"), "right": ("r_heel", "r_midfoot", "r_toe")}
ROOT = ("GT1", "GT2", "GT3", "GR1", "GR2", "GR3")


@pytest.fixture(scope="session")
def physics(solved):
    """Quantities recomputed with pinocchio from the bag's URDF at every sample."""
    _, rec, _, _ = solved
    model = load_urdf_model(rec.urdf)  # gravity from config/model_geometry.yaml, as the model builder's
    data = model.createData()
    perm = dof_permutation(model, rec.dof_names)
    names = [rec.dof_names[k] for k in perm]
    Q, V, A, TAU = (np.asarray(x)[:, perm] for x in (rec.q, rec.qd, rec.qdd, rec.tau))
    frame_ids = {f: model.getFrameId(f) for side in CONTACTS for f in CONTACTS[side]}
    n = len(rec.time_s)
    tau_id = np.zeros_like(TAU)
    residual = np.zeros((n, 6))
    points = {f: np.zeros((n, 3)) for side in CONTACTS for f in CONTACTS[side]}
    speeds = {f: np.zeros(n) for f in points}
    com = np.zeros((n, 3))
    root_j = model.getJointId("GR3")
    for k in range(n):
        tau_id[k] = rnea_with_foot_wrenches(model, data, Q[k], V[k], A[k], rec.grf_left[k], rec.grf_right[k])
        c = pin.centerOfMass(model, data, Q[k])
        com[k] = c
        # the root joint's generalised force is the unbalanced wrench: as a world wrench about the CoM
        f_root = data.f[root_j]
        w_world = data.oMi[root_j].act(f_root)
        residual[k, :3] = w_world.linear
        residual[k, 3:] = w_world.angular - np.cross(c, w_world.linear)
        for f in points:
            points[f][k] = data.oMf[frame_ids[f]].translation
            speeds[f][k] = np.linalg.norm(pin.getFrameVelocity(model, data, frame_ids[f],
                                                               pin.LOCAL_WORLD_ALIGNED).linear)
    act = np.array([nm not in ROOT for nm in names])
    return dict(model=model, names=names, Q=Q, TAU=TAU, tau_id=tau_id, act=act, residual=residual,
                points=points, speeds=speeds, com=com, bw=float(rec.body_weight_n))


def _loaded(rec, side, bw):
    W = rec.grf_left if side == "left" else rec.grf_right
    return np.asarray(W)[:, 2] > 0.05 * bw


# ---- the solve and its report --------------------------------------------------------------------------
def test_summary_reports_a_converged_two_stage_solve(solved):
    summary, rec, bag, stderr = solved
    assert summary["id"] == "straight_stride" and summary["success"] is True
    assert Path(summary["bag_path"]).name == "straight_stride" and bag.is_dir()
    assert summary["iterations"] > 0 and summary["solve_time_s"] > 0
    assert summary["constraint_violation"] <= 1e-3  # the thesis's feasibility tolerance
    assert set(summary["objective_terms"]) >= {"tracking", "effort"}
    assert "iteration" in stderr  # progress on the long work
    assert rec.result["success"] is True and rec.result["id"] == "straight_stride"
    assert 1.0 / np.median(np.diff(rec.time_s)) >= 100.0  # published at >= 100 Hz


def test_the_audit_of_the_bag_passes_at_every_sample(solved):
    _, rec, _, _ = solved
    report = audit_motion(rec, periodicity="stride")
    assert report.passed, report.text()


# ---- physics recomputed here, independently of the audit module -------------------------------------
def test_published_torques_are_inverse_dynamics_with_the_foot_wrenches(physics):
    p = physics
    peak = np.abs(p["TAU"][:, p["act"]]).max()
    err = np.abs(p["tau_id"][:, p["act"]] - p["TAU"][:, p["act"]]).max()
    assert err <= 1e-3 * peak, f"torque mismatch {err:.3g} N*m (peak {peak:.1f})"


def test_ground_reactions_balance_the_motion(physics):
    p = physics
    force = np.linalg.norm(p["residual"][:, :3], axis=1).max()
    moment = np.linalg.norm(p["residual"][:, 3:], axis=1).max()
    assert force <= 0.01 * p["bw"], f"residual root force {force:.2f} N > 1 % BW"
    assert moment <= 0.01 * p["bw"], f"residual root moment {moment:.2f} N*m > 1 % BW*m"


def test_feet_stay_on_or_above_the_ground_and_do_not_slide_when_loaded(solved, physics):
    _, rec, _, _ = solved
    p = physics
    lowest = min(p["points"][f][:, 2].min() for f in p["points"])
    assert lowest >= -0.002, f"a contact point {lowest * 1e3:.1f} mm below the ground"
    for side, frames in CONTACTS.items():
        loaded = _loaded(rec, side, p["bw"])
        assert loaded.any(), f"the {side} foot never carries load"
        z = np.stack([p["points"][f][:, 2] for f in frames], axis=1)
        low = np.argmin(z, axis=1)
        height = z[np.arange(len(low)), low]
        speed = np.stack([p["speeds"][f] for f in frames], axis=1)[np.arange(len(low)), low]
        assert height[loaded].max() <= 0.005, f"{side} foot loaded {height[loaded].max() * 1e3:.1f} mm up"
        assert speed[loaded].max() <= 0.05, f"{side} foot loaded and sliding at {speed[loaded].max():.3f} m/s"


def test_centre_of_pressure_of_each_loaded_foot_is_under_it(solved, physics):
    from jog_prediction.analysis.audit import distance_to_hull, zmp_of_wrench

    _, rec, _, _ = solved
    p = physics
    for side, frames in CONTACTS.items():
        W = np.asarray(rec.grf_left if side == "left" else rec.grf_right)
        for k in np.flatnonzero(_loaded(rec, side, p["bw"])):
            cop = np.asarray(zmp_of_wrench(W[k]))[:2]
            hull = np.array([p["points"][f][k, :2] for f in frames])
            d = distance_to_hull(cop, hull)
            assert d <= 0.05, f"{side} COP {d:.3f} m off the foot at t = {rec.time_s[k]:.3f} s"


def test_contact_forces_push_and_stay_in_the_friction_cone(solved):
    _, rec, _, _ = solved
    for W in (np.asarray(rec.grf_left), np.asarray(rec.grf_right)):
        assert W[:, 2].min() >= -1.0  # N: no pulling on the ground
        ft = np.linalg.norm(W[:, :2], axis=1)
        assert np.all(ft <= np.maximum(W[:, 2], 0.0) + 1e-6)


def test_joint_and_effort_limits_of_the_urdf_hold(physics):
    p = physics
    m = p["model"]
    lo, hi = m.lowerPositionLimit, m.upperPositionLimit
    for j, nm in enumerate(p["names"]):
        if nm == "GT1":
            continue
        assert p["Q"][:, j].min() >= lo[j] - 1e-6 and p["Q"][:, j].max() <= hi[j] + 1e-6, nm
        if p["act"][j]:
            assert np.abs(p["TAU"][:, j]).max() <= m.effortLimit[j] * (1 + 1e-6), (
                f"{nm}: {np.abs(p['TAU'][:, j]).max():.1f} N*m > effort {m.effortLimit[j]:.1f}")


def test_the_stride_is_periodic(solved):
    _, rec, _, _ = solved
    keep = [i for i, nm in enumerate(rec.dof_names) if nm != "GT1"]
    gap = np.abs(rec.q[-1, keep] - rec.q[0, keep]).max()
    assert gap <= 1e-3, f"q(T) - q(0) = {gap:.2e}"
    gt1 = rec.dof_names.index("GT1")
    assert rec.q[-1, gt1] - rec.q[0, gt1] > 1.0  # it went forward: two steps of ~0.7 m


# ---- it looks like jogging ----------------------------------------------------------------------------
def test_each_foot_carries_the_body_through_its_stance(solved):
    """Vertical GRF in body weights, at every published sample: one loading phase per foot and stride, with
    a single peak (prominence >= 0.1 BW, as jog-analyze counts them) of jogging size.

    The formulation's vertical_load_shape rows make F_z rise and fall at the dynamic nodes
    (docs/formulation.md, "Why two humps"); this checks the published samples between them too."""
    _, rec, _, _ = solved
    bw = rec.body_weight_n
    for side, W in (("left", np.asarray(rec.grf_left)), ("right", np.asarray(rec.grf_right))):
        fz = W[:, 2] / bw
        peaks, dip = vertical_force_peaks(fz)
        assert len(peaks) == 1, (f"{side} foot: {len(peaks)} vertical GRF peaks at t = "
                                 f"{[round(float(rec.time_s[i]), 3) for i in peaks]} s (low between: {dip} BW)")
        loaded = fz > 0.05
        # one contiguous loaded interval (allowing the stride's wrap-around at t = 0 / T)
        changes = int(np.count_nonzero(np.diff(loaded.astype(int)) != 0))
        assert changes <= 2, f"{changes} load on/off changes in one stride"
        assert 1.2 <= fz.max() <= 3.5, f"vertical GRF peak {fz.max():.2f} BW"
        assert 0.35 <= loaded.mean() <= 0.65, f"stance {loaded.mean():.2f} of the stride"


def test_fore_aft_grf_brakes_once_then_propels_once(solved):
    """At every published sample of each stance (read from its strike, across t = 0 / T): the forces beyond
    +-0.02 BW are braking ones first, then propulsive ones, with one change between them."""
    _, rec, _, _ = solved
    bw = rec.body_weight_n
    for side, W in (("left", np.asarray(rec.grf_left)), ("right", np.asarray(rec.grf_right))):
        loaded = W[:, 2] > 0.05 * bw
        start = int(np.flatnonzero(~loaded)[-1]) + 1  # the sample after the last unloaded one: the strike
        order = np.roll(np.arange(len(loaded)), -start)
        stance = order[loaded[order]]
        fx = W[stance, 0] / bw
        signs = np.sign(fx[np.abs(fx) > 0.02])
        runs = [int(v) for k, v in enumerate(signs) if k == 0 or v != signs[k - 1]]
        assert runs == [-1, 1], f"{side} foot: fore-aft sign sequence {runs} over the stance"
        assert fx.min() < -0.02 and fx.max() > 0.02


def test_hip_and_knee_move_with_jogging_amplitude(solved):
    _, rec, _, _ = solved
    deg = np.degrees
    for side in ("Left", "Right"):
        hip = deg(rec.q[:, rec.dof_names.index(f"{side}Hip_FlexionExtension")])
        knee = deg(rec.q[:, rec.dof_names.index(f"{side}Knee_ExtensionFlexion")])
        assert 25.0 <= hip.max() - hip.min() <= 80.0, f"{side} hip range {hip.max() - hip.min():.0f} deg"
        # knee flexion is negative (model/joints.py): swing flexion of jogging is 60-110 deg
        assert -130.0 <= knee.min() <= -50.0, f"{side} knee peak flexion {knee.min():.0f} deg"


def test_the_head_hands_and_clavicles_stay_near_neutral(solved):
    """The DOFs with no counterpart in the trial (neck, clavicles, wrists, subtalar, mid-foot) are held near neutral
    (config/solver.yaml untracked_neutral_weight): untracked, the lower neck bent through 1.35 rad (77 deg) and the
    wrists flexed through 2.26 rad at up to 37.7 rad/s, a head and hands no runner has."""
    _, rec, _, _ = solved
    from jog_prediction.model.joints import DOF_NAMES
    from jog_prediction.reference import load_reference_stride

    names = [n for n, t in zip(DOF_NAMES, load_reference_stride().tracked) if not t]
    assert len(names) == 17 and "LowerNeck_LeftRightBending" in names and "LeftWrist_ExtensionFlexion" in names
    q, qd = np.asarray(rec.q), np.asarray(rec.qd)
    for n in names:
        i = rec.dof_names.index(n)
        span, fastest = float(np.ptp(q[:, i])), float(np.abs(qd[:, i]).max())
        assert span < 1.0 and fastest < 20.0, f"{n}: range {span:.2f} rad, up to {fastest:.1f} rad/s"


def test_jog_analyze_writes_the_thesis_figures(solved, tmp_path):
    _, _, bag, _ = solved
    proc = subprocess.run([str(BIN / "jog-analyze"), str(bag), "--plots", str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    assert "audit passed" in proc.stdout
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert len(pngs) >= 4 and any(n.startswith("slices_") for n in pngs), pngs
    for p in tmp_path.glob("*.png"):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


def test_the_last_stage_again_with_a_node_added_between_two_nodes_holds_its_rows_there(solved):
    """pipeline.predict's refinement (config/solver.yaml, between_node_refinements): the last stage solved again
    from the session's solution with a dynamic node added between two of its nodes, where the solution's torque
    is nearest its effort; a real IPOPT run from the stored solution's primal-dual point, carried to the finer
    grid (solver/grid_transfer.py)."""
    from jog_msgs_py.task import load_task, thesis_task_path
    from jog_prediction import pipeline
    from jog_prediction.formulation.stride import with_extra_nodes, with_nodes
    from jog_prediction.solver.ipopt import Refinement, sample_motion, solve_stride
    from jog_prediction.solver.nlp import StrideNLP
    from jog_prediction.solver.solution_cache import SolutionCache

    _, rec, _, _ = solved
    task = load_task(str(thesis_task_path()))
    _, _, problem = pipeline._problem_for(task)
    warm = SolutionCache().load(problem)  # the session's cache (conftest.py: JOG_PREDICTION_CACHE)
    assert warm is not None, "the session's solve stored no solution"
    last = problem.settings.stages[-1]
    grid = with_nodes(problem, last.nodes).node_times
    # the sample farthest from every node (of those where a torque is nearest its effort): its worst between nodes
    model = load_urdf_model(rec.urdf)
    perm = dof_permutation(model, rec.dof_names)
    effort = np.asarray(model.effortLimit)[6:]
    rel = np.max(np.abs(np.asarray(rec.tau)[:, perm][:, 6:]) / effort, axis=1)
    t_all = np.asarray(rec.time_s)
    between = np.min(np.abs(t_all[:, None] - grid[None, :]), axis=1) > 2e-3
    t_new = float(t_all[between][np.argmax(rel[between])])
    refined = solve_stride(problem, refine=Refinement(warm.x[:problem.n_variables], (t_new,), warm))
    s = refined.summary
    assert s.success, s.message
    # it resumes where the solution was: a near start, few iterations (a solve from the reference takes ~250)
    assert s.extra["refined_start_violation"] <= problem.settings.cached_start_near_violation
    assert s.iterations <= 30, s.iterations
    assert len(s.stages) == 1 and s.stages[0].name == f"{last.name} (dynamic nodes added at t = {t_new:.3f} s)"
    assert s.extra["nodes"] == grid.size + 1 and s.extra["refined_nodes_s"] == [t_new]
    assert refined.final is not None and refined.final.x.size > warm.x.size  # the finer grid's: the next start
    # the rows hold at the added node, and the motion passes the audit
    prob = with_extra_nodes(with_nodes(problem, last.nodes), (t_new,))
    k = int(np.flatnonzero(np.isclose(prob.node_times, t_new, atol=1e-9))[0])
    nlp = StrideNLP(prob)
    lb, ub = nlp.bounds(last.constraints)
    g = nlp.g_value(nlp.lift(refined.x))
    R = prob.groups[0].rows.size
    rows = slice(k * R, (k + 1) * R)
    assert np.all(g[rows] >= lb[rows] - 1e-6) and np.all(g[rows] <= ub[rows] + 1e-6)
    report = audit_motion(sample_motion(problem, refined.x, s, "refined"), periodicity="stride")
    assert report.passed, report.failure_reason()
