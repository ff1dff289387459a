"""Build the 55-DOF digital human as a pinocchio model from stature, mass and sex.

The kinematic tree (bodies in brackets carry mass; the others are massless links between joints that share
a body in the thesis's model):

    world -GT1-GT2-GT3-GR1-GR2-GR3- [pelvis]
      pelvis -SpineLow(3)- [lumbar] -SpineMidLow(3)- [abdomen] -SpineMidHigh(3)- [lower_thorax] -SpineHigh(3)- [thorax]
        thorax -RightClavicle(2)- r_clavicle -RightShoulder(3)- [r_upper_arm] -RightElbow- [r_forearm] -RightWrist(3)- [r_hand]
        thorax -LeftClavicle(2)- ... [l_hand]
        thorax -LowerNeck(3)- neck -UpperNeck(2)- [head]
      pelvis -RightHip(3)- [r_thigh] -RightKnee- [r_shank] -RightAnkle(2)- [r_foot] -RightMidFootLateral- [r_toes]
      pelvis -LeftHip(3)- ... [l_toes]

de Leva's three trunk segments are the pelvis (lower trunk), lumbar + abdomen (middle trunk, split at the
mid-abdomen) and lower_thorax + thorax (upper trunk, split at the mid-thorax); the thesis has four spine
joints, placed at the omphalion (SpineLow), mid-abdomen (SpineMidLow), xiphion (SpineMidHigh) and mid-thorax
(SpineHigh). The clavicle and the neck have no de Leva segment of their own (their mass is in the thorax and
the head) and are massless links.

All joint frames are parallel to ``world`` in the neutral posture (q = 0): the pelvis origin (mid-point of
the hip joint centres) at the world origin, upright, arms hanging, feet flat. ``standing_configuration()``
lifts it so the soles touch z = 0.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from ..resources import config_path, read_parsed
from . import joints as J
from .anthropometry import SegmentParameters, Sex, segment_table


@dataclass(frozen=True)
class Subject:
    """Who is jogging. Defaults: the thesis's subject (816.78 N body weight, 1.80 m)."""

    stature_m: float = 1.80
    mass_kg: float = 83.26
    sex: Sex = "male"
    # Joint strength relative to the reference subject of this mass (config/torque_limits.yaml): every static
    # and dynamic torque limit, and so the effort limits of the URDF that the audit reads, times this factor.
    strength_scale: float = 1.0


@dataclass(frozen=True)
class Loads:
    """External loads carried as rigid bodies (kg). 40 lb = 18.14 kg, 80 lb = 36.29 kg."""

    backpack_kg: float = 0.0
    left_hand_kg: float = 0.0

    def __post_init__(self) -> None:
        for name in ("backpack_kg", "left_hand_kg"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not np.isfinite(v) or not (0.0 <= v <= 100.0):
                raise ValueError(f"loads.{name} must be a number within 0..100 kg, got {v!r}")


@dataclass(frozen=True)
class BodyRow:
    """One row of the model's segment table (for reports; the dynamics live in the pinocchio model)."""

    link: str
    segment: str  # de Leva segment or load it represents, "-" for massless links
    parent_joint: str
    mass_kg: float
    length_m: float
    com_world_neutral: tuple[float, float, float]  # CoM at q = 0 (pelvis origin at the world origin)


@dataclass(frozen=True)
class FootGeometry:
    """Contact points and sole of one foot, in the neutral posture relative to the pelvis origin."""

    side: str  # "left" | "right"
    sole_frame: str
    contact_frames: tuple[str, str, str]  # heel, mid-foot, toe
    length_m: float
    width_m: float


@dataclass(frozen=True)
class _Link:
    name: str
    joint: str | None  # the model joint whose motion moves it (None: fixed to parent_link)
    parent_link: str
    placement: pin.SE3  # for fixed links: relative to parent_link's frame; for moving: unused
    inertia: pin.Inertia  # in the link's own frame


LOAD_BODIES = ("backpack", "left_hand_load")  # the external loads' bodies, each fixed to one segment


@dataclass
class HumanModel:
    """The digital human: pinocchio model plus what the formulation and the reports need about it."""

    subject: Subject
    loads: Loads
    model: pin.Model
    segments: dict[str, SegmentParameters]
    bodies: tuple[BodyRow, ...]
    feet: dict[str, FootGeometry]
    standing_pelvis_height_m: float
    gravity_mps2: float
    _links: tuple[_Link, ...] = field(repr=False, default=())
    _joint_limits_source: str = field(repr=False, default="")
    # each load body's name (LOAD_BODIES) -> the joint whose body it is fixed to, whether the load is there or not
    load_joints: dict[str, int] = field(repr=False, default_factory=dict)

    # ---- basic facts -------------------------------------------------------------------------------
    @property
    def dof_names(self) -> tuple[str, ...]:
        return tuple(self.model.names[1:])

    @property
    def nq(self) -> int:
        return self.model.nq

    @cached_property
    def total_mass_kg(self) -> float:
        return float(sum(self.model.inertias[i].mass for i in range(self.model.njoints)))

    @property
    def body_weight_n(self) -> float:
        """Weight of the subject alone (the thesis normalises GRFs by this, not by weight + loads)."""
        return self.subject.mass_kg * self.gravity_mps2

    def frame_id(self, name: str) -> int:
        if not self.model.existFrame(name):
            raise KeyError(f"no frame named {name!r} in the human model")
        return self.model.getFrameId(name)

    def neutral_configuration(self) -> np.ndarray:
        return np.zeros(self.model.nq)

    def standing_configuration(self) -> np.ndarray:
        """Upright posture with both soles on the ground (z = 0) and the pelvis above the origin."""
        q = np.zeros(self.model.nq)
        q[J.DOF_INDEX["GT3"]] = self.standing_pelvis_height_m
        return q

    # ---- reports -----------------------------------------------------------------------------------
    def summary(self) -> str:
        m = self.model
        lines = [
            f"jog_prediction human model: {m.nq} DOF ({len(J.ROOT_DOF_NAMES)} root + {m.nq - 6} revolute)",
            f"subject: stature {self.subject.stature_m:.3f} m, mass {self.subject.mass_kg:.2f} kg, {self.subject.sex}"
            + ("" if self.subject.strength_scale == 1.0 else f", strength x {self.subject.strength_scale:g}"),
            f"loads: backpack {self.loads.backpack_kg:.2f} kg, left hand {self.loads.left_hand_kg:.2f} kg",
            f"total mass {self.total_mass_kg:.3f} kg; body weight {self.body_weight_n:.2f} N; "
            f"standing pelvis height {self.standing_pelvis_height_m:.3f} m",
            "",
            f"{'#':>2}  {'DOF':<46} {'type':<9} {'axis':<13} {'lower':>9} {'upper':>9} {'effort':>7}",
        ]
        for i, spec in enumerate(J.DOFS):
            jid = i + 1
            unit = "m" if spec.kind == "prismatic" else "deg"
            lo, hi = m.lowerPositionLimit[i], m.upperPositionLimit[i]
            if unit == "deg":
                lo, hi = np.degrees(lo), np.degrees(hi)
            ax = "(" + ",".join(f"{a:+.0f}" for a in spec.axis) + ")"
            eff = m.effortLimit[i]
            lines.append(
                f"{jid:>2}  {spec.name:<46} {spec.kind:<9} {ax:<13} {lo:>8.1f}{unit[0]} {hi:>8.1f}{unit[0]} {eff:>7.0f}"
            )
        lines += ["", f"{'link':<14} {'segment':<26} {'parent joint':<46} {'mass kg':>8} {'length m':>9}  CoM at q=0 (m)"]
        for b in self.bodies:
            c = ", ".join(f"{v:+.3f}" for v in b.com_world_neutral)
            lines.append(f"{b.link:<14} {b.segment:<26} {b.parent_joint:<46} {b.mass_kg:>8.3f} {b.length_m:>9.4f}  ({c})")
        lines += [
            "",
            "contact frames: " + ", ".join(f for ft in self.feet.values() for f in (ft.sole_frame, *ft.contact_frames)),
            "axes: REP-103 world (x forward, y left, z up); positive angle = first motion in the DOF name",
        ]
        return "\n".join(lines)

    def load_dynamic_parameters(self) -> np.ndarray:
        """(10 * len(LOAD_BODIES),): each load body's inertia (LOAD_BODIES order) as pinocchio's dynamic parameters
        (m, m c, inertia about the origin) in the frame of the joint it is fixed to; zeros for a load not carried.
        The model's inertia of that joint is the unloaded model's plus these (the formulation's node functions take
        them as parameters: formulation/stride.py)."""
        out = np.zeros(10 * len(LOAD_BODIES))
        for k, name in enumerate(LOAD_BODIES):
            link = next((lk for lk in self._links if lk.name == name), None)
            if link is not None:
                out[10 * k:10 * k + 10] = link.placement.act(link.inertia).toDynamicParameters()
        return out

    def to_urdf(self) -> str:
        return self._urdf_text

    @cached_property
    def _urdf_text(self) -> str:
        # written once: every sampled motion carries it and the solution cache's key hashes it (~0.015 s a write)
        from .urdf import model_to_urdf

        return model_to_urdf(self)

    def write_urdf(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.to_urdf())
        return path


# ---------------------------------------------------------------------------------------------------------
def _geometry_config() -> dict:
    return read_parsed(config_path("model_geometry.yaml"), yaml.safe_load, "yaml")


def gravity_mps2() -> float:
    """The gravity the models are built with (config/model_geometry.yaml, reference.gravity_mps2)."""
    g = _geometry_config()["reference"]["gravity_mps2"]
    return float(g["value"] if isinstance(g, dict) else g)


def _val(cfg: dict, *keys: str) -> float:
    node = cfg
    for k in keys:
        node = node[k]
    return float(node["value"] if isinstance(node, dict) else node)


def _segment_inertia(mass: float, length: float, com: np.ndarray, radii: tuple[float, float, float]) -> pin.Inertia:
    """Inertia with principal radii (fractions of length) about the x, y, z axes, CoM at ``com``."""
    diag = mass * (np.asarray(radii) * length) ** 2
    return pin.Inertia(mass, np.asarray(com, dtype=float), np.diag(diag))


def _box_inertia(mass: float, com: np.ndarray, dx: float, dy: float, dz: float) -> pin.Inertia:
    diag = mass / 12.0 * np.array([dy**2 + dz**2, dx**2 + dz**2, dx**2 + dy**2])
    return pin.Inertia(mass, np.asarray(com, dtype=float), np.diag(diag))


def _subtract_inertia(total: pin.Inertia, part: pin.Inertia, what: str) -> pin.Inertia:
    """The rest of a body once ``part`` is taken out, so that rest + part equals ``total`` exactly."""
    m = total.mass - part.mass
    c = (total.mass * total.lever - part.mass * part.lever) / m

    def about_origin(I: pin.Inertia) -> np.ndarray:
        cx = pin.skew(I.lever)
        return I.inertia - I.mass * cx @ cx

    rot_origin = about_origin(total) - about_origin(part)
    cx = pin.skew(c)
    rot_com = rot_origin + m * cx @ cx
    if np.min(np.linalg.eigvalsh(rot_com)) <= 0.0:
        raise ValueError(f"splitting {what} leaves a non-physical inertia")
    return pin.Inertia(m, c, rot_com)


def _lower_part(seg: SegmentParameters, z_bottom: float, z_split: float, x: float, y: float) -> pin.Inertia:
    """The part of a vertical trunk segment below ``z_split`` (the rest is ``_subtract_inertia``).

    Its mass is the share that puts the de Leva CoM where it is if each part's CoM were at the middle of
    its part (upper trunk: CoM 30 % below SUPR, so the lower part gets ~10 %); de Leva's radii are applied
    to the part's own length (the longitudinal one to the full length: the part is as wide as the segment).
    """
    length = z_split - z_bottom
    z_top = z_bottom + seg.length_m
    z_com = z_top - seg.com_fraction * seg.length_m  # trunk CoM fractions run downward from the top
    c_low, c_high = 0.5 * (z_bottom + z_split), 0.5 * (z_split + z_top)
    share = float(np.clip((c_high - z_com) / (c_high - c_low), 0.05, 0.95))
    m = seg.mass_kg * share
    radii = np.array([seg.r_sagittal * length, seg.r_transverse * length, seg.r_longitudinal * seg.length_m])
    return pin.Inertia(m, np.array([x, y, 0.5 * (z_bottom + z_split)]), np.diag(m * radii**2))


def build_human_model(subject: Subject | None = None, loads: Loads | None = None) -> HumanModel:
    """The 55-DOF model for a subject carrying the given loads (see the module docstring for the tree)."""
    from .limits import check_strength_scale, load_joint_limits, load_torque_limits

    subject = subject or Subject()
    loads = loads or Loads()
    try:
        check_strength_scale(subject.strength_scale)
    except ValueError as e:
        raise ValueError(f"subject.{e}") from None
    cfg = _geometry_config()
    seg = segment_table(subject.stature_m, subject.mass_kg, subject.sex)
    H = subject.stature_m

    # ---- landmarks in the neutral posture, standing on z = 0 ----
    z_ajc = _val(cfg, "vertical", "ankle_height_H") * H
    z_kjc = z_ajc + seg["shank"].length_m
    z_hjc = z_kjc + seg["thigh"].length_m
    z_omph = z_hjc + seg["lower_trunk"].length_m
    z_xyph = z_omph + seg["middle_trunk"].length_m
    z_supr = z_xyph + seg["upper_trunk"].length_m
    z_midg = H - seg["head"].length_m
    if z_midg <= z_supr:
        raise ValueError(f"subject.stature_m {H} m leaves no room for the neck with de Leva's segment lengths")
    y_hjc = _val(cfg, "lateral", "hip_joint_half_separation_H") * H
    y_sc = _val(cfg, "lateral", "sternoclavicular_half_separation_H") * H
    y_sjc = _val(cfg, "lateral", "shoulder_joint_half_separation_H") * H
    foot_w = _val(cfg, "lateral", "foot_width_H") * H
    Lf = seg["foot"].length_m
    f_ankle = _val(cfg, "foot", "ankle_joint_from_heel_foot")
    f_mtp = _val(cfg, "foot", "midfoot_joint_from_heel_foot")

    def foot_x(frac: float) -> float:  # along the foot, relative to the ankle joint centre
        return (frac - f_ankle) * Lf

    z_foot_com = _val(cfg, "foot", "com_height_ankle") * z_ajc
    pelvis_origin = np.array([0.0, 0.0, z_hjc])

    model = pin.Model()
    model.name = "jog_human"
    links: list[_Link] = []
    bodies: list[BodyRow] = []
    origin_of_joint: dict[int, np.ndarray] = {0: np.zeros(3)}  # world position (standing) of each joint at q = 0
    link_of_joint: dict[int, str] = {0: "world"}
    frame_of_link: dict[str, int] = {"world": 0}  # pinocchio's frame 0 is the universe
    jl = load_joint_limits()
    tl = load_torque_limits(subject.mass_kg, strength_scale=subject.strength_scale)
    vel_limit = float(cfg["limits"]["joint_velocity_limit_radps"])

    def add_group(parent_joint: int, dof_names: list[str], origin_world: np.ndarray, body: str) -> int:
        """Add one anatomical joint (1-3 DOFs at one point); returns the id of its last DOF."""
        jid = parent_joint
        for k, name in enumerate(dof_names):
            spec = J.DOFS[J.DOF_INDEX[name]]
            axis = spec.axis_array
            if spec.kind == "prismatic":
                jm = {0: pin.JointModelPX, 1: pin.JointModelPY, 2: pin.JointModelPZ}[int(np.argmax(np.abs(axis)))]()
                assert axis.max() == 1.0
            elif axis.max() == 1.0:
                jm = {0: pin.JointModelRX, 1: pin.JointModelRY, 2: pin.JointModelRZ}[int(np.argmax(axis))]()
            else:
                jm = pin.JointModelRevoluteUnaligned(axis)
            offset = origin_world - origin_of_joint[parent_joint] if k == 0 else np.zeros(3)
            i = J.DOF_INDEX[name]
            eff = 0.0 if i < 6 else max(abs(tl.lower[i]), abs(tl.upper[i]))
            vel = 1e3 if i < 6 else vel_limit
            jid_new = model.addJoint(
                jid, jm, pin.SE3(np.eye(3), offset), name,
                np.array([eff]), np.array([vel]), np.array([jl.lower[i]]), np.array([jl.upper[i]]),
            )
            assert jid_new == i + 1, f"{name} added out of Table 3.1 order"
            origin_of_joint[jid_new] = origin_world
            link_name = body if k == len(dof_names) - 1 else f"{name}_link"
            link_of_joint[jid_new] = link_name
            joint_frame = model.addJointFrame(jid_new, frame_of_link[link_of_joint[jid]])
            frame_of_link[link_name] = model.addBodyFrame(link_name, jid_new, pin.SE3.Identity(), joint_frame)
            links.append(_Link(link_name, name, link_of_joint[jid], pin.SE3.Identity(), pin.Inertia.Zero()))
            jid = jid_new
        return jid

    def put_mass(jid: int, link: str, segment: str, inertia_world: pin.Inertia, length: float) -> None:
        """Attach inertia (CoM given in standing world coordinates) to the body of joint ``jid``."""
        local = pin.Inertia(inertia_world.mass, inertia_world.lever - origin_of_joint[jid], inertia_world.inertia)
        model.appendBodyToJoint(jid, local, pin.SE3.Identity())
        for n, l in enumerate(links):
            if l.name == link:
                links[n] = _Link(l.name, l.joint, l.parent_link, l.placement, l.inertia + local)
        bodies.append(BodyRow(link, segment, model.names[jid], inertia_world.mass, length,
                              tuple(float(v) for v in inertia_world.lever - pelvis_origin)))

    def limb_inertia(name: str, top_z: float, x: float, y: float, downward: bool = True) -> pin.Inertia:
        s = seg[name]
        z = top_z - s.com_fraction * s.length_m if downward else top_z + s.com_fraction * s.length_m
        return _segment_inertia(s.mass_kg, s.length_m, np.array([x, y, z]),
                                (s.r_sagittal, s.r_transverse, s.r_longitudinal))

    def massless(jid: int, link: str) -> None:
        bodies.append(BodyRow(link, "-", model.names[jid], 0.0, 0.0,
                              tuple(float(v) for v in origin_of_joint[jid] - pelvis_origin)))

    names = list(J.DOF_NAMES)
    # Root chain: its origin is the world origin; the pelvis frame sits at the mid-hip point, so a standing
    # posture has GT3 = pelvis height. The joint origins below are therefore given relative to pelvis_origin.
    root = add_group(0, names[0:6], np.zeros(3), "pelvis")
    origin_of_joint[root] = pelvis_origin  # pelvis frame = mid-hip point (world origin when GT = 0)

    def at(*xyz: float) -> np.ndarray:
        return np.array(xyz, dtype=float)

    # pelvis = de Leva lower trunk (OMPH -> MIDH): CoM measured downward from OMPH
    put_mass(root, "pelvis", "lower_trunk", limb_inertia("lower_trunk", z_omph, 0.0, 0.0), seg["lower_trunk"].length_m)
    sp = names[6:18]
    # Each of de Leva's middle and upper trunk is shared by two spine bodies, split at the spine joint in
    # between; giving both bodies mass keeps the collinear spine rotation axes from making the mass matrix
    # singular, and the assembled segment keeps de Leva's mass, CoM and inertia exactly.
    z_mid_abdomen, z_mid_thorax = 0.5 * (z_omph + z_xyph), 0.5 * (z_xyph + z_supr)
    middle, upper = limb_inertia("middle_trunk", z_xyph, 0.0, 0.0), limb_inertia("upper_trunk", z_supr, 0.0, 0.0)
    lumbar_part = _lower_part(seg["middle_trunk"], z_omph, z_mid_abdomen, 0.0, 0.0)
    lower_thorax_part = _lower_part(seg["upper_trunk"], z_xyph, z_mid_thorax, 0.0, 0.0)
    j = add_group(root, sp[0:3], at(0, 0, z_omph), "lumbar")
    put_mass(j, "lumbar", "middle_trunk (lower half)", lumbar_part, z_mid_abdomen - z_omph)
    j = add_group(j, sp[3:6], at(0, 0, z_mid_abdomen), "abdomen")
    put_mass(j, "abdomen", "middle_trunk (upper half)", _subtract_inertia(middle, lumbar_part, "the middle trunk"),
             z_xyph - z_mid_abdomen)
    j = add_group(j, sp[6:9], at(0, 0, z_xyph), "lower_thorax")
    put_mass(j, "lower_thorax", "upper_trunk (lower half)", lower_thorax_part, z_mid_thorax - z_xyph)
    thorax = add_group(j, sp[9:12], at(0, 0, z_mid_thorax), "thorax")
    put_mass(thorax, "thorax", "upper_trunk (upper half)", _subtract_inertia(upper, lower_thorax_part, "the upper trunk"),
             z_supr - z_mid_thorax)

    hands: dict[str, int] = {}
    for side, sgn, lo in (("right", -1.0, 18), ("left", 1.0, 27)):
        p = side[0]
        arm = names[lo:lo + 9]
        j = add_group(thorax, arm[0:2], at(0, sgn * y_sc, z_supr), f"{p}_clavicle")
        massless(j, f"{p}_clavicle")
        j = add_group(j, arm[2:5], at(0, sgn * y_sjc, z_supr), f"{p}_upper_arm")
        put_mass(j, f"{p}_upper_arm", "upper_arm", limb_inertia("upper_arm", z_supr, 0.0, sgn * y_sjc), seg["upper_arm"].length_m)
        z_ejc = z_supr - seg["upper_arm"].length_m
        j = add_group(j, arm[5:6], at(0, sgn * y_sjc, z_ejc), f"{p}_forearm")
        put_mass(j, f"{p}_forearm", "forearm", limb_inertia("forearm", z_ejc, 0.0, sgn * y_sjc), seg["forearm"].length_m)
        z_wjc = z_ejc - seg["forearm"].length_m
        j = add_group(j, arm[6:9], at(0, sgn * y_sjc, z_wjc), f"{p}_hand")
        put_mass(j, f"{p}_hand", "hand", limb_inertia("hand", z_wjc, 0.0, sgn * y_sjc), seg["hand"].length_m)
        hands[side] = j

    j = add_group(thorax, names[36:39], at(0, 0, z_supr), "neck")
    massless(j, "neck")
    head = add_group(j, names[39:41], at(0, 0, z_midg), "head")
    # de Leva's head CoM is measured from the vertex downward
    put_mass(head, "head", "head", limb_inertia("head", H, 0.0, 0.0), seg["head"].length_m)

    feet: dict[str, FootGeometry] = {}
    toe_frac = _val(cfg, "foot", "toe_mass_fraction_of_foot")
    toe_thick = _val(cfg, "foot", "toe_thickness_m")
    for side, sgn, lo in (("right", -1.0, 41), ("left", 1.0, 48)):
        p = side[0]
        leg = names[lo:lo + 7]
        y = sgn * y_hjc
        j = add_group(root, leg[0:3], at(0, y, z_hjc), f"{p}_thigh")
        put_mass(j, f"{p}_thigh", "thigh", limb_inertia("thigh", z_hjc, 0.0, y), seg["thigh"].length_m)
        j = add_group(j, leg[3:4], at(0, y, z_kjc), f"{p}_shank")
        put_mass(j, f"{p}_shank", "shank", limb_inertia("shank", z_kjc, 0.0, y), seg["shank"].length_m)
        ankle = add_group(j, leg[4:6], at(0, y, z_ajc), f"{p}_foot")
        fs = seg["foot"]
        # de Leva's foot axis is heel -> toe (x): its longitudinal radius is about x, transverse about y.
        foot_total = _segment_inertia(fs.mass_kg, fs.length_m, at(foot_x(fs.com_fraction), y, z_foot_com),
                                      (fs.r_longitudinal, fs.r_transverse, fs.r_sagittal))
        toe_len = (1.0 - f_mtp) * Lf
        toes = _box_inertia(fs.mass_kg * toe_frac, at(foot_x(0.5 * (1.0 + f_mtp)), y, 0.5 * toe_thick),
                            toe_len, foot_w, toe_thick)
        put_mass(ankle, f"{p}_foot", "foot (rear)", _subtract_inertia(foot_total, toes, "the foot"), f_mtp * Lf)
        mtp = add_group(ankle, leg[6:7], at(foot_x(f_mtp), y, z_foot_com), f"{p}_toes")
        put_mass(mtp, f"{p}_toes", "foot (toes)", toes, toe_len)

        def fixed(name: str, jid: int, world: np.ndarray) -> None:
            placement = pin.SE3(np.eye(3), world - origin_of_joint[jid])
            model.addFrame(pin.Frame(name, jid, frame_of_link[link_of_joint[jid]], placement, pin.FrameType.OP_FRAME))
            links.append(_Link(name, None, link_of_joint[jid], placement, pin.Inertia.Zero()))

        fixed(f"{p}_sole", ankle, at(0.0, y, 0.0))
        heel, mid, toe = (f"{p}_heel", f"{p}_midfoot", f"{p}_toe")
        fixed(heel, ankle, at(foot_x(_val(cfg, "foot", "heel_contact_from_heel_foot")), y, 0.0))
        fixed(mid, ankle, at(foot_x(_val(cfg, "foot", "midfoot_contact_from_heel_foot")), y, 0.0))
        fixed(toe, mtp, at(foot_x(_val(cfg, "foot", "toe_contact_from_heel_foot")), y, 0.0))
        feet[side] = FootGeometry(side, f"{p}_sole", (heel, mid, toe), Lf, foot_w)

    # ---- external loads as bodies rigidly fixed to a segment ----
    def fixed_load(name: str, jid: int, inertia_world: pin.Inertia, length: float) -> None:
        placement = pin.SE3(np.eye(3), inertia_world.lever - origin_of_joint[jid])
        local = pin.Inertia(inertia_world.mass, np.zeros(3), inertia_world.inertia)  # in the load's own frame
        model.appendBodyToJoint(jid, local, placement)
        model.addFrame(pin.Frame(name, jid, frame_of_link[link_of_joint[jid]], placement, pin.FrameType.OP_FRAME))
        links.append(_Link(name, None, link_of_joint[jid], placement, local))
        bodies.append(BodyRow(name, name, model.names[jid], inertia_world.mass, length,
                              tuple(float(v) for v in inertia_world.lever - pelvis_origin)))

    if loads.backpack_kg > 0.0:
        bp = cfg["loads"]["backpack"]
        com = at(-(float(bp["trunk_half_depth_m"]) + 0.5 * float(bp["depth_m"])), 0.0,
                 z_supr - 0.5 * seg["upper_trunk"].length_m)
        fixed_load("backpack", thorax,
                   _box_inertia(loads.backpack_kg, com, float(bp["depth_m"]), float(bp["width_m"]), float(bp["height_m"])),
                   float(bp["height_m"]))
    if loads.left_hand_kg > 0.0:
        hl = cfg["loads"]["left_hand"]
        hand_com = np.array(next(b.com_world_neutral for b in bodies if b.link == "l_hand")) + pelvis_origin
        length = float(hl["length_m"])
        com = hand_com + at(float(hl["grip_offset_forward_m"]), 0.0, 0.0)
        # A slender rod along x; its own-axis inertia is that of a 2 cm-radius cylinder, not zero, so the
        # tensor stays positive definite.
        m_h = loads.left_hand_kg
        rod = pin.Inertia(m_h, com, np.diag([0.5 * m_h * 0.02**2, m_h * length**2 / 12.0, m_h * length**2 / 12.0]))
        fixed_load("left_hand_load", hands["left"], rod, length)

    # pinocchio's joint placements of the root chain are relative to the world origin, not pelvis_origin:
    # every first child of the pelvis was placed relative to pelvis_origin above, which is what we want
    # (GT = 0 puts the mid-hip point at the world origin).
    model.gravity = pin.Motion(np.array([0.0, 0.0, -gravity_mps2()]), np.zeros(3))
    return HumanModel(
        subject=subject,
        loads=loads,
        model=model,
        segments=seg,
        bodies=tuple(bodies),
        feet=feet,
        standing_pelvis_height_m=z_hjc,
        gravity_mps2=gravity_mps2(),
        _links=tuple(links),
        load_joints={"backpack": thorax, "left_hand_load": hands["left"]},
    )
