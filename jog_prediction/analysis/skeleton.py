"""A stick-figure view of a motion: joint centres, segments, foot loads and the ZMP, from the motion's URDF.

ROS-free: :func:`skeleton_from_motion` returns plain numpy arrays; ``jog_msgs_py.conversions
.skeleton_marker_arrays`` turns them into ``visualization_msgs/MarkerArray`` messages (topic
``/jog_planner/skeleton``, see ``docs/skeleton.md``), so a 3-D panel can show the motion without a URDF mesh
pipeline (the URDF has no visual geometry anyway).

What is drawn, all from pinocchio forward kinematics of ``motion.urdf`` (joints matched to
``motion.dof_names`` by name, like the audit):

- **Joints**: one point per *anatomical* joint. The URDF splits a multi-DOF joint (hip, ankle, shoulder,
  wrist, each spine level, ...) into a chain of 1-DOF joints that share one origin (zero translation to the
  previous one); such a chain is one group, drawn once, at the origin of its first joint and named by the
  prefix of its first DOF (``LeftHip``, ``SpineLow``, ...). The six root DOFs GT1..GR3 are zero-length virtual
  links: they are drawn as the single point ``pelvis`` (the origin of the pelvis body = the root joint GR3).
- **Sites** (segment ends, not joints): every fixed frame of the URDF (the foot contact points and soles,
  load bodies), and, for each distal group (head, hands, toes), the centre of mass of its own link (the
  URDF ``<inertial>`` origin, loads excluded), named ``<link>_com``: the URDF has no geometry that would
  say where a head or a hand ends.
- **Segments**: parent -> child between groups (the kinematic tree collapsed to the groups), group -> each of
  its sites.
- **Feet**: the world force of each foot's wrench and its centre of pressure on the ground, the point of
  z = 0 where the wrench's horizontal moment vanishes (``p = (-My/Fz, Mx/Fz, 0)`` for a wrench taken about
  the world origin); a foot is *loaded* while Fz > ``min_load_bw`` body weights, and its COP is nan otherwise.
- **ZMP**: ``motion.zmp`` as it is (nan where undefined).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from .audit import ROOT_DOFS, dof_permutation, load_urdf_model, zmp_of_wrench

ROOT_POINT = "pelvis"
SIDES = ("left", "right")
_ZERO_M = 1e-12  # a joint this close to its parent's origin belongs to the parent's group


@dataclass(frozen=True, eq=False)
class FootLoad:
    """One foot's ground reaction for drawing: force (n, 3) N in world, COP (n, 3) on z = 0 (nan unloaded)."""

    side: str
    force: np.ndarray
    cop: np.ndarray
    loaded: np.ndarray  # (n,) bool: Fz > min_load_bw * body weight


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Per-sample world positions of a motion's stick figure (metres, REP-103 world, time grid of the motion).

    ``points`` = joints then sites; ``segments`` index into it (``segment_names`` are the same pairs by name).
    """

    time_s: np.ndarray  # (n,)
    joint_names: tuple[str, ...]  # anatomical joints: "pelvis", "LeftHip", "LeftKnee", ...
    joint_dofs: tuple[tuple[str, ...], ...]  # the DOFs of each group (() for the pelvis: the root GT1..GR3)
    joint_positions: np.ndarray  # (n, n_joints, 3)
    site_names: tuple[str, ...]  # fixed frames and distal ends: "l_heel", ..., "head_com"
    site_positions: np.ndarray  # (n, n_sites, 3)
    segments: np.ndarray  # (n_segments, 2) int: (parent, child) rows of ``points``
    feet: tuple[FootLoad, FootLoad]  # (left, right)
    zmp: np.ndarray  # (n, 3), nan where undefined
    body_weight_n: float

    @property
    def point_names(self) -> tuple[str, ...]:
        return self.joint_names + self.site_names

    @property
    def points(self) -> np.ndarray:
        """(n, n_joints + n_sites, 3)."""
        return np.concatenate([self.joint_positions, self.site_positions], axis=1)

    @property
    def segment_names(self) -> tuple[tuple[str, str], ...]:
        names = self.point_names
        return tuple((names[a], names[b]) for a, b in self.segments)

    def foot(self, side: str) -> FootLoad:
        for f in self.feet:
            if f.side == side:
                return f
        raise KeyError(f"no foot {side!r}; have {[f.side for f in self.feet]}")


@dataclass(frozen=True)
class _Layout:
    joint_names: tuple[str, ...]
    joint_dofs: tuple[tuple[str, ...], ...]
    joint_ids: tuple[int, ...]  # pinocchio joint whose origin is the group's point
    site_names: tuple[str, ...]
    site_frames: tuple[int, ...]  # pinocchio frame id, or -1 for a COM end
    com_ends: tuple[tuple[int, np.ndarray], ...]  # per site: (joint id, offset in its frame) for COM ends
    segments: np.ndarray


def _link_coms(urdf: str) -> dict[str, np.ndarray]:
    """``<inertial><origin xyz>`` of each URDF link (in the link frame = its parent joint's frame)."""
    out = {}
    for link in ET.fromstring(urdf).iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        origin = inertial.find("origin")
        xyz = origin.get("xyz", "0 0 0") if origin is not None else "0 0 0"
        out[link.get("name")] = np.array([float(v) for v in xyz.split()])
    return out


def _layout(model: pin.Model, urdf: str) -> _Layout:
    root_ids = [model.getJointId(n) for n in ROOT_DOFS if model.existJointName(n)]
    if len(root_ids) != len(ROOT_DOFS):
        raise ValueError(f"the URDF lacks the root chain {ROOT_DOFS}")
    root_set = set(root_ids)
    root_joint = model.getJointId(ROOT_DOFS[-1])

    group_of: dict[int, int] = {jid: 0 for jid in root_set}  # joint id -> group index (0 = pelvis)
    group_first: list[int] = [root_joint]
    group_last: list[int] = [root_joint]
    group_dofs: list[list[str]] = [[]]
    group_parent: list[int] = [-1]
    for jid in range(1, model.njoints):  # parents come before children in pinocchio's order
        if jid in root_set:
            continue
        parent = model.parents[jid]
        if parent not in group_of:
            raise ValueError(f"joint {model.names[jid]} hangs from {model.names[parent]}, outside the root's tree")
        offset = float(np.linalg.norm(model.jointPlacements[jid].translation))
        if parent not in root_set and offset <= _ZERO_M and group_last[group_of[parent]] == parent:
            g = group_of[parent]  # same origin as its parent: one more DOF of the same anatomical joint
            group_last[g] = jid
        else:
            g = len(group_first)
            group_first.append(jid)
            group_last.append(jid)
            group_dofs.append([])
            group_parent.append(group_of[parent])
        group_of[jid] = g
        group_dofs[g].append(model.names[jid])

    names: list[str] = []
    for g, dofs in enumerate(group_dofs):
        base = ROOT_POINT if g == 0 else dofs[0].split("_")[0]
        name, k = base, 2
        while name in names:
            name, k = f"{base}{k}", k + 1
        names.append(name)
    n_joints = len(names)

    segments = [(group_parent[g], g) for g in range(1, n_joints)]
    site_names: list[str] = []
    site_frames: list[int] = []
    com_ends: list[tuple[int, np.ndarray]] = []
    for fid, frame in enumerate(model.frames):
        # a fixed frame of the URDF: the BODY frame of a link attached by a fixed joint
        if frame.type != pin.FrameType.BODY or frame.parentFrame >= len(model.frames):
            continue
        if model.frames[frame.parentFrame].type != pin.FrameType.FIXED_JOINT or frame.parentJoint == 0:
            continue
        if frame.parentJoint not in group_of:
            continue
        g = group_of[frame.parentJoint]
        if g == 0 and frame.parentJoint != root_joint:
            continue  # on a virtual root link (GT1..GR2): not part of the body
        segments.append((g, n_joints + len(site_names)))
        site_names.append(frame.name)
        site_frames.append(fid)
        com_ends.append((0, np.zeros(3)))

    is_parent = set(group_parent[1:])
    coms = _link_coms(urdf)
    for g in range(1, n_joints):
        if g in is_parent:
            continue
        last = group_last[g]
        link = next((f.name for f in model.frames
                     if f.type == pin.FrameType.BODY and f.parentJoint == last
                     and model.frames[f.parentFrame].type == pin.FrameType.JOINT), None)
        com = coms.get(link) if link is not None else None
        if com is None or np.linalg.norm(com) <= 1e-6:
            continue
        segments.append((g, n_joints + len(site_names)))
        site_names.append(f"{link}_com")
        site_frames.append(-1)
        com_ends.append((last, com))

    return _Layout(tuple(names), tuple(tuple(d) for d in group_dofs), tuple(group_first), tuple(site_names),
                   tuple(site_frames), tuple(com_ends), np.array(segments, dtype=int).reshape(-1, 2))


def skeleton_from_motion(motion: Any, *, min_load_bw: float = 0.01, model: pin.Model | None = None) -> Skeleton:
    """The stick figure of every sample of a motion (a Motion or a RecordedMotion).

    ``min_load_bw``: a foot with Fz at or below this many body weights is unloaded (no COP, no arrow).
    ``model``: the pinocchio model of ``motion.urdf`` if the caller already has it.
    """
    if model is None:
        model = load_urdf_model(motion.urdf)
    data = model.createData()
    layout = _layout(model, motion.urdf)
    perm = dof_permutation(model, motion.dof_names)
    Q = np.asarray(motion.q, dtype=float)[:, perm]
    t = np.asarray(motion.time_s, dtype=float)
    n = len(t)
    joints = np.zeros((n, len(layout.joint_names), 3))
    sites = np.zeros((n, len(layout.site_names), 3))
    for k in range(n):
        pin.forwardKinematics(model, data, Q[k])
        pin.updateFramePlacements(model, data)
        for i, jid in enumerate(layout.joint_ids):
            joints[k, i] = data.oMi[jid].translation
        for i, (fid, (jid, com)) in enumerate(zip(layout.site_frames, layout.com_ends)):
            sites[k, i] = data.oMf[fid].translation if fid >= 0 else data.oMi[jid].act(com)

    bw = getattr(motion, "body_weight_n", None)
    if bw is None or not np.isfinite(bw) or bw <= 0.0:
        bw = float(sum(I.mass for I in model.inertias)) * float(np.linalg.norm(model.gravity.linear))
    bw = float(bw)
    feet = []
    for side in SIDES:
        w = np.asarray(getattr(motion, f"grf_{side}"), dtype=float)
        loaded = w[:, 2] > min_load_bw * bw
        cop = np.full((n, 3), np.nan)
        cop[loaded] = zmp_of_wrench(w[loaded])
        feet.append(FootLoad(side=side, force=w[:, :3].copy(), cop=cop, loaded=loaded))
    return Skeleton(time_s=t.copy(), joint_names=layout.joint_names, joint_dofs=layout.joint_dofs,
                    joint_positions=joints, site_names=layout.site_names, site_positions=sites,
                    segments=layout.segments, feet=(feet[0], feet[1]),
                    zmp=np.asarray(motion.zmp, dtype=float).copy(), body_weight_n=bw)
