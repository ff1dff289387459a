"""The gait plan of one stride (or step): step length, duration, contact schedule and foot placements.

From the task inputs (gait, speed, stature, skill level, optional step length, path, marker) it computes what the
formulation's time-independent constraints need (thesis sec. 3.1.5 / 4.1.5 "foot contacting positions ...
specified based on the step length L") and when each contact point is on the ground (ground penetration, eq. 2.11;
the foot support region of the ZMP constraint, eq. 2.12). Equations and sources: docs/gait.md, config/gait.yaml.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

from ..resources import config_path
from .contacts import ContactPattern, FootContact, Phase, StanceSubphase, contact_schedule, foot_stance
from .feet import POINTS, SIDES, FootLayout, point_frame, sole_frame
from .path import (CURVED_PATHS, PATH_TURN, PATHS, FootPose, contact_point_xy, curve_point_xy, foot_poses,
                   foot_yaw_increment_rad, side_of_step, step_arc_length_m)

GAITS = ("jog", "walk")
FORMULATIONS = ("stride", "step")
_TIME_TOL_S = 1e-9


# ---- configuration ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GaitConfig:
    """config/gait.yaml, checked and typed."""

    default_gait: str
    default_formulation: str
    default_speed_mps: float
    default_skill_level: float
    default_path: str
    default_marker_xy_m: tuple[float, float]
    default_radius_m: float  # of the cw / ccw circle
    curve_foot_point: str  # the foot point (heel, midfoot, toe) placed on a curved path
    bc_intercept_m: float
    bc_slope_m_per_m_per_min: float
    bc_reference_stature_m: float
    max_speed_mps: tuple[tuple[str, float], ...]
    skill_level_range: tuple[float, float]
    stature_range_m: tuple[float, float]
    step_length_range_H: tuple[float, float]
    patterns: tuple[tuple[str, ContactPattern], ...]
    walk_step_length_m: float
    # lateral distance between the left and right foot centrelines, per gait; None: the hip joint separation
    step_widths_m: tuple[tuple[str, float | None], ...]
    sources: tuple[tuple[str, str], ...]

    def pattern(self, gait: str) -> ContactPattern:
        return dict(self.patterns)[gait]

    def source(self, key: str) -> str:
        return dict(self.sources)[key]


def _pattern(node: Mapping[str, Any]) -> ContactPattern:
    stance = tuple(StanceSubphase(float(sp["until"]), tuple(p for p in POINTS if p in sp["points"]))
                   for sp in node["stance"])
    for sp, raw in zip(stance, node["stance"]):
        if len(sp.points) != len(raw["points"]):
            raise ValueError(f"gait.yaml: unknown contact point in {raw['points']}; use {POINTS}")
    return ContactPattern(str(node["strike"]), float(node["double_support_fraction"]), stance)


@lru_cache(maxsize=8)
def _load(path: str) -> GaitConfig:
    with open(path) as fh:
        cfg = yaml.safe_load(fh)
    d, sl, lim, g, cv = cfg["defaults"], cfg["step_length"], cfg["limits"], cfg["gaits"], cfg["curve"]
    if sorted(g) != sorted(GAITS):
        raise ValueError(f"gait.yaml: gaits must be {GAITS}, got {tuple(g)}")
    sources = [
        ("defaults", d["source"]),
        ("step_length", sl["source"]),
        ("speed_limits", lim["speed_mps"]["source"]),
        ("skill_level", lim["skill_level_source"]),
        ("stature_m", lim["stature_m_source"]),
        ("step_length_limits", lim["step_length_H_source"]),
        ("walk_step_length", g["walk"]["step_length_source"]),
        ("curve_radius", cv["radius_source"]),
        ("curve_foot_point", cv["foot_point_source"]),
    ]
    for gait in GAITS:
        sources += [(f"{gait}_double_support", g[gait]["double_support_source"]),
                    (f"{gait}_stance", g[gait]["stance_source"]),
                    (f"{gait}_step_width", g[gait]["step_width_source"])]
    widths = []
    for gait in GAITS:
        w = g[gait]["step_width_m"]
        if w is not None and not (isinstance(w, (int, float)) and 0.0 <= float(w) < 0.5):
            raise ValueError(f"gait.yaml: gaits.{gait}.step_width_m must be null or in [0, 0.5) m, got {w!r}")
        widths.append((gait, None if w is None else float(w)))
    if cv["foot_point"] not in POINTS:
        raise ValueError(f"gait.yaml: curve.foot_point must be one of {POINTS}, got {cv['foot_point']!r}")
    r = cv["radius_m"]
    if isinstance(r, bool) or not isinstance(r, (int, float)) or not 0.0 < float(r) < math.inf:
        raise ValueError(f"gait.yaml: curve.radius_m must be a positive number (m), got {r!r}")
    return GaitConfig(
        default_gait=str(d["gait"]),
        default_formulation=str(d["formulation"]),
        default_speed_mps=float(d["speed_mps"]),
        default_skill_level=float(d["skill_level"]),
        default_path=str(d["path"]),
        default_marker_xy_m=(float(d["marker_xy_m"][0]), float(d["marker_xy_m"][1])),
        default_radius_m=float(r),
        curve_foot_point=str(cv["foot_point"]),
        bc_intercept_m=float(sl["intercept_m"]),
        bc_slope_m_per_m_per_min=float(sl["slope_m_per_m_per_min"]),
        bc_reference_stature_m=float(sl["reference_stature_m"]),
        max_speed_mps=tuple((k, float(lim["speed_mps"][k])) for k in GAITS),
        skill_level_range=(float(lim["skill_level"][0]), float(lim["skill_level"][1])),
        stature_range_m=(float(lim["stature_m"][0]), float(lim["stature_m"][1])),
        step_length_range_H=(float(lim["step_length_H"][0]), float(lim["step_length_H"][1])),
        patterns=tuple((k, _pattern(g[k])) for k in GAITS),
        walk_step_length_m=float(g["walk"]["step_length_m"]),
        step_widths_m=tuple(widths),
        sources=tuple(sources),
    )


def load_gait_config(path: str | Path | None = None) -> GaitConfig:
    return _load(str(Path(path) if path is not None else config_path("gait.yaml")))


# ---- the equations ---------------------------------------------------------------------------------------
def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def bruderlin_calvert_step_length_m(speed_mps: float, stature_m: float, skill_level: float = 0.0,
                                    config: GaitConfig | None = None) -> float:
    """Running step length, thesis eq. 3.1 / 4.1 (Bruderlin & Calvert 1996).

    L = 0.1394 + (0.00465 + level) * v * sqrt(H / 1.8) with v in m/min: the speed is converted here.
    """
    c = config or load_gait_config()
    v_m_per_min = 60.0 * speed_mps
    return c.bc_intercept_m + (c.bc_slope_m_per_m_per_min + skill_level) * v_m_per_min * math.sqrt(
        stature_m / c.bc_reference_stature_m)


def stride_time_s(step_length_m: float, speed_mps: float) -> float:
    """Two steps at the speed: T = 2 L / v (thesis sec. 4.1.2)."""
    return 2.0 * step_length_m / speed_mps


def stride_distance_m(step_length_m: float, path: str = "straight", radius_m: float | None = None) -> float:
    """Distance the path's centreline (the pelvis's track) covers in one stride, two steps.

    Straight: 2 L. Curved (thesis sec. 5.1.1.2, "the distance covered in one stride", T = distance / v): the
    feet's path points lie one chord L apart on the circle of radius R (eq. 5.1), theta apart at its centre
    (eq. 5.2), so the centreline runs the arc 2 R theta = 4 R asin(L / 2R) per stride, not the chords' 2 L.
    At R = 1.5 m, L = 0.55 m that is 1.1063 m (chords: 1.1 m), not the thesis's stated 1.6 m.
    """
    if path not in PATH_TURN:
        raise ValueError(f"path must be one of {PATHS}, got {path!r}")
    if path == "straight":
        return 2.0 * step_length_m
    if radius_m is None:
        raise ValueError(f"radius_m is required on the curved path {path!r}")
    return 2.0 * step_arc_length_m(step_length_m, radius_m)


def step_time_s(step_length_m: float, speed_mps: float) -> float:
    """One step: T = L / v (thesis sec. 3.1.2)."""
    return step_length_m / speed_mps


def steps_to_marker(distance_m: float, step_length_m: float) -> int:
    """Number of steps of the step formulation to cover distance_m: the odd number nearest to D / L, >= 1.

    Odd because the left step is followed by right-left pairs (thesis sec. 3.1.1); a tie (D / L even) rounds up,
    so the marker is reached rather than fallen short of.
    """
    d = _number("distance_m", distance_m)
    L = _number("step_length_m", step_length_m)
    if d < 0.0:
        raise ValueError(f"distance_m must be >= 0, got {distance_m!r}")
    if L <= 0.0:
        raise ValueError(f"step_length_m must be > 0, got {step_length_m!r}")
    return max(1, 2 * math.floor((d / L - 1.0) / 2.0 + 0.5) + 1)


# ---- the plan ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ContactPoint:
    frame: str
    x_m: float
    y_m: float


@dataclass(frozen=True)
class Foothold:
    """One foot placement: sole frame pose on the ground, its contact points in the world, and when it is used.

    strike_time_s / lift_off_time_s are on the plan's clock and may lie outside [0, duration_s] (the trailing foot
    struck before the plan starts, the last one lifts off after it ends).
    """

    side: str
    step_index: int
    sole_frame: str
    x_m: float
    y_m: float
    yaw_rad: float
    strike_time_s: float
    lift_off_time_s: float
    points: tuple[ContactPoint, ...]

    def point_xy(self, frame: str) -> tuple[float, float]:
        for p in self.points:
            if p.frame == frame:
                return (p.x_m, p.y_m)
        raise KeyError(f"{frame!r} is not a contact point of the {self.side} foot")


@dataclass(frozen=True)
class GaitPlan:
    gait: str
    formulation: str  # "stride" | "step"
    path: str
    speed_mps: float
    stature_m: float
    skill_level: float
    step_length_m: float
    stride_time_s: float
    duration_s: float  # of the optimised motion: the stride, or one step
    contact_pattern: ContactPattern
    phases: tuple[Phase, ...]
    footholds: tuple[Foothold, ...]
    heading_rad: float  # direction from the start toward the marker, about +z from +x
    marker_xy_m: tuple[float, float]
    foot_layout: FootLayout
    sources: tuple[tuple[str, str], ...]
    radius_m: float | None = None  # of the cw / ccw circle; None on the straight path
    foot_point: str | None = None  # the foot point on the curve (heel, midfoot, toe); None on the straight path
    # Where the plan's t = 0 lies on the stride clock (which starts at a left strike): 0, or T/2 for the right
    # step of the one-step formulation (thesis sec. 3.1.6), which starts at the right strike. Every time of the
    # plan (phases, strike and lift-off times, queries) is on the plan's own clock.
    start_s: float = 0.0

    # ---- derived facts --------------------------------------------------------------------------------
    @property
    def turn(self) -> int:
        """Sign of the path's yaw rate about +z: +1 ccw (left), -1 cw (right), 0 straight."""
        return PATH_TURN[self.path]

    @property
    def theta_rad(self) -> float:
        """Foot yaw increment per step, theta = 2 asin(L / 2R) (eq. 5.2); 0 on the straight path. Signed like
        the turn, so foothold k's yaw is heading_rad + k * theta_rad."""
        if self.radius_m is None:
            return 0.0
        return self.turn * foot_yaw_increment_rad(self.step_length_m, self.radius_m)

    @property
    def stride_distance_m(self) -> float:
        """Centreline distance of one stride: 2 L (straight) or the arc 2 R |theta| (curve);
        stride_time_s = stride_distance_m / speed_mps."""
        return stride_distance_m(self.step_length_m, self.path, self.radius_m)

    @property
    def yaw_rate_rad_s(self) -> float:
        """Rate of change of the path's heading: turn * v / R on a curve, 0 on the straight path."""
        return 0.0 if self.radius_m is None else self.turn * self.speed_mps / self.radius_m

    @property
    def turn_centre_xy_m(self) -> tuple[float, float] | None:
        """Centre of the cw / ccw circle (where the marker the thesis's subject jogs around stands): R to the
        right (cw) or left (ccw) of the start, across the start heading; None on the straight path."""
        if self.radius_m is None:
            return None
        return (-self.turn * self.radius_m * math.sin(self.heading_rad),
                self.turn * self.radius_m * math.cos(self.heading_rad))

    @property
    def strike(self) -> str:
        return self.contact_pattern.strike

    @property
    def double_support_fraction(self) -> float:
        return self.contact_pattern.double_support_fraction

    @property
    def step_width_m(self) -> float:
        """Lateral distance between the left and right foot centrelines (of the first left foothold from the
        start line, doubled)."""
        f = self.foothold(0)
        n = (-math.sin(self.heading_rad), math.cos(self.heading_rad))
        return 2.0 * abs(f.x_m * n[0] + f.y_m * n[1])

    @property
    def marker_distance_m(self) -> float:
        return math.hypot(*self.marker_xy_m)

    @property
    def n_steps_to_marker(self) -> int:
        return steps_to_marker(self.marker_distance_m, self.step_length_m)

    def source(self, key: str) -> str:
        return dict(self.sources)[key]

    # ---- queries over time ----------------------------------------------------------------------------
    def _check_time(self, t: float) -> float:
        t = _number("t", t)
        if not -_TIME_TOL_S <= t <= self.duration_s + _TIME_TOL_S:
            raise ValueError(f"t must lie within [0, duration_s = {self.duration_s}] s, got {t}")
        return min(max(t, 0.0), self.duration_s)

    def phase_at(self, t: float) -> Phase:
        """The phase containing t (phases are [start, end); the last one includes duration_s)."""
        t = self._check_time(t)
        for ph in self.phases:
            if t < ph.end_s:
                return ph
        return self.phases[-1]

    def _foot_contacts(self, t: float) -> tuple[FootContact, ...]:
        # Closed intervals: a foot or point touching down or lifting off at t is on the ground at t, so the
        # ground constraints (height and velocity zero) also hold at the event times.
        u = (self._check_time(t) + self.start_s) / self.stride_time_s
        out = []
        for side in SIDES:
            st = foot_stance(self.contact_pattern, side, u, closed=True)
            if st is not None:
                out.append(FootContact(side, st[0], self.contact_pattern.points_at(st[1], closed=True)))
        return tuple(out)

    def stance_feet(self, t: float) -> tuple[str, ...]:
        """Feet on the ground at t ("left", "right"); strike and lift-off instants count as stance."""
        return tuple(c.side for c in self._foot_contacts(t))

    def loaded_points(self, t: float) -> tuple[str, ...]:
        """Model frames of the contact points on the ground at t (e.g. "l_toe"), closed like stance_feet."""
        return tuple(f for c in self._foot_contacts(t) for f in c.frames)

    def stance_contacts(self, t: float) -> tuple[tuple[FootContact, Foothold], ...]:
        """Each foot on the ground at t with its foothold, in the order of stance_feet: what stance_feet,
        stance_footholds and contact_positions each derive, in one pass (a problem build asks all three at
        every node)."""
        return tuple((c, self.foothold(c.step_index)) for c in self._foot_contacts(t))

    def stance_footholds(self, t: float) -> tuple[Foothold, ...]:
        """The footholds on the ground at t (closed like stance_feet), in the order of stance_feet."""
        return tuple(self.foothold(c.step_index) for c in self._foot_contacts(t))

    def contact_positions(self, t: float) -> dict[str, tuple[float, float]]:
        """World (x, y) targets of the loaded points at t (their z target is 0: the ground)."""
        out = {}
        for c in self._foot_contacts(t):
            fh = self.foothold(c.step_index)
            for f in c.frames:
                out[f] = fh.point_xy(f)
        return out

    def heading_at(self, t: float) -> float:
        """Heading (rad, about +z) of the path's centreline at t: heading_rad + yaw_rate_rad_s * t. At foothold
        k's strike (t = k T / 2) it is that foot's yaw. For the pelvis's yaw reference on a curve."""
        return self.heading_rad + self.yaw_rate_rad_s * (self._check_time(t) + self.start_s)

    def path_xy_at(self, t: float) -> tuple[float, float]:
        """World (x, y) of the path's centreline at t, travelled at speed_mps from the origin at t = 0: the
        point at arc length s = v t. At foothold k's strike it is step k's path point (the foot's path point
        less its lateral offset). For the pelvis's horizontal reference on a curve."""
        s = self.speed_mps * (self._check_time(t) + self.start_s)
        if self.radius_m is None:
            return (s * math.cos(self.heading_rad), s * math.sin(self.heading_rad))
        return curve_point_xy(self.radius_m, s / self.radius_m, self.heading_rad, self.turn)

    def foothold(self, step_index: int) -> Foothold:
        for fh in self.footholds:
            if fh.step_index == step_index:
                return fh
        raise KeyError(f"no foothold with step_index {step_index} in this plan")

    def double_support_intervals(self) -> tuple[tuple[float, float], ...]:
        """(start_s, end_s) of each double-support phase within the plan."""
        out: list[tuple[float, float]] = []
        for ph in self.phases:
            if ph.support != "double":
                continue
            if out and abs(out[-1][1] - ph.start_s) <= _TIME_TOL_S:
                out[-1] = (out[-1][0], ph.end_s)
            else:
                out.append((ph.start_s, ph.end_s))
        return tuple(out)

    def event_times_s(self) -> tuple[float, ...]:
        """Phase boundaries (0 and duration_s included): a time grid should contain them, since the
        jogging double support (1.7 ms at the thesis's stride) is shorter than any practical grid spacing."""
        return tuple([ph.start_s for ph in self.phases] + [self.phases[-1].end_s])


# ---- building a plan -------------------------------------------------------------------------------------------
def _marker_xy(marker: Any, default: tuple[float, float]) -> tuple[float, float]:
    if marker is None:
        return default
    if isinstance(marker, Mapping):
        if set(marker) != {"x", "y"}:
            raise ValueError(f"marker must have exactly the keys x and y (metres), got {sorted(marker)}")
        xy = (marker["x"], marker["y"])
    elif isinstance(marker, Sequence) and not isinstance(marker, str) and len(marker) == 2:
        xy = (marker[0], marker[1])
    else:
        raise ValueError(f"marker must be {{x, y}} or (x, y) in metres, got {marker!r}")
    x, y = _number("marker.x", xy[0]), _number("marker.y", xy[1])
    if math.hypot(x, y) < 1e-6:
        raise ValueError("marker must not be at the start point (the jogging direction would be undefined)")
    return (x, y)


def make_gait_plan(
    gait: str | None = None,
    speed_mps: float | None = None,
    stature_m: float = 1.80,
    skill_level: float | None = None,
    step_length_m: float | None = None,
    path: str | None = None,
    marker: Mapping[str, float] | Sequence[float] | None = None,
    formulation: str | None = None,
    foot_layout: FootLayout | None = None,
    sex: str = "male",
    config: GaitConfig | None = None,
    radius_m: float | None = None,
    foot_point: str | None = None,
    step: str = "left",
) -> GaitPlan:
    """Plan one stride (formulation "stride", T = 2 L / v) or one step ("step", T = L / v): the left step (from
    the left strike) or, with ``step="right"``, the right step that follows it (from the right strike, half a
    stride later: thesis sec. 3.1.6). Both steps' footholds are those of the stride.

    On a curved path ("cw", "ccw": thesis ch. 5) the stride time is the centreline's arc over the speed,
    T = 2 R theta / v (``stride_distance_m``), the step half of it. radius_m (default config curve.radius_m,
    1.5 m) and foot_point (the foot point placed on the circle: heel, midfoot or toe; default config
    curve.foot_point) are used on curved paths only; the straight path keeps its sole frames on the line.

    foot_layout: the model's foot geometry (``FootLayout.from_model(human)``); by default computed from the
    configuration for this stature, which gives the same numbers as the model builder.
    """
    c = config or load_gait_config()
    gait = c.default_gait if gait is None else gait
    if gait not in GAITS:
        raise ValueError(f"gait must be one of {GAITS}, got {gait!r}")
    formulation = c.default_formulation if formulation is None else formulation
    if formulation not in FORMULATIONS:
        raise ValueError(f"formulation must be one of {FORMULATIONS}, got {formulation!r}")

    v = _number("speed_mps", c.default_speed_mps if speed_mps is None else speed_mps)
    v_max = dict(c.max_speed_mps)[gait]
    if not 0.0 < v <= v_max:
        raise ValueError(f"speed_mps must be > 0 and <= {v_max} m/s for gait {gait!r}, got {v}")
    H = _number("stature_m", stature_m)
    lo, hi = c.stature_range_m
    if not lo <= H <= hi:
        raise ValueError(f"stature_m must be within [{lo}, {hi}] m, got {H}")
    level = _number("skill_level", c.default_skill_level if skill_level is None else skill_level)
    lo, hi = c.skill_level_range
    if not lo - 1e-12 <= level <= hi + 1e-12:
        raise ValueError(f"skill_level must be within [{lo}, {hi}], got {level}")

    if step_length_m is not None:
        L, how = _number("step_length_m", step_length_m), "given"
        step_source = "task input (step_length_m override)"
    elif gait == "jog":
        L, how = bruderlin_calvert_step_length_m(v, H, level, c), "from eq. 4.1 with speed_mps and stature_m"
        step_source = c.source("step_length")
    else:
        L, how = c.walk_step_length_m, "the walking default"
        step_source = c.source("walk_step_length")
    lo_H, hi_H = c.step_length_range_H
    if not L > 0.0 or not lo_H * H <= L <= hi_H * H:
        raise ValueError(f"step_length_m ({how}) must be within [{lo_H}, {hi_H}] x stature_m = "
                         f"[{lo_H * H:.3f}, {hi_H * H:.3f}] m, got {L:.4f}")

    marker_xy = _marker_xy(marker, c.default_marker_xy_m)
    heading = math.atan2(marker_xy[1], marker_xy[0])
    path = c.default_path if path is None else path
    if path not in PATHS:
        raise ValueError(f"path must be one of {PATHS}, got {path!r}")
    layout = foot_layout or FootLayout.from_config(H, sex)
    width = dict(c.step_widths_m)[gait]
    half_width = layout.half_separation_m if width is None else 0.5 * width

    R = _number("radius_m", c.default_radius_m if radius_m is None else radius_m)
    if not R > 0.0:
        raise ValueError(f"radius_m must be > 0, got {R}")
    point = c.curve_foot_point if foot_point is None else foot_point
    if point not in POINTS:
        raise ValueError(f"foot_point must be one of {POINTS}, got {point!r}")
    curved = path in CURVED_PATHS
    if curved:
        if not R > 0.5 * L:  # eq. 5.2: asin(L / 2R) needs L / 2R < 1
            raise ValueError(f"radius_m must exceed half the step length on a curved path (eq. 5.2: theta = "
                             f"2 asin(L / 2R)); step_length_m ({how}) = {L:.4f} m needs R > {0.5 * L:.4f} m, "
                             f"got {R}")
        if not R > half_width:  # else the inner foot's circle would be on the far side of the centre
            raise ValueError(f"radius_m must exceed the feet's lateral offset from the path ({half_width:.4f} m) "
                             f"on a curved path, got {R}")
        # T = distance / v (thesis sec. 5.1.1.2) with the distance the centreline's arc, not 2 L / v
        T = stride_distance_m(L, path, R) / v
        duration = T if formulation == "stride" else 0.5 * T
    else:
        T = stride_time_s(L, v)
        duration = T if formulation == "stride" else step_time_s(L, v)
    if step not in ("left", "right"):
        raise ValueError(f"step must be 'left' or 'right', got {step!r}")
    if step == "right" and formulation != "step":
        raise ValueError("step='right' is a step of the one-step formulation (formulation 'step')")
    start = 0.5 * T if step == "right" else 0.0
    pattern = c.pattern(gait)
    phases = contact_schedule(pattern, T, duration, start)

    # every foothold whose ground contact [k T/2, k T/2 + duty T] touches the plan's window [start, start + duration]
    beta = pattern.duty_factor
    indices = [k for k in range(-4, 6) if k * T / 2 <= start + duration + _TIME_TOL_S
               and k * T / 2 + beta * T >= start - _TIME_TOL_S]
    poses = foot_poses(path, L, heading, half_width, indices, radius_m=R if curved else None,
                       path_point_x_m=layout.point_x_m(point) if curved else 0.0)
    footholds = tuple(_foothold(pose, layout, T, beta, start) for pose in poses)

    sources = (("step_length_m", step_source),
               ("double_support_fraction", c.source(f"{gait}_double_support")),
               ("stance_contacts", c.source(f"{gait}_stance")),
               ("step_width", c.source(f"{gait}_step_width")),
               ("speed_limits", c.source("speed_limits")),
               ("skill_level", c.source("skill_level")),
               ("step_length_limits", c.source("step_length_limits")),
               ("marker", c.source("defaults")))
    if curved:
        sources += (("radius_m", "task input (radius_m)" if radius_m is not None else c.source("curve_radius")),
                    ("foot_point", "argument foot_point" if foot_point is not None else c.source("curve_foot_point")),
                    ("stride_time_s", "thesis sec. 5.1.1.2: T = stride distance / v, the distance the arc "
                                      "2 R theta of eq. 5.1-5.2 (docs/gait.md, Curved paths)"))
    return GaitPlan(gait, formulation, path, v, H, level, L, T, duration, pattern, phases, footholds, heading,
                    marker_xy, layout, sources, R if curved else None, point if curved else None, start)


def _foothold(pose: FootPose, layout: FootLayout, stride_time: float, duty_factor: float,
              start_s: float = 0.0) -> Foothold:
    assert pose.side == side_of_step(pose.step_index)
    strike = pose.step_index * stride_time / 2.0 - start_s
    pts = tuple(ContactPoint(point_frame(pose.side, p), *contact_point_xy(pose, layout.point_x_m(p)))
                for p in POINTS)
    return Foothold(pose.side, pose.step_index, sole_frame(pose.side), pose.x_m, pose.y_m, pose.yaw_rad,
                    strike, strike + duty_factor * stride_time, pts)
