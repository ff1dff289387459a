"""Joint angle limits, static torque limits and dynamic strength (jog_prediction.model.limits, config/*.yaml)."""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml

from jog_prediction.model import limits as L
from jog_prediction.model.joints import (
    ACTUATED_DOF_NAMES,
    DOF_INDEX,
    DOF_NAMES,
    NDOF,
    ROOT_DOF_NAMES,
    mirror_partner,
)

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
JOINT_YAML, TORQUE_YAML, STRENGTH_YAML = (
    CONFIG / n for n in ("joint_limits.yaml", "torque_limits.yaml", "strength.yaml")
)
REF_MASS = 83.26

REQUIRED_STRENGTH = tuple(n for n in ACTUATED_DOF_NAMES if n.startswith("Spine")) + tuple(
    f"{side}{dof}"
    for side in ("Right", "Left")
    for dof in ("Hip_FlexionExtension", "Hip_AbductionAdduction", "Knee_ExtensionFlexion", "Elbow_FlexionExtension")
)


@pytest.fixture(scope="module")
def joint_limits() -> L.JointLimits:
    return L.load_joint_limits(JOINT_YAML)


@pytest.fixture(scope="module")
def torque_limits() -> L.TorqueLimits:
    return L.load_torque_limits(REF_MASS, TORQUE_YAML)


@pytest.fixture(scope="module")
def strength(torque_limits) -> L.StrengthModel:
    return L.load_strength_model(REF_MASS, STRENGTH_YAML, torque_limits=torque_limits)


def _raw(path: Path) -> dict:
    # a JSON round trip un-shares YAML anchors/aliases, so editing one side's entry leaves the other alone
    return json.loads(json.dumps(yaml.safe_load(path.read_text())))


def _key_count(path: Path, name: str) -> int:
    return len(re.findall(rf"^\s*{re.escape(name)}\s*:", path.read_text(), flags=re.MULTILINE))


def _neutral_with(strength: L.StrengthModel, angles: np.ndarray) -> np.ndarray:
    q = np.zeros(NDOF)
    q[list(strength.dof_indices)] = angles
    return q


# ---------------------------------------------------------------------------------------------------- configs


def test_joint_limits_config_names_each_exactly_once():
    dofs = _raw(JOINT_YAML)["dofs"]
    assert list(dofs) == list(DOF_NAMES)  # all 55, in DOF order
    for name in DOF_NAMES:
        assert _key_count(JOINT_YAML, name) == 1, name


def test_torque_limits_config_names_each_exactly_once():
    raw = _raw(TORQUE_YAML)
    assert set(raw["dofs"]) == set(ACTUATED_DOF_NAMES) and len(raw["dofs"]) == 49
    assert raw["unactuated"] == list(ROOT_DOF_NAMES)
    for name in ACTUATED_DOF_NAMES:
        assert _key_count(TORQUE_YAML, name) == 1, name


def test_strength_config_covers_the_thesis_joints_once():
    names = list(_raw(STRENGTH_YAML)["dofs"])
    assert set(REQUIRED_STRENGTH) <= set(names)
    assert set(names) <= set(ACTUATED_DOF_NAMES)
    for name in names:
        assert _key_count(STRENGTH_YAML, name) == 1, name


@pytest.mark.parametrize("path", [JOINT_YAML, TORQUE_YAML, STRENGTH_YAML], ids=lambda p: p.name)
def test_every_entry_has_a_source_that_cites_a_reference(path):
    raw = _raw(path)
    refs = set(raw["references"])
    for name, entry in raw["dofs"].items():
        items = [entry[d] for d in ("positive", "negative")] if "positive" in entry else [entry]
        for item in items:
            src = item.get("source", "")
            assert isinstance(src, str) and src.strip(), name
            assert any(r in src for r in refs), f"{name}: source cites none of {sorted(refs)}"


def test_paired_joints_have_mirror_image_values(joint_limits, torque_limits, strength):
    # same anatomical motion has the same sign on both sides, so left and right values are identical
    for name in DOF_NAMES:
        j, k = DOF_INDEX[name], DOF_INDEX[mirror_partner(name)]
        if name.startswith(("Right", "Left")):
            assert joint_limits.lower[j] == joint_limits.lower[k] and joint_limits.upper[j] == joint_limits.upper[k]
            assert torque_limits.lower[j] == torque_limits.lower[k] and torque_limits.upper[j] == torque_limits.upper[k]
    pos = {n: i for i, n in enumerate(strength.dof_names)}
    for name, i in pos.items():
        i2 = pos[mirror_partner(name)]
        for curves in (strength.positive, strength.negative):
            for field in ("tau_peak", "optimal_angle", "half_width", "omega_max", "curvature", "eccentric_max"):
                assert getattr(curves, field)[i] == getattr(curves, field)[i2], (name, field)


# ------------------------------------------------------------------------------------------- range of motion


def test_joint_limits_shapes_units_and_order(joint_limits):
    assert joint_limits.lower.shape == joint_limits.upper.shape == (NDOF,)
    assert np.all(joint_limits.lower < joint_limits.upper)
    assert not joint_limits.lower.flags.writeable
    raw = _raw(JOINT_YAML)["dofs"]
    knee = DOF_INDEX["RightKnee_ExtensionFlexion"]
    assert joint_limits.lower[knee] == pytest.approx(math.radians(raw["RightKnee_ExtensionFlexion"]["lower"]))
    assert joint_limits.upper[DOF_INDEX["GT3"]] == pytest.approx(raw["GT3"]["upper"])  # metres, not converted


def test_neutral_posture_strictly_inside_every_range(joint_limits):
    assert np.all(joint_limits.lower < 0.0) and np.all(joint_limits.upper > 0.0)
    assert joint_limits.contains(np.zeros(NDOF)).all()


def test_jogging_postures_fit_in_our_sign_convention(joint_limits):
    def admits(name, value):
        i = DOF_INDEX[name]
        return joint_limits.lower[i] <= value <= joint_limits.upper[i]

    for side in ("Right", "Left"):
        assert admits(f"{side}Knee_ExtensionFlexion", -2.0)        # ~115 deg of knee flexion in swing
        assert not admits(f"{side}Knee_ExtensionFlexion", +0.5)    # but no 30 deg hyperextension
        assert admits(f"{side}Hip_FlexionExtension", +1.0)         # thigh forward in swing
        assert admits(f"{side}Hip_FlexionExtension", -0.3)         # hip extension at toe-off
        assert admits(f"{side}Ankle_DorsiPlantarFlexion", -0.6)    # plantarflexion at push-off
        assert admits(f"{side}Ankle_DorsiPlantarFlexion", +0.3)    # dorsiflexion in mid-stance
        assert admits(f"{side}Elbow_FlexionExtension", +1.9)       # elbow bent ~110 deg
        assert not admits(f"{side}Elbow_FlexionExtension", -0.5)
        assert admits(f"{side}MidFootLateral_ExtensionFlexion", +0.6)  # toes bent up at push-off
    spine = [n for n in DOF_NAMES if n.startswith("Spine") and n.endswith("RightLeftRotation")]
    total = sum(joint_limits.upper[DOF_INDEX[n]] for n in spine)
    assert total == pytest.approx(math.radians(45.0))  # AAOS thoracolumbar rotation, split over the levels


def test_reference_running_motion_lies_within_the_limb_ranges(joint_limits):
    mot = ROOT / "data" / "mocap" / "bmclab_running_ik.mot"
    lines = mot.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip() == "endheader") + 1
    header = lines[start].split()
    data = np.array([[float(v) for v in line.split()] for line in lines[start + 1:] if line.strip()])
    col = {h: np.radians(data[:, i]) for i, h in enumerate(header)}
    # OpenSim coordinate -> (our DOF, sign): OpenSim knee and adduction/internal rotation are the opposite sense
    mapping = {
        "hip_flexion_{s}": ("{S}Hip_FlexionExtension", 1.0),
        "hip_adduction_{s}": ("{S}Hip_AbductionAdduction", -1.0),
        "hip_rotation_{s}": ("{S}Hip_ExternalRotationInternalRotation", -1.0),
        "knee_angle_{s}": ("{S}Knee_ExtensionFlexion", -1.0),
        "ankle_angle_{s}": ("{S}Ankle_DorsiPlantarFlexion", 1.0),
        "elbow_flex_{s}": ("{S}Elbow_FlexionExtension", 1.0),
    }
    for s, side in (("r", "Right"), ("l", "Left")):
        for coord, (dof, sign) in mapping.items():
            values = sign * col[coord.format(s=s)]
            i = DOF_INDEX[dof.format(S=side)]
            assert values.min() >= joint_limits.lower[i] and values.max() <= joint_limits.upper[i], dof


# ----------------------------------------------------------------------------------------------- torque limits


def test_torque_limits_signs_root_and_abs_max(torque_limits):
    act = torque_limits.actuated
    assert act.dtype == bool and act.sum() == 49
    assert not act[[DOF_INDEX[n] for n in ROOT_DOF_NAMES]].any()
    assert np.all(np.isneginf(torque_limits.lower[~act])) and np.all(np.isposinf(torque_limits.upper[~act]))
    assert np.all(torque_limits.lower[act] < 0.0) and np.all(torque_limits.upper[act] > 0.0)
    expected = max(np.abs(torque_limits.lower[act]).max(), torque_limits.upper[act].max())
    assert torque_limits.abs_max == expected and np.isfinite(torque_limits.abs_max)
    knee = DOF_INDEX["LeftKnee_ExtensionFlexion"]
    assert torque_limits.upper[knee] > -torque_limits.lower[knee] > 0  # extensors stronger than flexors
    hip = DOF_INDEX["LeftHip_FlexionExtension"]
    assert -torque_limits.lower[hip] > torque_limits.upper[hip]  # hip extension stronger than flexion


def test_mass_scaling_is_proportional_to_body_mass(torque_limits):
    light = L.load_torque_limits(60.0, TORQUE_YAML)
    act = light.actuated
    ratio = 60.0 / REF_MASS
    np.testing.assert_allclose(light.upper[act], torque_limits.upper[act] * ratio, rtol=1e-14)
    np.testing.assert_allclose(light.lower[act], torque_limits.lower[act] * ratio, rtol=1e-14)
    assert light.abs_max == pytest.approx(torque_limits.abs_max * ratio, rel=1e-14)
    assert light.scale == pytest.approx(ratio) and light.reference_mass_kg == REF_MASS

    s_ref = L.load_strength_model(REF_MASS, STRENGTH_YAML, torque_limits=torque_limits)
    s_light = L.load_strength_model(60.0, STRENGTH_YAML, torque_limits=light)
    rng = np.random.default_rng(3)
    q, qd = rng.uniform(-0.5, 0.5, (7, NDOF)), rng.uniform(-5, 5, (7, NDOF))
    for a, b in zip(s_light.bounds(q, qd), s_ref.bounds(q, qd)):
        np.testing.assert_allclose(a, b * ratio, rtol=1e-13)
    for bad in (0.0, -70.0, float("nan"), 1000.0):
        with pytest.raises(ValueError, match="body_mass_kg"):
            L.load_torque_limits(bad, TORQUE_YAML)
    with pytest.raises(ValueError, match="kg"):
        L.load_strength_model(70.0, STRENGTH_YAML, torque_limits=torque_limits)


def test_strength_scale_multiplies_every_static_and_dynamic_limit(torque_limits):
    """subject.strength_scale: a uniformly stronger subject of the same mass; the effort's |tau|max (eq. 2.4) stays
    the reference subject's."""
    strong = L.load_torque_limits(REF_MASS, TORQUE_YAML, strength_scale=2.0)
    act = strong.actuated
    np.testing.assert_allclose(strong.upper[act], 2.0 * torque_limits.upper[act], rtol=1e-14)
    np.testing.assert_allclose(strong.lower[act], 2.0 * torque_limits.lower[act], rtol=1e-14)
    assert strong.abs_max == pytest.approx(2.0 * torque_limits.abs_max, rel=1e-14)
    assert strong.effort_normaliser == pytest.approx(torque_limits.abs_max, rel=1e-14)  # the effort's measure
    assert (strong.strength_scale, strong.scale, torque_limits.strength_scale) == (2.0, 1.0, 1.0)
    s_ref = L.load_strength_model(REF_MASS, STRENGTH_YAML, torque_limits=torque_limits)
    s_strong = L.load_strength_model(REF_MASS, STRENGTH_YAML, torque_limits=strong)
    rng = np.random.default_rng(5)
    q, qd = rng.uniform(-0.5, 0.5, (7, NDOF)), rng.uniform(-5, 5, (7, NDOF))
    for a, b in zip(s_strong.bounds(q, qd), s_ref.bounds(q, qd)):
        np.testing.assert_allclose(a, 2.0 * b, rtol=1e-13)
    for bad in (0.0, -1.0, 0.2, 4.5, float("inf"), True):
        with pytest.raises(ValueError, match="strength_scale"):
            L.load_torque_limits(REF_MASS, TORQUE_YAML, strength_scale=bad)


def test_static_normalisations(torque_limits):
    act = torque_limits.actuated_indices
    lo, up = torque_limits.lower.copy(), torque_limits.upper.copy()
    lo[~torque_limits.actuated] = up[~torque_limits.actuated] = 0.0
    # eq. 2.10 as printed: [tau^L, tau^U] -> [0, 1] ...
    np.testing.assert_allclose(L.normalised_static_torque(lo, torque_limits), 0.0, atol=1e-15)
    np.testing.assert_allclose(L.normalised_static_torque(up, torque_limits), 1.0, atol=1e-15)
    # ... so its bound of -1 admits a torque a whole range below tau^L (the inconsistency the docstring records)
    too_low = lo - (up - lo)
    np.testing.assert_allclose(L.normalised_static_torque(too_low, torque_limits), -1.0, atol=1e-12)
    assert not L.static_torque_bounds_satisfied(too_low, torque_limits).any()
    # the form the solver uses: [-1, 1] <=> eq. 2.9
    np.testing.assert_allclose(L.scaled_static_torque(lo, torque_limits), -1.0, atol=1e-15)
    np.testing.assert_allclose(L.scaled_static_torque(up, torque_limits), 1.0, atol=1e-15)
    mid = 0.5 * (lo + up)
    assert L.static_torque_bounds_satisfied(mid, torque_limits).all()
    assert L.static_torque_bounds_satisfied(np.stack([lo, up]), torque_limits).shape == (2, 49)
    # CasADi evaluation agrees, one row per actuated DOF
    tau = ca.SX.sym("tau", NDOF)
    outputs = [L.scaled_static_torque(tau, torque_limits), L.normalised_static_torque(tau, torque_limits)]
    f = ca.Function("f", [tau], outputs)
    rng = np.random.default_rng(0)
    t = rng.uniform(-100, 100, NDOF)
    s_ca, n_ca = (np.asarray(v).ravel() for v in f(t))
    np.testing.assert_allclose(s_ca, L.scaled_static_torque(t, torque_limits), rtol=1e-14)
    np.testing.assert_allclose(n_ca, L.normalised_static_torque(t, torque_limits), rtol=1e-14)
    assert s_ca.shape == (len(act),)


# -------------------------------------------------------------------------------------------- dynamic strength


def test_strength_equals_static_limit_at_optimal_angle_and_rest(strength, torque_limits):
    idx = list(strength.dof_indices)
    qd = np.zeros(NDOF)
    _, up = strength.bounds(_neutral_with(strength, strength.positive.optimal_angle), qd)
    lo, _ = strength.bounds(_neutral_with(strength, strength.negative.optimal_angle), qd)
    np.testing.assert_allclose(up, torque_limits.upper[idx], rtol=1e-12)
    np.testing.assert_allclose(lo, torque_limits.lower[idx], rtol=1e-12)
    # and never above it at rest, whatever the angle
    rng = np.random.default_rng(1)
    lo_r, up_r = strength.bounds(rng.uniform(-1.5, 1.5, (200, NDOF)), np.zeros((200, NDOF)))
    assert np.all(up_r <= torque_limits.upper[idx] * (1 + 1e-12))
    assert np.all(lo_r >= torque_limits.lower[idx] * (1 + 1e-12))


def test_concentric_velocity_lowers_and_eccentric_raises_strength(strength, torque_limits):
    idx = list(strength.dof_indices)
    speeds = np.linspace(0.0, 20.0, 201)
    n = len(speeds)
    # positive direction (upper bound): concentric = qd > 0, eccentric = qd < 0
    q = np.tile(_neutral_with(strength, strength.positive.optimal_angle), (n, 1))
    qd = np.zeros((n, NDOF))
    qd[:, idx] = speeds[:, None]
    _, up_conc = strength.bounds(q, qd)
    _, up_ecc = strength.bounds(q, -qd)
    # negative direction (lower bound): concentric = qd < 0
    q = np.tile(_neutral_with(strength, strength.negative.optimal_angle), (n, 1))
    lo_conc, _ = strength.bounds(q, -qd)
    lo_ecc, _ = strength.bounds(q, qd)
    peak_up, peak_lo = torque_limits.upper[idx], -torque_limits.lower[idx]
    for mag_conc, mag_ecc, peak, ecc in (
        (up_conc, up_ecc, peak_up, strength.positive.eccentric_max),
        (-lo_conc, -lo_ecc, peak_lo, strength.negative.eccentric_max),
    ):
        assert np.all(np.diff(mag_conc, axis=0) < 0)           # strictly decreasing with concentric speed
        assert np.all(np.diff(mag_ecc, axis=0) > 0)            # strictly increasing with eccentric speed
        assert np.all(mag_ecc[1:] > peak) and np.all(mag_ecc <= ecc * peak * (1 + 1e-12))
        np.testing.assert_allclose(mag_ecc[-1], ecc * peak, rtol=0.02)   # plateau reached by 20 rad/s
        floor = strength.floor_fraction * peak
        assert np.all(mag_conc >= floor * 0.999)               # the floor holds past omega_max
        np.testing.assert_allclose(mag_conc[-1], floor, rtol=0.05)


def test_knee_extension_follows_hill_curve_through_andersons_points(strength, torque_limits):
    # Anderson et al. 2007 young-male knee extension: 75 % of isometric at C4 = 1.517 rad/s, 50 % at C5 = 3.952
    i = strength.dof_names.index("RightKnee_ExtensionFlexion")
    j = strength.dof_indices[i]
    q = _neutral_with(strength, strength.positive.optimal_angle)
    for speed, fraction in ((1.517, 0.75), (3.952, 0.5)):
        qd = np.zeros(NDOF)
        qd[j] = speed
        up = strength.bounds(q, qd)[1][i]
        assert up / torque_limits.upper[j] == pytest.approx(fraction, abs=0.03)


def test_bounds_keep_their_sign_over_the_operating_range(strength, joint_limits):
    rng = np.random.default_rng(2)
    n = 4000
    q = rng.uniform(joint_limits.lower, joint_limits.upper, (n, NDOF))
    qd = rng.uniform(-20.0, 20.0, (n, NDOF))
    lo, up = strength.bounds(q, qd)
    assert lo.shape == up.shape == (n, strength.size)
    assert np.all(np.isfinite(lo)) and np.all(np.isfinite(up))
    assert np.all(lo < 0.0) and np.all(up > 0.0)
    assert np.all(up >= strength.floor_fraction * strength.positive.tau_peak * 0.999)
    assert np.all(-lo >= strength.floor_fraction * strength.negative.tau_peak * 0.999)
    # vectorised evaluation equals the row-by-row one
    for k in (0, 17, n - 1):
        lo_k, up_k = strength.bounds(q[k], qd[k])
        np.testing.assert_array_equal(lo_k, lo[k])
        np.testing.assert_array_equal(up_k, up[k])


def _grid(strength, joint_limits, n, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(joint_limits.lower, joint_limits.upper, (n, NDOF))
    qd = rng.uniform(-20.0, 20.0, (n, NDOF))
    # the points where kinks would hide: zero velocity, optimal angles, both at once
    qd[: n // 4] = 0.0
    q[n // 8: n // 4] = _neutral_with(strength, strength.positive.optimal_angle)
    q[n // 4: n // 4 + n // 8] = _neutral_with(strength, strength.negative.optimal_angle)
    return q, qd


def test_numpy_and_casadi_agree(strength, joint_limits):
    q, qd = _grid(strength, joint_limits, 400, seed=4)
    lo_np, up_np = strength.bounds(q, qd)
    f = strength.casadi_function()
    lo_ca, up_ca = (np.asarray(v).T for v in f.map(len(q))(q.T, qd.T))
    np.testing.assert_allclose(lo_ca, lo_np, rtol=0, atol=1e-12)
    np.testing.assert_allclose(up_ca, up_np, rtol=0, atol=1e-12)
    # MX symbols and multi-column (55 x n) inputs work too
    qm, qdm = ca.MX.sym("q", NDOF, 3), ca.MX.sym("qd", NDOF, 3)
    fm = ca.Function("fm", [qm, qdm], list(strength.bounds(qm, qdm)))
    lo_m, up_m = (np.asarray(v).T for v in fm(q[:3].T, qd[:3].T))
    np.testing.assert_allclose(lo_m, lo_np[:3], atol=1e-12)
    np.testing.assert_allclose(up_m, up_np[:3], atol=1e-12)


def test_casadi_gradient_and_hessian_are_finite_and_continuous(strength, joint_limits):
    q, qd = ca.SX.sym("q", NDOF), ca.SX.sym("qd", NDOF)
    lo, up = strength.bounds(q, qd)
    out = ca.vertcat(lo, up)
    x = ca.vertcat(q, qd)
    lam = ca.SX.sym("lam", out.shape[0])
    hess, _ = ca.hessian(ca.dot(lam, out), x)
    f = ca.Function("derivs", [q, qd, lam], [ca.jacobian(out, x), hess])
    n = 300
    qv, qdv = _grid(strength, joint_limits, n, seed=5)
    lamv = np.random.default_rng(6).uniform(-1, 1, (out.shape[0], n))
    jac, hes = f.map(n)(qv.T, qdv.T, lamv)
    assert np.all(np.isfinite(np.asarray(jac))) and np.all(np.isfinite(np.asarray(hes)))
    # C2 across the concentric/eccentric switch (qd = 0): second derivatives match on both sides
    fv = ca.Function("h", [q, qd, lam], [hess])
    q0 = _neutral_with(strength, strength.positive.optimal_angle)
    lam1 = np.ones(out.shape[0])
    for eps in (1e-6,):
        h_minus = np.asarray(fv(q0, -eps * np.ones(NDOF), lam1))
        h_zero = np.asarray(fv(q0, np.zeros(NDOF), lam1))
        h_plus = np.asarray(fv(q0, eps * np.ones(NDOF), lam1))
        scale = np.abs(h_zero).max()
        assert np.abs(h_plus - h_minus).max() <= 1e-3 * scale


# ----------------------------------------------------------------------------------------- default locations


def test_default_config_locations_load():
    jl = L.load_joint_limits()
    tl = L.load_torque_limits(REF_MASS)
    sm = L.load_strength_model(REF_MASS)
    assert jl.lower.shape == (NDOF,) and tl.actuated.sum() == 49 and sm.size >= len(REQUIRED_STRENGTH)


# -------------------------------------------------------------------------------------------- malformed files


def _write(tmp_path: Path, name: str, data: dict) -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def test_malformed_joint_limits_name_the_dof(tmp_path):
    raw = _raw(JOINT_YAML)

    bad = _raw(JOINT_YAML)
    del bad["dofs"]["LeftKnee_ExtensionFlexion"]
    with pytest.raises(ValueError, match="missing DOF.*LeftKnee_ExtensionFlexion"):
        L.load_joint_limits(_write(tmp_path, "missing.yaml", bad))

    bad = _raw(JOINT_YAML)
    bad["dofs"]["RightHip_FlexionExtension"] = {"lower": 120.0, "upper": -30.0, "source": "AAOS1965"}
    with pytest.raises(ValueError, match="RightHip_FlexionExtension.*lower"):
        L.load_joint_limits(_write(tmp_path, "swapped.yaml", bad))

    bad = _raw(JOINT_YAML)
    bad["dofs"]["RightKnee_Flexion"] = {"lower": -1.0, "upper": 1.0, "source": "x"}
    with pytest.raises(ValueError, match="unknown DOF.*RightKnee_Flexion"):
        L.load_joint_limits(_write(tmp_path, "unknown.yaml", bad))

    bad = _raw(JOINT_YAML)
    del bad["dofs"]["GR2"]["source"]
    with pytest.raises(ValueError, match="GR2.*source"):
        L.load_joint_limits(_write(tmp_path, "nosource.yaml", bad))

    bad = dict(raw, units={"angle": "grad", "length": "m"})
    with pytest.raises(ValueError, match="units"):
        L.load_joint_limits(_write(tmp_path, "units.yaml", bad))

    dup = tmp_path / "dup.yaml"
    text = JOINT_YAML.read_text()
    line = next(ln for ln in text.splitlines() if ln.strip().startswith("LeftAnkle_DorsiPlantarFlexion:"))
    dup.write_text(text + line + "\n")
    with pytest.raises(ValueError, match="duplicate key 'LeftAnkle_DorsiPlantarFlexion'"):
        L.load_joint_limits(dup)


def test_malformed_torque_limits_name_the_dof(tmp_path):
    bad = _raw(TORQUE_YAML)
    del bad["dofs"]["UpperNeck_ExtensionFlexion"]
    with pytest.raises(ValueError, match="missing DOF.*UpperNeck_ExtensionFlexion"):
        L.load_torque_limits(REF_MASS, _write(tmp_path, "missing.yaml", bad))

    bad = _raw(TORQUE_YAML)
    bad["dofs"]["RightKnee_ExtensionFlexion"].update(lower=250.0, upper=-120.0)
    with pytest.raises(ValueError, match="RightKnee_ExtensionFlexion.*lower"):
        L.load_torque_limits(REF_MASS, _write(tmp_path, "swapped.yaml", bad))

    bad = _raw(TORQUE_YAML)
    bad["dofs"]["LeftElbow_FlexionExtension"].update(lower=10.0, upper=75.0)
    with pytest.raises(ValueError, match="LeftElbow_FlexionExtension.*< 0"):
        L.load_torque_limits(REF_MASS, _write(tmp_path, "onesided.yaml", bad))

    bad = _raw(TORQUE_YAML)
    bad["dofs"]["GT1"] = {"lower": -1.0, "upper": 1.0, "source": "x"}
    with pytest.raises(ValueError, match="GT1"):
        L.load_torque_limits(REF_MASS, _write(tmp_path, "root.yaml", bad))

    bad = _raw(TORQUE_YAML)
    bad["dofs"]["LeftWrist_ExtensionFlexion"]["source"] = "  "
    with pytest.raises(ValueError, match="LeftWrist_ExtensionFlexion.*source"):
        L.load_torque_limits(REF_MASS, _write(tmp_path, "nosource.yaml", bad))

    bad = _raw(TORQUE_YAML)
    bad["units"] = "kgf*m"
    with pytest.raises(ValueError, match="units"):
        L.load_torque_limits(REF_MASS, _write(tmp_path, "units.yaml", bad))


def test_malformed_strength_names_the_dof(tmp_path, torque_limits):
    def load(name, data):
        return L.load_strength_model(REF_MASS, _write(tmp_path, name, data), torque_limits=torque_limits)

    bad = _raw(STRENGTH_YAML)
    del bad["dofs"]["LeftKnee_ExtensionFlexion"]["negative"]["omega_max"]
    with pytest.raises(ValueError, match="LeftKnee_ExtensionFlexion.negative.omega_max"):
        load("missing_param.yaml", bad)

    bad = _raw(STRENGTH_YAML)
    bad["dofs"]["SpineHigh_Twist"] = bad["dofs"]["SpineHigh_RightLeftRotation"]
    with pytest.raises(ValueError, match="unknown DOF.*SpineHigh_Twist"):
        load("unknown.yaml", bad)

    bad = _raw(STRENGTH_YAML)
    bad["dofs"]["RightHip_FlexionExtension"]["positive"]["eccentric_max"] = 0.9
    with pytest.raises(ValueError, match="RightHip_FlexionExtension.positive.eccentric_max"):
        load("ecc.yaml", bad)

    bad = _raw(STRENGTH_YAML)
    del bad["dofs"]["RightElbow_FlexionExtension"]["negative"]["source"]
    with pytest.raises(ValueError, match="RightElbow_FlexionExtension.negative.*source"):
        load("nosource.yaml", bad)

    bad = _raw(STRENGTH_YAML)
    bad["units"] = {"angle": "deg", "angular_velocity": "deg/s"}
    with pytest.raises(ValueError, match="units"):
        load("units.yaml", bad)
