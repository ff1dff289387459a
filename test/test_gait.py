"""Gait plan: thesis eq. 3.1 / 4.1 numbers, contact schedule, foot placements, validation."""
from __future__ import annotations

import math

import numpy as np
import pytest

from jog_prediction.gait import (
    ContactPattern,
    FootLayout,
    StanceSubphase,
    bruderlin_calvert_step_length_m,
    curve_point_xy,
    curved_path,
    foot_yaw_increment_rad,
    load_gait_config,
    make_gait_plan,
    steps_to_marker,
    stride_distance_m,
)


@pytest.fixture(scope="module")
def jog():
    return make_gait_plan()


@pytest.fixture(scope="module")
def walk():
    return make_gait_plan("walk")


# ---- step length and durations ------------------------------------------------------------------------------
def test_thesis_numbers(jog):
    # thesis sec. 4.1.2: v = 2 m/s = 120 m/min, H = 1.8 m, level 0
    assert bruderlin_calvert_step_length_m(2.0, 1.8, 0.0) == pytest.approx(0.1394 + 0.00465 * 120, abs=1e-12)
    assert jog.step_length_m == pytest.approx(0.6974, abs=1e-9)
    assert jog.stride_time_s == pytest.approx(0.6974, abs=1e-9)  # T = 2 L / v
    assert jog.duration_s == jog.stride_time_s
    assert (jog.gait, jog.formulation, jog.speed_mps, jog.path) == ("jog", "stride", 2.0, "straight")
    step = make_gait_plan(formulation="step")
    assert step.duration_s == pytest.approx(0.3487, abs=1e-9)  # T = L / v (sec. 3.1.2)


def test_step_length_grows_with_speed_skill_and_stature():
    speeds = np.linspace(0.5, 3.0, 11)
    L = [bruderlin_calvert_step_length_m(v, 1.8) for v in speeds]
    assert np.all(np.diff(L) > 0)
    poor, avg, good = (bruderlin_calvert_step_length_m(2.0, 1.8, lv) for lv in (-0.001, 0.0, 0.001))
    assert poor < avg < good
    assert good - avg == pytest.approx(0.001 * 120, abs=1e-12)
    # the speed term scales with sqrt(H / 1.8)
    tall = bruderlin_calvert_step_length_m(2.0, 1.8 * 1.21, 0.0)
    assert tall - 0.1394 == pytest.approx(1.1 * (avg - 0.1394), rel=1e-12)
    assert make_gait_plan(skill_level=0.001).step_length_m > make_gait_plan(skill_level=-0.001).step_length_m


def test_steps_to_marker_is_the_nearest_odd_number():
    L = 0.7
    assert steps_to_marker(0.0, L) == 1
    assert steps_to_marker(0.3, L) == 1
    assert steps_to_marker(1.0 * L, L) == 1
    assert steps_to_marker(2.9 * L, L) == 3
    assert steps_to_marker(3.9 * L, L) == 3
    assert steps_to_marker(4.1 * L, L) == 5
    assert steps_to_marker(4.0 * L, L) == 5  # tie: reach the marker
    assert steps_to_marker(10.0, 0.6974) == 15  # 14.34 steps
    for d in np.linspace(0.0, 20.0, 97):
        n = steps_to_marker(d, L)
        assert n % 2 == 1 and n >= 1
        assert abs(d / L - n) <= 1.0 + 1e-12
    with pytest.raises(ValueError, match="step_length_m"):
        steps_to_marker(5.0, 0.0)
    with pytest.raises(ValueError, match="distance_m"):
        steps_to_marker(-1.0, 0.5)


# ---- contact schedule ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("gait", ["jog", "walk"])
@pytest.mark.parametrize("formulation", ["stride", "step"])
def test_schedule_covers_the_plan_without_gaps_or_overlaps(gait, formulation):
    plan = make_gait_plan(gait, formulation=formulation)
    ph = plan.phases
    assert ph[0].start_s == 0.0 and ph[-1].end_s == plan.duration_s
    for a, b in zip(ph, ph[1:]):
        assert a.end_s == b.start_s
        assert a.contacts != b.contacts
    assert all(p.duration_s > 0 for p in ph)
    assert all(p.support != "flight" for p in ph)  # jogging has double support, not a flight phase
    assert plan.event_times_s() == tuple([p.start_s for p in ph] + [plan.duration_s])


def _strike_time(plan, step_index):
    for p in plan.phases:
        if step_index in [c.step_index for c in p.contacts]:
            return p.start_s
    return None


def test_left_strike_at_zero_right_strike_at_half_stride(jog, walk):
    for plan in (jog, walk):
        T = plan.stride_time_s
        first = plan.phases[0]
        assert [c.step_index for c in first.contacts] == [0, -1]  # new left foot + trailing right foot
        assert _strike_time(plan, 0) == 0.0
        assert _strike_time(plan, 1) == pytest.approx(T / 2, abs=1e-12)
        assert plan.stance_feet(0.0) == ("left", "right")
        assert plan.stance_feet(0.25 * T) == ("left",)
        assert plan.stance_feet(0.75 * T) == ("right",)
        assert plan.foothold(1).strike_time_s == pytest.approx(T / 2)


def test_jogging_double_support_is_the_configured_short_fraction(jog):
    cfg = load_gait_config()
    frac = cfg.pattern("jog").double_support_fraction
    assert frac == pytest.approx(0.005)  # Kalron et al. (2013): up to 0.5 % of the gait cycle
    T = jog.stride_time_s
    ds = jog.double_support_intervals()
    assert len(ds) == 2
    assert sum(b - a for a, b in ds) == pytest.approx(frac * T, rel=1e-9)
    assert ds[0][0] == 0.0 and ds[1][0] == pytest.approx(T / 2)
    assert all(b - a < 0.01 * T for a, b in ds)
    assert sum(p.duration_s for p in jog.phases if p.support == "single") == pytest.approx((1 - frac) * T)


def test_walking_has_long_double_support_and_heel_strike(jog, walk):
    T = walk.stride_time_s
    ds = walk.double_support_intervals()
    assert len(ds) == 2
    total = sum(b - a for a, b in ds)
    assert total == pytest.approx(0.24 * T, rel=1e-9)  # ~12 % per transfer (Perry & Burnfield)
    assert total / T > 10 * sum(b - a for a, b in jog.double_support_intervals()) / jog.stride_time_s
    assert walk.strike == "heel"
    assert walk.step_length_m == pytest.approx(0.5)  # thesis sec. 4.2 walking baseline
    # heel first, then foot flat, then roll-off over the fore-foot
    left = [tuple(f for f in p.points if f.startswith("l_")) for p in walk.phases if "left" in p.feet]
    assert left[0] == ("l_heel",)
    assert ("l_heel", "l_midfoot", "l_toe") in left
    assert left[-1] == ("l_midfoot", "l_toe")
    assert walk.phase_at(T / 2).points == ("l_midfoot", "l_toe", "r_heel")


def test_jogging_fore_foot_strike(jog):
    assert jog.strike == "forefoot"
    T = jog.stride_time_s
    assert jog.phase_at(0.0).points == ("l_midfoot", "l_toe", "r_midfoot", "r_toe")
    assert "r_heel" not in jog.phase_at(T / 2).points and "r_toe" in jog.phase_at(T / 2).points
    left = [tuple(f for f in p.points if f.startswith("l_")) for p in jog.phases if "left" in p.feet]
    assert "l_heel" not in left[0]
    assert ("l_heel", "l_midfoot", "l_toe") in left  # the heel comes down in mid-stance (toe-heel-toe)
    assert left[-1] == ("l_midfoot", "l_toe")  # push-off on the fore-foot


def test_closed_contact_intervals_at_events(jog):
    T = jog.stride_time_s
    # at the end of the stride the next left foot strikes, as at t = 0 with the footholds two steps on
    assert jog.stance_feet(T) == ("left", "right")
    assert [p.replace("l_", "") for p in jog.loaded_points(T) if p.startswith("l_")] == ["midfoot", "toe"]
    assert jog.loaded_points(T) == jog.loaded_points(0.0)
    end = jog.contact_positions(T)
    start = jog.contact_positions(0.0)
    for f in end:
        assert end[f][0] - start[f][0] == pytest.approx(2 * jog.step_length_m)
        assert end[f][1] == pytest.approx(start[f][1])
    # at the heel-down instant the heel is on the ground as well
    heel_down = next(p.start_s for p in jog.phases if "l_heel" in p.points)
    assert "l_heel" in jog.loaded_points(heel_down)
    assert "l_heel" not in jog.phase_at(heel_down - 1e-6).points
    with pytest.raises(ValueError, match="t must lie"):
        jog.stance_feet(T + 0.01)


def test_step_formulation_window():
    plan = make_gait_plan(formulation="step")
    assert plan.phases[-1].end_s == pytest.approx(plan.step_length_m / plan.speed_mps)
    assert [f.step_index for f in plan.footholds] == [-1, 0, 1]
    assert plan.stance_feet(plan.duration_s) == ("left", "right")  # right strike closes the left step


# ---- foot placements ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("marker, heading_deg", [(None, 0.0), ({"x": 5.0, "y": 5.0}, 45.0), ((-3.0, 4.0), 126.87)])
def test_footholds_spaced_by_step_length_along_the_marker_direction(marker, heading_deg):
    plan = make_gait_plan(marker=marker)
    assert math.degrees(plan.heading_rad) == pytest.approx(heading_deg, abs=0.01)
    d = np.array([math.cos(plan.heading_rad), math.sin(plan.heading_rad)])
    n = np.array([-d[1], d[0]])
    w = 0.5 * plan.step_width_m
    assert plan.step_width_m == pytest.approx(0.06)  # config/gait.yaml: the jog's running step width
    L = plan.step_length_m
    assert [f.step_index for f in plan.footholds] == [-1, 0, 1, 2]
    assert [f.side for f in plan.footholds] == ["right", "left", "right", "left"]
    for f in plan.footholds:
        sole = np.array([f.x_m, f.y_m])
        assert sole @ d == pytest.approx(f.step_index * L, abs=1e-12)
        assert sole @ n == pytest.approx(w if f.side == "left" else -w, abs=1e-12)
        assert f.yaw_rad == pytest.approx(plan.heading_rad)
        assert f.sole_frame == f"{f.side[0]}_sole"
        for p in f.points:  # on the foot's midline, at the layout's distance along the foot
            r = np.array([p.x_m, p.y_m]) - sole
            assert r @ n == pytest.approx(0.0, abs=1e-12)
            assert r @ d == pytest.approx(plan.foot_layout.point_x_m(p.frame.split("_", 1)[1]), abs=1e-12)
    left0 = plan.foothold(0)
    assert (left0.x_m, left0.y_m) == pytest.approx(tuple(w * n))  # left foot first, at the origin offset laterally
    assert plan.foothold(1).x_m - plan.foothold(-1).x_m == pytest.approx(2 * L * d[0])


def test_foot_layout_is_the_models():
    from jog_prediction.model import Subject, build_human_model

    for H in (1.8, 1.62):
        human = build_human_model(Subject(stature_m=H))
        a, b = FootLayout.from_model(human), FootLayout.from_config(H)
        assert a.half_separation_m == pytest.approx(b.half_separation_m, abs=1e-12)
        assert a.foot_length_m == pytest.approx(b.foot_length_m, abs=1e-12)
        for (pa, xa), (pb, xb) in zip(a.points_x_m, b.points_x_m):
            assert pa == pb and xa == pytest.approx(xb, abs=1e-12)
        plan = make_gait_plan(gait="walk", stature_m=H, foot_layout=a)  # walking: feet under the hips
        assert plan.foothold(0).y_m == pytest.approx(a.half_separation_m)


def test_contact_positions_are_the_footholds_points(jog):
    T = jog.stride_time_s
    for t in np.linspace(0.0, T, 37):
        pos = jog.contact_positions(t)
        assert tuple(pos) == jog.loaded_points(t)
        for frame, xy in pos.items():
            fh = next(f for f in jog.footholds
                      if f.side[0] == frame[0] and f.strike_time_s - 1e-9 <= t <= f.lift_off_time_s + 1e-9)
            assert xy == fh.point_xy(frame)



@pytest.mark.parametrize("path", ["straight", "cw"])
def test_stance_contacts_agree_with_the_single_queries(path):
    # node_parameters reads stance_contacts alone; the rest of the formulation reads the single queries
    plan = make_gait_plan(path=path)
    seen = set()
    for t in np.concatenate([np.linspace(0.0, plan.duration_s, 53), plan.event_times_s()]):
        stance = plan.stance_contacts(t)
        assert tuple(c.side for c, _ in stance) == plan.stance_feet(t)
        assert tuple(fh for _, fh in stance) == plan.stance_footholds(t)
        assert {f: fh.point_xy(f) for c, fh in stance for f in c.frames} == plan.contact_positions(t)
        seen.add(len(stance))
    assert seen == {1, 2}  # single and double support both met (the thesis jog has no flight phase)

# ---- validation -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, field", [
    ({"gait": "run"}, "gait"),
    ({"speed_mps": 0.0}, "speed_mps"),
    ({"speed_mps": -1.0}, "speed_mps"),
    ({"speed_mps": 3.5}, "speed_mps"),
    ({"speed_mps": float("nan")}, "speed_mps"),
    ({"speed_mps": True}, "speed_mps"),
    ({"gait": "walk", "speed_mps": 2.6}, "speed_mps"),
    ({"skill_level": 0.002}, "skill_level"),
    ({"skill_level": -0.0011}, "skill_level"),
    ({"step_length_m": 0.0}, "step_length_m"),
    ({"step_length_m": -0.5}, "step_length_m"),
    ({"step_length_m": 1.5}, "step_length_m"),
    ({"step_length_m": "0.7"}, "step_length_m"),
    ({"stature_m": 0.5}, "stature_m"),
    ({"stature_m": 3.0}, "stature_m"),
    ({"marker": {"x": 0.0, "y": 0.0}}, "marker"),
    ({"marker": {"x": 1.0}}, "marker"),
    ({"marker": (1.0, float("inf"))}, "marker"),
    ({"marker": "ahead"}, "marker"),
    ({"path": "circle"}, "path"),
    ({"path": "zigzag"}, "path"),
    ({"formulation": "half"}, "formulation"),
    ({"speed_mps": 3.0, "skill_level": 0.001, "stature_m": 1.5}, "step_length_m"),  # eq. 4.1 gives > 0.65 H
])
def test_validation_errors_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        make_gait_plan(**kwargs)


def test_contact_pattern_validation():
    flat = (StanceSubphase(1.0, ("heel", "midfoot", "toe")),)
    with pytest.raises(ValueError, match="fore-foot"):
        ContactPattern("forefoot", 0.005, flat)
    with pytest.raises(ValueError, match="double_support_fraction"):
        ContactPattern("heel", 0.6, (StanceSubphase(1.0, ("heel",)),))
    with pytest.raises(ValueError, match="strike"):
        ContactPattern("midfoot", 0.0, flat)
    with pytest.raises(ValueError, match="1.0"):
        ContactPattern("heel", 0.2, (StanceSubphase(0.5, ("heel",)),))


def test_plan_carries_its_sources(jog, walk):
    for plan in (jog, walk):
        keys = dict(plan.sources)
        for k in ("step_length_m", "double_support_fraction", "stance_contacts", "speed_limits"):
            assert keys[k].strip()
    assert "Bruderlin" in jog.source("step_length_m")
    assert "Kalron" in jog.source("double_support_fraction")
    assert "Perry" in walk.source("double_support_fraction")
    assert make_gait_plan(step_length_m=0.8).source("step_length_m").startswith("task input")
    assert hash(jog) == hash(make_gait_plan())  # frozen and hashable: safe as a cache key


# ---- curved paths (thesis ch. 5) -------------------------------------------------------------------------------
THESIS_R, THESIS_L = 1.5, 0.55  # thesis sec. 5.1.1.2 / 5.2.1.2


def _curve(path, **kw):
    kw.setdefault("step_length_m", THESIS_L)
    return make_gait_plan(path=path, **kw)


def test_curve_theta_is_eq_5_2_not_the_thesis_30_degrees():
    # theta = 2 asin(L / 2R): asin(0.55 / 3) = 0.184376 rad
    theta = foot_yaw_increment_rad(THESIS_L, THESIS_R)
    assert theta == pytest.approx(0.368752382, abs=1e-9)
    assert math.degrees(theta) == pytest.approx(21.128, abs=1e-3)
    assert abs(math.degrees(theta) - 30.0) > 8.0  # the thesis's "approximately 30 degrees" does not follow
    default_L = make_gait_plan(path="ccw")  # eq. 4.1: L = 0.6974 m at 2 m/s, H = 1.8 m
    assert default_L.step_length_m == pytest.approx(0.6974, abs=1e-9)
    assert default_L.radius_m == 1.5 and default_L.theta_rad == pytest.approx(0.469226127, abs=1e-9)  # 26.88 deg
    # signed like the turn: cw turns right (negative yaw rate), ccw left
    assert _curve("cw").theta_rad == pytest.approx(-theta) and _curve("ccw").theta_rad == pytest.approx(theta)
    assert _curve("cw").yaw_rate_rad_s == pytest.approx(-2.0 / 1.5) and _curve("ccw").yaw_rate_rad_s > 0
    assert make_gait_plan().theta_rad == 0.0 and make_gait_plan().yaw_rate_rad_s == 0.0


def test_eq_5_4_path_point_by_hand():
    # chord L at half the angle: forward L sqrt(1 - (L/2R)^2) = 0.540678 m, lateral 2R sin^2(theta/2) = L^2 / 2R
    theta = foot_yaw_increment_rad(THESIS_L, THESIS_R)
    z, x = curve_point_xy(THESIS_R, theta, 0.0, +1)
    assert (z, x) == pytest.approx((0.5406779, 0.1008333), abs=1e-7)
    assert math.hypot(z, x) == pytest.approx(THESIS_L, abs=1e-12)  # eq. 5.1: |r_1| = L
    assert curve_point_xy(THESIS_R, theta, 0.0, -1) == pytest.approx((0.5406779, -0.1008333), abs=1e-7)  # cw: right
    # r_1p = (0.1 m ahead, 0) rotated by theta (eq. 5.3): + 0.1 (cos theta, sin theta), with u = L / 2R = 0.18333,
    # cos theta = 1 - 2 u^2 = 0.932778, sin theta = 2 u sqrt(1 - u^2) = 0.360452
    assert curve_point_xy(THESIS_R, theta, 0.0, +1, 0.1) == pytest.approx(
        (0.5406779 + 0.0932778, 0.1008333 + 0.0360452), abs=1e-6)
    # the start frame rotates with the heading: at 90 deg, forward is +y and ccw's left is -x
    assert curve_point_xy(THESIS_R, theta, math.pi / 2, +1) == pytest.approx((-0.1008333, 0.5406779), abs=1e-7)


def _polar_foothold(R, theta, k, w, x_point, turn):
    """Foothold k's path point (the configured foot point) and sole frame, computed from the circle's centre:
    an independent route to eq. 5.4 (the centre is R to the left for ccw, to the right for cw)."""
    side = +1 if k % 2 == 0 else -1  # left feet even
    rho = R - turn * side * w  # ccw: the left foot is the inner one
    phi = -turn * math.pi / 2 + turn * k * theta  # polar angle about the centre, start heading +x
    px, py = rho * math.cos(phi), turn * R + rho * math.sin(phi)
    yaw = turn * k * theta
    return (px, py), (px - x_point * math.cos(yaw), py - x_point * math.sin(yaw)), yaw


@pytest.mark.parametrize("path, turn", [("cw", -1), ("ccw", +1)])
@pytest.mark.parametrize("L", [THESIS_L, None])
def test_curve_footholds_match_the_circle(path, turn, L):
    plan = make_gait_plan(path=path, step_length_m=L)
    theta = abs(plan.theta_rad)
    w = 0.5 * plan.step_width_m
    assert w == pytest.approx(0.03)
    assert plan.foot_point == "midfoot"
    x_mid = plan.foot_layout.point_x_m("midfoot")
    assert [f.step_index for f in plan.footholds] == [-1, 0, 1, 2]
    for f in plan.footholds:
        point, sole, yaw = _polar_foothold(plan.radius_m, theta, f.step_index, w, x_mid, turn)
        assert f.point_xy(f"{f.side[0]}_midfoot") == pytest.approx(point, abs=1e-12)
        assert (f.x_m, f.y_m) == pytest.approx(sole, abs=1e-12)
        assert f.yaw_rad == pytest.approx(yaw, abs=1e-12)
        for p in ("heel", "toe"):  # on the foot's midline, along its yaw
            q = np.array(f.point_xy(f"{f.side[0]}_{p}")) - np.array(sole)
            along = np.array([math.cos(yaw), math.sin(yaw)])
            assert q @ along == pytest.approx(plan.foot_layout.point_x_m(p), abs=1e-12)
            assert abs(q[0] * along[1] - q[1] * along[0]) < 1e-12
    assert plan.turn_centre_xy_m == pytest.approx((0.0, turn * 1.5))


def test_curve_foot_positions_literal_values():
    # ccw, R = 1.5, L = 0.55, w = 0.03 (jog step width / 2), midfoot 0.1201 m ahead of the sole frame (H = 1.8 m)
    plan = _curve("ccw")
    f1, f2 = plan.foothold(1), plan.foothold(2)
    assert f1.point_xy("r_midfoot") == pytest.approx((0.551492, 0.072850), abs=1e-6)  # (R + w) about the centre
    assert f2.point_xy("l_midfoot") == pytest.approx((0.988491, 0.411981), abs=1e-6)  # (R - w), angle 2 theta
    assert (f1.x_m, f1.y_m) == pytest.approx((0.439483, 0.029567), abs=1e-6)
    assert (f2.x_m, f2.y_m) == pytest.approx((0.899614, 0.331234), abs=1e-6)
    assert math.degrees(f2.yaw_rad) == pytest.approx(42.2559, abs=1e-4)
    assert plan.foothold(0).point_xy("l_midfoot") == pytest.approx((0.0, 0.03), abs=1e-12)  # the start, to the left


@pytest.mark.parametrize("marker", [None, {"x": 5.0, "y": 5.0}, (-3.0, 4.0)])
def test_cw_and_ccw_mirror_each_other_about_the_start_heading(marker):
    cw, ccw = _curve("cw", marker=marker), _curve("ccw", marker=marker)
    psi = cw.heading_rad
    d = np.array([math.cos(psi), math.sin(psi)])
    M = 2.0 * np.outer(d, d) - np.eye(2)  # reflection about the start heading's line
    w = 0.5 * cw.step_width_m
    assert M @ np.array(ccw.turn_centre_xy_m) == pytest.approx(np.array(cw.turn_centre_xy_m), abs=1e-12)
    assert cw.stride_time_s == ccw.stride_time_s and cw.phases == ccw.phases
    for a, b in zip(cw.footholds, ccw.footholds):
        assert (a.step_index, a.side) == (b.step_index, b.side)
        assert a.yaw_rad - psi == pytest.approx(-(b.yaw_rad - psi), abs=1e-12)
        # the mirror swaps the sides of the path: a left foot outside the cw circle mirrors to one inside ccw's,
        # so mirror the ccw foot's points, then move them 2 w across to the cw foot's side
        s = 1.0 if a.side == "left" else -1.0
        n = np.array([-math.sin(a.yaw_rad), math.cos(a.yaw_rad)])
        for pa, pb in zip(a.points, b.points):
            assert pa.frame == pb.frame
            assert M @ np.array([pb.x_m, pb.y_m]) + 2 * s * w * n == pytest.approx(np.array([pa.x_m, pa.y_m]),
                                                                                   abs=1e-12)
        assert M @ np.array(ccw.path_xy_at(0.3 * ccw.duration_s)) == pytest.approx(
            np.array(cw.path_xy_at(0.3 * cw.duration_s)), abs=1e-12)
    # with no step width the mirror is exact (the thesis's feet all on the circle)
    cwp = curved_path(-1, 1.5, 0.55, 0.3, 0.0, range(-1, 3), 0.12)
    ccwp = curved_path(+1, 1.5, 0.55, 0.3, 0.0, range(-1, 3), 0.12)
    d = np.array([math.cos(0.3), math.sin(0.3)])
    M = 2.0 * np.outer(d, d) - np.eye(2)
    for a, b in zip(cwp, ccwp):
        assert M @ np.array([b.x_m, b.y_m]) == pytest.approx(np.array([a.x_m, a.y_m]), abs=1e-12)


@pytest.mark.parametrize("path, turn", [("cw", -1), ("ccw", +1)])
def test_curve_feet_alternate_sides_and_the_marker_is_inside_the_turn(path, turn):
    plan = _curve(path)
    c = np.array(plan.turn_centre_xy_m)
    w = 0.5 * plan.step_width_m
    # the marker (centre) is on the right for cw, on the left for ccw, of the start heading
    assert (np.array([-math.sin(plan.heading_rad), math.cos(plan.heading_rad)]) @ c) == pytest.approx(turn * 1.5)
    for f in plan.footholds:
        p = np.array(f.point_xy(f"{f.side[0]}_midfoot"))
        t = np.array([math.cos(f.yaw_rad), math.sin(f.yaw_rad)])
        to_centre = c - p
        left_of_foot = t[0] * to_centre[1] - t[1] * to_centre[0]  # > 0: the centre is to the foot's left
        assert np.sign(left_of_foot) == turn
        inner = (f.side == "left") == (turn == +1)  # the foot on the turn's side runs the smaller circle
        assert np.linalg.norm(to_centre) == pytest.approx(1.5 - w if inner else 1.5 + w, abs=1e-12)
    sides = [f.side for f in plan.footholds]
    assert sides == ["right", "left", "right", "left"]


@pytest.mark.parametrize("path", ["cw", "ccw"])
def test_curve_foot_yaw_increments_by_theta_per_step(path):
    plan = _curve(path)
    th = plan.theta_rad
    fh = plan.footholds
    for a, b in zip(fh, fh[1:]):
        assert b.step_index == a.step_index + 1
        assert b.yaw_rad - a.yaw_rad == pytest.approx(th, abs=1e-12)
    assert plan.foothold(2).yaw_rad - plan.foothold(0).yaw_rad == pytest.approx(2 * th, abs=1e-12)  # same foot
    for f in fh:  # the path's heading at a foot's strike is that foot's yaw
        if 0.0 <= f.strike_time_s <= plan.duration_s:
            assert plan.heading_at(f.strike_time_s) == pytest.approx(f.yaw_rad, abs=1e-12)
    assert plan.heading_at(plan.duration_s) == pytest.approx(plan.heading_rad + 2 * th, abs=1e-12)


def test_curve_stride_time_from_the_arc_covered():
    plan = _curve("cw")
    # the centreline runs the arc 2 R theta = 4 R asin(L / 2R) = 1.106257 m per stride: T = 0.553129 s at 2 m/s
    assert plan.stride_distance_m == pytest.approx(1.1062571, abs=1e-7)
    assert plan.stride_time_s == pytest.approx(0.5531286, abs=1e-7)
    assert plan.stride_time_s > 2 * THESIS_L / 2.0  # more than the chords' 2 L / v = 0.55 s
    assert plan.stride_time_s != pytest.approx(0.8, abs=0.1)  # not the thesis's 1.6 m / 2 m/s
    assert stride_distance_m(THESIS_L, "ccw", THESIS_R) == plan.stride_distance_m
    assert stride_distance_m(THESIS_L) == 2 * THESIS_L
    default = make_gait_plan(path="ccw")  # eq. 4.1's L = 0.6974 m: 1.407678 m, 0.703839 s
    assert default.stride_distance_m == pytest.approx(1.4076784, abs=1e-7)
    assert default.stride_time_s == pytest.approx(0.7038392, abs=1e-7)
    assert make_gait_plan(path="ccw", formulation="step").duration_s == pytest.approx(0.5 * default.stride_time_s)
    # strikes every T / 2, and the centreline at a strike is that step's path point (the foot less its offset)
    w = 0.5 * plan.step_width_m
    for f in plan.footholds:
        assert f.strike_time_s == pytest.approx(f.step_index * plan.stride_time_s / 2, abs=1e-12)
        if 0.0 <= f.strike_time_s <= plan.duration_s:
            s = 1.0 if f.side == "left" else -1.0
            n = np.array([-math.sin(f.yaw_rad), math.cos(f.yaw_rad)])
            on_path = np.array(f.point_xy(f"{f.side[0]}_midfoot")) - s * w * n
            assert np.array(plan.path_xy_at(f.strike_time_s)) == pytest.approx(on_path, abs=1e-12)
    # a straight plan's centreline is the line at speed v
    assert make_gait_plan().path_xy_at(0.5) == pytest.approx((1.0, 0.0))


@pytest.mark.parametrize("path", ["cw", "ccw"])
@pytest.mark.parametrize("gait", ["jog", "walk"])
@pytest.mark.parametrize("formulation", ["stride", "step"])
def test_curve_contact_schedule_is_the_straight_one(path, gait, formulation):
    straight = make_gait_plan(gait, step_length_m=THESIS_L, formulation=formulation)
    curve = make_gait_plan(gait, step_length_m=THESIS_L, formulation=formulation, path=path)
    Ts, Tc = straight.stride_time_s, curve.stride_time_s
    assert Tc > Ts
    assert [p.contacts for p in curve.phases] == [p.contacts for p in straight.phases]
    for a, b in zip(curve.phases, straight.phases):  # same fractions of the stride
        assert a.start_s / Tc == pytest.approx(b.start_s / Ts, abs=1e-12)
        assert a.end_s / Tc == pytest.approx(b.end_s / Ts, abs=1e-12)
    assert [f.step_index for f in curve.footholds] == [f.step_index for f in straight.footholds]
    for t in np.linspace(0.0, curve.duration_s, 23):
        pos = curve.contact_positions(t)
        assert tuple(pos) == straight.loaded_points(t * Ts / Tc)
        for frame, xy in pos.items():
            fh = next(f for f in curve.footholds
                      if f.side[0] == frame[0] and f.strike_time_s - 1e-9 <= t <= f.lift_off_time_s + 1e-9)
            assert xy == fh.point_xy(frame)


def test_curve_foot_point_is_a_parameter():
    cfg = load_gait_config()
    assert cfg.curve_foot_point == "midfoot" and cfg.default_radius_m == 1.5
    assert "5.1.1.2" in cfg.source("curve_foot_point") and "assumption" in cfg.source("curve_foot_point")
    assert "1.5 m" in cfg.source("curve_radius")
    theta = foot_yaw_increment_rad(THESIS_L, THESIS_R)
    x = {}
    for point in ("heel", "midfoot", "toe"):
        plan = _curve("ccw", foot_point=point)
        assert plan.foot_point == point
        f = plan.foothold(2)  # left, the inner circle R - w, at angle 2 theta
        p = np.array(f.point_xy(f"l_{point}"))
        assert np.linalg.norm(p - np.array([0.0, 1.5])) == pytest.approx(1.5 - 0.03, abs=1e-12)
        assert math.atan2(p[1] - 1.5, p[0]) == pytest.approx(-math.pi / 2 + 2 * theta, abs=1e-12)
        x[point] = (f.x_m, f.y_m)
    assert x["heel"] != pytest.approx(x["toe"], abs=1e-3)  # the choice moves the feet
    sources = dict(_curve("cw").sources)
    assert "1.5" in sources["radius_m"] and "assumption" in sources["foot_point"]
    assert "arc" in sources["stride_time_s"]
    assert dict(_curve("cw", radius_m=2.0).sources)["radius_m"].startswith("task input")


def test_curve_tends_to_the_straight_path_for_a_large_radius():
    straight = make_gait_plan(step_length_m=THESIS_L)
    big = _curve("cw", radius_m=1e6)
    x_mid = big.foot_layout.point_x_m("midfoot")
    assert big.stride_time_s == pytest.approx(straight.stride_time_s, rel=1e-9)
    for a, b in zip(big.footholds, straight.footholds):  # the midfoot, not the sole frame, on the line
        assert (a.x_m + x_mid, a.y_m) == pytest.approx((b.x_m, b.y_m), abs=1e-5)


def test_curve_radius_from_the_task():
    from jog_msgs_py import JogTask

    t = JogTask(id="curve", path="cw", radius_m=3.0, step_length_m=0.55)
    plan = make_gait_plan(**t.gait_plan_kwargs())
    assert plan.radius_m == 3.0 and plan.path == "cw"
    assert plan.theta_rad == pytest.approx(-2 * math.asin(0.55 / 6.0))
    assert JogTask(id="x").radius_m == load_gait_config().default_radius_m  # the schema's default is the config's
    assert make_gait_plan(**JogTask(id="s").gait_plan_kwargs()).radius_m is None  # unused on the straight path


@pytest.mark.parametrize("kwargs, field", [
    ({"path": "cw", "step_length_m": 0.55, "radius_m": 0.27}, "radius_m"),  # L / 2R > 1: no asin
    ({"path": "ccw", "step_length_m": 0.55, "radius_m": 0.275}, "radius_m"),  # R = L / 2 exactly
    ({"path": "ccw", "radius_m": 0.3}, "radius_m"),  # eq. 4.1's L = 0.6974 m needs R > 0.3487 m
    ({"path": "cw", "radius_m": 0.0}, "radius_m"),
    ({"path": "cw", "radius_m": -1.5}, "radius_m"),
    ({"path": "cw", "radius_m": float("nan")}, "radius_m"),
    ({"path": "cw", "radius_m": "1.5"}, "radius_m"),
    ({"path": "cw", "radius_m": True}, "radius_m"),
    ({"path": "cw", "foot_point": "ankle"}, "foot_point"),
    ({"path": "CW"}, "path"),
])
def test_curve_errors_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=f"^{field}"):
        make_gait_plan(**kwargs)


def test_curve_radius_must_clear_the_feet():
    wide = FootLayout(0.4, (("heel", -0.03), ("midfoot", 0.12), ("toe", 0.18)), 0.27, 0.1)
    with pytest.raises(ValueError, match="^radius_m must exceed the feet's lateral offset"):
        make_gait_plan("walk", path="cw", radius_m=0.35, foot_layout=wide)  # R > L / 2 = 0.25, R < 0.4
    assert make_gait_plan("walk", path="cw", radius_m=0.45, foot_layout=wide).radius_m == 0.45
    with pytest.raises(ValueError, match="^radius_m must exceed half the step length"):
        foot_yaw_increment_rad(1.0, 0.5)


@pytest.mark.parametrize("path", ["cw", "ccw"])
@pytest.mark.parametrize("L, R", [(0.55, 0.5), (0.999, 0.5), (1.0, 0.5), (0.6974, 100.0), (1.17, 0.585)])
def test_curve_schema_and_plan_accept_the_same_radii(path, L, R):
    from jog_msgs_py import JogTask, TaskValidationError

    try:
        t = JogTask(id="r", path=path, step_length_m=L, radius_m=R)
        schema_ok = True
    except TaskValidationError as e:
        assert e.field == "radius_m"
        schema_ok = False
    try:
        plan = make_gait_plan(path=path, step_length_m=L, radius_m=R)
        plan_ok = True
    except ValueError as e:
        assert str(e).startswith("radius_m")
        plan_ok = False
    assert schema_ok == plan_ok == (L < 2 * R)
    if plan_ok:
        assert make_gait_plan(**t.gait_plan_kwargs()).footholds == plan.footholds
