"""Cause and effect of a backpack (thesis ch. 3.3 / 4.3 load studies) and of the gun in the left hand (sec.
4.1.1): the 40 lb case and the 3.4 kg hand load, each solved through the CLI from the session's unloaded solve
(the cache's nearest-load start), then compared with it.

The unloaded motion is the session's one full solve (conftest.py ``solved``); the loaded one runs only the last
stage, from the unloaded solution (solver/solution_cache.py ``load_nearest``): a real IPOPT run whose bag is
audited like any other.
"""
from __future__ import annotations


import numpy as np
import pytest

from jog_prediction.analysis.audit import audit_motion
from jog_prediction.analysis.metrics import motion_metrics
from jog_prediction.bag import read_motion
from jog_prediction.formulation.settings import FormulationSettings
from solves import solve_thesis_task

BACKPACK_40LB_KG = 18.14
GUN_KG = 3.4  # config/studies/straight_stride_hand_load.yaml: an assumed carbine (the thesis states no mass)


@pytest.fixture(scope="module")
def loaded(solved, tmp_path_factory):
    out = tmp_path_factory.mktemp("backpack")
    summary, stderr = solve_thesis_task(out, f"loads.backpack_kg={BACKPACK_40LB_KG}", "id=backpack_40lb")
    return summary, read_motion(out / "backpack_40lb"), stderr


def test_the_loaded_task_starts_from_the_unloaded_solution_and_passes_the_audit(loaded):
    summary, motion, stderr = loaded
    assert "from the cached solution with backpack 0 kg, left hand 0 kg" in stderr
    # it converged from there: no fall-back to the full staged solve (config/solver.yaml, cached_start_max_iter)
    assert "did not converge" not in stderr and "[kinematic]" not in stderr
    assert summary["iterations"] <= FormulationSettings.load().cached_start_max_iter
    report = audit_motion(motion, periodicity="stride")
    assert report.passed, report.text()


def test_a_ten_percent_heavier_backpack_re_plans_from_the_40_lb_solution_near_it(loaded, tmp_path):
    """A small change of the task starts from a point that nearly holds its rows: IPOPT's barrier parameter starts
    small there (config/solver.yaml cached_start_mu_init, cached_start_near_violation), and the last stage
    converges in a few iterations (session 14: 9, against 74 with the far starts' 1e-3) to a motion that passes
    the audit."""
    settings = FormulationSettings.load()
    kg = round(1.1 * BACKPACK_40LB_KG, 3)
    summary, stderr = solve_thesis_task(tmp_path, f"loads.backpack_kg={kg}", "id=backpack_44lb")
    assert "from the cached solution with backpack 18.14 kg, left hand 0 kg" in stderr
    assert f"mu_init {settings.cached_start_mu_init:g}" in stderr, stderr[-2000:]
    assert "[kinematic]" not in stderr  # no fall-back to the staged solve
    assert summary["iterations"] <= 30
    report = audit_motion(read_motion(tmp_path / "backpack_44lb"), periodicity="stride")
    assert report.passed, report.text()


def _spine_flexion_deg(motion) -> np.ndarray:
    """Sum over the four spine levels of flexion (the model's ExtensionFlexion is + for extension)."""
    cols = [motion.dof_names.index(f"{level}_ExtensionFlexion")
            for level in ("SpineLow", "SpineMidLow", "SpineMidHigh", "SpineHigh")]
    return -np.degrees(np.asarray(motion.q)[:, cols].sum(axis=1))


def test_peak_vertical_grf_and_spine_flexion_grow_with_the_backpack(solved, loaded):
    _, base, _, _ = solved
    _, heavy, _ = loaded
    bw = base.body_weight_n  # the subject's weight: the load adds to the force, not to the unit
    assert heavy.body_weight_n == pytest.approx(bw)
    for side in ("left", "right"):
        f0 = np.asarray(getattr(base, f"grf_{side}"))[:, 2].max() / bw
        f1 = np.asarray(getattr(heavy, f"grf_{side}"))[:, 2].max() / bw
        # the 18.14 kg load is 22 % of the body mass: the stance foot carries it
        assert f1 > f0 + 0.1, f"{side} peak vertical GRF {f0:.2f} -> {f1:.2f} BW"
    s0, s1 = _spine_flexion_deg(base).mean(), _spine_flexion_deg(heavy).mean()
    assert s1 > s0, f"mean spine flexion {s0:.1f} -> {s1:.1f} deg"


@pytest.fixture(scope="module")
def gun(solved, tmp_path_factory):
    out = tmp_path_factory.mktemp("gun")
    summary, stderr = solve_thesis_task(out, f"loads.left_hand_kg={GUN_KG}", "id=left_hand_gun")
    return summary, read_motion(out / "left_hand_gun"), stderr


def test_the_gun_in_the_left_hand_loads_the_left_arm_and_the_motion_passes_the_audit(solved, gun):
    _, base, _, _ = solved
    summary, armed, stderr = gun
    assert "from the cached solution with backpack 0 kg, left hand 0 kg" in stderr
    assert "did not converge" not in stderr and "[kinematic]" not in stderr
    report = audit_motion(armed, periodicity="stride")
    assert report.passed, report.text()
    # the 3.4 kg held ~0.3 m in front of the elbow weighs ~10 N*m on it, more as the arm swings: the left
    # elbow's and shoulder's peak torques grow, the right arm's stay within a few N*m
    p0, p1 = (motion_metrics(m)["peak_torque"] for m in (base, armed))
    for joint, more in (("left_elbow", 15.0), ("left_shoulder", 5.0)):
        t0, t1 = p0[joint]["peak_abs_nm"], p1[joint]["peak_abs_nm"]
        assert t1 > t0 + more, f"{joint} peak |torque| {t0:.1f} -> {t1:.1f} N*m"
    t0, t1 = p0["right_elbow"]["peak_abs_nm"], p1["right_elbow"]["peak_abs_nm"]
    assert abs(t1 - t0) < 10.0, f"right elbow peak |torque| {t0:.1f} -> {t1:.1f} N*m"
