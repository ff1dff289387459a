"""The one-stride predictive-dynamics problem (thesis ch. 2 and 4) as a CasADi NLP.

Design variables: the control points P (n_ctrl x 55) of one cubic B-spline per DOF. Everything else is a
function of P: q, q', q'' at the time nodes are linear maps of P; the ground reaction wrench the motion needs
(the six global generalised forces of inverse dynamics, expressed as one world wrench) is assigned to the
stance foot, or split between the feet in double support; the joint torques are inverse dynamics with those
foot wrenches applied. So the equations of motion hold by construction and the root residual is zero.

Constraints, each a named block of rows per node (``NodeRows``) so a study can find and switch one off:
- joint angle limits (eq. 2.7) as bounds on the control points: a B-spline lies in the convex hull of its
  control points, so the limits hold at every instant, not only at the nodes;
- torque limits: static (eq. 2.9, scaled to [-1, 1]) and the dynamic strength model (eq. 2.8) for the hip,
  knee, spine and elbow DOFs it covers;
- ground contact (eq. 2.11): loaded contact points at height 0, zero velocity, at their planned positions,
  within narrow bands (equalities at every node over-determine the spline, see docs/formulation.md);
  every contact point at or above the ground;
- unilateral contact and friction of the ground reaction (F_z >= 0, friction pyramid);
- ZMP in the foot support region (eq. 2.12), written as (p - c) F_z in [a F_z, b F_z] so no division by F_z;
- continuity between the ends of the stride (Table 4.1, eq. 4.8) on the first/last control points; for a step
  of the one-step formulation (thesis ch. 3) its boundary rows instead (formulation/step.py).

Double-support force split (the issue asks to state the method): the ZMP p of the total wrench is projected
on the segment between the two feet's centres; the projection's barycentric weight alpha gives each foot its
share of the force (alpha f, (1 - alpha) f), each foot's centre of pressure is its centre plus the same offset
p - projection, and the free moment about z is shared in the same proportion. The two wrenches then add up to
the total exactly and each centre of pressure lies under its own foot. (A time ramp would put both centres of
pressure at the ZMP, between the feet.)
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import casadi as ca
import numpy as np

from ..dynamics.symbolic import ModelConstants, SymbolicModel
from ..gait.plan import GaitPlan
from ..model.builder import LOAD_BODIES, HumanModel, Subject, build_human_model, gravity_mps2
from ..model.joints import DOF_INDEX, NDOF
from ..motion import StrideTurn
from ..object_cache import ObjectCache
from ..reference.alignment import ContactTiming, EventAlignment
from ..model.limits import StrengthModel, TorqueLimits, load_strength_model, load_torque_limits
from .bspline import BSplineBasis
from .settings import FormulationSettings
from .step import StepBoundary, boundary_rows, constrained_fit, symmetry_objective

CONTACT_FRAMES = ("l_heel", "l_midfoot", "l_toe", "r_heel", "r_midfoot", "r_toe")
FOOT_BODY_FRAMES = {"left": "l_sole", "right": "r_sole"}  # the foot wrench acts on the rear-foot body
N_NODE_PARAMS = 17


def _smax(a, b, eps):
    return 0.5 * (a + b + ca.sqrt((a - b) ** 2 + eps**2))


def _smin(a, b, eps):
    return 0.5 * (a + b - ca.sqrt((a - b) ** 2 + eps**2))


def _double_support_split(W, params, fz_reg: float):
    """(alpha, off, p): the left foot's share, the centres of pressure's common offset from their foot centres,
    and the ZMP of W (module docstring)."""
    f, n = W[0:3], W[3:6]
    cL, cR = params[0:2], params[2:4]
    fzr = ca.sqrt(f[2]**2 + fz_reg**2)
    p = ca.vertcat(-n[1] / fzr, n[0] / fzr)
    d = cL - cR
    alpha_raw = ca.dot(p - cR, d) / ca.fmax(ca.dot(d, d), 1e-6)
    alpha = _smax(_smin(alpha_raw, 1.0, 0.02), 0.0, 0.02)
    return alpha, p - (cR + alpha * d), p


def split_ground_wrench(W, params, fz_reg: float):
    """(W_left, W_right) from the total wrench W (force, moment about the origin) and node parameters.

    params: [cLx, cLy, cRx, cRy, is_double, left_share, ...]: in single support left_share (0 or 1) gives the
    whole wrench to one foot; in double support the ZMP-based split of the module docstring.
    """
    f, n = W[0:3], W[3:6]
    cL = params[0:2]
    is_double, left_share = params[4], params[5]
    alpha, off, p = _double_support_split(W, params, fz_reg)
    cop_l = cL + off
    tz = n[2] - (p[0] * f[1] - p[1] * f[0])

    def wrench_at(cop, share):
        fs = share * f
        m = ca.vertcat(cop[1] * fs[2], -cop[0] * fs[2], cop[0] * fs[1] - cop[1] * fs[0] + share * tz)
        return ca.vertcat(fs, m)

    W_left_double = wrench_at(cop_l, alpha)
    W_left = is_double * W_left_double + (1.0 - is_double) * left_share * W
    return W_left, W - W_left


@dataclass(frozen=True)
class NodeRows:
    """Names and sizes of the per-node constraint blocks, in row order."""

    blocks: tuple[tuple[str, int], ...]

    @property
    def size(self) -> int:
        return sum(n for _, n in self.blocks)

    def slice(self, name: str) -> slice:
        start = 0
        for b, n in self.blocks:
            if b == name:
                return slice(start, start + n)
            start += n
        raise KeyError(name)


KINEMATIC_BLOCKS = ("contact_height", "contact_velocity", "contact_position", "contact_roll", "contact_order")
# The pairs of one foot's contact points whose height difference the contact_order rows bound (CONTACT_FRAMES'
# indices: heel, midfoot, toe of the left foot, then of the right)
CONTACT_ORDER_PAIRS = tuple((f + a, f + b) for f in (0, 3) for a, b in ((0, 1), (0, 2), (1, 2)))
# Rows linear in x across nodes (after the node rows): the continuity rows are always bounded, these by name.
LINEAR_BLOCKS = ("vertical_load_shape", "fore_aft_shape", "stance_load_shape")
# The dynamic group's lifted variables w, in order, each block of them defined by the node rows of the same name
# (row = its value / scale - w, bounded to 0): the ground wrench (6, in body weights), then the strength DOFs'
# torques (in units of their URDF effort)
LIFT_BLOCKS = ("ground_wrench", "strength_torque")
# the rows that read each lifted block: where a stage bounds any of them, it bounds the block's defining rows
_LIFT_READERS = {"strength_torque": ("strength_upper", "strength_lower", "effort_cap")}


@dataclass(frozen=True, eq=False)
class NodeGroup:
    """Constraints evaluated at a set of time points by one SX function of (q, q', q'', node parameters).

    The dynamic group (inverse dynamics, ground reaction, ZMP, torque limits) lives on the time nodes; the
    kinematic group (contact heights, velocities, positions: forward kinematics only, cheap) on a denser
    grid, so the feet stay on / above the ground between the dynamic nodes too.
    """

    name: str
    function: ca.Function  # (q, v, a, p, w) -> (g, tau_normalised); tau_normalised is empty without effort
    times: np.ndarray  # (n,)
    params: np.ndarray  # (N_NODE_PARAMS, n)
    rows: NodeRows
    lbg: np.ndarray  # (rows, n)
    ubg: np.ndarray
    effort_weights: np.ndarray  # (n,) quadrature weights of the effort integral (zeros: no effort term)

    @property
    def n_lift(self) -> int:
        """Variables of the group's own per node (the dynamic group's w: the ground wrench's 6, then the strength
        DOFs' torques; kinematic: 0)."""
        return int(self.function.size1_in(4))

    def lift_layout(self) -> tuple[tuple[str, slice, slice], ...]:
        """(block, its rows in the node's g, its entries in the node's w) of each lifted block (LIFT_BLOCKS)."""
        if not self.n_lift:
            return ()
        out, start = [], 0
        for name in LIFT_BLOCKS:
            rows = self.rows.slice(name)
            n = rows.stop - rows.start
            out.append((name, rows, slice(start, start + n)))
            start += n
        assert start == self.n_lift, "the lifted variables are the LIFT_BLOCKS' rows, in order"
        return tuple(out)

    def bounds(self, blocks: Sequence[str] | None) -> tuple[np.ndarray, np.ndarray]:
        """Bounds with only ``blocks`` enforced (None: all)."""
        if blocks is None:
            return self.lbg.copy(), self.ubg.copy()
        lb, ub = np.full_like(self.lbg, -np.inf), np.full_like(self.ubg, np.inf)
        for name, _ in self.rows.blocks:
            if name in blocks:
                sl = self.rows.slice(name)
                lb[sl], ub[sl] = self.lbg[sl], self.ubg[sl]
        return lb, ub


@dataclass
class StrideProblem:
    """Everything the solver needs, and what turns a solution back into a motion."""

    human: HumanModel
    plan: GaitPlan
    settings: FormulationSettings
    basis: BSplineBasis
    groups: tuple[NodeGroup, ...]  # (dynamic, kinematic)
    sample_function: ca.Function  # (q, v, a, p) -> (tau, W_left, W_right, W_total)
    lbx: np.ndarray  # (n_ctrl * 55,)
    ubx: np.ndarray
    tracking_times: np.ndarray
    tracking_weights: np.ndarray
    tracking_reference: np.ndarray  # (n_track, 55)
    tracked: np.ndarray  # (55,) bool: the reference has the DOF
    x0: np.ndarray
    # A step of the one-step formulation (plan.formulation "step"): its boundary rows replace the stride's
    # continuity rows (formulation/step.py); None for a stride
    boundary: StepBoundary | None = None

    def symmetry_objective(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(A, b) of the left step's f3 = ||A x - b||^2 (eq. 3.4, on the control points); None otherwise."""
        if self.boundary is None or self.boundary.step != "left":
            return None
        return symmetry_objective(self.basis, self.plan.heading_rad)

    @property
    def tracking_dof_weights(self) -> np.ndarray:
        """(55,) weight of each DOF's squared tracking error: the settings' weight where tracked; where untracked
        (the reference holds 0 there), ``untracked_neutral_weight``, which holds the DOF near neutral."""
        w = np.ones(NDOF)
        for name, value in self.settings.tracking_dof_weights:
            w[DOF_INDEX[name]] = value
        return np.where(self.tracked, w, float(self.settings.untracked_neutral_weight))

    @property
    def tracking_mean_free(self) -> np.ndarray:
        """(55,) bool: the DOF's tracking error is taken about its mean over the stride (its shape is tracked)."""
        out = np.zeros(NDOF, dtype=bool)
        for name in self.settings.tracking_mean_free_dofs:
            out[DOF_INDEX[name]] = True
        return out

    def tracking_weight_matrices(self) -> np.ndarray:
        """(55, N, N) quadratic form of each DOF's tracking error e (N quadrature points): f1 = sum_i e_i' W_i e_i.

        W_i = m_i diag(w) (eq. 2.3 with the DOF weight m_i); for a mean-free DOF the weighted mean of the error
        is removed first: W_i = m_i (diag(w) - w w' / sum(w)).
        """
        w = self.tracking_weights
        base = np.diag(w)
        centred = base - np.outer(w, w) / float(np.sum(w))
        m = self.tracking_dof_weights
        free = self.tracking_mean_free
        return np.stack([m[i] * (centred if free[i] else base) for i in range(NDOF)])

    @property
    def node_times(self) -> np.ndarray:
        """The dynamic nodes (the kinematic grid contains them)."""
        return self.groups[0].times

    def block_names(self) -> tuple[str, ...]:
        """The node blocks of every group, then the linear blocks across nodes."""
        return tuple(b for g in self.groups for b, _ in g.rows.blocks) + LINEAR_BLOCKS

    @property
    def n_lifted_variables(self) -> int:
        """Control points, then each group's per-node variables (node-major): the NLP's x."""
        return self.n_variables + sum(g.n_lift * g.times.size for g in self.groups)

    def lifted_columns(self, group: int) -> np.ndarray:
        """(nodes, n_lift) columns of ``groups[group]``'s per-node variables in the NLP's x."""
        start = self.n_variables + sum(g.n_lift * g.times.size for g in self.groups[:group])
        g = self.groups[group]
        return start + np.arange(g.times.size * g.n_lift).reshape(g.times.size, g.n_lift)

    def ground_wrench_columns(self) -> np.ndarray:
        """(dynamic nodes, 6) columns of the lifted ground wrench w = (force, moment) in BW in the NLP's x."""
        return self.lifted_columns(0)[:, :6]

    def chosen_blocks(self, constraints: str) -> tuple[str, ...] | None:
        """The block names a stage's ``constraints`` bound ("all": None)."""
        if constraints == "all":
            return None
        if constraints == "kinematic":
            return KINEMATIC_BLOCKS
        chosen = tuple(c.strip() for c in constraints.split(","))
        unknown = set(chosen) - set(self.block_names())
        if unknown:
            raise ValueError(f"stage constraints: unknown blocks {sorted(unknown)}; known: {self.block_names()}")
        # w only means the motion's ground wrench where its defining rows hold
        dyn = ({b for b, _ in self.groups[0].rows.blocks} | set(LINEAR_BLOCKS)) - set(LIFT_BLOCKS)
        if dyn & set(chosen):
            chosen = tuple(chosen) + ("ground_wrench",)
        for block, readers in _LIFT_READERS.items():
            if set(readers) & set(chosen) and block not in chosen:
                chosen = tuple(chosen) + (block,)
        return chosen

    def stage_bounds(self, constraints: str, torque_limit_scale: float = 1.0) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per group, the bounds for a stage: "all" blocks, "kinematic" ones, or a comma-separated list of
        block names (the others unbounded). ``torque_limit_scale`` s > 1 widens the torque rows: the static
        limits to s times their half range about their centre, the strength curves by (s - 1) x their peak."""
        chosen = self.chosen_blocks(constraints)
        out = [g.bounds(chosen) for g in self.groups]
        if torque_limit_scale != 1.0:
            if not torque_limit_scale > 1.0:
                raise ValueError(f"torque_limit_scale must be >= 1, got {torque_limit_scale}")
            for (lb, ub), g in zip(out, self.groups):
                names = dict(g.rows.blocks)
                if "torque_static" in names:
                    sl = g.rows.slice("torque_static")
                    lb[sl], ub[sl] = lb[sl] * torque_limit_scale, ub[sl] * torque_limit_scale
                for name in ("strength_upper", "strength_lower", "effort_cap"):
                    if name in names:
                        sl = g.rows.slice(name)
                        ub[sl] = np.where(np.isfinite(ub[sl]), ub[sl] + (torque_limit_scale - 1.0), ub[sl])
        return out

    @property
    def n_variables(self) -> int:
        return self.basis.n_ctrl * NDOF

    def control_points(self, x: np.ndarray) -> np.ndarray:
        """(n_ctrl, 55) from the flat variable vector (each DOF's control points contiguous)."""
        return np.asarray(x, dtype=float).reshape(NDOF, self.basis.n_ctrl).T


def _mean(values: Sequence[float]) -> float:
    """numpy's mean of a few numbers, to the bit: added in order (Python's sum() compensates since 3.12, and the
    parameters' last bits move IPOPT's path)."""
    total = 0.0
    for v in values:
        total += v
    return total / len(values)


# Each plan's node parameters by support state (what node_parameters depends on t through): a problem build asks
# at every node of both groups (~220) and a sampling at every sample (~140), over a handful of support states.
_SUPPORT_PARAMETERS: ObjectCache[dict] = ObjectCache(kept=8)


def node_parameters(plan: GaitPlan, t: float, settings: FormulationSettings) -> np.ndarray:
    """The numbers a node's constraints depend on: foot centres, support mode, support rectangle."""
    stance = plan.stance_contacts(t)
    known = _SUPPORT_PARAMETERS.get(plan, dict, (settings.zmp_margin_m, settings.zmp_lateral_inset_m))
    state = tuple((c.side, c.step_index, c.points) for c, _ in stance)
    params = known.get(state)
    if params is None:
        params = known[state] = _support_parameters(plan, stance, settings)
    return params.copy()


def node_parameter_matrix(human: HumanModel, plan: GaitPlan, times, settings: FormulationSettings) -> np.ndarray:
    """(N_NODE_PARAMS + N_LOAD_PARAMS + the subject's, len(times)): the node functions' parameters at ``times``:
    each node's support (node_parameters), then the loads' inertias (HumanModel.load_dynamic_parameters), then the
    subject's numbers (SubjectLayout), the same at every node."""
    times = np.asarray(times, dtype=float).ravel()
    support = np.stack([node_parameters(plan, t, settings) for t in times], axis=1).reshape(N_NODE_PARAMS, -1)
    constant = np.concatenate([human.load_dynamic_parameters(), subject_parameters(human.subject)[1]])
    return np.vstack([support, np.repeat(constant[:, None], times.size, axis=1)])


def _support_parameters(plan: GaitPlan, stance, settings: FormulationSettings) -> np.ndarray:
    # plain floats where they give numpy's numbers to the bit (tiny arrays cost more than their arithmetic)
    feet = tuple(c.side for c, _ in stance)
    pos = {f: fh.point_xy(f) for c, fh in stance for f in c.frames}
    centres = {}
    for side in ("left", "right"):
        pts = [pos[f] for f in pos if f.startswith(side[0] + "_")]
        if pts:
            centres[side] = (_mean([p[0] for p in pts]), _mean([p[1] for p in pts]))
    cL = centres.get("left", (0.0, 0.0))
    cR = centres.get("right", (0.0, 0.0))
    is_double = 1.0 if len(feet) == 2 else 0.0
    left_share = 1.0 if feet == ("left",) else 0.0
    # The support rectangle's long axis: the stance foot's yaw (on a curve each foot is yawed by theta from
    # the last; in double support the bisector of the two feet). The straight path's feet all point along
    # the heading, and keep exactly that axis.
    yaw = plan.heading_rad
    if plan.turn != 0 and feet:
        yaw = _mean([fh.yaw_rad for _, fh in stance])
    ex, ey = math.cos(yaw), math.sin(yaw)
    if pos:
        xy = np.array(list(pos.values()))
        centre = (_mean(xy[:, 0].tolist()), _mean(xy[:, 1].tolist()))
        # numpy's products, as before: a written-out dot product differs in the last bit on a curve
        along = (xy - centre) @ np.array([ex, ey])
        lateral = (xy - centre) @ np.array([-ey, ex])
        s_min, s_max = along.min() - settings.zmp_margin_m, along.max() + settings.zmp_margin_m
        half_w = max(np.abs(lateral).max(), 0.0) + 0.5 * plan.foot_layout.foot_width_m - settings.zmp_lateral_inset_m
    else:  # flight: no support region
        centre, s_min, s_max, half_w = (0.0, 0.0), 0.0, 0.0, 0.0
    # Double support: each foot's centre of pressure is its centre plus one common offset (split_ground_wrench).
    # The offset's range along e that keeps both on their feet: the sole from heel to toe (the points the audit
    # takes the hull of) relative to each foot's centre, grown by the ZMP margin, intersected over the two feet;
    # across, the single-support rectangle's half-width.
    ds_lo, ds_hi, ds_half_w = 0.0, 0.0, 0.0
    if is_double:
        lo, hi = [], []
        for (c, fh), side in zip(stance, feet):
            cx, cy = centres[side]
            along_foot = [(np.array(fh.point_xy(f"{side[0]}_{pt}")) - (cx, cy)) @ np.array([ex, ey])
                          for pt in ("heel", "midfoot", "toe")]
            lo.append(min(along_foot))
            hi.append(max(along_foot))
        ds_lo, ds_hi = max(lo) - settings.zmp_margin_m, min(hi) + settings.zmp_margin_m
        ds_half_w = 0.5 * plan.foot_layout.foot_width_m - settings.zmp_lateral_inset_m
    return np.array([*cL, *cR, is_double, left_share, *centre, ex, ey, s_min, s_max, half_w, float(len(feet)),
                     ds_lo, ds_hi, ds_half_w])


# The node functions, for the last few layouts of the subject's numbers and three settings: they do not depend on
# the plan, and building them (symbolic inverse dynamics) was ~0.2 s of every problem build, their derivatives
# (solver/nlp.py) ~0.6 s and their compile (dynamics/codegen.py) ~2.5 min. The loads (backpack, hand: their
# bodies' inertias, N_LOAD_PARAMS after the support's) and the subject (its model's numbers, torque limits and
# weight: SubjectLayout, after the loads') are parameters of them, so every subject and load shares one set: a
# task with another subject or load builds and compiles none. Keyed by the canonical layout object.
_NODE_FUNCTIONS: ObjectCache[tuple] = ObjectCache(kept=4)
N_LOAD_PARAMS = 10 * len(LOAD_BODIES)


@functools.lru_cache(maxsize=4)
def _unloaded_model(subject: Subject) -> HumanModel:
    return build_human_model(subject)


@dataclass(frozen=True)
class SubjectLayout:
    """What the node functions take of the subject, as parameters after the loads': its model's numbers without
    loads (ModelConstants: segment lengths, masses, CoMs, inertias, contact points), the static torque limits of
    the actuated DOFs (lower, upper), for the strength DOFs their effort limit and the strength curves' peaks
    (positive, negative: the curves' shapes are the config's, the same for every subject), the effort objective's
    normaliser and the body weight."""

    model: ModelConstants
    actuated: tuple[int, ...]
    strength_dofs: tuple[int, ...]

    @property
    def size(self) -> int:
        return self.model.size + 2 * len(self.actuated) + 3 * len(self.strength_dofs) + 2

    def split(self, par) -> dict:
        """The parts of a parameter vector laid out so (CasADi or numpy), by name."""
        sizes = (("model", self.model.size), ("lower", len(self.actuated)), ("upper", len(self.actuated)),
                 ("effort", len(self.strength_dofs)), ("peak_positive", len(self.strength_dofs)),
                 ("peak_negative", len(self.strength_dofs)), ("effort_normaliser", 1), ("body_weight", 1))
        out, at = {}, 0
        for name, n in sizes:
            out[name] = par[at:at + n]
            at += n
        return out

    def values(self, base: HumanModel, torque: TorqueLimits, strength: StrengthModel) -> np.ndarray:
        if tuple(int(i) for i in torque.actuated_indices) != self.actuated or \
                tuple(strength.dof_indices) != self.strength_dofs:
            raise ValueError("the subject's actuated or strength DOFs differ from the layout's")
        lo, hi = torque.lower, torque.upper
        act, sdofs = list(self.actuated), list(self.strength_dofs)
        effort = [max(abs(lo[i]), abs(hi[i])) for i in sdofs]
        return np.concatenate([self.model.values(base.model), lo[act], hi[act], effort,
                               strength.positive.tau_peak, strength.negative.tau_peak,
                               [torque.effort_normaliser, base.body_weight_n]])


_LAYOUTS: dict[SubjectLayout, SubjectLayout] = {}  # one object per layout: the caches keyed by it go by identity


def _subject_limits(subject: Subject) -> tuple[TorqueLimits, StrengthModel]:
    torque = load_torque_limits(subject.mass_kg, strength_scale=subject.strength_scale)
    return torque, load_strength_model(subject.mass_kg, torque_limits=torque)


@functools.lru_cache(maxsize=8)
def subject_parameters(subject: Subject) -> tuple[SubjectLayout, np.ndarray]:
    """The layout of the subject's numbers in the node functions' parameters, and their values. The layout is the
    default subject's (so every subject whose model has zeros where its model has shares its node functions); a
    subject that does not fit it (a number where the default has an exact zero) gets a layout of its own."""
    base = _unloaded_model(subject)
    torque, strength = _subject_limits(subject)
    for source in (Subject(), subject):
        model = base.model if source == subject else _unloaded_model(source).model
        layout = SubjectLayout(ModelConstants.of(model), tuple(int(i) for i in torque.actuated_indices),
                               tuple(strength.dof_indices))
        try:
            values = layout.values(base, torque, strength)
        except ValueError:
            continue
        return _LAYOUTS.setdefault(layout, layout), values
    raise AssertionError("a subject fits the layout of its own model")


def _cached_node_functions(human: HumanModel, settings: FormulationSettings):
    depends_on = (bool(settings.strength_effort_cap), float(settings.double_support_fz_regularisation_bw),
                  float(settings.friction_pyramid_mu))
    layout, _ = subject_parameters(human.subject)

    def build():
        base = _unloaded_model(human.subject)
        return _node_functions(base, layout, _subject_limits(base.subject)[1], settings)

    return _NODE_FUNCTIONS.get(layout, build, depends_on)


def _node_functions(base: HumanModel, layout: SubjectLayout, strength: StrengthModel,
                    settings: FormulationSettings):
    """The node functions of ``base``'s tree with the loads' inertias and the subject's numbers (``layout``) as
    parameters: ``base`` (a subject without loads) and ``strength`` give the structure and the strength curves'
    shapes, and no number that differs between subjects."""
    q = ca.SX.sym("q", NDOF)
    v = ca.SX.sym("v", NDOF)
    a = ca.SX.sym("a", NDOF)
    p = ca.SX.sym("p", N_NODE_PARAMS + N_LOAD_PARAMS + layout.size)
    loads = p[N_NODE_PARAMS:N_NODE_PARAMS + N_LOAD_PARAMS]
    subject = layout.split(p[N_NODE_PARAMS + N_LOAD_PARAMS:])
    sym = SymbolicModel(base.model, {base.load_joints[name]: loads[10 * k:10 * k + 10]
                                     for k, name in enumerate(LOAD_BODIES)},
                        constants=(layout.model, subject["model"]))
    tau0, kin, f = sym.rnea(q, v, a)
    W_needed = sym.root_wrench(kin, f)
    bw = subject["body_weight"]
    # The ground wrench is a variable of its own (w, in body weights) tied to the motion's by the six
    # ground_wrench rows; everything downstream sees w. Written through W(q, q', q'') directly, every torque
    # row of both legs depended on all 55 DOFs (the stance foot carries the whole body), and those dense rows
    # were most of the KKT factorisation's work.
    act = layout.actuated
    strength_idx = list(strength.dof_indices)
    # The strength DOFs' torques are lifted too (w's entries after the wrench, each in units of its DOF's URDF
    # effort), tied to the motion's by the strength_torque rows: their strength and effort_cap rows then see one
    # lifted torque and their own DOF's (q, q') instead of the joint's whole chain. Four dense rows per strength
    # DOF became one (the KKT factorisation's work goes with the rows' squared widths).
    # the subject's limits, by DOF index (the layout's parameters)
    lo = dict(zip(layout.actuated, ca.vertsplit(subject["lower"])))
    hi = dict(zip(layout.actuated, ca.vertsplit(subject["upper"])))
    effort = subject["effort"]
    w = ca.SX.sym("w", 6 + len(strength_idx))
    W = bw * w[:6]
    WL, WR = split_ground_wrench(W, p, settings.double_support_fz_regularisation_bw * bw)
    fext = {}
    for side, Wf in (("left", WL), ("right", WR)):
        jid, _ = sym.frame_placement(FOOT_BODY_FRAMES[side])
        fext[jid] = sym.world_to_local_wrench(kin.oR[jid], kin.op[jid], Wf)
    tau = tau0 + sym.external_wrench_torques(kin, fext)

    static_idx = [int(i) for i in act if int(i) not in strength_idx]
    static_rows = ca.vertcat(*[(2 * tau[i] - (hi[i] + lo[i])) / (hi[i] - lo[i]) for i in static_idx])
    peak_hi = subject["peak_positive"]
    peak_lo = subject["peak_negative"]
    s_lo, s_hi = strength.bounds(q, v, tau_peak=(peak_hi, peak_lo))
    tau_motion = ca.vertcat(*[tau[i] for i in strength_idx])
    strength_torque_rows = tau_motion / effort - w[6:]  # = 0
    tau_s = effort * w[6:]
    strength_upper = (tau_s - s_hi) / peak_hi  # <= 0
    strength_lower = (s_lo - tau_s) / peak_lo  # <= 0
    # strength_effort_cap: the URDF effort limit, max(|lower|, |upper|) of the static limits, which the published
    # model declares and the audit checks, bounds the strength DOFs' torques in rows of their own beside the
    # strength rows, with the same margin (a fraction of the curve's peak): the strength model's eccentric side
    # (f_vel > 1) allows more, and a ccw solve used it (upper spine rotation 52.7 N*m against 45). Until session
    # 17 the strength curve itself was capped by a smooth minimum (1 N*m smoothing, curved where the curve
    # crosses the effort); with it the straight stride's last stage stayed at IPOPT's first barrier parameter
    # for ~190 of its 269 iterations, with these rows it takes 107. One two-sided row per DOF (half the rows)
    # took 111 with the static rows' margin (a fraction of the effort) but 527 at 2.2 m/s, and failed its audit
    # there; with this margin 74 at 2 m/s, to a 2 % worse solution (docs/formulation.md, "Speed (session 17)").
    cap_idx = strength_idx if settings.strength_effort_cap else []
    if cap_idx:
        effort_rows = ca.vertcat((tau_s - effort) / peak_hi, (-effort - tau_s) / peak_lo)  # <= 0
    else:
        effort_rows = ca.SX(0, 1)
    fx, fy, fz = W[0], W[1], W[2]
    mu = settings.friction_pyramid_mu
    friction = ca.vertcat(mu * fz - fx, mu * fz + fx, mu * fz - fy, mu * fz + fy)
    centre, e, s_min, s_max, half_w = p[6:8], p[8:10], p[10], p[11], p[12]
    e_perp = ca.vertcat(-e[1], e[0])
    m = ca.vertcat(-W[4] - centre[0] * fz, W[3] - centre[1] * fz)  # (zmp - centre) * F_z
    zmp_rows = ca.vertcat(ca.dot(e, m) - s_min * fz, s_max * fz - ca.dot(e, m),
                          half_w * fz - ca.dot(e_perp, m), half_w * fz + ca.dot(e_perp, m)) / bw
    # Double support: the ZMP rows keep the total's centre of pressure in the hull of both feet, which still let
    # one foot's own centre of pressure lie 5 cm off that foot (a solve failed the audit so). These rows keep
    # each foot's (its centre + the common offset, in m) in its own region (node_parameters).
    _, off, _ = _double_support_split(W, p, settings.double_support_fz_regularisation_bw * bw)
    ds_lo, ds_hi, ds_half_w = p[14], p[15], p[16]
    off_e, off_perp = ca.dot(e, off), ca.dot(e_perp, off)
    ds_rows = ca.vertcat(off_e - ds_lo, ds_hi - off_e, ds_half_w - off_perp, ds_half_w + off_perp)
    dyn_rows = NodeRows((
        ("ground_wrench", 6),
        ("strength_torque", len(strength_idx)),
        ("torque_static", len(static_idx)),
        ("strength_upper", len(strength_idx)),
        ("strength_lower", len(strength_idx)),
        ("effort_cap", 2 * len(cap_idx)),
        ("unilateral", 1),
        ("friction", 4),
        ("zmp", 4),
        ("double_support_cop", 4),
        ("flight_wrench", 6),
    ))
    g = ca.vertcat(W_needed / bw - w[:6], strength_torque_rows, static_rows, strength_upper, strength_lower,
                   effort_rows, fz / bw, friction / bw, zmp_rows, ds_rows, w[:6])
    assert g.shape[0] == dyn_rows.size
    tau_n = ca.vertcat(*[tau[int(i)] for i in act]) / subject["effort_normaliser"]
    dyn_fn = ca.Function("stride_node", [q, v, a, p, w], [g, tau_n], ["q", "v", "a", "p", "w"], ["g", "tau_n"])

    # the kinematic rows need positions and velocities only: a forward pass without accelerations
    kin_v = sym.forward(q, v)
    heights, vels, xys = [], [], []
    for name in CONTACT_FRAMES:
        pos, vel = sym.frame_point(kin_v, name)
        heights.append(pos[2])
        xys.append(pos[0:2])
        vels.append(vel)
    # The contact points lie on the foot's midline, so they leave the foot free to roll about it while all of
    # them touch the ground (a first run ended with a stance ankle at its eversion bound). A loaded sole is
    # flat across its width: the height of the rear foot's lateral axis, one row per foot.
    rolls = []
    for side in ("left", "right"):
        jid, _ = sym.frame_placement(FOOT_BODY_FRAMES[side])  # identity frame rotation (model builder)
        rolls.append(kin_v.oR[jid][2, 1])
    kin_rows = NodeRows((
        ("contact_height", len(CONTACT_FRAMES)),
        ("contact_velocity", 3 * len(CONTACT_FRAMES)),
        ("contact_position", 2 * len(CONTACT_FRAMES)),
        ("contact_roll", 2),
        ("contact_order", len(CONTACT_ORDER_PAIRS)),
    ))
    order = [heights[a] - heights[b] for a, b in CONTACT_ORDER_PAIRS]
    gk = ca.vertcat(ca.vertcat(*heights), ca.vertcat(*vels), ca.vertcat(*xys), ca.vertcat(*rolls),
                    ca.vertcat(*order))
    no_lift = ca.SX.sym("w", 0)
    kin_fn = ca.Function("stride_kinematics", [q, v, a, p, no_lift], [gk, ca.SX(0, 1)], ["q", "v", "a", "p", "w"],
                         ["g", "tau_n"])
    # the published sample: the wrench the motion needs (at the nodes the ground_wrench rows make w equal it)
    sample_fn = ca.Function("stride_sample", [q, v, a, p, w], [tau, WL, WR, W], ["q", "v", "a", "p", "w"],
                            ["tau", "W_left", "W_right", "W"])
    sample_fn = ca.Function("stride_sample", [q, v, a, p],
                            sample_fn(q, v, a, p, ca.vertcat(W_needed / bw, ca.SX.zeros(len(strength_idx)))),
                            ["q", "v", "a", "p"], ["tau", "W_left", "W_right", "W"])
    return dyn_rows, dyn_fn, kin_rows, kin_fn, sample_fn


def _dynamic_bounds(rows: NodeRows, plan: GaitPlan, t: float,
                    settings: FormulationSettings) -> tuple[np.ndarray, np.ndarray]:
    lb = np.full(rows.size, -np.inf)
    ub = np.full(rows.size, np.inf)
    for name in LIFT_BLOCKS:
        lb[rows.slice(name)], ub[rows.slice(name)] = 0.0, 0.0
    m = settings.torque_margin  # the rows hold at the nodes; the margin keeps the limits between them
    lb[rows.slice("torque_static")], ub[rows.slice("torque_static")] = -1.0 + m, 1.0 - m
    ub[rows.slice("strength_upper")] = -m
    ub[rows.slice("strength_lower")] = -m
    ub[rows.slice("effort_cap")] = -m
    feet = plan.stance_feet(t)
    if feet:
        lb[rows.slice("unilateral")] = 0.0
        # In single support away from the transfers the stance foot carries the body: a load near zero
        # there made the centre of pressure (moment / F_z) swing 10 cm off the foot between two nodes.
        clear = settings.min_load_transfer_clearance_s
        if len(feet) == 1 and all(t < a - clear or t > b + clear for a, b in _periodic_intervals(plan)):
            lb[rows.slice("unilateral")] = settings.single_support_min_fz_bw
        lb[rows.slice("friction")] = 0.0
        lb[rows.slice("zmp")] = 0.0
        if len(feet) == 2:
            lb[rows.slice("double_support_cop")] = 0.0
    else:  # flight: the motion must need no external wrench
        band = settings.flight_wrench_band_bw
        lb[rows.slice("flight_wrench")], ub[rows.slice("flight_wrench")] = -band, band
    return lb, ub


def _periodic_intervals(plan: GaitPlan) -> list[tuple[float, float]]:
    """The double supports, also shifted by +-T (the stride repeats)."""
    T = plan.duration_s
    return [(a + k * T, b + k * T) for a, b in plan.double_support_intervals() for k in (-1, 0, 1)]


def _kinematic_bounds(rows: NodeRows, plan: GaitPlan, t: float,
                      settings: FormulationSettings) -> tuple[np.ndarray, np.ndarray]:
    lb = np.full(rows.size, -np.inf)
    ub = np.full(rows.size, np.inf)
    loaded = plan.contact_positions(t)
    junction = _at_step_junction(plan, t)
    hs, vs, ps = rows.slice("contact_height"), rows.slice("contact_velocity"), rows.slice("contact_position")
    for k, name in enumerate(CONTACT_FRAMES):
        if name in loaded:
            lb[hs.start + k], ub[hs.start + k] = -settings.contact_height_band_m, settings.contact_height_band_m
            if junction:  # a point loaded here may be unloaded ~2 ms later in the next step: not below the ground
                lb[hs.start + k] = 0.0
            b = settings.contact_speed_band_mps
            lb[vs.start + 3 * k: vs.start + 3 * k + 3], ub[vs.start + 3 * k: vs.start + 3 * k + 3] = -b, b
            x, y = loaded[name]
            d = settings.contact_position_band_m
            if junction:
                d = min(d, settings.step_junction_position_band_m)
            lb[ps.start + 2 * k: ps.start + 2 * k + 2] = (x - d, y - d)
            ub[ps.start + 2 * k: ps.start + 2 * k + 2] = (x + d, y + d)
        else:
            lb[hs.start + k] = 0.0
    rs = rows.slice("contact_roll")
    band = np.sin(settings.contact_roll_band_rad)
    for k, prefix in enumerate(("l_", "r_")):
        if any(name.startswith(prefix) for name in loaded):
            lb[rs.start + k], ub[rs.start + k] = -band, band
    if plan.gait in settings.contact_order_gaits:
        # a stance foot's unloaded points are not below its loaded ones (the heel rocker after a heel strike: the
        # fore-foot comes down onto the ground, it does not reach it first)
        os_ = rows.slice("contact_order")
        for k, (a, b) in enumerate(CONTACT_ORDER_PAIRS):  # row: height of a - height of b
            na, nb = CONTACT_FRAMES[a], CONTACT_FRAMES[b]
            if na not in loaded and nb in loaded:
                lb[os_.start + k] = 0.0
            elif na in loaded and nb not in loaded:
                ub[os_.start + k] = 0.0
    return lb, ub


def _at_step_junction(plan: GaitPlan, t: float) -> bool:
    """A step's ends (thesis ch. 3), where it is joined to the step before and after it: t = 0 with the double
    support it starts with, and t = T. The left step places the trailing foot at its start and the leading one at
    its end within the contact band each; the right step plants that one foot from its strike (the left step's
    end) to its toe-off (the left step's start, a stride on), so both places must agree to within the drift the
    contact speed band allows over a stance (formulation/step.py, docs/formulation.md). And a point loaded there
    may be unloaded ~2 ms into the next step (the double support ends), which its height band's lower half, with
    the contact speed band, would not let it rise out of in time: at a junction loaded points are not below the
    ground (a right step's kinematic stage failed with the left toe 1.5 mm below it)."""
    if plan.formulation != "step":
        return False
    T = plan.duration_s
    if t <= 1e-9 or t >= T - 1e-9:
        return True
    return any(a <= 1e-9 and t <= b + 1e-9 for a, b in plan.double_support_intervals())


def _group(name: str, fn: ca.Function, rows: NodeRows, times: np.ndarray, human: HumanModel, plan: GaitPlan,
           settings: FormulationSettings, bounds_fn, effort: bool) -> NodeGroup:
    params = node_parameter_matrix(human, plan, times, settings)
    b = [bounds_fn(rows, plan, t, settings) for t in times]
    return NodeGroup(name, fn, times, params, rows, np.stack([x[0] for x in b], axis=1),
                     np.stack([x[1] for x in b], axis=1),
                     _trapezoid_weights(times) if effort else np.zeros(len(times)))


def _merge_times(*arrays: np.ndarray) -> np.ndarray:
    t = np.unique(np.concatenate(arrays))
    keep = [t[0]]  # times within a few microseconds of each other are one node
    for x in t[1:]:
        if x - keep[-1] > 1e-6:
            keep.append(x)
    return np.array(keep)


def _time_nodes(plan: GaitPlan, n_nodes: int, refine_after_s: Sequence[float] = (),
                knots: Sequence[float] = (), refine_after_events_s: Sequence[float] = ()) -> np.ndarray:
    """Uniform nodes, the gait events, the spline's knots, and extra nodes just before and after each double
    support: there the load and the ZMP move from one foot to the other, faster than a uniform grid resolves;
    and ``refine_after_events_s`` before and after every gait event (a walk's foot-flat and heel-off as well: a
    foot's loaded points, and so its centre and share in the double-support split, jump there, and rows that
    compare consecutive nodes, stance_load_shape's, see the jump only with a node on either side).

    q'' of a cubic spline is piecewise linear with kinks at the knots, so the needed wrench and the torques
    are extreme there: the worst violations of a solve on a uniform grid sat at knots, between nodes.
    """
    T = plan.duration_s
    extra = [t for start, end in plan.double_support_intervals() for d in refine_after_s
             for t in (start - d, end + d, T + start - d)]  # T + start: the transfer at t = 0 recurs at T
    extra += [e + sign * d for e in plan.event_times_s() for d in refine_after_events_s for sign in (-1.0, 1.0)]
    extra = np.array([t for t in extra if 0.0 < t < T])
    return _merge_times(np.linspace(0.0, T, n_nodes), np.clip(plan.event_times_s(), 0.0, T), extra,
                        np.clip(np.asarray(knots, dtype=float), 0.0, T))


def _kinematic_times(plan: GaitPlan, dynamic: np.ndarray, rate_hz: float) -> np.ndarray:
    T = plan.duration_s
    return _merge_times(dynamic, np.linspace(0.0, T, int(np.ceil(T * rate_hz)) + 1))


def _trapezoid_weights(t: np.ndarray) -> np.ndarray:
    w = np.zeros_like(t)
    dt = np.diff(t)
    w[:-1] += 0.5 * dt
    w[1:] += 0.5 * dt
    return w


ReferenceFn = Callable[[np.ndarray], np.ndarray]


def plan_reference(reference, plan: GaitPlan, settings: FormulationSettings) -> ReferenceFn:
    """The tracking reference of a plan: the trial's angles at phase t / T (with
    ``settings.reference_time_alignment == "events"``: at the trial phases aligned to the plan's contact
    events, reference/alignment.py), and its pelvis progression GT1 = x0 + v t (+ the trial's surge, scaled,
    if ``settings.reference_keep_surge``).

    x0 puts the pelvis over the centre of the first left foothold's contact points at the middle of that
    stance, where a runner's pelvis passes over the foot; with GT1 tracked, 0 (the pelvis over the foot at
    the strike) would pull the body 0.35 m ahead of where the footholds let it be.

    On a curved path (cw / ccw) the trial's straight jog is bent along the circle: GT1 - as above - is the
    distance s travelled along the arc, the pelvis (GT1, GT2) is the path point at s plus the trial's
    lateral sway GT2 along the path's left normal there, and GR1 is the path's heading at s plus the trial's
    yaw. The heading is the tangent's at the pelvis's own path point, not heading_at(t): at the middle of a
    stance the pelvis is over the stance foot, whose yaw is the tangent's there, while heading_at(t) equals
    the feet's yaw at their strikes, 0.26 rad (v t_mid / R) further round. Both change by 2 theta over the
    stride, so either meets the curved continuity; the straight path's reference is unchanged (+x only).
    With ``settings.reference_turn_lean`` (the curves' setting) the body leans into the turn first, as a whole
    about the path's line on the ground (``_bend_along_path``): upright, the tracked pelvis stayed over the path
    and the solutions leaned by bending the trunk (docs/formulation.md, "Curved paths").
    """
    first = plan.foothold(0)
    s0 = plan.start_s  # the right step of the one-step formulation reads the reference from T/2 on
    centre_x = float(np.mean([p.x_m for p in first.points]))
    if plan.turn != 0:  # the distance along the path: the start tangent's, where foothold 0 stands
        centre_x = float(np.mean([p.x_m * np.cos(plan.heading_rad) + p.y_m * np.sin(plan.heading_rad)
                                  for p in first.points]))
    t_mid = 0.5 * (first.strike_time_s + first.lift_off_time_s)
    T, v = plan.stride_time_s, plan.speed_mps
    x0 = centre_x - v * t_mid
    keep = settings.reference_keep_surge
    alignment = None
    if settings.reference_time_alignment == "events":
        second = plan.foothold(1)
        plan_timing = ContactTiming((second.strike_time_s + s0) / T, (first.lift_off_time_s - first.strike_time_s) / T,
                                    (second.lift_off_time_s - second.strike_time_s) / T)
        alignment = EventAlignment(reference.contact_timing, plan_timing)
    if plan.turn == 0:
        return lambda t: reference.at_time(np.asarray(t) + s0, T, v, gt1_offset_m=x0 - v * s0, keep_surge=keep,
                                           alignment=alignment)
    if s0:
        raise ValueError("the one-step formulation's right step is planned on the straight path only")
    lean = 0.0
    if settings.reference_turn_lean:  # the lean of the trial's mean pelvis height (the centre of mass's, nearly)
        upright = reference.at_time(np.linspace(0.0, T, 41), T, v, gt1_offset_m=x0, keep_surge=keep,
                                    alignment=alignment)
        lean = turn_lean_rad(plan, float(np.mean(np.asarray(upright)[:, DOF_INDEX["GT3"]])))
    return lambda t: _bend_along_path(reference.at_time(t, T, v, gt1_offset_m=x0, keep_surge=keep,
                                                        alignment=alignment), plan, lean)


def turn_lean_rad(plan: GaitPlan, height_m: float = 0.0) -> float:
    """The lean phi into the plan's turn of a body whose ground force passes through its centre of mass, at
    ``height_m`` above the ground, leaned about the path: the centre of mass runs at the path's angular rate
    v / R on the circle of radius r = R - h sin(phi), so tan(phi) = (v / R)^2 r / g. h = 0 (a point mass on the
    path): atan(v^2 / (g R)), 15.2 deg at 2 m/s, R = 1.5 m; h = 0.98 m: 13.1 deg. 0 on the straight path."""
    if plan.turn == 0:
        return 0.0
    R, k = plan.radius_m, plan.speed_mps ** 2 / (gravity_mps2() * plan.radius_m)
    phi = float(np.arctan(k))
    for _ in range(50):  # a contraction: its slope is at most k h / R (0.18 at 2 m/s, R = 1.5 m, h = 0.98 m)
        nxt = float(np.arctan(k * (1.0 - height_m * np.sin(phi) / R)))
        if abs(nxt - phi) < 1e-12:
            break
        phi = nxt
    return phi


def _bend_along_path(q: np.ndarray, plan: GaitPlan, lean_rad: float = 0.0) -> np.ndarray:
    """The straight reference q (GT1: distance along the path, GT2: lateral sway, GR1: yaw relative to the
    path) on the plan's circle: world GT1, GT2, GR1 (see plan_reference). ``lean_rad``: the whole body leaned
    toward the turn centre about the path's line on the ground, before the bend: the pelvis rolled by it (GR3;
    + about the forward axis tilts the body to the right, the cw centre's side) and its position (GT2, GT3)
    rotated with it, so that the pelvis moves toward the centre by its height times sin(lean)."""
    q = np.array(q, dtype=float, copy=True)
    i1, i2, i3, iy = DOF_INDEX["GT1"], DOF_INDEX["GT2"], DOF_INDEX["GT3"], DOF_INDEX["GR1"]
    if lean_rad:
        roll = -plan.turn * lean_rad  # about the forward axis; ccw (turn +1) leans left: a negative roll
        lateral, height = q[..., i2].copy(), q[..., i3].copy()
        q[..., i2] = lateral * np.cos(roll) - height * np.sin(roll)
        q[..., i3] = lateral * np.sin(roll) + height * np.cos(roll)
        q[..., DOF_INDEX["GR3"]] += roll
    s, lateral = q[..., i1], q[..., i2]
    heading = plan.heading_rad + plan.turn * s / plan.radius_m
    c = np.asarray(plan.turn_centre_xy_m, dtype=float)
    # the circle through the origin (the path's start) about c: the start's offset from c rotated by s / R
    r0 = -c
    ca_, sa_ = np.cos(heading - plan.heading_rad), np.sin(heading - plan.heading_rad)
    x = c[0] + ca_ * r0[0] - sa_ * r0[1] - lateral * np.sin(heading)
    y = c[1] + sa_ * r0[0] + ca_ * r0[1] + lateral * np.cos(heading)
    q[..., i1], q[..., i2] = x, y
    q[..., iy] = q[..., iy] + heading
    return q


def stride_turn(plan: GaitPlan) -> StrideTurn | None:
    """The end rotation of a stride on the plan's curve (2 theta about the turn centre); None when straight."""
    if plan.turn == 0:
        return None
    return StrideTurn(2.0 * plan.theta_rad, plan.turn_centre_xy_m)


def with_nodes(problem: StrideProblem, nodes: int) -> StrideProblem:
    """The same problem (variables, objective, bounds) with its constraints on another time grid."""
    if not isinstance(nodes, int) or nodes < 2:
        raise ValueError(f"nodes must be an integer >= 2, got {nodes!r}")
    settings = dataclasses.replace(problem.settings, nodes=nodes)
    plan = problem.plan
    dyn, kin = problem.groups
    t_nodes = _time_nodes(plan, nodes, settings.transfer_refinement_s, problem.basis.interior_knots(),
                          settings.event_refinement_s)
    t_kin = _kinematic_times(plan, t_nodes, settings.kinematic_rate_hz)
    human = problem.human
    groups = (_group(dyn.name, dyn.function, dyn.rows, t_nodes, human, plan, settings, _dynamic_bounds, effort=True),
              _group(kin.name, kin.function, kin.rows, t_kin, human, plan, settings, _kinematic_bounds, effort=False))
    return dataclasses.replace(problem, settings=settings, groups=groups)


def with_extra_nodes(problem: StrideProblem, times_s: Sequence[float]) -> StrideProblem:
    """The same problem with dynamic nodes added at ``times_s`` (in [0, T]; the kinematic grid contains them)."""
    t = np.asarray(times_s, dtype=float).ravel()
    plan = problem.plan
    if t.size and (np.any(t < 0.0) or np.any(t > plan.duration_s)):
        raise ValueError(f"extra nodes must lie in [0, {plan.duration_s:.4f}] s, got {t.tolist()}")
    settings = problem.settings
    dyn, kin = problem.groups
    t_nodes = _merge_times(dyn.times, t)
    t_kin = _kinematic_times(plan, t_nodes, settings.kinematic_rate_hz)
    human = problem.human
    groups = (_group(dyn.name, dyn.function, dyn.rows, t_nodes, human, plan, settings, _dynamic_bounds, effort=True),
              _group(kin.name, kin.function, kin.rows, t_kin, human, plan, settings, _kinematic_bounds, effort=False))
    return dataclasses.replace(problem, groups=groups)


def build_stride_problem(human: HumanModel, plan: GaitPlan, reference: ReferenceFn, tracked: Sequence[bool],
                         settings: FormulationSettings | None = None,
                         boundary: StepBoundary | None = None,
                         initial_motion: ReferenceFn | None = None) -> StrideProblem:
    """The NLP pieces for one stride, or one step of the one-step formulation (``plan.formulation == "step"``,
    with its ``boundary``: formulation/step.py); ``reference(t)`` gives the (n, 55) tracking reference at
    times t. ``initial_motion(t)``: what the initial guess fits (default: the reference)."""
    if (plan.formulation == "step") != (boundary is not None):
        raise ValueError("a step (plan.formulation 'step') needs its StepBoundary, and a stride has none")
    if boundary is not None and plan.turn != 0:
        raise ValueError("the one-step formulation is planned on the straight path only (thesis ch. 3)")
    settings = settings or FormulationSettings.load()
    T = plan.duration_s
    basis = BSplineBasis.clamped_uniform(settings.control_points, T)
    dyn_rows, dyn_fn, kin_rows, kin_fn, sample_fn = _cached_node_functions(human, settings)
    t_nodes = _time_nodes(plan, settings.nodes, settings.transfer_refinement_s, basis.interior_knots(),
                          settings.event_refinement_s)
    t_kin = _kinematic_times(plan, t_nodes, settings.kinematic_rate_hz)
    groups = (_group("dynamic", dyn_fn, dyn_rows, t_nodes, human, plan, settings, _dynamic_bounds, effort=True),
              _group("kinematic", kin_fn, kin_rows, t_kin, human, plan, settings, _kinematic_bounds, effort=False))

    # joint limits on the control points (convex hull property)
    lo = np.array(human.model.lowerPositionLimit)
    hi = np.array(human.model.upperPositionLimit)
    n = basis.n_ctrl
    lbx = np.repeat(lo, n)
    ubx = np.repeat(hi, n)

    quad = basis.quadrature(settings.tracking_quadrature_per_span)
    ref_track = np.asarray(reference(quad.times_s), dtype=float)
    # initial guess: the reference fitted by the spline with the stride's continuity, clipped into the limits
    t_fit = np.linspace(0.0, T, 8 * n)
    y_fit = np.asarray((initial_motion or reference)(t_fit), dtype=float)
    if boundary is None:
        P0 = periodic_fit(basis, t_fit, y_fit, stride_turn(plan))
    else:  # the step's rows as equalities (the left step's f3 too: its start is a symmetric one)
        A, lb, ub = boundary_rows(basis, plan.heading_rad, boundary, settings)
        rhs = 0.5 * (lb + ub)
        if boundary.step == "left":
            Af, bf = symmetry_objective(basis, plan.heading_rad)
            A, rhs = np.vstack([A, Af]), np.concatenate([rhs, bf])
        P0 = constrained_fit(basis, t_fit, y_fit, A, rhs)
    x0 = np.clip(P0.T.reshape(-1), lbx, ubx)
    return StrideProblem(
        human=human, plan=plan, settings=settings, basis=basis, groups=groups, sample_function=sample_fn,
        lbx=lbx, ubx=ubx, tracking_times=quad.times_s, tracking_weights=quad.weights,
        tracking_reference=ref_track, tracked=np.asarray(tracked, dtype=bool),
        x0=x0, boundary=boundary,
    )


def periodic_fit(basis: BSplineBasis, t: np.ndarray, y: np.ndarray,
                 turn: StrideTurn | None = None) -> np.ndarray:
    """Least-squares control points (n_ctrl, 55) for y(t) with q, q', q'' equal at both ends (q of GT1 free).

    A plain fit of the clamped spline leaves end accelerations of a few hundred rad/s^2 that differ between
    t = 0 and T: the first stage then spent most of its iterations on the continuity rows alone.
    ``turn``: a curved stride's end rotation; the fit then meets the curved continuity rows exactly as
    ``continuity_rows`` writes them (GR1 gains the heading change, the pelvis's horizontal motion rotates).
    """
    T = basis.duration_s
    B = basis.matrices(np.asarray(t, dtype=float))[0]
    E0, E1, E2 = basis.matrices(np.array([0.0, T]))
    C_all = np.stack([E0[0] - E0[1], E1[0] - E1[1], E2[0] - E2[1]])
    n = basis.n_ctrl
    P = np.zeros((n, y.shape[1]))
    coupled = () if turn is None else (DOF_INDEX["GT1"], DOF_INDEX["GT2"])
    for d in range(y.shape[1]):
        if d in coupled:
            continue
        C = C_all[1:] if d == DOF_INDEX["GT1"] else C_all
        rhs_c = np.zeros(len(C))
        if turn is not None and d == DOF_INDEX["GR1"]:
            rhs_c[0] = -turn.heading_change_rad  # q(0) - q(T) = -2 theta turn
        K = np.block([[B.T @ B, C.T], [C, np.zeros((len(C), len(C)))]])
        rhs = np.concatenate([B.T @ y[:, d], rhs_c])
        P[:, d] = np.linalg.solve(K, rhs)[:n]
    if turn is not None:  # GT1 and GT2 together: their end conditions couple them
        A, b = _curved_pelvis_rows(basis, turn)
        BB = np.kron(np.eye(2), B.T @ B)
        K = np.block([[BB, A.T], [A, np.zeros((len(A), len(A)))]])
        rhs = np.concatenate([B.T @ y[:, coupled[0]], B.T @ y[:, coupled[1]], b])
        sol = np.linalg.solve(K, rhs)[:2 * n]
        P[:, coupled[0]], P[:, coupled[1]] = sol[:n], sol[n:]
    return P


def _curved_pelvis_rows(basis: BSplineBasis, turn: StrideTurn) -> tuple[np.ndarray, np.ndarray]:
    """(A, b): a curved stride's end conditions on the pelvis's horizontal motion p = (GT1, GT2),
    A [P_GT1; P_GT2] = b (A: 6 x 2 n_ctrl), with Rot the heading change and c the turn centre:
    position Rot p(0) - p(T) = Rot c - c, velocity Rot p'(0) - p'(T) = 0, acceleration Rot p''(0) - p''(T)
    (= 0 here; ``continuity_rows`` bounds it by +-eps like every DOF's), two rows each, x then y.

    The position is constrained in full: the straight path frees GT1, the translation along the jogging
    direction (eq. 4.8 / 5.11), but on a curve that direction depends on where the pelvis is, and the end
    rotated onto the start is what makes the stride repeat round the circle. The feet impose it anyway: their
    targets at T are those at 0 rotated, and the posture at T is the start's rotated.
    """
    T = basis.duration_s
    Rot = turn.rotation()
    c = np.asarray(turn.turn_centre_xy_m, dtype=float)
    rows = []
    for E in basis.matrices(np.array([0.0, T])):  # q, q', q'' at (0, T)
        Z = np.zeros_like(E[0])
        start = np.array([np.concatenate([E[0], Z]), np.concatenate([Z, E[0]])])
        end = np.array([np.concatenate([E[1], Z]), np.concatenate([Z, E[1]])])
        rows.append(Rot @ start - end)
    return np.vstack(rows), np.concatenate([Rot @ c - c, np.zeros(4)])


def continuity_rows(problem: StrideProblem, P: ca.MX) -> tuple[ca.MX, np.ndarray, np.ndarray]:
    """Table 4.1 / eq. 4.8 on the clamped spline: q(0) = q(T) except GT1, q'(0) = q'(T), |q''(0) - q''(T)| <= eps.

    On a curved path (thesis ch. 5: eq. 5.11 read for a stride that turns by 2 theta) the end is the start
    rotated about the turn centre: GR1(T) = GR1(0) + 2 theta turn, and the rows of GT2's position and GT1's /
    GT2's velocity and acceleration give way to ``_curved_pelvis_rows`` (the pelvis's horizontal position in
    full, its velocity, its acceleration rotated), appended in that order after the straight path's layout.
    GR2, GR3, GT3 and the joint angles are unchanged by a rotation about +z (Z-Y-X Euler: the yaw comes
    first), so their rows are the straight path's.
    """
    T = problem.basis.duration_s
    B0, B1, B2 = problem.basis.matrices(np.array([0.0, T]))
    dq = ca.mtimes(ca.DM(B0[0] - B0[1]).T, P)  # 1 x 55
    dv = ca.mtimes(ca.DM(B1[0] - B1[1]).T, P)
    da = ca.mtimes(ca.DM(B2[0] - B2[1]).T, P)
    keep = [i for i in range(NDOF) if i != DOF_INDEX["GT1"]]
    eps = problem.settings.acceleration_continuity_epsilon
    turn = stride_turn(problem.plan)
    if turn is None:
        g = ca.vertcat(dq[0, keep].T, dv.T, da.T)
        lb = np.concatenate([np.zeros(len(keep)), np.zeros(NDOF), -eps * np.ones(NDOF)])
        ub = np.concatenate([np.zeros(len(keep)), np.zeros(NDOF), eps * np.ones(NDOF)])
        return g, lb, ub
    i1, i2, iy = DOF_INDEX["GT1"], DOF_INDEX["GT2"], DOF_INDEX["GR1"]
    keep_q = [i for i in keep if i != i2]
    keep_d = [i for i in range(NDOF) if i not in (i1, i2)]
    A, b = _curved_pelvis_rows(problem.basis, turn)
    pelvis = ca.mtimes(ca.DM(A), ca.vertcat(P[:, i1], P[:, i2]))
    g = ca.vertcat(dq[0, keep_q].T, dv[0, keep_d].T, da[0, keep_d].T, pelvis)
    q_lb = np.zeros(len(keep_q))
    q_lb[keep_q.index(iy)] = -turn.heading_change_rad  # q(0) - q(T)
    lb = np.concatenate([q_lb, np.zeros(len(keep_d)), -eps * np.ones(len(keep_d)), b[:4], b[4:] - eps])
    ub = np.concatenate([q_lb, np.zeros(len(keep_d)), eps * np.ones(len(keep_d)), b[:4], b[4:] + eps])
    return g, lb, ub


def vertical_load_shape_pairs(problem: StrideProblem) -> list[tuple[int, int, int]]:
    """(node a, node b, sign) for consecutive dynamic nodes a < b of one foot's single support with
    sign * (F_z(b) - F_z(a)) >= 0: +1 while both lie before the first fraction of the foot's stance in
    ``settings.vertical_load_peak_window`` of the plan's gait (the load rises), -1 while both lie after the
    second (it falls); none for a gait without a window (walking's vertical force has two humps).

    In single support the needed wrench w is the stance foot's, so these are rows on w_z alone. Why: every
    solve without them split each stance's vertical force into a loading and a push-off hump with a low of
    0.2-0.4 BW between them (docs/formulation.md, "Why two humps"), where jogging has one.
    """
    window = problem.settings.shape_window("vertical_load_peak_window", problem.plan.gait)
    if window is None:
        return []
    rise, fall = window
    pairs = []
    for hold, own, u in _single_support_nodes(problem):
        for a, b in zip(own[:-1], own[1:]):
            if u[b] <= rise:
                pairs.append((a, b, 1))
            elif u[a] >= fall:
                pairs.append((a, b, -1))
    return sorted(set(pairs))


def _single_support_nodes(problem: StrideProblem):
    """(foothold, its single-support dynamic node indices in order, {node: fraction of its stance}) for every
    foothold that alone carries the body at some dynamic node."""
    plan, t = problem.plan, problem.node_times
    own: dict[int, tuple[object, list[int]]] = {}
    for k, tk in enumerate(t):
        holds = plan.stance_footholds(tk)
        if len(holds) == 1:
            own.setdefault(holds[0].step_index, (holds[0], []))[1].append(k)
    return [(hold, ks, {k: (t[k] - hold.strike_time_s) / (hold.lift_off_time_s - hold.strike_time_s) for k in ks})
            for hold, ks in own.values()]


def foot_vertical_force_row(params: np.ndarray, side: str, double: bool) -> np.ndarray:
    """The coefficients c with F_z(side) = c . w of one foot's vertical force at a node, w = (force, moment about
    the origin) of the total ground wrench there: in single support the stance foot's is w_z; in double support
    split_ground_wrench's share alpha f_z, which is linear in w: alpha = ((p - c_R) . d) / |d|^2 with
    d = c_L - c_R and p f_z = (-n_y, n_x), so alpha f_z = (d_y n_x - d_x n_y - (c_R . d) f_z) / |d|^2 (the split
    regularises 1 / f_z and clamps alpha smoothly to [0, 1]; the rows use it unregularised and unclamped)."""
    c = np.zeros(6)
    if not double:
        c[2] = 1.0
        return c
    cL, cR = np.asarray(params[0:2], dtype=float), np.asarray(params[2:4], dtype=float)
    d = cL - cR
    D = max(float(d @ d), 1e-6)
    c[2], c[3], c[4] = -float(cR @ d) / D, d[1] / D, -d[0] / D
    if side == "right":
        c = -c
        c[2] += 1.0
    return c


def stance_load_shape_pairs(problem: StrideProblem) -> list[tuple[int, np.ndarray, int, np.ndarray, int, float]]:
    """(node a, c_a, node b, c_b, sign, least) with sign * (c_b . w_b - c_a . w_a) >= least (BW), for the
    intervals [u0, u1, sign, change] of a foot's stance fraction that ``settings.stance_load_shape`` lists for
    the plan's gait (+1: the foot's vertical force rises, -1: it falls; single and double support alike,
    foot_vertical_force_row): one row with least 0 per pair of consecutive dynamic nodes of that foot's stance
    that both lie in the interval, and, when change > 0, one more from the interval's first such node to its
    last with least = change. None for a gait not listed.

    Why (walking): without them the walk's vertical force was not walking's two humps: the heel strike's
    0.9 BW fell to 0.3 BW before the main peak, and a foot unloaded to ~0 before its toe-off and reloaded
    (docs/formulation.md, "The walking baseline"), in the double supports, where the jogging's rows (single
    support only) cannot reach; with the monotone rows alone the second hump was a plateau."""
    intervals = dict(problem.settings.stance_load_shape).get(problem.plan.gait)
    if not intervals:
        return []
    plan, t = problem.plan, problem.node_times
    params = problem.groups[0].params
    own: dict[int, tuple[object, list[int]]] = {}
    for k, tk in enumerate(t):
        for hold in plan.stance_footholds(tk):
            own.setdefault(hold.step_index, (hold, []))[1].append(k)

    def row(k: int, side: str) -> np.ndarray:
        return foot_vertical_force_row(params[:, k], side, len(plan.stance_footholds(t[k])) == 2)

    rows = []
    for hold, ks in own.values():
        span = hold.lift_off_time_s - hold.strike_time_s
        for u0, u1, sign, change in intervals:
            inside = [k for k in ks if u0 <= (t[k] - hold.strike_time_s) / span <= u1]
            rows += [(a, row(a, hold.side), b, row(b, hold.side), int(sign), 0.0)
                     for a, b in zip(inside[:-1], inside[1:])]
            if change > 0.0 and len(inside) >= 2:
                a, b = inside[0], inside[-1]
                rows.append((a, row(a, hold.side), b, row(b, hold.side), int(sign), float(change)))
    return rows


def fore_aft_shape_nodes(problem: StrideProblem) -> list[tuple[int, float, int]]:
    """(node, foot yaw, sign) with sign * (F . e_foot) >= 0 at that single-support node: -1 (braking) before the
    first fraction of the gait's ``settings.fore_aft_switch_window`` of the foot's stance, +1 (propulsion) after
    the second."""
    window = problem.settings.shape_window("fore_aft_switch_window", problem.plan.gait)
    if window is None:
        return []
    brake, propel = window
    out = []
    for hold, own, u in _single_support_nodes(problem):
        out += [(k, hold.yaw_rad, -1) for k in own if u[k] < brake]
        out += [(k, hold.yaw_rad, 1) for k in own if u[k] > propel]
    return sorted(set(out))


# continuity_rows as a matrix: each stage's bounds and NLP ask for the linear rows (16 ms a build, ~18 times a stride)
_CONTINUITY: ObjectCache[tuple] = ObjectCache(kept=8)


def _continuity_jacobian(problem: StrideProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(G, lb, ub) of ``continuity_rows``, which are linear in the control points (G: their Jacobian), built once
    for the basis, the plan and the acceleration epsilon they depend on; read-only (the cache's own arrays)."""
    def build():
        X = ca.MX.sym("x", problem.n_variables)
        gc, lbc, ubc = continuity_rows(problem, ca.reshape(X, problem.basis.n_ctrl, NDOF))
        G = np.array(ca.densify(ca.Function("gc", [X], [ca.jacobian(gc, X)])(np.zeros(problem.n_variables))))
        out = (G, np.array(lbc, dtype=float), np.array(ubc, dtype=float))
        for a in out:
            a.setflags(write=False)
        return out

    return _CONTINUITY.get(problem.basis, build,
                           (problem.plan, problem.n_variables, problem.settings.acceleration_continuity_epsilon))


def linear_rows(problem: StrideProblem, constraints: str = "all") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, lb, ub) of the rows linear in the NLP's x (``problem.n_lifted_variables`` columns): the continuity
    rows (always bounded), then the vertical_load_shape, fore_aft_shape and stance_load_shape rows (bounded when
    the stage's constraints name them)."""
    if problem.boundary is None:
        Gc, lbc, ubc = _continuity_jacobian(problem)
    else:
        Gc, lbc, ubc = boundary_rows(problem.basis, problem.plan.heading_rad, problem.boundary, problem.settings)
    pairs = vertical_load_shape_pairs(problem)
    fore = fore_aft_shape_nodes(problem)
    stance = stance_load_shape_pairs(problem)
    nc, ns, nf = Gc.shape[0], len(pairs), len(fore)
    A = np.zeros((nc + ns + nf + len(stance), problem.n_lifted_variables))
    A[:nc, :problem.n_variables] = Gc
    wcol = problem.ground_wrench_columns()  # w = (force, moment) in BW
    for r, (a, b, sign) in enumerate(pairs):
        A[nc + r, wcol[b, 2]], A[nc + r, wcol[a, 2]] = sign, -sign
    for r, (k, yaw, sign) in enumerate(fore):
        A[nc + ns + r, wcol[k, 0]], A[nc + ns + r, wcol[k, 1]] = sign * np.cos(yaw), sign * np.sin(yaw)
    for r, (a, ca_, b, cb, sign, _) in enumerate(stance):
        A[nc + ns + nf + r, wcol[b, :]] += sign * cb
        A[nc + ns + nf + r, wcol[a, :]] -= sign * ca_
    chosen = problem.chosen_blocks(constraints)

    def lower(name: str, n: int) -> np.ndarray:
        return np.zeros(n) if chosen is None or name in chosen else np.full(n, -np.inf)

    lb = np.concatenate([lbc, lower("vertical_load_shape", ns), lower("fore_aft_shape", nf),
                         lower("stance_load_shape", len(stance)) + np.array([least for *_, least in stance])])
    ub = np.concatenate([ubc, np.full(ns + nf + len(stance), np.inf)])
    return A, lb, ub
