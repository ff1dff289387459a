"""Time alignment of the reference stride to a gait plan's contact events ("normalised to the gait cycle").

The trial runs at 2.7 m/s with short flights (left stance 47 % of its stride, right 44 %, the right foot in
the air for the last 8 %), while the thesis's jogging plan has each foot on the ground for 50.25 % of the
stride and no flight. Read at the uniform phase t / T, the trial's right leg is already swinging 56 ms
before the plan lets the right foot lift, and its pelvis is at its highest (mid-flight) while the plan is
still in single support: tracking then pulls the stance leg off the ground and the pelvis out of phase
with the stances.

Each body part is therefore read at its own phase, piecewise linear between events (gait-cycle time
normalisation per phase, as in gait analysis):
- a leg by its own foot's events: its trial stance maps onto its plan stance, its trial swing onto its
  plan swing;
- the rest (pelvis, trunk, head, arms) by the middles of the two stances and of the two foot transfers: the
  trial's mid-stance onto the plan's mid-stance, the middle of a flight onto the middle of the matching
  double support. A single map for the legs too is impossible: in the trial a foot lifts before the other
  strikes, in the plan after.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..model import joints as J

Side = Literal["left", "right"]

_LEG_GROUPS = ("Hip", "Knee", "Ankle", "MidFootLateral")


def _leg_columns(side: str) -> np.ndarray:
    prefix = "Left" if side == "left" else "Right"
    return np.array([any(n == prefix + g or n.startswith(prefix + g + "_") for g in _LEG_GROUPS)
                     for n in J.DOF_NAMES])


LEFT_LEG = _leg_columns("left")
RIGHT_LEG = _leg_columns("right")


@dataclass(frozen=True)
class ContactTiming:
    """Strike phases and stance fractions of both feet over one stride (phase 0: left strike)."""

    right_strike_phase: float
    left_stance_fraction: float
    right_stance_fraction: float

    def __post_init__(self) -> None:
        for name in ("right_strike_phase", "left_stance_fraction", "right_stance_fraction"):
            v = getattr(self, name)
            if not 0.0 < v < 1.0:
                raise ValueError(f"{name} must lie in (0, 1), got {v!r}")

    def knots(self, part: str) -> np.ndarray:
        """Phases in [0, 1) of the events that delimit the pieces of ``part``'s time map ("left", "right" or
        "body"), in event order (the same order for any timing, so that plan and trial knots correspond)."""
        ls, rs, rf = self.left_stance_fraction, self.right_strike_phase, self.right_stance_fraction
        if part == "left":
            return np.array([0.0, ls])
        if part == "right":
            return np.array([rs, rs + rf]) % 1.0
        if part == "body":
            return np.mod([0.5 * ls, 0.5 * (ls + rs), rs + 0.5 * rf, 0.5 * (rs + rf + 1.0)], 1.0)
        raise ValueError(f"part must be 'left', 'right' or 'body', got {part!r}")


def _periodic_map(u: np.ndarray, plan_knots: np.ndarray, trial_knots: np.ndarray) -> np.ndarray:
    """Piecewise-linear, increasing, degree-one circle map with plan_knots[i] -> trial_knots[i]."""
    # Unwrap the trial knots so that they increase with the plan's (both lists start at the same event).
    order = np.argsort(plan_knots)
    p, s = plan_knots[order], trial_knots[order].copy()
    for i in range(1, s.size):
        while s[i] <= s[i - 1]:
            s[i] += 1.0
    if s[-1] - s[0] >= 1.0:
        raise ValueError("the trial's events are not in the plan's order")
    xp = np.concatenate([p - 1.0, p, p + 1.0])
    fp = np.concatenate([s - 1.0, s, s + 1.0])
    return np.interp(np.mod(u, 1.0), xp, fp) + np.floor(u)


@dataclass(frozen=True)
class EventAlignment:
    """Maps plan phase u = t / T to the trial phase at which each DOF's reference is read."""

    trial: ContactTiming
    plan: ContactTiming

    def parts(self, u: np.ndarray | float) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """((column mask (55,), trial phases shaped like u), ...) for the body, the left and the right leg."""
        u = np.asarray(u, dtype=float)
        return tuple((cols, _periodic_map(u, self.plan.knots(part), self.trial.knots(part)))
                     for part, cols in (("body", ~(LEFT_LEG | RIGHT_LEG)), ("left", LEFT_LEG), ("right", RIGHT_LEG)))
