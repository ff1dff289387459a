"""The 55-DOF human model: names, order, anthropometry, posture conventions, loads, URDF round trip."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from jog_prediction.model import Loads, Subject, build_human_model, mirror_matrix
from jog_prediction.model.anthropometry import segment_table
from jog_prediction.model.joints import DOF_INDEX, DOF_NAMES

# Table 3.1 of the thesis, typed in from the document (not derived from our code).
TABLE_3_1 = """GT1 GT2 GT3 GR1 GR2 GR3
SpineLow_LeftRightBend SpineLow_ExtensionFlexion SpineLow_RightLeftRotation
SpineMidLow_LeftRightBend SpineMidLow_ExtensionFlexion SpineMidLow_RightLeftRotation
SpineMidHigh_LeftRightBend SpineMidHigh_ExtensionFlexion SpineMidHigh_RightLeftRotation
SpineHigh_LeftRightBend SpineHigh_ExtensionFlexion SpineHigh_RightLeftRotation
RightClavicle_ElevationDepressionShrug RightClavicle_RetractionProtraction RightShoulder_AbductionAdduction
RightShoulder_ExtensionForwardFlexion RightShoulder_InternalRotationExternalRotation RightElbow_FlexionExtension
RightWrist_PronationSupination RightWrist_RadialUlnarDeviation RightWrist_ExtensionFlexion
LeftClavicle_ElevationDepressionShrug LeftClavicle_RetractionProtraction LeftShoulder_AbductionAdduction
LeftShoulder_ExtensionForwardFlexion LeftShoulder_InternalRotationExternalRotation LeftElbow_FlexionExtension
LeftWrist_PronationSupination LeftWrist_RadialUlnarDeviation LeftWrist_ExtensionFlexion
LowerNeck_LeftRightBending LowerNeck_ExtensionFlexion LowerNeck_RightLeftRotation
UpperNeck_LeftRightBending UpperNeck_ExtensionFlexion
RightHip_AbductionAdduction RightHip_FlexionExtension RightHip_ExternalRotationInternalRotation
RightKnee_ExtensionFlexion RightAnkle_DorsiPlantarFlexion RightAnkle_EversionInversion
RightMidFootLateral_ExtensionFlexion
LeftHip_AbductionAdduction LeftHip_FlexionExtension LeftHip_ExternalRotationInternalRotation
LeftKnee_ExtensionFlexion LeftAnkle_DorsiPlantarFlexion LeftAnkle_EversionInversion
LeftMidFootLateral_ExtensionFlexion""".split()

CONTACT_FRAMES = ["l_sole", "r_sole", "l_heel", "l_midfoot", "l_toe", "r_heel", "r_midfoot", "r_toe"]


@pytest.fixture(scope="module")
def human():
    return build_human_model()


@pytest.fixture(scope="module")
def loaded():
    return build_human_model(loads=Loads(backpack_kg=18.14, left_hand_kg=3.4))


def _fk(human, q):
    m = human.model
    d = m.createData()
    pin.framesForwardKinematics(m, d, q)
    return {f.name: d.oMf[i].translation.copy() for i, f in enumerate(m.frames)}


def test_dof_names_and_order_are_table_3_1(human):
    assert len(TABLE_3_1) == 55
    assert list(DOF_NAMES) == TABLE_3_1
    assert list(human.model.names[1:]) == TABLE_3_1
    assert human.model.nq == human.model.nv == 55


def test_root_chain_is_three_translations_then_three_rotations(human):
    m = human.model
    kinds = [m.joints[i].shortname() for i in range(1, 7)]
    assert kinds == ["JointModelPX", "JointModelPY", "JointModelPZ", "JointModelRZ", "JointModelRY", "JointModelRX"]
    assert all(m.parents[i] == i - 1 for i in range(1, 7))
    for i in range(7, 56):
        assert m.joints[i].shortname().startswith("JointModelR"), m.names[i]


@pytest.mark.parametrize("stature,mass,sex", [(1.80, 83.26, "male"), (1.60, 55.0, "female"), (1.95, 100.0, "male")])
def test_total_mass_and_stature(stature, mass, sex):
    h = build_human_model(Subject(stature, mass, sex))
    assert h.total_mass_kg == pytest.approx(mass, rel=1e-12)
    q = h.standing_configuration()
    frames = _fk(h, q)
    for f in CONTACT_FRAMES:
        assert abs(frames[f][2]) < 1e-12, f  # flat on the ground
    # vertex = head joint + head length (de Leva VERT-MIDG) must be the stature
    m = h.model
    d = m.createData()
    pin.forwardKinematics(m, d, q)
    head_joint = d.oMi[DOF_INDEX["UpperNeck_ExtensionFlexion"] + 1].translation
    assert head_joint[2] + h.segments["head"].length_m == pytest.approx(stature, abs=1e-12)


def test_segment_table_follows_de_leva():
    seg = segment_table(1.741, 73.0, "male")
    assert seg["thigh"].mass_kg == pytest.approx(0.1416 * 73.0, rel=1e-3)
    assert seg["thigh"].length_m == pytest.approx(0.4222)
    assert seg["shank"].com_fraction == pytest.approx(0.4395)  # the KJC-AJC pair, not 0.4459
    assert seg["shank"].endpoints == "KJC-AJC"
    total = sum(s.mass_kg * (2 if n in ("upper_arm", "forearm", "hand", "thigh", "shank", "foot") else 1)
                for n, s in seg.items())
    assert total == pytest.approx(73.0, rel=1e-12)
    fem = segment_table(1.735, 61.9, "female")
    assert fem["thigh"].mass_kg == pytest.approx(0.1478 * 61.9, rel=1e-3)


def test_body_masses_follow_segments(human):
    rows = {b.link: b for b in human.bodies}
    seg = human.segments
    assert rows["r_thigh"].mass_kg == pytest.approx(seg["thigh"].mass_kg)
    assert rows["l_foot"].mass_kg + rows["l_toes"].mass_kg == pytest.approx(seg["foot"].mass_kg)
    assert rows["head"].mass_kg == pytest.approx(seg["head"].mass_kg)
    assert rows["lumbar"].mass_kg + rows["abdomen"].mass_kg == pytest.approx(seg["middle_trunk"].mass_kg)
    assert rows["lower_thorax"].mass_kg + rows["thorax"].mass_kg == pytest.approx(seg["upper_trunk"].mass_kg)
    for link in ("neck", "r_clavicle", "l_clavicle"):
        assert rows[link].mass_kg == 0.0
    # every body inertia is physical (positive definite about its CoM)
    for i in range(1, 56):
        I = human.model.inertias[i]
        if I.mass > 0:
            assert np.min(np.linalg.eigvalsh(I.inertia)) > 0, human.model.names[i]
    # the mass matrix is invertible: every DOF moves some mass
    m = human.model
    M = pin.crba(m, m.createData(), human.standing_configuration())
    assert np.min(np.linalg.eigvalsh(0.5 * (M + M.T))) > 0


def test_invalid_subject_is_rejected_with_the_field_name():
    with pytest.raises(ValueError, match="subject.sex"):
        build_human_model(Subject(1.8, 80.0, "robot"))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="subject.stature_m"):
        build_human_model(Subject(4.0, 80.0, "male"))
    with pytest.raises(ValueError, match="subject.mass_kg"):
        build_human_model(Subject(1.8, -5.0, "male"))
    with pytest.raises(ValueError, match="subject.strength_scale"):
        build_human_model(Subject(1.8, 80.0, "male", strength_scale=0.1))
    with pytest.raises(ValueError, match="loads.backpack_kg"):
        Loads(backpack_kg=float("nan"))


def test_contact_points_lie_heel_to_toe_under_each_foot(human):
    fr = _fk(human, human.standing_configuration())
    for p, sign in (("l", 1.0), ("r", -1.0)):
        heel, mid, toe, sole = fr[f"{p}_heel"], fr[f"{p}_midfoot"], fr[f"{p}_toe"], fr[f"{p}_sole"]
        assert heel[0] < sole[0] < mid[0] < toe[0]
        assert sign * heel[1] > 0.05
        assert toe[0] - heel[0] == pytest.approx((0.86 - 0.10) * human.feet["left"].length_m)


def test_sign_conventions_follow_the_dof_names(human):
    """Positive = first motion in the name, the same on both sides."""
    q0 = human.standing_configuration()
    base = _fk(human, q0)

    def moved(dof, angle, frame):
        q = q0.copy()
        q[DOF_INDEX[dof]] = angle
        return _fk(human, q)[frame] - base[frame]

    assert moved("RightKnee_ExtensionFlexion", -0.5, "r_heel")[0] < -0.05  # flexion swings the foot back
    assert moved("LeftKnee_ExtensionFlexion", -0.5, "l_heel")[0] < -0.05
    assert moved("RightHip_FlexionExtension", 0.5, "r_heel")[0] > 0.3  # flexion: leg forward
    assert moved("LeftHip_FlexionExtension", 0.5, "l_heel")[0] > 0.3
    assert moved("RightHip_AbductionAdduction", 0.3, "r_heel")[1] < -0.2  # abduction: away from midline
    assert moved("LeftHip_AbductionAdduction", 0.3, "l_heel")[1] > 0.2
    assert moved("RightAnkle_DorsiPlantarFlexion", 0.3, "r_toe")[2] > 0.03  # dorsiflexion: toes up
    assert moved("LeftAnkle_DorsiPlantarFlexion", 0.3, "l_toe")[2] > 0.03
    assert moved("LeftMidFootLateral_ExtensionFlexion", 0.3, "l_toe")[2] > 0.01
    assert moved("RightHip_ExternalRotationInternalRotation", 0.5, "r_toe")[1] < -0.03  # toes out
    assert moved("LeftHip_ExternalRotationInternalRotation", 0.5, "l_toe")[1] > 0.03
    assert moved("RightElbow_FlexionExtension", 1.0, "r_hand")[0] > 0.1
    assert moved("LeftShoulder_ExtensionForwardFlexion", 0.5, "l_hand")[0] < -0.1  # extension: arm back
    assert moved("RightShoulder_AbductionAdduction", 0.5, "r_hand")[1] < -0.1
    assert moved("LeftShoulder_AbductionAdduction", 0.5, "l_hand")[1] > 0.1
    assert moved("SpineLow_ExtensionFlexion", 0.3, "head")[0] < -0.1  # extension: lean back
    assert moved("SpineLow_LeftRightBend", 0.3, "head")[1] > 0.1  # bend left
    assert moved("SpineLow_RightLeftRotation", 0.3, "l_upper_arm")[0] > 0.02  # turn right: left shoulder forward
    assert moved("LowerNeck_ExtensionFlexion", 0.3, "head")[0] < 0.0
    assert moved("GR2", 0.2, "head")[0] > 0.1  # pitch about +y leans forward


def test_mirroring_maps_left_to_right(human):
    """FK of the mirrored posture is the reflection (y -> -y) of FK, frame for frame across sides."""
    S = mirror_matrix()
    assert np.allclose(S @ S, np.eye(55))
    rng = np.random.default_rng(3)
    lo, hi = human.model.lowerPositionLimit, human.model.upperPositionLimit
    q = human.standing_configuration()
    q[6:] = rng.uniform(np.maximum(lo[6:], -0.6), np.minimum(hi[6:], 0.6))
    q[:6] += rng.uniform(-0.3, 0.3, 6)
    a = _fk(human, q)
    b = _fk(human, S @ q)
    M = np.diag([1.0, -1.0, 1.0])
    for left, right in (("l_heel", "r_heel"), ("l_toe", "r_toe"), ("l_hand", "r_hand"), ("head", "head"),
                        ("l_upper_arm", "r_upper_arm"), ("l_midfoot", "r_midfoot")):
        assert np.allclose(b[right], M @ a[left], atol=1e-12), (left, right)
        assert np.allclose(b[left], M @ a[right], atol=1e-12), (left, right)


def test_loads_add_mass_where_they_are_carried(human, loaded):
    assert loaded.total_mass_kg == pytest.approx(human.subject.mass_kg + 18.14 + 3.4)
    m0, m1 = human.model, loaded.model
    q = human.standing_configuration()
    c0 = pin.centerOfMass(m0, m0.createData(), q)
    c1 = pin.centerOfMass(m1, m1.createData(), q)
    assert c1[0] < c0[0] - 0.02  # the backpack pulls the CoM backward
    assert c1[1] > c0[1] + 0.001  # the gun in the left hand pulls it left
    fr = _fk(loaded, q)
    assert fr["backpack"][0] < -0.15 and fr["backpack"][2] > fr["l_upper_arm"][2] - 0.3
    assert np.linalg.norm(fr["left_hand_load"] - fr["l_hand"]) < 0.2
    # the backpack moves with the thorax
    q2 = q.copy()
    q2[DOF_INDEX["SpineHigh_ExtensionFlexion"]] = -0.4  # flexion
    assert _fk(loaded, q2)["backpack"][2] > fr["backpack"][2]  # leaning forward lifts the pack behind


def test_urdf_round_trip_gives_the_same_dynamics(loaded, tmp_path):
    path = loaded.write_urdf(tmp_path / "human.urdf")
    m2 = pin.buildModelFromUrdf(str(path))
    m1 = loaded.model
    assert m2.nq == 55
    assert set(m2.names[1:]) == set(DOF_NAMES)
    assert sum(i.mass for i in m2.inertias) == pytest.approx(loaded.total_mass_kg, rel=1e-12)
    # pinocchio's URDF reader orders sibling subtrees by name: compare through the names
    perm = np.array([m2.getJointId(n) - 1 for n in DOF_NAMES])  # our index -> URDF index
    for f in CONTACT_FRAMES + ["backpack", "left_hand_load"]:
        assert m2.existFrame(f), f
    d1, d2 = m1.createData(), m2.createData()
    rng = np.random.default_rng(7)
    for _ in range(5):
        q, v, a = rng.uniform(-1, 1, 55), rng.uniform(-3, 3, 55), rng.uniform(-10, 10, 55)
        q2, v2, a2 = np.empty(55), np.empty(55), np.empty(55)
        q2[perm], v2[perm], a2[perm] = q, v, a
        t1 = pin.rnea(m1, d1, q, v, a)
        t2 = pin.rnea(m2, d2, q2, v2, a2)
        assert np.max(np.abs(t1 - t2[perm])) < 1e-9
        pin.framesForwardKinematics(m1, d1, q)
        pin.framesForwardKinematics(m2, d2, q2)
        for f in CONTACT_FRAMES + ["backpack", "left_hand_load"]:
            assert np.allclose(d1.oMf[m1.getFrameId(f)].translation, d2.oMf[m2.getFrameId(f)].translation, atol=1e-12)
    assert np.allclose(m1.lowerPositionLimit, m2.lowerPositionLimit[perm])
    assert np.allclose(m1.upperPositionLimit, m2.upperPositionLimit[perm])
    assert np.allclose(m1.effortLimit, m2.effortLimit[perm])


def test_summary_names_every_dof_and_the_mass(human):
    text = human.summary()
    for name in DOF_NAMES:
        assert name in text
    assert "83.260 kg" in text and "thigh" in text


def test_a_stronger_subject_has_proportionally_larger_effort_limits_in_the_urdf_the_audit_reads():
    import pinocchio as pin

    base, strong = build_human_model(), build_human_model(Subject(strength_scale=1.5))
    np.testing.assert_allclose(np.array(strong.model.effortLimit)[6:], 1.5 * np.array(base.model.effortLimit)[6:],
                               rtol=1e-12)
    urdf = strong.to_urdf()
    assert "strength x 1.5" in urdf and "strength" not in base.to_urdf()
    parsed = pin.buildModelFromXML(urdf)  # the audit's model: its own joint order, matched by name
    for name in DOF_NAMES[6:]:
        jid = parsed.getJointId(name)
        assert parsed.effortLimit[parsed.joints[jid].idx_v] == pytest.approx(
            strong.model.effortLimit[DOF_INDEX[name]], rel=1e-9)
    assert strong.total_mass_kg == base.total_mass_kg  # stronger, not heavier
