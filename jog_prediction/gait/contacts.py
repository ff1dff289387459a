"""Contact schedule of a stride: which foot is on the ground when, and on which of its contact points.

Time runs from the LEFT foot strike (thesis sec. 3.2.1 / 4.2.1: "the hip begins to flex with the left toe
strike"); the right foot strikes half a stride later, as in a symmetric gait. Each foot stays on the ground for
``duty_factor`` of the stride, so the two stances overlap by ``(duty_factor - 0.5)`` of the stride after each
strike: that overlap is the double support, and ``double_support_fraction`` is its total over the stride. A
foot's stance is split into sub-phases (fractions of its stance time) naming the loaded points, which is where
the fore-foot strike of jogging and the heel strike of walking differ.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .feet import POINTS, SIDES, point_frame

STRIKES = ("forefoot", "heel")
STRIKE_OFFSET_FRACTION = {"left": 0.0, "right": 0.5}  # when each foot strikes, as a fraction of the stride
_EPS = 1e-9  # in stride fractions: event times computed two ways must compare equal


@dataclass(frozen=True)
class StanceSubphase:
    """Part of one foot's stance, ending at ``until_fraction`` of its stance time, with these points loaded."""

    until_fraction: float
    points: tuple[str, ...]  # from POINTS, in POINTS order


@dataclass(frozen=True)
class ContactPattern:
    strike: str  # "forefoot" | "heel": which part of the foot lands first
    double_support_fraction: float  # total double support per stride (both foot transfers)
    stance: tuple[StanceSubphase, ...]

    def __post_init__(self) -> None:
        if self.strike not in STRIKES:
            raise ValueError(f"strike must be one of {STRIKES}, got {self.strike!r}")
        f = self.double_support_fraction
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not (0.0 <= f < 0.5):
            raise ValueError(f"double_support_fraction must be a number in [0, 0.5), got {f!r}")
        if not self.stance:
            raise ValueError("stance must have at least one sub-phase")
        prev = 0.0
        for sp in self.stance:
            if not (prev < sp.until_fraction <= 1.0):
                raise ValueError(f"stance: sub-phase ends must increase within (0, 1], got {sp.until_fraction}")
            if not sp.points or any(p not in POINTS for p in sp.points) or len(set(sp.points)) != len(sp.points):
                raise ValueError(f"stance: points must be distinct names from {POINTS}, got {sp.points}")
            prev = sp.until_fraction
        if self.stance[-1].until_fraction != 1.0:
            raise ValueError("stance: the last sub-phase must end at 1.0 (toe-off)")
        first = self.stance[0].points
        if self.strike == "forefoot" and "heel" in first:
            raise ValueError("stance: a fore-foot strike cannot load the heel at strike")
        if self.strike == "heel" and ("heel" not in first or "toe" in first):
            raise ValueError("stance: a heel strike loads the heel, and not the toe, at strike")

    @property
    def duty_factor(self) -> float:
        """Fraction of the stride each foot is on the ground."""
        return 0.5 + 0.5 * self.double_support_fraction

    def stance_boundaries(self) -> tuple[float, ...]:
        """Sub-phase ends inside the stance (not the toe-off), as fractions of the stance time."""
        return tuple(sp.until_fraction for sp in self.stance[:-1])

    def points_at(self, stance_fraction: float, closed: bool = False) -> tuple[str, ...]:
        """Points loaded at this fraction of the stance. ``closed``: at a sub-phase boundary, both sides' points
        (a point touching down or lifting off at that instant is on the ground then)."""
        loaded: set[str] = set()
        start = 0.0
        for i, sp in enumerate(self.stance):
            if closed:
                hit = start - _EPS <= stance_fraction <= sp.until_fraction + _EPS
            else:
                hit = start <= stance_fraction < sp.until_fraction or (
                    i == len(self.stance) - 1 and stance_fraction >= start)
            if hit:
                loaded.update(sp.points)
                if not closed:
                    break
            start = sp.until_fraction
        return tuple(p for p in POINTS if p in loaded)


@dataclass(frozen=True)
class FootContact:
    """One foot on the ground during a phase."""

    side: str
    step_index: int  # which foothold (see gait.path): even = left, odd = right
    points: tuple[str, ...]

    @property
    def frames(self) -> tuple[str, ...]:
        return tuple(point_frame(self.side, p) for p in self.points)


@dataclass(frozen=True)
class Phase:
    """An interval [start_s, end_s) of the plan with a constant set of loaded contact points."""

    start_s: float
    end_s: float
    contacts: tuple[FootContact, ...]  # left before right

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    @property
    def feet(self) -> tuple[str, ...]:
        return tuple(c.side for c in self.contacts)

    @property
    def points(self) -> tuple[str, ...]:
        """Model frames of the loaded contact points, e.g. ("l_midfoot", "l_toe", "r_toe")."""
        return tuple(f for c in self.contacts for f in c.frames)

    @property
    def support(self) -> str:
        return {0: "flight", 1: "single", 2: "double"}[len(self.contacts)]


def foot_stance(pattern: ContactPattern, side: str, stride_fraction: float,
                closed: bool = True) -> tuple[int, float] | None:
    """(step index, fraction of its stance) of the ``side`` foot at this time, or None if it is in swing.

    ``closed``: the strike and toe-off instants count as stance.
    """
    if side not in SIDES:
        raise ValueError(f"side must be one of {SIDES}, got {side!r}")
    rel = stride_fraction - STRIKE_OFFSET_FRACTION[side]
    n = math.floor(rel)
    local = rel - n
    if local > 1.0 - _EPS:  # round-off just before a strike is the strike
        n, local = n + 1, 0.0
    beta = pattern.duty_factor
    in_stance = local <= beta + _EPS if closed else local < beta
    if not in_stance:
        return None
    return 2 * n + (0 if side == "left" else 1), min(local / beta, 1.0)


def _contacts_at(pattern: ContactPattern, stride_fraction: float) -> tuple[FootContact, ...]:
    out = []
    for side in SIDES:
        st = foot_stance(pattern, side, stride_fraction, closed=False)
        if st is not None:
            out.append(FootContact(side, st[0], pattern.points_at(st[1])))
    return tuple(out)


def contact_schedule(pattern: ContactPattern, stride_time_s: float, duration_s: float,
                     start_s: float = 0.0) -> tuple[Phase, ...]:
    """The phases covering [0, duration_s] without gaps or overlaps (duration_s = the stride or one step).

    ``start_s``: where the plan's t = 0 lies on the stride clock (0: the left strike; T/2: the right strike, the
    right step of the one-step formulation). Phase times are on the plan's clock."""
    if not stride_time_s > 0.0:
        raise ValueError(f"stride_time_s must be > 0, got {stride_time_s!r}")
    if not 0.0 < duration_s <= stride_time_s + 1e-12:
        raise ValueError(f"duration_s must be in (0, stride_time_s], got {duration_s!r}")
    window = duration_s / stride_time_s
    offset = start_s / stride_time_s
    beta = pattern.duty_factor
    events = {0.0, window}
    for side in SIDES:
        for n in range(-2, 3):
            strike = STRIKE_OFFSET_FRACTION[side] + n - offset
            for f in (0.0, *pattern.stance_boundaries(), 1.0):
                e = strike + beta * f
                if _EPS < e < window - _EPS:
                    events.add(e)
    ordered = sorted(events)
    cuts = [ordered[0]] + [e for a, e in zip(ordered, ordered[1:]) if e - a > _EPS]
    phases: list[Phase] = []
    for a, b in zip(cuts, cuts[1:]):
        contacts = _contacts_at(pattern, 0.5 * (a + b) + offset)
        if phases and phases[-1].contacts == contacts:
            phases[-1] = Phase(phases[-1].start_s, b * stride_time_s, contacts)
        else:
            phases.append(Phase(a * stride_time_s, b * stride_time_s, contacts))
    # the ends are exact, not a product of round-off
    phases[0] = Phase(0.0, phases[0].end_s, phases[0].contacts)
    phases[-1] = Phase(phases[-1].start_s, float(duration_s), phases[-1].contacts)
    return tuple(phases)
