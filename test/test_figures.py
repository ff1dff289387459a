"""Figures and metrics on a synthetic motion (kinematics and GRF made up, not physical: drawing needs neither)."""
from __future__ import annotations

import dataclasses
import json

import matplotlib.image as mpimg
import numpy as np
import pytest

from jog_prediction.analysis import motion_metrics, save_figures
from jog_prediction.analysis.figures import FIGURE_NAMES
from jog_prediction.model import Loads, build_human_model
from jog_prediction.model.joints import DOF_INDEX, DOF_NAMES
from jog_prediction.motion import Motion, SolveStage, SolveSummary


def synthetic(human, label="synthetic", n=41, amp=1.0) -> Motion:
    t = np.linspace(0.0, 0.8, n)
    ph = 2 * np.pi * t / t[-1]
    q = np.tile(human.standing_configuration(), (n, 1))
    q[:, DOF_INDEX["GT1"]] = 2.0 * t  # moving forward at 2 m/s
    for side, s in (("Left", 1.0), ("Right", -1.0)):
        q[:, DOF_INDEX[f"{side}Hip_FlexionExtension"]] = amp * 0.4 * s * np.sin(ph)
        q[:, DOF_INDEX[f"{side}Knee_ExtensionFlexion"]] = -amp * 0.6 * (1 - np.cos(ph + (s < 0) * np.pi)) / 2
        q[:, DOF_INDEX[f"{side}Shoulder_ExtensionForwardFlexion"]] = -amp * 0.3 * s * np.sin(ph)
        q[:, DOF_INDEX[f"{side}Elbow_FlexionExtension"]] = 1.2
    tau = np.zeros_like(q)
    tau[:, 6:] = 50.0 * np.sin(ph)[:, None] * amp
    bw = human.body_weight_n
    gl, gr = np.zeros((n, 6)), np.zeros((n, 6))
    for g, y, s in ((gl, 0.09, 1.0), (gr, -0.09, -1.0)):
        g[:, 2] = bw * (0.5 + 0.3 * s * np.sin(ph))  # both feet loaded all along
        g[:, 0] = 0.2 * bw * np.sin(2 * ph)
        g[:, 1] = -0.05 * s * bw
        g[:, 3] = y * g[:, 2]
        g[:, 4] = -0.05 * g[:, 2]
    W = gl + gr
    zmp = np.column_stack([-W[:, 4] / W[:, 2], W[:, 3] / W[:, 2], np.zeros(n)])
    stage = SolveStage("stage 1", {"tracking": 1.0}, True, "Solve_Succeeded", 12, 1.5, 2.49, 1e-9)
    summary = SolveSummary(label, True, "", {"tracking": 2.491, "effort": 1.6738}, 1e-9, 12, 3.25, (stage,))
    return Motion(label, DOF_NAMES, t, q, np.gradient(q, t, axis=0), np.zeros_like(q), tau, gl, gr, zmp,
                  human.to_urdf(), bw, summary)


@pytest.fixture(scope="module")
def motions():
    plain = build_human_model()
    loaded = build_human_model(loads=Loads(backpack_kg=18.14))
    return [synthetic(plain, "no load"), synthetic(loaded, "40 lb backpack", n=53, amp=0.8)]


def test_save_figures_writes_the_expected_pngs(motions, tmp_path):
    paths = save_figures(motions, ["no load", "40 lb backpack"], tmp_path / "fig")
    names = [p.name for p in paths]
    assert names == list(FIGURE_NAMES) + ["slices_no_load.png", "slices_40_lb_backpack.png"]
    for p in paths:
        assert p.is_file() and p.stat().st_size > 10_000, p
        img = mpimg.imread(p)
        assert img.ndim == 3 and img.shape[0] >= 1000 and img.shape[1] >= 1000, (p.name, img.shape)
        assert np.std(img[..., :3]) > 0.01, f"{p.name} is blank"


def test_save_figures_single_motion_and_label_checks(motions, tmp_path):
    paths = save_figures(motions[0], out_dir=tmp_path)  # labels default to the task ids
    assert [p.name for p in paths][-1] == "slices_no_load.png"
    with pytest.raises(ValueError):
        save_figures(motions, ["only one"], tmp_path)


def test_metrics_are_json_and_read_the_motion(motions):
    m = motions[0]
    met = motion_metrics(m)
    text = json.dumps(met, allow_nan=False)
    assert json.loads(text) == met
    for side in ("left", "right"):
        assert met["grf"][side]["stance_fraction"] == 1.0
        assert met["grf"][side]["vertical_peak_bw"] == pytest.approx(0.8, abs=0.01)
        assert met["grf"][side]["fore_aft_min_bw"] == pytest.approx(-0.2, abs=0.01)
        assert met["grf"][side]["fore_aft_max_bw"] == pytest.approx(0.2, abs=0.01)
    assert met["range_of_motion"]["left_hip"]["range_deg"] == pytest.approx(np.degrees(0.8), rel=0.02)
    assert met["range_of_motion"]["left_knee"]["min_deg"] == pytest.approx(-np.degrees(0.6), rel=0.02)
    assert met["peak_torque"]["right_knee"]["peak_abs_nm"] == pytest.approx(50.0, rel=0.02)
    assert met["peak_torque"]["right_knee"]["peak_abs_nm_per_kg"] == pytest.approx(50.0 / 83.26, rel=0.02)
    # the arms' torques too (a load in the left hand changes them most), but no arm range-of-motion rows
    assert met["peak_torque"]["left_elbow"]["dof"] == "LeftElbow_FlexionExtension"
    assert met["peak_torque"]["left_shoulder"]["peak_abs_nm"] == pytest.approx(50.0, rel=0.02)
    assert "left_elbow" not in met["range_of_motion"]
    assert met["solve"]["objective_terms"] == {"tracking": 2.491, "effort": 1.6738}
    assert met["solve"]["wall_time_s"] == 3.25 and met["solve"]["stages"][0]["iterations"] == 12


def test_stance_fraction_counts_flight(motions):
    m = motions[0]
    gl = m.grf_left.copy()
    gl[: len(gl) // 2] = 0.0  # the first half in the air
    met = motion_metrics(dataclasses.replace(m, grf_left=gl))
    assert met["grf"]["left"]["stance_fraction"] == pytest.approx(0.5, abs=0.03)
    assert met["grf"]["right"]["stance_fraction"] == 1.0


def test_the_grf_toward_the_turn_centre_is_measured_from_each_foot(motions):
    """Synthetic feet at y = +-0.09 m pushed sideways by -+0.05 BW (toward each other): with the turn centre far
    to the right (a cw curve) the left foot's force points toward it and the right foot's away."""
    from jog_prediction.motion import StrideTurn

    m = motions[0]
    assert "toward_turn_centre" not in motion_metrics(m)  # a straight stride
    met = motion_metrics(dataclasses.replace(m, stride_turn=StrideTurn(-0.9, (0.05, -1.5))))["toward_turn_centre"]
    assert met["left"]["mean_bw"] == pytest.approx(0.05, abs=1e-9)
    assert met["left"]["fraction_toward"] == 1.0
    assert met["right"]["mean_bw"] == pytest.approx(-0.05, abs=1e-9)
    assert met["right"]["fraction_toward"] == 0.0
    assert met["total_mean_bw"] == pytest.approx(0.0, abs=1e-9)
    # seen from ahead (centre at x = +100 m) the feet's fore-aft force is what points to it: 0.2 BW sin(2 ph)
    ahead = motion_metrics(dataclasses.replace(m, stride_turn=StrideTurn(0.9, (100.0, 0.0))))["toward_turn_centre"]
    assert ahead["left"]["min_bw"] == pytest.approx(-0.2, abs=0.01)
    assert ahead["left"]["fraction_toward"] == pytest.approx(0.5, abs=0.1)  # 41 samples, zeros at the ends


def test_the_spine_posture_sums_the_four_levels_and_reads_the_bend_toward_a_turn_centre(motions):
    """Flexion + forward (the model's ExtensionFlexion is + for extension), lateral bend + to the left; on a cw curve
    (the centre on the right) a bend to the right is toward the centre."""
    from jog_prediction.motion import StrideTurn

    m = motions[0]
    q = np.array(m.q, dtype=float)
    for level in ("SpineLow", "SpineMidLow", "SpineMidHigh", "SpineHigh"):
        q[:, m.dof_names.index(f"{level}_ExtensionFlexion")] = -0.1
        q[:, m.dof_names.index(f"{level}_LeftRightBend")] = np.linspace(-0.1, 0.0, len(q))
    bent = dataclasses.replace(m, q=q)
    spine = motion_metrics(bent)["spine"]
    assert spine["flexion_mean_deg"] == pytest.approx(4 * np.degrees(0.1))
    assert spine["flexion_max_deg"] == pytest.approx(4 * np.degrees(0.1))
    assert spine["lateral_bend_mean_deg"] == pytest.approx(-2 * np.degrees(0.1))
    assert spine["lateral_bend_peak_abs_deg"] == pytest.approx(4 * np.degrees(0.1))
    assert "lateral_bend_toward_centre_mean_deg" not in spine  # a straight stride
    for turn, toward in ((-0.9, 2.0), (0.9, -2.0)):  # cw, ccw
        spine = motion_metrics(dataclasses.replace(bent, stride_turn=StrideTurn(turn, (0.0, 1.5 * np.sign(turn)))))
        assert spine["spine"]["lateral_bend_toward_centre_mean_deg"] == pytest.approx(toward * np.degrees(0.1))


def test_the_strength_use_measures_each_torque_against_a_reference_subjects_static_limit_of_its_direction(motions):
    """strength.peak_over_reference_static: tau / tau^U or tau / tau^L of config/torque_limits.yaml at the
    motion's body mass, worst DOF; strength.strength_scale: the motion's URDF effort limits over those."""
    from jog_prediction.model import Subject
    from jog_prediction.model.limits import load_torque_limits

    m = motions[0]
    tau = np.zeros_like(np.array(m.tau, dtype=float))
    ref = load_torque_limits(m.body_weight_n / 9.81)
    knee, hip = m.dof_names.index("RightKnee_ExtensionFlexion"), m.dof_names.index("LeftHip_ExternalRotationInternalRotation")
    tau[3, knee] = 0.5 * ref.upper[knee]
    tau[5, hip] = 1.8 * ref.lower[hip]  # 1.8 x the hip's strength in its negative direction
    tau[6, hip] = 0.9 * ref.upper[hip]
    got = motion_metrics(dataclasses.replace(m, tau=tau))["strength"]
    assert got["worst_dof"] == "LeftHip_ExternalRotationInternalRotation"
    assert got["peak_over_reference_static"] == pytest.approx(1.8, rel=1e-3)  # g: the metrics' 9.81 vs the model's
    assert [d["dof"] for d in got["worst_dofs"][:2]] == [m.dof_names[hip], m.dof_names[knee]]
    assert got["strength_scale"] == pytest.approx(1.0)
    strong = build_human_model(Subject(strength_scale=2.0))
    got2 = motion_metrics(dataclasses.replace(m, tau=tau, urdf=strong.to_urdf()))["strength"]
    assert got2["strength_scale"] == pytest.approx(2.0)
    assert got2["peak_over_reference_static"] == pytest.approx(got["peak_over_reference_static"])
