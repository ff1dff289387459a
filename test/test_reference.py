"""Motion-capture tracking reference: .mot parsing, Rajagopal -> our DOF mapping, the normalised stride."""
from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from jog_prediction.model import build_human_model
from jog_prediction.model.joints import DOF_INDEX, DOF_NAMES, NDOF, mirror_partner
from jog_prediction.reference import (
    MAPPING_TABLE,
    NO_COUNTERPART_DOFS,
    MocapTrial,
    MotFormatError,
    load_bmclab_running,
    map_trial,
    normalise_stride,
    read_mot,
)
from jog_prediction.reference.interpolation import NaturalCubic, PeriodicCubic
from jog_prediction.reference.mapping import IGNORED_COORDINATES, model_hip_half_width
from jog_prediction.reference.rotations import compose, extract, rotation_exp, rotation_log
from jog_prediction.reference.stride import contact_points, detect_events

I = DOF_INDEX


@pytest.fixture(scope="module")
def human():
    return build_human_model()


@pytest.fixture(scope="module")
def trial():
    return load_bmclab_running()


@pytest.fixture(scope="module")
def motion(trial, human):
    return map_trial(trial, model_hip_half_width(human))


@pytest.fixture(scope="module")
def stride(motion, human):
    return normalise_stride(motion, human)


@pytest.fixture(scope="module")
def feet(stride, human):
    """Lowest contact point (n, 3) of each foot over the normalised stride."""
    out = {}
    for side, p in contact_points(human, stride.q).items():
        low = np.argmin(p[:, :, 2], axis=1)
        out[side] = p[np.arange(p.shape[0]), low]
    return out


def q_of(stride, name):
    return stride.q[:, I[name]]


# ---- parsing ---------------------------------------------------------------------------------------
def test_parser_reads_the_packaged_trial(trial):
    assert trial.n_rows == 122
    assert len(trial.names) + 1 == 40  # + time
    assert trial.time_s[0] == 0.0 and trial.duration_s == pytest.approx(0.80667, abs=1e-4)
    assert trial.rate_hz == pytest.approx(150.0, rel=1e-6)
    # degrees -> radians for angles, metres kept for translations
    assert trial["hip_flexion_r"][0] == pytest.approx(math.radians(42.59125421))
    assert trial["pelvis_ty"][0] == pytest.approx(0.89878937)
    assert trial.is_constant("subtalar_angle_r") and not trial.is_constant("knee_angle_r")
    with pytest.raises(ValueError):
        trial["knee_angle_r"][0] = 0.0  # frozen


GOOD = "Coordinates\nversion=1\nnRows=3\nnColumns=3\ninDegrees={deg}\nendheader\ntime\tknee_angle_r\tpelvis_tx\n" \
       "0.0\t10.0\t0.5\n0.1\t20.0\t0.6\n0.2\t30.0\t0.7\n"


def test_parser_units_and_header(tmp_path):
    p = tmp_path / "a.mot"
    p.write_text(GOOD.format(deg="yes"))
    tr = read_mot(p)
    assert tr["knee_angle_r"][1] == pytest.approx(math.radians(20.0))
    assert tr["pelvis_tx"][1] == pytest.approx(0.6)
    p.write_text(GOOD.format(deg="no"))
    assert read_mot(p)["knee_angle_r"][1] == pytest.approx(20.0)


@pytest.mark.parametrize("text,match", [
    (GOOD.format(deg="yes").replace("endheader\n", ""), "endheader"),
    (GOOD.format(deg="yes").replace("nColumns=3", "nColumns=4"), "nColumns"),
    (GOOD.format(deg="yes").replace("nRows=3", "nRows=5"), "nRows"),
    (GOOD.format(deg="yes").replace("20.0", "abc"), "non-numeric"),
    (GOOD.format(deg="yes").replace("0.1\t20.0\t0.6", "0.1\t20.0"), "values, expected 3"),
    (GOOD.format(deg="yes").replace("0.2\t30.0", "0.05\t30.0"), "strictly increasing"),
    (GOOD.format(deg="maybe"), "inDegrees"),
    (GOOD.format(deg="yes").replace("time\tknee", "t\tknee"), "first column"),
    (GOOD.format(deg="yes").replace("pelvis_tx\n", "knee_angle_r\n"), "duplicate"),
])
def test_parser_rejects_malformed_files(tmp_path, text, match):
    p = tmp_path / "bad.mot"
    p.write_text(text)
    with pytest.raises(MotFormatError, match=match):
        read_mot(p)


def test_missing_file_is_a_format_error(tmp_path):
    with pytest.raises(MotFormatError, match="cannot read"):
        read_mot(tmp_path / "nope.mot")


# ---- mapping ---------------------------------------------------------------------------------------
def test_mapping_table_names_exist_and_cover_the_file(trial):
    for row in MAPPING_TABLE:
        assert row.dof in DOF_NAMES, row
        assert row.coordinate in trial.names, row
    assert len({r.dof for r in MAPPING_TABLE}) == len(MAPPING_TABLE)  # one source per DOF
    mapped = {r.coordinate for r in MAPPING_TABLE}
    assert set(trial.names) == mapped | set(IGNORED_COORDINATES)
    assert set(NO_COUNTERPART_DOFS) == {n for n in DOF_NAMES if "Clavicle" in n or "Neck" in n}


def test_tracked_mask(motion):
    assert motion.tracked.shape == (NDOF,) and motion.tracked.dtype == bool
    untracked = {DOF_NAMES[i] for i in np.flatnonzero(~motion.tracked)}
    locked = {f"{s}{j}" for s in ("Right", "Left") for j in (
        "Ankle_EversionInversion", "MidFootLateral_ExtensionFlexion", "Wrist_RadialUlnarDeviation",
        "Wrist_ExtensionFlexion")}
    assert untracked == set(NO_COUNTERPART_DOFS) | locked
    assert np.all(motion.q[:, ~motion.tracked] == 0.0)  # neutral value
    assert set(motion.untracked_reason) == untracked


def test_rotation_extraction_round_trips():
    rng = np.random.default_rng(3)
    for axes in ([(0, 0, 1), (0, 1, 0), (1, 0, 0)], [(-1, 0, 0), (0, -1, 0), (0, 0, -1)],
                 [(1, 0, 0), (0, -1, 0), (0, 0, 1)], [(0, 1, 0), (-1, 0, 0), (0, 0, 1)]):
        ang = rng.uniform(-1.2, 1.2, size=(50, 3))
        r = compose(axes, list(ang.T))
        assert np.allclose(extract(r, axes), ang, atol=1e-12)
    w = rng.uniform(-1, 1, size=(20, 3))
    assert np.allclose(rotation_log(rotation_exp(w)), w, atol=1e-12)


def _synthetic(trial, coordinate, value):
    cols = {n: np.zeros(2) for n in trial.names}
    cols[coordinate] = np.array([0.0, value])
    return MocapTrial(time_s=np.array([0.0, 0.01]), columns=cols)


@pytest.mark.parametrize("row", [r for r in MAPPING_TABLE if r.method != "root_translation"],
                         ids=lambda r: f"{r.coordinate}->{r.dof}")
def test_matrix_conversion_agrees_with_the_table_signs(trial, row):
    """A small single-coordinate motion lands on the table's DOF with the table's sign, and nowhere else."""
    eps = 0.01
    q = map_trial(_synthetic(trial, row.coordinate, eps)).q[1]
    expected = row.sign * eps + row.offset_rad
    assert q[I[row.dof]] == pytest.approx(expected, abs=2e-5)
    peers = {I[r.dof] for r in MAPPING_TABLE if r.coordinate == row.coordinate}  # the 4 spine levels
    rest = [k for k in range(3, NDOF) if k not in peers]
    assert np.all(np.abs(q[rest]) < 1e-4)


def test_pelvis_translation_axes(trial):
    tx = map_trial(_synthetic(trial, "pelvis_tx", 0.1)).q
    tz = map_trial(_synthetic(trial, "pelvis_tz", 0.1)).q
    ty = map_trial(_synthetic(trial, "pelvis_ty", 0.1)).q
    assert tx[1, I["GT1"]] - tx[0, I["GT1"]] == pytest.approx(0.1)
    assert tz[1, I["GT2"]] - tz[0, I["GT2"]] == pytest.approx(-0.1)  # OpenSim z is to the right
    assert ty[1, I["GT3"]] - ty[0, I["GT3"]] == pytest.approx(0.1)
    # the mid-hip point sits below and behind the OpenSim pelvis origin
    assert tx[0, I["GT3"]] < -0.05 and tx[0, I["GT1"]] < -0.03


def test_mapped_segments_have_the_trials_orientations(trial, motion, human):
    """Our FK of the mapped motion reproduces the OpenSim pelvis, thigh, thorax and humerus orientations."""
    from jog_prediction.reference.mapping import _osim_rotation
    from jog_prediction.reference.rotations import osim_to_ros

    m = human.model
    d = m.createData()

    def rot(dof):
        return d.oMi[I[dof] + 1].rotation

    for k in range(0, trial.n_rows, 11):
        pin.forwardKinematics(m, d, motion.q[k])
        pelvis, thorax = rot("GR3"), rot("SpineHigh_RightLeftRotation")
        ref = {j: osim_to_ros(_osim_rotation(trial, j))[k] for j in
               ("ground_pelvis", "hip_r", "hip_l", "back", "acromial_r", "acromial_l")}
        assert np.allclose(pelvis, ref["ground_pelvis"], atol=1e-12)
        assert np.allclose(pelvis.T @ rot("RightHip_ExternalRotationInternalRotation"), ref["hip_r"], atol=1e-12)
        assert np.allclose(pelvis.T @ rot("LeftHip_ExternalRotationInternalRotation"), ref["hip_l"], atol=1e-12)
        assert np.allclose(pelvis.T @ thorax, ref["back"], atol=1e-12)
        assert np.allclose(thorax.T @ rot("RightShoulder_InternalRotationExternalRotation"), ref["acromial_r"],
                           atol=1e-12)
        assert np.allclose(thorax.T @ rot("LeftShoulder_InternalRotationExternalRotation"), ref["acromial_l"],
                           atol=1e-12)


def test_spine_levels_share_the_lumbar_rotation_equally(motion):
    for dof in ("LeftRightBend", "ExtensionFlexion", "RightLeftRotation"):
        cols = motion.q[:, [I[f"{lv}_{dof}"] for lv in ("SpineLow", "SpineMidLow", "SpineMidHigh", "SpineHigh")]]
        assert np.allclose(cols, cols[:, :1])


# ---- events and the normalised stride --------------------------------------------------------------
def test_events_of_the_trial(motion, human):
    ev = detect_events(motion, human)
    assert len(ev.strikes_s["right"]) == 2 and len(ev.strikes_s["left"]) == 1
    r0, r1 = ev.strikes_s["right"]
    assert r0 < ev.strikes_s["left"][0] < r1
    assert 0.6 < r1 - r0 < 0.8


@pytest.mark.parametrize("stature_m", [1.95, 2.1])
def test_a_tall_subjects_events_are_the_trials_and_its_stride_is_cut(trial, stature_m):
    """On a model taller than the trial's subject, the trial's angles lift the planted foot's lowest point for
    60-100 ms within the stance: that is no swing (detect_events' min_swing_s), so the events are the default
    model's (two right strikes around one left) and the stride is cut as for it (before: "no right strike
    between the left strikes", for statures the task schema accepts)."""
    from jog_prediction.model import Subject

    tall = build_human_model(Subject(stature_m=stature_m, mass_kg=95.0))
    ev = detect_events(map_trial(trial, model_hip_half_width(tall)), tall)
    assert len(ev.strikes_s["right"]) == 2 and len(ev.strikes_s["left"]) == 1
    assert ev.strikes_s["right"][0] < ev.strikes_s["left"][0] < ev.strikes_s["right"][1]
    # without the minimum swing the lifted foot is a strike and a toe-off of its own
    short = detect_events(map_trial(trial, model_hip_half_width(tall)), tall, min_swing_s=0.0)
    assert len(short.strikes_s["left"]) + len(short.strikes_s["right"]) > 3
    from jog_prediction.reference import load_reference_stride

    ref = load_reference_stride(tall)
    assert ref.trial_stride_time_s == pytest.approx(0.69, abs=0.02) and 0.4 <= ref.right_strike_phase <= 0.6


def test_stride_numbers(stride):
    assert stride.n_samples == 100 and stride.q.shape == (100, NDOF)
    assert stride.trial_stride_time_s == pytest.approx(0.69, abs=0.02)
    assert stride.trial_speed_mps == pytest.approx(2.75, abs=0.1)
    assert stride.trial_stride_length_m == pytest.approx(stride.trial_speed_mps * stride.trial_stride_time_s)
    assert stride.left_strike_phase == 0.0
    assert 0.4 <= stride.right_strike_phase <= 0.6
    for f in (stride.left_stance_fraction, stride.right_stance_fraction):
        assert 0.3 < f < 0.55
    assert abs(stride.heading_rad) < math.radians(10)


def test_knee_convention(stride):
    for side, strike in (("Left", 0.0), ("Right", stride.right_strike_phase)):
        knee = q_of(stride, f"{side}Knee_ExtensionFlexion")
        assert knee.max() <= 0.1  # extension positive: never hyper-extended
        assert knee.min() < -1.2  # max flexion ~95 deg
        stance = np.mod(stride.phase - strike, 1.0) < 0.4
        assert knee[~stance].min() < knee[stance].min() - 0.5  # flexes far more in swing


def test_hip_convention(stride):
    for side in ("Left", "Right"):
        hip = q_of(stride, f"{side}Hip_FlexionExtension")
        # relative to the pelvis: the trial's hip barely extends (-6 deg) and flexes to ~54 deg ...
        assert -0.35 < hip.min() < 0.0 and 0.75 < hip.max() < 1.05
        # ... the thigh relative to the vertical (pelvis pitched forward by GR2) spans about -0.4..0.7 rad
        thigh = hip - q_of(stride, "GR2")
        assert -0.5 < thigh.min() < -0.25 and 0.5 < thigh.max() < 0.8
    assert q_of(stride, "GR2").mean() > 0.15  # anterior pelvic tilt in running


def test_pelvis_height_and_progression(stride):
    gt3 = q_of(stride, "GT3")
    assert 0.03 < np.ptp(gt3) < 0.12
    # lowest in each stance, highest around the flights
    s = stride.phase
    assert gt3[(s > 0.05) & (s < 0.35)].min() < gt3.mean() - 0.02
    assert gt3[(s > 0.55) & (s < 0.85)].min() < gt3.mean() - 0.02
    gt1 = q_of(stride, "GT1")
    assert gt1[0] == 0.0 and np.all(np.diff(gt1) > 0)
    speed = np.diff(gt1) / np.diff(s) / stride.trial_stride_time_s
    assert np.mean(speed) == pytest.approx(stride.trial_speed_mps, rel=0.02)
    # the pelvis brakes in every stance: the trial's own pelvis_tx rate runs 2.1..3.2 m/s
    assert speed.min() > 0.7 * stride.trial_speed_mps and speed.max() < 1.3 * stride.trial_speed_mps
    assert abs(q_of(stride, "GT2").mean()) < 1e-12 and np.ptp(q_of(stride, "GT2")) < 0.08


def test_ground_calibration(stride, feet):
    lowest = min(f[:, 2].min() for f in feet.values())
    assert abs(lowest) < 0.01
    assert lowest > -0.02
    assert stride.gt3_offset_m > 0.0  # our model's legs are longer than the subject's


def test_left_strike_at_phase_zero(stride, feet, human):
    left, right = feet["left"], feet["right"]
    gt1 = q_of(stride, "GT1")
    # in front of the pelvis, and the right foot is up in swing
    assert left[0, 0] - gt1[0] > 0.2
    assert right[0, 2] > left[0, 2] + 0.1
    # at the ground: planted (no longer moving forward) and within 8 cm of z = 0 at the strike; the
    # trial's pelvis keeps dropping after the strike, so the foot settles onto z ~ 0 early in stance
    assert left[0, 2] < 0.08
    dx = (left[1:6, 0] - left[0:5, 0]) / (stride.trial_stride_time_s / stride.n_samples)
    assert np.all(np.abs(dx) < 0.5 * stride.trial_speed_mps)
    assert left[:10, 2].min() < 0.015
    # the left foot is planted during its stance, the right one at the right strike
    assert stride.in_stance("left", 0.2) and not stride.in_stance("left", 0.7)
    k = int(round(stride.right_strike_phase * stride.n_samples))
    assert right[k, 0] - gt1[k] > 0.1 and right[k, 2] < 0.08  # the trial's right step is the shorter one


def test_arm_swing_is_counter_phase_with_the_same_side_leg(stride):
    for side in ("Left", "Right"):
        hip = q_of(stride, f"{side}Hip_FlexionExtension")
        shoulder_ext = q_of(stride, f"{side}Shoulder_ExtensionForwardFlexion")  # + = arm back
        assert np.corrcoef(hip, shoulder_ext)[0, 1] > 0.6  # leg forward while the arm is back
        other = q_of(stride, f"{'Right' if side == 'Left' else 'Left'}Hip_FlexionExtension")
        assert np.corrcoef(other, shoulder_ext)[0, 1] < -0.4


def test_forearms_are_near_neutral(stride):
    for side in ("Left", "Right"):
        pro = q_of(stride, f"{side}Wrist_PronationSupination")
        assert np.all(np.abs(pro) < math.radians(30))  # thumbs up, palms facing the body
        assert np.all(q_of(stride, f"{side}Elbow_FlexionExtension") > math.radians(50))  # bent throughout


def test_stride_is_periodic(stride):
    q = stride.q.copy()
    q[:, I["GT1"]] -= stride.trial_stride_length_m * stride.phase
    steps = np.abs(np.diff(q, axis=0))
    wrap = np.abs(q[0] - q[-1])
    # the wrap-around step is no bigger than the largest step inside the stride (per DOF)
    assert np.all(wrap <= 1.5 * steps.max(axis=0) + 1e-9)
    assert np.allclose(stride.q_at(1.0), stride.q_at(0.0) + np.eye(NDOF)[I["GT1"]] * stride.trial_stride_length_m)
    assert np.allclose(stride.q_at(stride.phase), stride.q, atol=1e-12)
    drift = np.degrees(np.abs(stride.drift_removed[6:]))
    assert drift.max() < 20.0  # reported in docs/reference.md: arms up to ~16 deg, legs < 7 deg


def test_time_scaling(stride):
    T, v = 0.75, 3.0
    t = np.linspace(0.0, 2 * T, 41)
    q = stride.at_time(t, T, v, gt1_offset_m=0.5)
    assert np.allclose(q[:, I["GT1"]], 0.5 + v * t)
    ref = stride.q_at(np.mod(t / T, 1.0))
    others = [k for k in range(NDOF) if k != I["GT1"]]
    assert np.allclose(q[:, others], ref[:, others], atol=1e-12)
    dq = stride.velocity_at_time(t, T, v)
    h = 1e-6
    num = (stride.at_time(t + h, T, v) - stride.at_time(t - h, T, v)) / (2 * h)
    assert np.allclose(dq, num, atol=1e-4)
    with pytest.raises(ValueError, match="stride_time_s"):
        stride.at_time(0.1, 0.0, v)


def test_mirrored_stride(stride, human):
    m = stride.mirrored()
    assert m.right_strike_phase == 0.0 and m.left_strike_phase == pytest.approx(stride.right_strike_phase)
    assert m.right_stance_fraction == stride.left_stance_fraction
    for a in ("Hip_FlexionExtension", "Knee_ExtensionFlexion", "Shoulder_ExtensionForwardFlexion"):
        assert np.allclose(q_of(m, f"Right{a}"), q_of(stride, f"Left{a}"))
        assert np.allclose(q_of(m, f"Left{a}"), q_of(stride, f"Right{a}"))
    assert np.allclose(q_of(m, "GT2"), -q_of(stride, "GT2"))
    assert np.allclose(q_of(m, "GR1"), -q_of(stride, "GR1"))
    assert np.allclose(q_of(m, "GT3"), q_of(stride, "GT3"))
    for name in DOF_NAMES:
        assert m.tracked[I[mirror_partner(name)]] == stride.tracked[I[name]]
    pts = contact_points(human, m.q)
    right_low = pts["right"][0, :, 2].min()
    assert right_low < 0.08 and pts["left"][0, :, 2].min() > right_low + 0.1  # right strike at phase 0
    # starting with a left strike: the mirror of the original's right step, comparable with the original
    ml = stride.mirrored("left")
    assert ml.left_strike_phase == 0.0
    assert ml.right_strike_phase == pytest.approx(1.0 - stride.right_strike_phase)
    at_right_strike = stride.q_at(stride.right_strike_phase)
    assert q_of(ml, "LeftHip_FlexionExtension")[0] == pytest.approx(at_right_strike[I["RightHip_FlexionExtension"]])


def test_splines():
    x = np.arange(16) / 16
    y = np.stack([np.sin(2 * np.pi * x), np.cos(4 * np.pi * x)], axis=1)
    sp = PeriodicCubic(y)
    s = np.linspace(-0.5, 1.5, 77)
    assert np.allclose(sp(s), np.stack([np.sin(2 * np.pi * s), np.cos(4 * np.pi * s)], axis=1), atol=3e-3)
    assert np.allclose(sp.derivative(s)[:, 0], 2 * np.pi * np.cos(2 * np.pi * s), atol=3e-2)
    nc = NaturalCubic(0.0, 0.1, np.arange(10.0) ** 2)
    assert nc(0.45) == pytest.approx(4.5**2, abs=0.05)
    with pytest.raises(ValueError):
        nc(1.0)


def test_stride_needs_two_strikes_of_one_foot(trial, human):
    cols = {n: v[:60] for n, v in trial.columns.items()}
    short = MocapTrial(time_s=trial.time_s[:60], columns=cols, source="first 0.4 s")
    with pytest.raises(ValueError, match="strikes"):
        normalise_stride(map_trial(short, model_hip_half_width(human)), human)


# --- event alignment (reference/alignment.py) ---------------------------------------------------------------

def _plan_and_reference(stride, alignment):
    import dataclasses

    from jog_prediction.formulation.settings import FormulationSettings
    from jog_prediction.formulation.stride import plan_reference
    from jog_prediction.gait.plan import make_gait_plan

    plan = make_gait_plan()
    settings = dataclasses.replace(FormulationSettings.load(), reference_time_alignment=alignment)
    return plan, plan_reference(stride, plan, settings)


def test_event_aligned_reference_meets_each_event_in_the_trials_posture(stride):
    from jog_prediction.reference.alignment import LEFT_LEG, RIGHT_LEG

    plan, ref = _plan_and_reference(stride, "events")
    T = plan.stride_time_s
    left, right = plan.foothold(0), plan.foothold(1)
    tr = stride.contact_timing
    body = ~(LEFT_LEG | RIGHT_LEG)
    body[DOF_INDEX["GT1"]] = False  # x0 + v t, not the trial's
    cases = [  # (plan time, trial phase, columns that must agree)
        (left.lift_off_time_s, tr.left_stance_fraction, LEFT_LEG),
        (right.strike_time_s, tr.right_strike_phase, RIGHT_LEG),
        (right.lift_off_time_s - T, tr.right_strike_phase + tr.right_stance_fraction - 1.0, RIGHT_LEG),
        (0.5 * (left.strike_time_s + left.lift_off_time_s), 0.5 * tr.left_stance_fraction, body),
        (0.5 * (right.strike_time_s + right.lift_off_time_s),
         tr.right_strike_phase + 0.5 * tr.right_stance_fraction, body),
    ]
    for t, phase, cols in cases:
        got = ref(np.array([t]))[0]
        want = stride.q_at(np.array([phase]))[0]
        np.testing.assert_allclose(got[cols], want[cols], atol=1e-9, err_msg=f"t = {t:.4f} s")
    # and the uniform reading does not: the trial's right foot lifts 8 % of a stride before the plan's
    _, uniform = _plan_and_reference(stride, "uniform")
    t = right.lift_off_time_s - T
    gap = uniform(np.array([t]))[0] - stride.q_at(np.array([tr.right_strike_phase + tr.right_stance_fraction - 1]))[0]
    assert np.max(np.abs(gap[RIGHT_LEG])) > 0.1


def test_event_aligned_reference_is_periodic_and_continuous(stride):
    plan, ref = _plan_and_reference(stride, "events")
    T = plan.stride_time_s
    t = np.linspace(0.0, T, 2001)
    q = ref(t)
    free = np.ones(NDOF, bool)
    free[DOF_INDEX["GT1"]] = False
    np.testing.assert_allclose(q[0, free], q[-1, free], atol=1e-9)
    # piecewise-linear time maps of a smooth trial: no jumps between neighbouring samples (0.35 ms apart)
    assert np.max(np.abs(np.diff(q[:, free], axis=0))) < 0.01


def test_contact_timing_and_time_maps_reject_bad_input(stride):
    from jog_prediction.reference.alignment import ContactTiming, EventAlignment

    with pytest.raises(ValueError, match="left_stance_fraction"):
        ContactTiming(0.5, 1.2, 0.5)
    with pytest.raises(ValueError, match="left strike"):
        stride.mirrored("right").contact_timing
    # events in another cyclic order (the right stance inside the left one) have no increasing time map
    odd = EventAlignment(ContactTiming(0.5, 0.5, 0.5), ContactTiming(0.3, 0.9, 0.2))
    with pytest.raises(ValueError, match="order"):
        odd.parts(np.array([0.3]))
