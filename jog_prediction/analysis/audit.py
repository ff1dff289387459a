"""Independent physical audit of a predicted motion, with pinocchio only.

The solver evaluates its constraints with our CasADi dynamics (``jog_prediction.dynamics.symbolic``) at its
collocation points; this module re-derives everything from the motion's own URDF string with
``pinocchio.rnea`` / forward kinematics at EVERY sample of the motion, so an error in the CasADi model, in
the URDF export or between collocation points shows up here instead of being trusted twice.

Decisions the solver side has to match:

- **Which body takes a foot's wrench.** A foot's ground reaction is reported as one world wrench (force,
  moment about the world origin). It is applied to the body of the foot's *sole frame* (``l_sole`` /
  ``r_sole``: the rear foot, child of the ankle). Applying the same wrench to the toes body would give the
  same root residual but different mid-foot (and no other) joint torques; with the rear-foot choice the
  mid-foot joint torque carries only the toes' own inertia. ``wrench_frames`` overrides it.
- **Moment reference of the residual.** The root residual's moment is taken about the whole-body CoM at
  that sample, not about the world origin: about the origin a small residual force would grow with the
  distance jogged and the check would depend on where the world origin is.
- pinocchio's URDF reader orders sibling subtrees by joint name, so its q vector is a permutation of Table
  3.1: joints are matched to ``motion.dof_names`` by name, never by position.
- The URDF has no gravity; the audit uses the model's configured gravity (``config/model_geometry.yaml``).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal, Mapping, Sequence

import numpy as np
import pinocchio as pin
import yaml

from ..motion import Motion
from ..resources import config_path, read_parsed

ROOT_DOFS = ("GT1", "GT2", "GT3", "GR1", "GR2", "GR3")
ROOT_BODY_JOINT = "GR3"  # the pelvis hangs from it: its transmitted wrench is the whole body's residual
DEFAULT_WRENCH_FRAMES: Mapping[str, str] = MappingProxyType({"left": "l_sole", "right": "r_sole"})
DEFAULT_CONTACT_FRAMES: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "left": ("l_heel", "l_midfoot", "l_toe"),
    "right": ("r_heel", "r_midfoot", "r_toe"),
})
Periodicity = Literal["none", "stride", "step"]


@dataclass(frozen=True)
class AuditTolerances:
    """Limits of the checks; BW = ``motion.body_weight_n``."""

    torque_rel: float = 1e-3  # |tau_rnea - tau| <= torque_rel * peak |tau| (actuated DOFs)
    residual_force_bw: float = 0.01  # |residual force| <= 1 % BW
    residual_moment_bw_m: float = 0.01  # |residual moment about the CoM| <= 1 % BW * 1 m
    penetration_m: float = 0.002  # every contact point z >= -2 mm
    loaded_fz_bw: float = 0.05  # a foot (or the whole body, for the ZMP) is loaded above 5 % BW
    loaded_height_m: float = 0.005  # a loaded foot's lowest contact point within 5 mm of the ground
    loaded_speed_mps: float = 0.05  # ... and slower than 5 cm/s
    cop_outside_m: float = 0.05  # a loaded foot's COP within 5 cm of its contact points' hull
    min_fz_n: float = -1.0  # no pulling on the ground beyond numerical noise
    friction_mu: float = 1.0
    friction_slack_n: float = 1e-6  # |F_t| - mu * max(Fz, 0) allowed (keeps flight's 0 vs 0 from failing)
    joint_limit: float = 1e-6  # rad (m for GT1..GT3) beyond the URDF lower/upper limit
    effort_rel: float = 1e-6  # |tau| <= effort * (1 + effort_rel)
    periodicity: float = 1e-3  # |q(T) - q(0)| (rad / m), all DOFs but GT1
    zmp_m: float = 0.005  # reported vs recomputed ZMP where total Fz > loaded_fz_bw * BW


@dataclass(frozen=True)
class AuditCheck:
    """One check: ``value`` is the worst sample's figure, compared to ``limit`` in the direction ``sense``."""

    name: str
    passed: bool
    value: float
    limit: float
    unit: str
    where: float  # time (s) of the worst sample; nan if no sample was subject to the check
    sense: str = "<="  # "<=": value must not exceed limit; ">=": value must not fall below it
    detail: str = ""  # e.g. which DOF or foot was worst


@dataclass(frozen=True)
class AuditReport:
    checks: tuple[AuditCheck, ...]
    passed: bool

    def check(self, name: str) -> AuditCheck:
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(f"no audit check named {name!r}; have {[c.name for c in self.checks]}")

    @property
    def failed(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.checks if not c.passed)

    def failure_reason(self) -> str:
        """One line for a failure status: each failed check, its worst value against its limit, where and what."""
        parts = []
        for c in self.checks:
            if c.passed:
                continue
            where = f" at t = {c.where:.3f} s" if c.where == c.where else ""  # nan: no sample was subject to it
            detail = f", {c.detail}" if c.detail else ""
            parts.append(f"{c.name} ({c.value:.3g} {c.unit}, limit {c.sense} {c.limit:.3g}{where}{detail})")
        return "; ".join(parts)

    def text(self) -> str:
        rows = [("check", "result", "value", "limit", "unit", "worst at t (s)", "detail")]
        for c in self.checks:
            where = "-" if not np.isfinite(c.where) else f"{c.where:.4f}"
            rows.append((c.name, "ok" if c.passed else "FAIL", f"{c.value:.4g}", f"{c.sense} {c.limit:.4g}",
                         c.unit, where, c.detail))
        widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
        lines = ["  ".join(s.ljust(w) for s, w in zip(r, widths)).rstrip() for r in rows]
        lines.insert(1, "  ".join("-" * w for w in widths))
        lines.append(f"audit {'PASSED' if self.passed else 'FAILED'}: "
                     f"{sum(c.passed for c in self.checks)}/{len(self.checks)} checks pass")
        return "\n".join(lines)


# ---------------------------------------------------------------------------------------------------------
def _gravity_mps2() -> float:
    cfg = read_parsed(config_path("model_geometry.yaml"), yaml.safe_load, "yaml")
    g = cfg["reference"]["gravity_mps2"]
    return float(g["value"] if isinstance(g, dict) else g)


def load_urdf_model(urdf: str, gravity_mps2: float | None = None) -> pin.Model:
    """The pinocchio model of a URDF string, with the package's gravity (the URDF does not carry it)."""
    model = pin.buildModelFromXML(urdf)
    g = _gravity_mps2() if gravity_mps2 is None else gravity_mps2
    model.gravity = pin.Motion(np.array([0.0, 0.0, -g]), np.zeros(3))
    return model


@functools.lru_cache(maxsize=8)
def _audit_model(urdf: str, gravity_mps2: float | None) -> pin.Model:
    # read, never changed, by the audits of one model's motions (a parse took ~6 ms of each)
    return load_urdf_model(urdf, gravity_mps2)


def dof_permutation(model: pin.Model, dof_names: Sequence[str]) -> np.ndarray:
    """``perm`` with ``x_model = x_motion[:, perm]``: the motion column of each of the model's q entries."""
    if model.nq != model.nv:
        raise ValueError("the audit supports 1-DOF joints only (nq == nv)")
    index = {n: i for i, n in enumerate(dof_names)}
    if len(index) != len(dof_names):
        raise ValueError("motion.dof_names has duplicates")
    perm = np.full(model.nq, -1, dtype=int)
    for jid in range(1, model.njoints):
        name = model.names[jid]
        if model.nqs[jid] != 1:
            raise ValueError(f"joint {name} has {model.nqs[jid]} coordinates; only 1-DOF joints are supported")
        if name not in index:
            raise ValueError(f"URDF joint {name!r} is not in motion.dof_names")
        perm[model.idx_qs[jid]] = index[name]
    missing = set(dof_names) - {model.names[j] for j in range(1, model.njoints)}
    if missing:
        raise ValueError(f"motion DOFs not in the URDF: {sorted(missing)}")
    return perm


def _frame_joint(model: pin.Model, name: str) -> int:
    if not model.existFrame(name):
        raise KeyError(f"the motion's URDF has no frame {name!r}")
    return model.frames[model.getFrameId(name)].parentJoint


def zmp_of_wrench(w: np.ndarray) -> np.ndarray:
    """Point on z = 0 where the horizontal moment of a world wrench (force, moment about the origin) vanishes."""
    w = np.asarray(w, dtype=float)
    fz = w[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.stack([-w[..., 4] / fz, w[..., 3] / fz, np.zeros_like(fz)], axis=-1)


# The hull helpers work on plain floats: a foot has 3-4 contact points, and numpy's per-call overhead on such
# tiny arrays was most of the audit's hull time (~0.1 s of a stride's 140 samples).
def _cross2(ox: float, oy: float, ax: float, ay: float, bx: float, by: float) -> float:
    """z of (a - o) x (b - o)."""
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


def _convex_hull(pts) -> list[tuple[float, float]]:
    """Counter-clockwise hull (Andrew's monotone chain); collinear input gives its two end points."""
    p = sorted({(round(float(x), 12), round(float(y), 12)) for x, y in pts})
    if len(p) <= 2:
        return p

    def half(points):
        h: list[tuple[float, float]] = []
        for pt in points:
            while len(h) >= 2 and _cross2(*h[-2], *h[-1], *pt) <= 0.0:
                h.pop()
            h.append(pt)
        return h

    lower, upper = half(p), half(p[::-1])
    return lower[:-1] + upper[:-1]


def _segment_distance(px: float, py: float, a: tuple[float, float], b: tuple[float, float]) -> float:
    abx, aby = b[0] - a[0], b[1] - a[1]
    L2 = abx * abx + aby * aby
    t = 0.0 if L2 == 0.0 else min(max(((px - a[0]) * abx + (py - a[1]) * aby) / L2, 0.0), 1.0)
    return math.hypot(px - (a[0] + t * abx), py - (a[1] + t * aby))


def distance_to_hull(p: np.ndarray, pts: np.ndarray) -> float:
    """Distance (2-D) from ``p`` to the convex hull of ``pts``; 0 inside."""
    px, py = float(p[0]), float(p[1])
    h = _convex_hull(np.asarray(pts, dtype=float)[:, :2].tolist())
    if len(h) == 1:
        return math.hypot(px - h[0][0], py - h[0][1])
    if len(h) == 2:
        return _segment_distance(px, py, h[0], h[1])
    edges = [(h[i], h[(i + 1) % len(h)]) for i in range(len(h))]
    if all(_cross2(*a, *b, px, py) >= 0.0 for a, b in edges):
        return 0.0
    return min(_segment_distance(px, py, a, b) for a, b in edges)


def _check(name, value, limit, unit, where_idx, time_s, sense="<=", detail="") -> AuditCheck:
    value = float(value)
    ok = bool(value <= limit) if sense == "<=" else bool(value >= limit)  # nan never passes
    where = float(time_s[where_idx]) if where_idx is not None else float("nan")
    return AuditCheck(name, ok, value, float(limit), unit, where, sense, detail)


# ---------------------------------------------------------------------------------------------------------
def audit_motion(
    motion: Motion,
    tolerances: AuditTolerances = AuditTolerances(),
    *,
    periodicity: Periodicity = "none",
    wrench_frames: Mapping[str, str] = DEFAULT_WRENCH_FRAMES,
    contact_frames: Mapping[str, Sequence[str]] = DEFAULT_CONTACT_FRAMES,
    gravity_mps2: float | None = None,
) -> AuditReport:
    """Recompute the motion's dynamics and contacts from ``motion.urdf`` at every sample and check them.

    ``periodicity``: "stride" checks q(T) = q(0), "step" checks q(T) = mirror(q(0)) (a half stride), both
    for every DOF but GT1; "none" (default) omits the check. A motion with a ``stride_turn`` (a curved path)
    is checked against its start rotated: GT1 / GT2 about the turn centre, GR1 + the heading change. ``wrench_frames``: the frame whose body takes
    each foot's wrench (see the module docstring).
    """
    tol = tolerances
    model = _audit_model(motion.urdf, gravity_mps2)
    data = model.createData()
    perm = dof_permutation(model, motion.dof_names)
    Q, V, A, T = (np.asarray(x, dtype=float)[:, perm] for x in (motion.q, motion.qd, motion.qdd, motion.tau))
    t = np.asarray(motion.time_s, dtype=float)
    n = len(t)
    bw = float(motion.body_weight_n)
    names_q = [motion.dof_names[k] for k in perm]  # DOF name of each model q entry
    root_q = np.array([nm in ROOT_DOFS for nm in names_q])
    act_q = ~root_q
    sides = tuple(wrench_frames)
    grf = {"left": np.asarray(motion.grf_left, dtype=float), "right": np.asarray(motion.grf_right, dtype=float)}
    wrench_joint = {s: _frame_joint(model, wrench_frames[s]) for s in sides}
    contact_ids = {s: [model.getFrameId(f) for f in contact_frames[s]] for s in sides}
    for s in sides:
        for f in contact_frames[s]:
            _frame_joint(model, f)
    root_jid = model.getJointId(ROOT_BODY_JOINT)

    tau_id = np.zeros((n, model.nv))
    residual = np.zeros((n, 6))  # world force, moment about the CoM
    contact_z = {s: np.zeros((n, len(contact_ids[s]))) for s in sides}
    contact_xy = {s: np.zeros((n, len(contact_ids[s]), 2)) for s in sides}
    lowest_speed = {s: np.zeros(n) for s in sides}
    # one vector of external forces for every sample (a list was converted on each rnea call); only the wrench
    # joints' entries are ever non-zero, and they are reset per sample
    fext = pin.StdVec_Force()
    fext.extend(pin.Force.Zero() for _ in range(model.njoints))
    for k in range(n):
        q, v, a = Q[k], V[k], A[k]
        com = pin.centerOfMass(model, data, q, False)
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        for jid in wrench_joint.values():
            fext[jid] = pin.Force.Zero()
        for s in sides:
            jid = wrench_joint[s]
            fext[jid] += data.oMi[jid].actInv(pin.Force(grf[s][k, :3], grf[s][k, 3:]))
            pos = np.array([data.oMf[fid].translation for fid in contact_ids[s]])
            contact_z[s][k] = pos[:, 2]
            contact_xy[s][k] = pos[:, :2]
            low = contact_ids[s][int(np.argmin(pos[:, 2]))]
            vel = pin.getFrameVelocity(model, data, low, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear
            lowest_speed[s][k] = float(np.linalg.norm(vel))
        tau_id[k] = pin.rnea(model, data, q, v, a, fext)
        w = data.oMi[root_jid].act(data.f[root_jid])
        f_world, n_origin = np.array(w.linear), np.array(w.angular)
        residual[k] = np.concatenate([f_world, n_origin - np.cross(com, f_world)])

    checks: list[AuditCheck] = []

    # ---- dynamics ----
    peak = float(np.max(np.abs(T[:, act_q]))) if act_q.any() else 0.0
    tlim = tol.torque_rel * max(peak, 1e-9)
    err = np.abs(tau_id - T)
    ea = np.where(act_q[None, :], err, 0.0)
    k, j = np.unravel_index(int(np.argmax(ea)), ea.shape)
    checks.append(_check("torque_consistency", ea[k, j], tlim, "N*m", k, t,
                         detail=f"{names_q[j]}; peak |tau| {peak:.4g} N*m"))
    er = np.where(root_q[None, :], err, 0.0)
    k, j = np.unravel_index(int(np.argmax(er)), er.shape)
    checks.append(_check("residual_reported", er[k, j], tlim, "N or N*m", k, t,
                         detail=f"{names_q[j]}: reported root tau vs rnea with the foot wrenches"))
    rf = np.linalg.norm(residual[:, :3], axis=1)
    k = int(np.argmax(rf))
    checks.append(_check("residual_force", rf[k], tol.residual_force_bw * bw, "N", k, t,
                         detail=f"{rf[k] / bw * 100:.3g} % BW"))
    rm = np.linalg.norm(residual[:, 3:], axis=1)
    k = int(np.argmax(rm))
    checks.append(_check("residual_moment", rm[k], tol.residual_moment_bw_m * bw, "N*m", k, t,
                         detail="about the whole-body CoM"))

    # ---- contact ----
    zmin = {s: contact_z[s].min(axis=1) for s in sides}
    worst = min(sides, key=lambda s: zmin[s].min())
    k = int(np.argmin(zmin[worst]))
    checks.append(_check("contact_penetration", zmin[worst][k], -tol.penetration_m, "m", k, t, ">=",
                         detail=f"{worst} foot"))
    loaded = {s: grf[s][:, 2] > tol.loaded_fz_bw * bw for s in sides}

    def worst_over_loaded(name, per_side, limit, unit, extra=""):
        best = (-np.inf, None, "")
        for s in sides:
            vals = np.where(loaded[s], per_side[s], -np.inf)
            i = int(np.argmax(vals))
            if vals[i] > best[0]:
                best = (vals[i], i, s)
        if best[1] is None:
            checks.append(_check(name, 0.0, limit, unit, None, t, detail="no loaded foot"))
        else:
            checks.append(_check(name, best[0], limit, unit, best[1], t, detail=f"{best[2]} foot{extra}"))

    worst_over_loaded("loaded_foot_on_ground", zmin, tol.loaded_height_m, "m", ", lowest contact point")
    worst_over_loaded("loaded_foot_sliding", lowest_speed, tol.loaded_speed_mps, "m/s", ", lowest contact point")
    cop_dist = {}
    for s in sides:
        cop = zmp_of_wrench(grf[s])[:, :2]
        cop_dist[s] = np.array([distance_to_hull(cop[k], contact_xy[s][k]) if loaded[s][k] else 0.0
                                for k in range(n)])
    worst_over_loaded("cop_in_foot", cop_dist, tol.cop_outside_m, "m", ", distance to the contact points' hull")
    fz = {s: grf[s][:, 2] for s in sides}
    worst = min(sides, key=lambda s: fz[s].min())
    k = int(np.argmin(fz[worst]))
    checks.append(_check("normal_force", fz[worst][k], tol.min_fz_n, "N", k, t, ">=", detail=f"{worst} foot"))
    slip = {s: np.linalg.norm(grf[s][:, :2], axis=1) - tol.friction_mu * np.maximum(fz[s], 0.0) for s in sides}
    worst = max(sides, key=lambda s: slip[s].max())
    k = int(np.argmax(slip[worst]))
    ratio = np.linalg.norm(grf[worst][k, :2]) / fz[worst][k] if fz[worst][k] > 0 else np.inf
    checks.append(_check("friction", slip[worst][k], tol.friction_slack_n, "N", k, t,
                         detail=f"{worst} foot: |F_t| - mu*Fz, |F_t|/Fz = {ratio:.3g}, mu = {tol.friction_mu:g}"))

    # ---- limits ----
    lo, hi = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    over = np.maximum(lo[None, :] - Q, Q - hi[None, :])
    k, j = np.unravel_index(int(np.argmax(over)), over.shape)
    checks.append(_check("joint_limits", over[k, j], tol.joint_limit, "rad or m beyond", k, t,
                         detail=f"{names_q[j]} = {Q[k, j]:.6g} in [{lo[j]:.6g}, {hi[j]:.6g}]"))
    eff = np.array(model.effortLimit)
    with np.errstate(divide="ignore", invalid="ignore"):
        use = act_q & (eff > 0.0) & np.isfinite(eff)
        r = np.where(use[None, :], np.abs(T) / np.where(use, eff, 1.0)[None, :], 0.0)
    k, j = np.unravel_index(int(np.argmax(r)), r.shape)
    checks.append(_check("effort_limits", r[k, j], 1.0 + tol.effort_rel, "|tau|/effort", k, t,
                         detail=f"{names_q[j]}: {T[k, j]:.4g} N*m, effort {eff[j]:.4g}"))

    # ---- periodicity ----
    if periodicity != "none":
        turn = getattr(motion, "stride_turn", None)  # a curved path's end rotation (bag: custom_data)
        if turn is not None and periodicity != "stride":
            raise ValueError(f"periodicity {periodicity!r} is not defined on a curved path (only 'stride')")
        if periodicity == "stride":
            target = Q[0].copy()
            if turn is not None:  # the end is the start rotated about the turn centre (StrideTurn)
                i1, i2, iy = (names_q.index(nm) for nm in ("GT1", "GT2", "GR1"))
                target[[i1, i2]] = turn.end_point(Q[0, [i1, i2]])
                target[iy] += turn.heading_change_rad
        elif periodicity == "step":
            from ..model.joints import DOF_NAMES, mirror_matrix

            S = mirror_matrix()
            tbl = {nm: i for i, nm in enumerate(DOF_NAMES)}
            order = [tbl[nm] for nm in names_q]
            target = (S @ np.asarray([Q[0, names_q.index(nm)] for nm in DOF_NAMES]))[order]
        else:
            raise ValueError(f"periodicity must be 'none', 'stride' or 'step', got {periodicity!r}")
        # GT1 is free on the straight path (eq. 4.8); a curved stride's position is rotated onto the start in
        # full (formulation/stride.py, _curved_pelvis_rows), so there GT1 is checked too
        free = "GT1" if turn is None else None
        gap = np.where(np.array([nm != free for nm in names_q]), np.abs(Q[-1] - target), 0.0)
        j = int(np.argmax(gap))
        how = "" if turn is None else f", start rotated by {turn.heading_change_rad:.4g} rad"
        checks.append(_check("periodicity", gap[j], tol.periodicity, "rad or m", n - 1, t,
                             detail=f"{periodicity}: {names_q[j]}{how}"))

    # ---- ZMP ----
    total = grf["left"] + grf["right"]
    zl = total[:, 2] > tol.loaded_fz_bw * bw
    if zl.any():
        zerr = np.linalg.norm(np.asarray(motion.zmp, dtype=float) - zmp_of_wrench(total), axis=1)
        zerr = np.where(zl, np.nan_to_num(zerr, nan=np.inf), -np.inf)
        k = int(np.argmax(zerr))
        checks.append(_check("zmp", zerr[k], tol.zmp_m, "m", k, t, detail="reported vs from the summed wrench"))
    else:
        checks.append(_check("zmp", 0.0, tol.zmp_m, "m", None, t, detail="never loaded"))

    return AuditReport(tuple(checks), all(c.passed for c in checks))
