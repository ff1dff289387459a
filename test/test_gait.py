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
    load_gait_config,
    make_gait_plan,
    steps_to_marker,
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
    ({"path": "cw"}, "path"),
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
