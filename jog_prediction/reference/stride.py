"""One stride of the mapped trial, cut at the gait events and normalised to the gait cycle.

Gait events (no force data): a foot is *planted* while the lowest of its three contact points (our model's
forward kinematics of the mapped motion) moves slower than ``plant_speed_fraction`` x the trial speed
horizontally and sits in the lower half of that foot's height range; a strike is the start of a planted
interval, a toe-off its end (linear interpolation between frames). The horizontal arrest is used rather than
the height, because in this trial the foot keeps sinking ~6 cm after it stops moving forward (the subject's
pelvis drops more during stance than our model's legs shorten for the same joint angles; the same happens
with the Rajagopal segment lengths, so it is in the IK data, not the mapping) and because the swinging foot
passes under the body lower than where it later lands.

The trial holds two right strikes but one left strike, so the right-to-right stride is the measured one.
Its angles are made periodic by removing the linear drift between its two ends, and it is then wrapped
periodically to start at the left strike: phase s = 0 is the left strike, the right strike is at
``right_strike_phase``. GT1 is the forward progression (stride length x s plus the periodic within-stride
surge: the pelvis brakes in every stance), GT2 the lateral sway about the stride's mean path (the lab path's
heading is removed from GT1/GT2/GR1), and GT3 is the trial's pelvis height shifted by one constant so that
the lowest contact point over the stride is at z = 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
import pinocchio as pin

from ..model import joints as J
from .alignment import ContactTiming, EventAlignment
from .interpolation import NaturalCubic, PeriodicCubic
from .mapping import MappedMotion, map_trial, model_hip_half_width
from .mocap import MocapTrial, load_bmclab_running

Side = Literal["left", "right"]
_GT1, _GT2, _GT3, _GR1 = (J.DOF_INDEX[n] for n in ("GT1", "GT2", "GT3", "GR1"))


def contact_points(human, q: np.ndarray) -> dict[Side, np.ndarray]:
    """World positions (n, 3, 3) of each foot's heel, mid-foot and toe points for configurations q (n, 55)."""
    m = human.model
    d = m.createData()
    ids = {side: [m.getFrameId(f) for f in human.feet[side].contact_frames] for side in ("left", "right")}
    q = np.atleast_2d(q)
    out = {side: np.zeros((q.shape[0], 3, 3)) for side in ids}
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(m, d, qk)
        for side, fids in ids.items():
            for j, fid in enumerate(fids):
                out[side][k, j] = d.oMf[fid].translation
    return out


@dataclass(frozen=True, eq=False)
class GaitEvents:
    """Event times (s) found in a trial, per foot, in increasing order."""

    strikes_s: dict[Side, tuple[float, ...]]
    toe_offs_s: dict[Side, tuple[float, ...]]


def _crossings(t: np.ndarray, planted: np.ndarray, speed: np.ndarray, threshold: float):
    """Rising (strike) and falling (toe-off) edges of ``planted``, placed where speed crosses the threshold."""
    strikes, offs = [], []
    for k in range(1, t.size):
        if planted[k] == planted[k - 1]:
            continue
        s0, s1 = speed[k - 1], speed[k]
        a = 0.5 if s1 == s0 else float(np.clip((threshold - s0) / (s1 - s0), 0.0, 1.0))
        tc = float(t[k - 1] + a * (t[k] - t[k - 1]))
        (strikes if planted[k] else offs).append(tc)
    return strikes, offs


def _runs(flags: np.ndarray) -> list[tuple[bool, int, int]]:
    """(value, start, stop) of each run of equal values."""
    edges = np.flatnonzero(np.diff(flags.astype(int))) + 1
    bounds = np.concatenate([[0], edges, [flags.size]])
    return [(bool(flags[a]), int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]


def _fill_gaps(planted: np.ndarray, min_frames: int) -> None:
    """Fill (in place) the inner gaps shorter than ``min_frames``."""
    for value, a, b in _runs(planted):
        if not value and a > 0 and b < planted.size and b - a < min_frames:
            planted[a:b] = True


def _debounce(planted: np.ndarray, min_frames: int, min_swing_frames: int = 0) -> np.ndarray:
    """Fill inner gaps shorter than ``min_frames``, drop planted runs shorter than it, then fill the gaps left that
    are shorter than ``min_swing_frames``."""
    out = planted.copy()
    _fill_gaps(out, min_frames)
    for value, a, b in _runs(out):
        if value and b - a < min_frames:
            out[a:b] = False
    _fill_gaps(out, min_swing_frames)
    return out


def detect_events(motion: MappedMotion, human, plant_speed_fraction: float = 0.3,
                  min_interval_s: float = 0.05, min_swing_s: float = 0.2) -> GaitEvents:
    """Foot strikes and toe-offs of ``motion`` from our model's contact points (module docstring). A foot off the
    ground for less than ``min_swing_s`` between two planted intervals did not swing: it stays planted."""
    t = motion.time_s
    dt = float(np.mean(np.diff(t)))
    pts = contact_points(human, motion.q)
    v_trial = abs(motion.q[-1, _GT1] - motion.q[0, _GT1]) / (t[-1] - t[0])
    threshold = plant_speed_fraction * v_trial
    strikes: dict[Side, tuple[float, ...]] = {}
    offs: dict[Side, tuple[float, ...]] = {}
    for side, p in pts.items():
        low = np.argmin(p[:, :, 2], axis=1)
        rows = np.arange(t.size)
        z = p[rows, low, 2]
        vel = np.gradient(p, dt, axis=0)[rows, low]
        speed = np.hypot(vel[:, 0], vel[:, 1])
        planted = (speed < threshold) & (z < z.min() + 0.5 * (z.max() - z.min()))
        # The lowest point hops from heel to toe and the IK is noisy: brief blips are not events.
        # The swing: on a model taller than the trial's subject (1.95 m and up) the planted foot's lowest point
        # lifted for 60-100 ms within the stance (the trial's angles on longer segments): a strike and a toe-off of
        # their own, and then no stride could be cut ("no right strike between the left strikes"). A running or
        # walking swing lasts 0.3 s or more.
        planted = _debounce(planted, max(1, round(min_interval_s / dt)), round(min_swing_s / dt))
        # a trial that starts or ends planted has no event there
        s, o = _crossings(t, planted, speed, threshold)
        strikes[side], offs[side] = tuple(s), tuple(o)
    return GaitEvents(strikes_s=strikes, toe_offs_s=offs)


@dataclass(frozen=True, eq=False)
class ReferenceStride:
    """One normalised stride in our 55 DOFs: samples at phases k/n, with periodic evaluation in between.

    ``q[:, GT1]`` runs from 0 to (n-1)/n x stride length (progression); every other column is periodic.
    """

    phase: np.ndarray  # (n,) = k/n
    q: np.ndarray  # (n, 55), our axes and sign convention
    tracked: np.ndarray  # (55,) bool: False = no counterpart in the trial (neutral 0, no tracking weight)
    trial_stride_time_s: float
    trial_speed_mps: float
    trial_stride_length_m: float
    right_strike_phase: float
    left_stance_fraction: float
    right_stance_fraction: float
    source: str
    left_strike_phase: float = 0.0
    drift_removed: np.ndarray = field(default_factory=lambda: np.zeros(J.NDOF))  # (55,) end - start
    gt3_offset_m: float = 0.0  # added to the trial's pelvis height by the ground calibration
    heading_rad: float = 0.0  # lab heading of the trial's path, removed from GT1/GT2/GR1

    def __post_init__(self) -> None:
        for name in ("phase", "q", "tracked", "drift_removed"):
            a = np.array(getattr(self, name))
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if self.q.shape != (self.phase.size, J.NDOF):
            raise ValueError(f"q must be ({self.phase.size}, {J.NDOF}), got {self.q.shape}")
        if not np.allclose(self.phase, np.arange(self.phase.size) / self.phase.size):
            raise ValueError("phase must be the uniform grid k/n")
        detrended = self.q.copy()
        detrended[:, _GT1] -= self.trial_stride_length_m * self.phase
        object.__setattr__(self, "_spline", PeriodicCubic(detrended))

    @property
    def contact_timing(self) -> ContactTiming:
        """The trial's strike phases and stance fractions (phase 0: the left strike)."""
        if self.left_strike_phase != 0.0:
            raise ValueError("the contact timing is defined for a stride that starts with the left strike")
        return ContactTiming(self.right_strike_phase, self.left_stance_fraction, self.right_stance_fraction)

    @property
    def n_samples(self) -> int:
        return int(self.phase.size)

    def contact_interval(self, side: Side) -> tuple[float, float]:
        """(strike phase, toe-off phase) of one foot; the toe-off phase may exceed 1 (wraps)."""
        if side == "left":
            return self.left_strike_phase, self.left_strike_phase + self.left_stance_fraction
        return self.right_strike_phase, self.right_strike_phase + self.right_stance_fraction

    def in_stance(self, side: Side, phase: np.ndarray | float) -> np.ndarray:
        start, end = self.contact_interval(side)
        return np.mod(np.asarray(phase, dtype=float) - start, 1.0) < (end - start)

    def q_at(self, phase: np.ndarray | float) -> np.ndarray:
        """Configuration(s) at any phase (periodic cubic spline; GT1 keeps progressing past s = 1)."""
        s = np.asarray(phase, dtype=float)
        q = self._spline(s)  # type: ignore[attr-defined]
        q[..., _GT1] += self.trial_stride_length_m * s
        return q

    def dq_dphase(self, phase: np.ndarray | float) -> np.ndarray:
        d = self._spline.derivative(np.asarray(phase, dtype=float))  # type: ignore[attr-defined]
        d[..., _GT1] += self.trial_stride_length_m
        return d

    def _phase_of(self, t, stride_time_s):
        if not (stride_time_s > 0.0 and math.isfinite(stride_time_s)):
            raise ValueError(f"stride_time_s must be a positive number, got {stride_time_s!r}")
        return np.asarray(t, dtype=float) / stride_time_s

    def at_time(self, t: np.ndarray | float, stride_time_s: float | None = None,
                speed_mps: float | None = None, gt1_offset_m: float = 0.0, keep_surge: bool = False,
                alignment: EventAlignment | None = None) -> np.ndarray:
        """Reference for a task with stride time T and speed v: GT1 = offset + v t, the rest at phase t / T.

        t = 0 is the left strike; T and v default to the trial's. The trial's within-stride surge of GT1
        (its deviation from uniform progression, 6.6 cm peak to peak in the BMClab trial, mostly from its
        unequal steps) is dropped unless ``keep_surge``, then scaled by v T / trial stride length.
        ``alignment``: read each body part at its event-aligned trial phase (reference/alignment.py) instead
        of t / T.
        """
        T = self.trial_stride_time_s if stride_time_s is None else float(stride_time_s)
        v = self.trial_speed_mps if speed_mps is None else float(speed_mps)
        s = self._phase_of(t, T)
        if alignment is None:
            q = self._spline(s)  # type: ignore[attr-defined]
        else:
            q = np.empty(s.shape + (J.NDOF,))
            for cols, s_part in alignment.parts(s):
                q[..., cols] = self._spline(s_part)[..., cols]  # type: ignore[attr-defined]
        surge = q[..., _GT1] * (v * T / self.trial_stride_length_m) if keep_surge else 0.0
        q[..., _GT1] = gt1_offset_m + v * np.asarray(t, dtype=float) + surge
        return q

    def velocity_at_time(self, t: np.ndarray | float, stride_time_s: float | None = None,
                         speed_mps: float | None = None, keep_surge: bool = False) -> np.ndarray:
        """d/dt of ``at_time`` (rad/s, m/s)."""
        T = self.trial_stride_time_s if stride_time_s is None else float(stride_time_s)
        v = self.trial_speed_mps if speed_mps is None else float(speed_mps)
        d = self._spline.derivative(self._phase_of(t, T)) / T  # type: ignore[attr-defined]
        surge = d[..., _GT1] * (v * T / self.trial_stride_length_m) if keep_surge else 0.0
        d[..., _GT1] = v + surge
        return d

    def mirrored(self, start_with: Side = "right") -> ReferenceStride:
        """The same stride with left and right swapped (``joints.mirror_matrix``).

        ``start_with="right"``: phase unchanged, so the mirrored right foot strikes at 0 (the original left
        strike) and the left one at the original right-strike phase, half a cycle later than in the
        original. ``start_with="left"``: shifted by the original right-strike phase (~ half a cycle) so it
        starts with a left strike like the original and can be averaged with it (a symmetric stride).
        """
        S = J.mirror_matrix()
        shift = 0.0 if start_with == "right" else self.right_strike_phase
        q = self.q_at(self.phase + shift) @ S.T
        q[:, _GT1] -= q[0, _GT1]
        if start_with == "right":
            left, right = self.right_strike_phase, 0.0
        else:
            left, right = 0.0, (1.0 - self.right_strike_phase) % 1.0
        return replace(
            self, q=q, tracked=np.abs(S) @ self.tracked.astype(float) > 0.5,
            left_strike_phase=left, right_strike_phase=right,
            left_stance_fraction=self.right_stance_fraction, right_stance_fraction=self.left_stance_fraction,
            drift_removed=S @ self.drift_removed, heading_rad=-self.heading_rad,
            source=f"{self.source} (mirrored, starts with a {start_with} strike)",
        )


def normalise_stride(motion: MappedMotion, human, n_samples: int = 100, plant_speed_fraction: float = 0.3,
                     max_drift_rad: float = math.radians(20.0)) -> ReferenceStride:
    """Cut, align, make periodic, wrap to the left strike, resample and ground-calibrate (module docstring)."""
    if n_samples < 8:
        raise ValueError("n_samples must be at least 8")
    ev = detect_events(motion, human, plant_speed_fraction)
    t = motion.time_s
    spline = NaturalCubic(t[0], float(np.mean(np.diff(t))), motion.q)

    # The measured stride: between two consecutive strikes of the same foot, left preferred.
    first = "left" if len(ev.strikes_s["left"]) >= 2 else "right"
    if len(ev.strikes_s[first]) < 2:
        raise ValueError(f"{motion.source}: no foot strikes twice (strikes {ev.strikes_s}); cannot cut a stride")
    other: Side = "right" if first == "left" else "left"
    t0, t1 = ev.strikes_s[first][0], ev.strikes_s[first][1]
    T = t1 - t0
    inside = [s for s in ev.strikes_s[other] if t0 < s < t1]
    if not inside:
        raise ValueError(f"{motion.source}: no {other} strike between the {first} strikes at {t0:.3f}, {t1:.3f} s")

    def toe_off_after(side: Side, strike: float) -> float:
        later = [o for o in ev.toe_offs_s[side] if o > strike]
        if later and later[0] - strike < T:
            return later[0]
        # the stride is periodic: a stance cut by the trial's end continues from the stride's start
        earlier = [o + T for o in ev.toe_offs_s[side] if t0 <= o < strike]
        if not earlier:
            raise ValueError(f"{motion.source}: no {side} toe-off after the strike at {strike:.3f} s")
        return earlier[0]

    strike_at = {first: t0, other: inside[0]}
    stance = {side: (toe_off_after(side, strike_at[side]) - strike_at[side]) / T for side in ("left", "right")}

    q0, q1 = spline(t0), spline(t1)
    heading = math.atan2(q1[_GT2] - q0[_GT2], q1[_GT1] - q0[_GT1])
    c, s_ = math.cos(-heading), math.sin(-heading)

    def aligned(tq: np.ndarray) -> np.ndarray:
        q = spline(tq)
        x, y = q[..., _GT1].copy(), q[..., _GT2].copy()
        q[..., _GT1], q[..., _GT2] = c * x - s_ * y, s_ * x + c * y
        q[..., _GR1] -= heading
        return q

    a0, a1 = aligned(np.array(t0)), aligned(np.array(t1))
    length = float(a1[_GT1] - a0[_GT1])
    drift = a1 - a0
    drift[_GT1] = 0.0
    drift[~motion.tracked] = 0.0
    rot = np.array([J.DOFS[i].kind == "revolute" for i in range(J.NDOF)])
    worst = int(np.argmax(np.abs(drift) * rot))
    if abs(drift[worst]) > max_drift_rad:
        raise ValueError(f"{motion.source}: {J.DOF_NAMES[worst]} drifts {math.degrees(drift[worst]):.1f} deg over "
                         f"the stride, more than max_drift_rad allows; removing it would distort the stride")

    # Wrap the measured stride (phase s' from its first strike) to start at the left strike.
    s_left = (strike_at["left"] - t0) / T
    phase = np.arange(n_samples) / n_samples
    s_meas = np.mod(phase + s_left, 1.0)
    q = aligned(t0 + s_meas * T) - np.outer(s_meas, drift)
    progression = q[:, _GT1] - a0[_GT1] - length * s_meas  # periodic surge
    q[:, _GT1] = length * phase + progression - progression[0]
    q[:, _GT2] -= q[:, _GT2].mean()

    lowest = min(float(p[:, :, 2].min()) for p in contact_points(human, q).values())
    q[:, _GT3] -= lowest
    q[:, ~motion.tracked] = 0.0

    right_phase = (strike_at["right"] - strike_at["left"]) / T % 1.0
    return ReferenceStride(
        phase=phase, q=q, tracked=motion.tracked.copy(), trial_stride_time_s=float(T),
        trial_speed_mps=float(length / T), trial_stride_length_m=length, right_strike_phase=float(right_phase),
        left_stance_fraction=float(stance["left"]), right_stance_fraction=float(stance["right"]),
        source=motion.source, left_strike_phase=0.0, drift_removed=drift, gt3_offset_m=-lowest,
        heading_rad=heading,
    )


def reference_stride_from_trial(trial: MocapTrial, human=None, n_samples: int = 100) -> ReferenceStride:
    """Map a trial onto ``human`` (default: the thesis subject) and normalise one stride of it."""
    if human is None:
        from ..model import build_human_model

        human = build_human_model()
    motion = map_trial(trial, model_hip_half_width(human))
    return normalise_stride(motion, human, n_samples)


def load_reference_stride(human=None, n_samples: int = 100) -> ReferenceStride:
    """The packaged BMClab running trial as a normalised reference stride."""
    return reference_stride_from_trial(load_bmclab_running(), human, n_samples)
