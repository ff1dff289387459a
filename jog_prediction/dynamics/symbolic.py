"""Inverse dynamics and kinematics of a pinocchio model tree as CasADi SX expressions.

pinocchio's PyPI wheel has no ``pinocchio.casadi``, so this is our own recursive Newton-Euler pass over the
model tree (parents, joint placements, motion subspaces, body inertias), written with pinocchio's
conventions so results compare one to one with ``pinocchio.rnea``:

- spatial motions and forces are (linear, angular) pairs expressed in the joint's local frame;
- external wrenches ``fext[i]`` act on the body of joint i and are expressed in that joint's frame;
- gravity enters as the acceleration of the universe, ``a_0 = -g``.

World-frame wrenches (force, and moment about the world origin - the convention of the ROS GRF topics) are
converted to local ones here, once. Only 1-DOF revolute/prismatic joints are supported, which is all the
human model has (the root is a 6-joint chain, not a free flyer).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import casadi as ca
import numpy as np
import pinocchio as pin

Vec = ca.SX


@dataclass(frozen=True)
class _Joint:
    parent: int
    prismatic: bool
    axis: np.ndarray  # unit axis in the joint frame
    # The joint placement's translation and the body's CoM and inertia, which may be parameters, are in
    # SymbolicModel._numbers; the mass and CoM here serve the structure (the root, the loads' bodies) and
    # center_of_mass_function, which takes no parameters.
    placement_R: np.ndarray  # joint placement's rotation in the parent joint frame
    mass: float
    com: np.ndarray  # in the joint frame


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _tree(model: pin.Model) -> list[_Joint]:
    joints: list[_Joint] = []
    q0 = pin.neutral(model)
    for i in range(1, model.njoints):
        jm = model.joints[i]
        if jm.nq != 1 or jm.nv != 1:
            raise ValueError(f"joint {model.names[i]} ({jm.shortname()}) is not a 1-DOF joint")
        jd = jm.createData()
        jm.calc(jd, q0)
        S = np.array(jd.S).ravel()
        lin, ang = S[:3], S[3:]
        prismatic = bool(np.linalg.norm(lin) > 0.5)
        if prismatic == bool(np.linalg.norm(ang) > 0.5):
            raise ValueError(f"joint {model.names[i]} is neither purely revolute nor purely prismatic")
        if "Unaligned" not in jm.shortname() and not any(jm.shortname().endswith(s) for s in ("X", "Y", "Z")):
            raise ValueError(f"joint {model.names[i]} ({jm.shortname()}) is not a plain revolute/prismatic joint")
        M = model.jointPlacements[i]
        I = model.inertias[i]
        joints.append(_Joint(
            parent=int(model.parents[i]),
            prismatic=prismatic,
            axis=(lin if prismatic else ang).copy(),
            placement_R=np.array(M.rotation),
            mass=float(I.mass),
            com=np.array(I.lever),
        ))
    return joints


_INERTIA_ENTRIES = ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))  # the symmetric tensor's upper triangle
# A number this small (SI: m, kg, kg m^2) is a zero that round-off left: a CoM that is on its joint's axis for one
# subject is 1e-17 m off it for another (a foot's rest after its toes are taken out), and must not make a layout.
_ROUND_OFF_ZERO = 1e-12


def _model_numbers(model: pin.Model) -> dict[tuple[str, str, int], float]:
    """Every number of a model tree that the expressions use, by (what, whose, component): each joint's placement
    translation, its body's mass, CoM and rotational inertia about the CoM, each frame's translation."""
    out: dict[tuple[str, str, int], float] = {}
    for i in range(1, model.njoints):
        name = model.names[i]
        M, I = model.jointPlacements[i], model.inertias[i]
        out.update({("placement", name, c): float(M.translation[c]) for c in range(3)})
        out[("mass", name, 0)] = float(I.mass)
        out.update({("com", name, c): float(I.lever[c]) for c in range(3)})
        out.update({("inertia", name, k): float(I.inertia[r, c]) for k, (r, c) in enumerate(_INERTIA_ENTRIES)})
    for fr in model.frames:
        out.update({("frame", fr.name, c): float(fr.placement.translation[c]) for c in range(3)})
    return out


def _model_structure(model: pin.Model) -> tuple:
    """What a model's expressions are built from besides its numbers: the tree, the joints' types and axes, the
    placements' rotations, the frames' parents and rotations, gravity."""
    joints = tuple((model.names[i], int(model.parents[i]), model.joints[i].shortname(),
                    np.array(model.jointPlacements[i].rotation).tobytes()) for i in range(1, model.njoints))
    frames = tuple((fr.name, int(fr.parentJoint), np.array(fr.placement.rotation).tobytes()) for fr in model.frames)
    return joints, frames, np.array(model.gravity.linear).tobytes()


@dataclass(frozen=True)
class ModelConstants:
    """Where a model's numbers sit in a parameter vector, so that one set of expressions serves every model of the
    same tree: a subject's segment lengths, masses and inertias become inputs (formulation/stride.py), and a new
    subject builds (and compiles) no functions. The entries are the numbers that are not zero in the model the
    layout was taken from; the zeros stay constants, so the expressions fold them away as with numbers (the values
    agree to round-off: with numbers CasADi also folds products of constants, in another order). A model fits the
    layout when it has the same structure and no number that is not zero where the layout's is."""

    structure: tuple
    entries: tuple[tuple[str, str, int], ...]

    @classmethod
    def of(cls, model: pin.Model) -> "ModelConstants":
        numbers = _model_numbers(model)
        return cls(_model_structure(model), tuple(k for k, v in numbers.items() if abs(v) > _ROUND_OFF_ZERO))

    @property
    def size(self) -> int:
        return len(self.entries)

    def values(self, model: pin.Model) -> np.ndarray:
        """The parameter vector of ``model``; ValueError when it does not fit the layout. Its numbers outside the
        layout are zeros, or round-off below 1e-12 that the expressions take as zero."""
        if _model_structure(model) != self.structure:
            raise ValueError("the model's tree, joints or frames differ from the layout's")
        numbers = _model_numbers(model)
        known = set(self.entries)
        extra = [k for k, v in numbers.items() if abs(v) > _ROUND_OFF_ZERO and k not in known]
        if extra:
            raise ValueError(f"the model has numbers where the layout has zeros: {extra[:3]}")
        return np.array([numbers[k] for k in self.entries])


def _rotation(axis: np.ndarray, q: ca.SX) -> ca.SX:
    """Rodrigues' formula with a numeric axis: CasADi folds the zero entries away."""
    K = _skew(axis)
    return ca.DM.eye(3) + ca.sin(q) * ca.DM(K) + (1.0 - ca.cos(q)) * ca.DM(K @ K)


@dataclass
class _Kinematics:
    oR: list  # world rotation of each joint frame (index 0 = universe)
    op: list  # world position
    v: list  # spatial velocity (lin, ang) in the local frame
    a: list  # spatial acceleration (lin, ang), gravity included as a_0 = -g
    liR: list
    lip: list


class SymbolicModel:
    """CasADi view of a pinocchio model: RNEA, frame kinematics, CoM, ground reaction wrench and ZMP.

    ``added_inertia`` maps a joint id to a 10-vector (SX or numbers: pinocchio's dynamic parameters m, m c,
    inertia about the joint origin, in that joint's frame) added to that joint's body: a load fixed to it, as an
    input of the expressions instead of a constant, so that one set of functions serves every load
    (formulation/stride.py). Such a body must have mass of its own (the root joint is found by its mass).

    ``constants`` = (layout, vector): the model's numbers (joint placements, body inertias, frame translations) as
    the entries of an SX vector laid out by ``ModelConstants``, so that the expressions serve every model that fits
    the layout; ``layout.values(other_model)`` is then what to feed them. Without it they are numbers."""

    def __init__(self, model: pin.Model, added_inertia: dict[int, Vec] | None = None,
                 constants: tuple[ModelConstants, Vec] | None = None):
        self.model = model
        self.joints = _tree(model)
        self.nq = model.nq
        self.gravity = np.array(model.gravity.linear)
        self._total_mass = sum(j.mass for j in self.joints)
        self._parametric = constants is not None
        # the functions below take the constants' vector as their last input, "constants"
        self._inputs = ([constants[1]], ["constants"]) if constants is not None else ([], [])
        self._numbers = self._constant_terms(model, constants)
        self._added = {}
        for jid, par in (added_inertia or {}).items():
            if not 1 <= jid <= len(self.joints) or self.joints[jid - 1].mass <= 0.0:
                raise ValueError(f"added inertia on joint {jid}: not a joint whose body has mass")
            par = ca.SX(par) if not isinstance(par, ca.SX) else par
            if par.numel() != 10:
                raise ValueError(f"added inertia on joint {jid}: 10 dynamic parameters, got {par.numel()}")
            Ixx, Ixy, Iyy, Ixz, Iyz, Izz = (par[k] for k in range(4, 10))
            inertia = ca.vertcat(ca.horzcat(Ixx, Ixy, Ixz), ca.horzcat(Ixy, Iyy, Iyz), ca.horzcat(Ixz, Iyz, Izz))
            self._added[jid] = (par[0], par[1:4], inertia)

    @staticmethod
    def _constant_terms(model: pin.Model, constants: tuple[ModelConstants, Vec] | None) -> dict:
        """Each number the expressions use, as a DM (or float) or, with ``constants``, an SX entry of its vector
        (the layout's zeros as the constant 0)."""
        numbers = _model_numbers(model)
        if constants is None:
            value = numbers.__getitem__
        else:
            layout, par = constants
            if par.numel() != layout.size:
                raise ValueError(f"constants: {layout.size} entries, got {par.numel()}")
            layout.values(model)  # the model must fit the layout: its structure, and its zeros where the layout's are
            slot = {k: n for n, k in enumerate(layout.entries)}
            value = lambda k: par[slot[k]] if k in slot else 0.0  # noqa: E731

        def vector(what: str, whose: str):
            if constants is None:
                return ca.DM([value((what, whose, c)) for c in range(3)])
            return ca.vertcat(*[value((what, whose, c)) for c in range(3)])

        terms: dict = {}
        for i in range(1, model.njoints):
            name = model.names[i]
            if constants is None:
                inertia = ca.DM(np.array(model.inertias[i].inertia))
            else:
                e = [value(("inertia", name, k)) for k in range(6)]
                inertia = ca.vertcat(ca.horzcat(e[0], e[1], e[3]), ca.horzcat(e[1], e[2], e[4]),
                                     ca.horzcat(e[3], e[4], e[5]))
            terms[i] = (vector("placement", name), value(("mass", name, 0)), vector("com", name), inertia)
        frames = {fr.name: vector("frame", fr.name) for fr in model.frames}
        return {"joints": terms, "frames": frames}

    # ---- core passes (pure expression builders) ----------------------------------------------------
    def _forward(self, q, v=None, a=None) -> _Kinematics:
        n = len(self.joints) + 1
        oR: list = [ca.DM.eye(3)] + [None] * (n - 1)
        op: list = [ca.DM.zeros(3)] + [None] * (n - 1)
        vs: list = [(ca.DM.zeros(3), ca.DM.zeros(3))] + [None] * (n - 1)
        acc: list = [(ca.DM(-self.gravity), ca.DM.zeros(3))] + [None] * (n - 1)
        liR: list = [None] * n
        lip: list = [None] * n
        for i, jt in enumerate(self.joints, start=1):
            qi = q[i - 1]
            if jt.prismatic:
                RJ, pJ = ca.DM.eye(3), ca.DM(jt.axis) * qi
            else:
                RJ, pJ = _rotation(jt.axis, qi), ca.DM.zeros(3)
            R = ca.mtimes(ca.DM(jt.placement_R), RJ)
            p = self._numbers["joints"][i][0] + ca.mtimes(ca.DM(jt.placement_R), pJ)
            liR[i], lip[i] = R, p
            lam = jt.parent
            oR[i] = ca.mtimes(oR[lam], R)
            op[i] = op[lam] + ca.mtimes(oR[lam], p)
            if v is None:
                continue
            S_lin = ca.DM(jt.axis) if jt.prismatic else ca.DM.zeros(3)
            S_ang = ca.DM.zeros(3) if jt.prismatic else ca.DM(jt.axis)
            vl, va = self._act_inv_motion(R, p, vs[lam])
            vj = (S_lin * v[i - 1], S_ang * v[i - 1])
            vs[i] = (vl + vj[0], va + vj[1])
            if a is None:
                continue
            al, aa = self._act_inv_motion(R, p, acc[lam])
            cl, ca_ = self._cross_motion(vs[i], vj)
            acc[i] = (al + S_lin * a[i - 1] + cl, aa + S_ang * a[i - 1] + ca_)
        return _Kinematics(oR, op, vs, acc, liR, lip)

    @staticmethod
    def _act_inv_motion(R, p, m):
        lin, ang = m
        Rt = R.T
        return ca.mtimes(Rt, lin - ca.cross(p, ang)), ca.mtimes(Rt, ang)

    @staticmethod
    def _act_force(R, p, f):
        lin, ang = f
        fl = ca.mtimes(R, lin)
        return fl, ca.mtimes(R, ang) + ca.cross(p, fl)

    @staticmethod
    def _cross_motion(v, m):
        vl, va = v
        ml, ma = m
        return ca.cross(va, ml) + ca.cross(vl, ma), ca.cross(va, ma)

    @staticmethod
    def _cross_force(v, f):
        vl, va = v
        fl, fa = f
        return ca.cross(va, fl), ca.cross(va, fa) + ca.cross(vl, fl)

    def _inertia_times(self, i: int, m):
        """pinocchio's Inertia * Motion of joint i's own body: (m (v - c x w), I_c w + c x f_lin)."""
        ml, ma = m
        _, mass, c, inertia = self._numbers["joints"][i]
        fl = mass * (ml - ca.cross(c, ma))
        return fl, ca.mtimes(inertia, ma) + ca.cross(c, fl)

    def _body_inertia_times(self, i: int, m):
        """Joint i's body inertia (its own and any added one) times a motion."""
        fl, fa = self._inertia_times(i, m)
        if i in self._added:
            mass, h, inertia = self._added[i]  # about the joint origin: (m v - h x w, I w + h x v)
            ml, ma = m
            fl, fa = fl + mass * ml - ca.cross(h, ma), fa + ca.mtimes(inertia, ma) + ca.cross(h, ml)
        return fl, fa

    def rnea(self, q, v, a, fext_local: dict[int, Vec] | None = None):
        """Generalised forces and the wrench transmitted into the root body, as SX expressions.

        ``fext_local`` maps a joint id (1-based, pinocchio's) to a 6-vector (force, moment) in that joint's
        frame. Returns (tau, kinematics, f) with f[i] the spatial force through joint i (local frame).
        """
        kin = self._forward(q, v, a)
        n = len(self.joints) + 1
        f: list = [None] * n
        for i in range(1, len(self.joints) + 1):
            Ia = self._body_inertia_times(i, kin.a[i])
            Iv = self._body_inertia_times(i, kin.v[i])
            cl, cang = self._cross_force(kin.v[i], Iv)
            fl, fa = Ia[0] + cl, Ia[1] + cang
            if fext_local and i in fext_local:
                w = fext_local[i]
                fl, fa = fl - w[0:3], fa - w[3:6]
            f[i] = (fl, fa)
        return self._backward(kin, f), kin, f

    def _backward(self, kin: _Kinematics, f: list):
        """RNEA's backward pass: project each body's force on its joint axis and pass it to the parent.
        ``f`` is updated in place (None = no force on that body's subtree yet)."""
        n = len(self.joints) + 1
        tau = [ca.SX(0)] * (n - 1)
        for i in range(n - 1, 0, -1):
            if f[i] is None:
                continue
            jt = self.joints[i - 1]
            fl, fa = f[i]
            tau[i - 1] = ca.dot(ca.DM(jt.axis), fl if jt.prismatic else fa)
            lam = jt.parent
            if lam > 0:
                pl, pa = self._act_force(kin.liR[i], kin.lip[i], f[i])
                f[lam] = (pl, pa) if f[lam] is None else (f[lam][0] + pl, f[lam][1] + pa)
        return ca.vertcat(*tau)

    def external_wrench_torques(self, kin: _Kinematics, fext_local: dict[int, Vec]):
        """Generalised forces that balance external wrenches alone: rnea(q, v, a, fext) = rnea(q, v, a) +
        this. RNEA is linear in fext, so only a backward pass is needed (half the cost of a second rnea)."""
        f: list = [None] * (len(self.joints) + 1)
        for i, w in fext_local.items():
            f[i] = (-w[0:3], -w[3:6])
        return self._backward(kin, f)

    def forward(self, q, v=None, a=None) -> _Kinematics:
        """Positions, rotations, spatial velocities and accelerations of every joint frame."""
        return self._forward(q, v, a)

    def root_wrench(self, kin: _Kinematics, f) -> Vec:
        """World wrench transmitted into the root body, from rnea's third output."""
        root = self.root_joint_id()
        return self.local_to_world_wrench(kin.oR[root], kin.op[root], *f[root])

    def frame_point(self, kin: _Kinematics, name: str):
        """World position and linear velocity (None without velocities) of a frame's origin."""
        jid, _ = self.frame_placement(name)
        td = self._numbers["frames"][name]
        pos = kin.op[jid] + ca.mtimes(kin.oR[jid], td)
        if kin.v[jid] is None:
            return pos, None
        vl, va = kin.v[jid]
        return pos, ca.mtimes(kin.oR[jid], vl + ca.cross(va, td))

    # ---- helpers on frames -------------------------------------------------------------------------
    def frame_placement(self, name: str) -> tuple[int, np.ndarray]:
        """Parent joint id and translation of a frame (frames here carry no rotation of their own)."""
        fid = self.model.getFrameId(name)
        if fid >= len(self.model.frames) or self.model.frames[fid].name != name:
            raise KeyError(f"no frame named {name!r}")
        fr = self.model.frames[fid]
        if not np.allclose(fr.placement.rotation, np.eye(3)):
            raise ValueError(f"frame {name} is rotated relative to its joint; only translated frames are supported")
        return int(fr.parentJoint), np.array(fr.placement.translation)

    @staticmethod
    def world_to_local_wrench(oR, op, w_world):
        """A wrench (force, moment about the world origin) in world axes -> the joint's local frame."""
        f = w_world[0:3]
        n = w_world[3:6]
        return ca.vertcat(ca.mtimes(oR.T, f), ca.mtimes(oR.T, n - ca.cross(op, f)))

    @staticmethod
    def local_to_world_wrench(oR, op, fl, fa):
        f = ca.mtimes(oR, fl)
        return ca.vertcat(f, ca.mtimes(oR, fa) + ca.cross(op, f))

    # ---- CasADi Functions --------------------------------------------------------------------------
    def _symbols(self):
        q = ca.SX.sym("q", self.nq)
        v = ca.SX.sym("v", self.nq)
        a = ca.SX.sym("a", self.nq)
        return q, v, a

    def inverse_dynamics_function(self) -> ca.Function:
        """tau = ID(q, v, a, fext) with fext a 6 x njoints matrix of local-frame wrenches (pinocchio's fext)."""
        q, v, a = self._symbols()
        F = ca.SX.sym("fext", 6, self.nq)
        tau, _, _ = self.rnea(q, v, a, {i: F[:, i - 1] for i in range(1, self.nq + 1)})
        return ca.Function("inverse_dynamics", [q, v, a, F, *self._inputs[0]], [tau],
                           ["q", "v", "a", "fext", *self._inputs[1]], ["tau"])

    def inverse_dynamics_world_function(self, frames: Sequence[str]) -> ca.Function:
        """tau, root_residual = ID(q, v, a, W): W is 6 x len(frames), world wrenches (force, moment about
        the world origin) applied to the bodies the frames belong to.

        root_residual is the world wrench the root chain still has to supply (zero when W balances the
        motion): the six GT/GR generalised forces expressed as one world wrench.
        """
        q, v, a = self._symbols()
        W = ca.SX.sym("W", 6, len(frames))
        kin = self._forward(q, v, a)
        fext: dict[int, Vec] = {}
        for k, name in enumerate(frames):
            jid, _ = self.frame_placement(name)
            w = self.world_to_local_wrench(kin.oR[jid], kin.op[jid], W[:, k])
            fext[jid] = fext[jid] + w if jid in fext else w
        tau, kin, f = self.rnea(q, v, a, fext)
        root = self.root_joint_id()
        residual = self.local_to_world_wrench(kin.oR[root], kin.op[root], *f[root])
        return ca.Function("inverse_dynamics_world", [q, v, a, W, *self._inputs[0]], [tau, residual],
                           ["q", "v", "a", "W", *self._inputs[1]], ["tau", "root_residual"])

    def root_joint_id(self) -> int:
        """The last joint of the root chain (GR3): the first with a body that has mass."""
        for i, jt in enumerate(self.joints, start=1):
            if jt.mass > 0.0:
                return i
        raise ValueError("model has no mass")

    def ground_wrench_function(self) -> ca.Function:
        """The total external wrench (world, about the origin) the motion needs: W = ID root wrench with no
        external forces. In flight it must be zero; in stance it is the ground reaction."""
        q, v, a = self._symbols()
        _, kin, f = self.rnea(q, v, a)
        root = self.root_joint_id()
        w = self.local_to_world_wrench(kin.oR[root], kin.op[root], *f[root])
        return ca.Function("ground_wrench", [q, v, a, *self._inputs[0]], [w], ["q", "v", "a", *self._inputs[1]],
                           ["wrench"])

    def frame_kinematics_function(self, frames: Sequence[str]) -> ca.Function:
        """Positions (3 x n) and linear velocities (3 x n) of frame origins in the world."""
        q, v, _ = self._symbols()
        kin = self._forward(q, v)
        pos, vel = [], []
        for name in frames:
            jid, _ = self.frame_placement(name)
            t = self._numbers["frames"][name]
            r = ca.mtimes(kin.oR[jid], t)
            pos.append(kin.op[jid] + r)
            vl, va = kin.v[jid]
            vel.append(ca.mtimes(kin.oR[jid], vl + ca.cross(va, t)))
        return ca.Function("frame_kinematics", [q, v, *self._inputs[0]], [ca.horzcat(*pos), ca.horzcat(*vel)],
                           ["q", "v", *self._inputs[1]], ["position", "velocity"])

    def center_of_mass_function(self) -> ca.Function:
        if self._added or self._parametric:
            raise ValueError("the centre of mass of a model with added or parametric inertias is not defined here")
        q = ca.SX.sym("q", self.nq)
        kin = self._forward(q)
        c = ca.DM.zeros(3)
        for i, jt in enumerate(self.joints, start=1):
            if jt.mass > 0.0:
                c = c + jt.mass * (kin.op[i] + ca.mtimes(kin.oR[i], ca.DM(jt.com)))
        return ca.Function("center_of_mass", [q], [c / self._total_mass], ["q"], ["com"])


def zero_moment_point(wrench, ground_height: float = 0.0):
    """ZMP on the plane z = ground_height of a ground reaction wrench (force, moment about the origin).

    The point p on the plane where the wrench's horizontal moment vanishes: n_p = n - p x f with n_p,x =
    n_p,y = 0. Works on numpy arrays and CasADi expressions; undefined when f_z = 0 (flight).
    """
    fx, fy, fz = wrench[0], wrench[1], wrench[2]
    nx, ny = wrench[3], wrench[4]
    h = ground_height
    px = (-ny + h * fx) / fz
    py = (nx + h * fy) / fz
    return px, py
