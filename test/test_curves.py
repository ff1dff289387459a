"""Cause and effect on a curved path (thesis ch. 5): the clockwise and the counter-clockwise stride around the
marker (R = 1.5 m), each solved from the reference through the CLI, its physics audited from the bag, and what a
curve does to the motion: the ground force points toward the turn centre and supplies the centre of mass's
centripetal force, and the body leans into the turn as a whole, its trunk upright.

A curve solve takes 2-4 min on 2 cores; the loaded curves are the load studies' (`jog-study run
cw_stride_loads`, docs/studies.md).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from jog_prediction.analysis.audit import audit_motion, dof_permutation, load_urdf_model, zmp_of_wrench
from jog_prediction.analysis.metrics import motion_metrics
from jog_prediction.bag import read_motion
from solves import solve_thesis_task

RADIUS_M = 1.5


@pytest.fixture(scope="module", params=["cw", "ccw"])
def curve(request, tmp_path_factory):
    """(the JSON summary, the recorded motion, stderr, the path) of the stride on the path."""
    path = request.param
    out = tmp_path_factory.mktemp(path)
    summary, stderr = solve_thesis_task(out, f"path={path}", f"radius_m={RADIUS_M}", f"id={path}")
    return summary, read_motion(out / path), stderr, path


def _centre_of_mass(motion) -> tuple[np.ndarray, float]:
    """The motion's centre of mass at each sample (pinocchio, from the bag's URDF) and the model's gravity."""
    model = load_urdf_model(motion.urdf)
    data = model.createData()
    perm = dof_permutation(model, motion.dof_names)
    com = np.array([pin.centerOfMass(model, data, q[perm], False) for q in np.asarray(motion.q)])
    return com, float(-model.gravity.linear[2])


def test_the_curved_stride_solves_and_passes_the_audit(curve):
    summary, motion, stderr, path = curve
    assert "cached solution" not in stderr  # the session's only stride on this path: a full solve
    turn = motion.stride_turn
    # clockwise: the heading turns right (negative about +z); counter-clockwise: left
    assert turn is not None and np.sign(turn.heading_change_rad) == (-1.0 if path == "cw" else 1.0)
    report = audit_motion(motion, periodicity="stride")
    assert report.passed, report.text()


def test_the_ground_force_points_toward_the_turn_centre_and_turns_the_centre_of_mass(curve):
    _, motion, _, _ = curve
    toward = motion_metrics(motion)["toward_turn_centre"]
    for side in ("left", "right"):
        # inward through each stance; a few samples by a toe-off or strike carry < 0.2 BW (docs/formulation.md)
        assert toward[side]["mean_bw"] > 0.15, (side, toward[side])
        assert toward[side]["fraction_toward"] >= 0.95, (side, toward[side])
    # Newton, recomputed: the inward force over the stride is what turns the centre of mass on its circle at the
    # stride's angular rate (its radius from pinocchio: a point mass on the 1.5 m path would need 0.272 BW)
    com, g = _centre_of_mass(motion)
    r_com = np.linalg.norm(com[:, :2] - np.asarray(motion.stride_turn.turn_centre_xy_m), axis=1).mean()
    omega = abs(motion.stride_turn.heading_change_rad) / motion.duration_s
    need_bw = omega ** 2 * r_com / g  # m omega^2 r in body weights (m g)
    assert toward["total_mean_bw"] == pytest.approx(need_bw, rel=0.1), (toward["total_mean_bw"], need_bw, r_com)


def test_the_body_leans_into_the_turn_with_an_upright_trunk(curve):
    _, motion, _, _ = curve
    com, _ = _centre_of_mass(motion)
    c = np.asarray(motion.stride_turn.turn_centre_xy_m)
    r_com = np.linalg.norm(com[:, :2] - c, axis=1)
    w = motion.grf_left + motion.grf_right
    loaded = w[:, 2] > 0.05 * motion.body_weight_n
    cop = zmp_of_wrench(w[loaded])[:, :2]
    r_cop = np.linalg.norm(cop - c, axis=1)
    # the line from the centre of pressure to the centre of mass leans toward the centre by about
    # atan(a / g) of the centre of mass's centripetal acceleration (12.8 deg here; 15.2 deg for v = 2 m/s on R)
    lean = np.degrees(np.arctan2(r_cop - r_com[loaded], com[loaded, 2]))
    assert 9.0 < np.average(lean, weights=w[loaded, 2]) < 17.0
    # the trunk stays upright over the leaning pelvis: the spine's mean flexion (four levels, + forward) is the
    # straight stride's extension, not the 34 deg hunch of the reference bent along the path upright (session 12)
    spine = motion_metrics(motion)["spine"]
    assert spine["flexion_mean_deg"] < 5.0, spine
    assert spine["lateral_bend_toward_centre_mean_deg"] < 5.0, spine
