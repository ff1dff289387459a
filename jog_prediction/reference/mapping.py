"""Mapping the OpenSim Rajagopal (2015) full-body coordinates onto our 55 DOFs, axes and signs.

Conventions on the two sides (both upright with all angles zero, arms hanging, feet flat):

* OpenSim ground and body frames: x forward, y up, z right. Ball joints (``ground_pelvis``, ``hip_*``,
  ``back``, ``acromial_*``) are CustomJoints whose three rotations are body-fixed, in the order
  rotation1 -> rotation2 -> rotation3 of the model file (verified in Rajagopal2015.osim): pelvis
  tilt (z) -> list (x) -> rotation (y); hip flexion (z) -> adduction (x on the right, -x on the left) ->
  rotation (y / -y); lumbar extension (z) -> bending (x) -> rotation (y); arm flexion (z) -> adduction
  (x / -x) -> rotation (y / -y). The left side's axes are the mirror of the right's, so the same anatomical
  motion has the same sign on both sides there too (confirmed by the trial: both arms' ``arm_add`` stay
  negative, i.e. abducted; with a +x left axis the left arm would be inside the chest).
* Ours (``jog_prediction.model.joints``): REP-103 axes (x forward, y left, z up), the first motion named in
  the DOF name positive, ball joints chained abduction (x) -> flexion (y) -> rotation (z) for the hip and the
  shoulder, bend (x) -> extension (y) -> rotation (z) per spine level, yaw (z) -> pitch (y) -> roll (x) at the
  root.

The orders differ, so ball joints are converted through their rotation matrix (OpenSim axes -> REP-103 with
x_ros = x_osim, y_ros = -z_osim, z_ros = y_osim) and re-extracted in our order; MAPPING_TABLE's signs are the
small-angle equivalents (and a test checks the matrix path against them). Hinges map one-to-one with a sign
(the OpenSim knee, ankle and elbow axes are a little oblique; only the angle is carried over).

What has no counterpart gets no tracking weight (``tracked`` False) and the neutral value 0: the clavicles
and the neck (the Rajagopal torso is one rigid body from the lumbar joint to the head), and every DOF whose
source coordinate is constant over the trial (coordinates locked in the IK: subtalar, mtp and wrist in this
trial), because a constant there is the model's default, not a measurement. (The formulation still holds them
near that 0 with a weight of its own, config/solver.yaml untracked_neutral_weight: nothing else would.)
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

import numpy as np

from ..model import joints as J
from .mocap import MocapTrial
from .rotations import OSIM_TO_ROS, compose, extract, osim_to_ros, rotation_exp, rotation_log

Method = Literal["hinge", "ball", "spine", "root_rotation", "root_translation"]

SPINE_LEVELS = ("SpineLow", "SpineMidLow", "SpineMidHigh", "SpineHigh")
# The one OpenSim lumbar joint is spread over our four spine levels in equal shares of its rotation
# (each level gets the quarter rotation R^(1/4) along the geodesic), a choice of the simplest prior: the
# trial says how much the thorax turns relative to the pelvis, not where along the spine.
SPINE_SHARES = (0.25, 0.25, 0.25, 0.25)
assert abs(sum(SPINE_SHARES) - 1.0) < 1e-12

# Rajagopal (2015) generic model: hip joint centre in the pelvis frame (location_in_parent of hip_r).
RAJAGOPAL_HIP_IN_PELVIS_M = (-0.056276, -0.07849, 0.07726)

X, Y, Z = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
NX, NY = (-1.0, 0.0, 0.0), (0.0, -1.0, 0.0)


@dataclass(frozen=True)
class MappingRow:
    """coordinate -> DOF: dof ~= sign * coordinate + offset_rad for small angles (exact for hinges)."""

    coordinate: str
    dof: str
    sign: float
    method: Method
    offset_rad: float = 0.0
    note: str = ""


def _side_rows(side: str) -> list[MappingRow]:
    s, P = side[0], side.capitalize()
    return [
        MappingRow(f"hip_flexion_{s}", f"{P}Hip_FlexionExtension", +1.0, "ball", note="flexion positive in both"),
        MappingRow(f"hip_adduction_{s}", f"{P}Hip_AbductionAdduction", -1.0, "ball",
                   note="OpenSim: adduction positive"),
        MappingRow(f"hip_rotation_{s}", f"{P}Hip_ExternalRotationInternalRotation", -1.0, "ball",
                   note="OpenSim: internal rotation positive"),
        MappingRow(f"knee_angle_{s}", f"{P}Knee_ExtensionFlexion", -1.0, "hinge",
                   note="Rajagopal: flexion positive (0..120 deg); knee_angle_*_beta (patella coupler) ignored"),
        MappingRow(f"ankle_angle_{s}", f"{P}Ankle_DorsiPlantarFlexion", +1.0, "hinge",
                   note="dorsiflexion positive in both; OpenSim axis oblique"),
        MappingRow(f"subtalar_angle_{s}", f"{P}Ankle_EversionInversion", -1.0, "hinge",
                   note="OpenSim: inversion positive; locked (0) in this trial -> untracked"),
        MappingRow(f"mtp_angle_{s}", f"{P}MidFootLateral_ExtensionFlexion", -1.0, "hinge",
                   note="Rajagopal's mtp PinJoint frame is flipped (orientation x = -pi): its axis points "
                        "laterally, so positive = toes down; locked (0) in this trial -> untracked"),
        MappingRow(f"arm_flex_{s}", f"{P}Shoulder_ExtensionForwardFlexion", -1.0, "ball",
                   note="OpenSim: forward flexion positive"),
        MappingRow(f"arm_add_{s}", f"{P}Shoulder_AbductionAdduction", -1.0, "ball",
                   note="OpenSim: adduction positive"),
        MappingRow(f"arm_rot_{s}", f"{P}Shoulder_InternalRotationExternalRotation", +1.0, "ball",
                   note="internal rotation positive in both"),
        MappingRow(f"elbow_flex_{s}", f"{P}Elbow_FlexionExtension", +1.0, "hinge",
                   note="flexion positive in both; OpenSim axis oblique (carrying angle)"),
        MappingRow(f"pro_sup_{s}", f"{P}Wrist_PronationSupination", +1.0, "hinge", offset_rad=-math.pi / 2,
                   note="OpenSim 0 = full supination (palm forward: radial styloid marker lateral of the "
                        "ulnar one), + pronation, 90 deg = palm facing the thigh = our 0"),
        MappingRow(f"wrist_flex_{s}", f"{P}Wrist_ExtensionFlexion", -1.0, "hinge",
                   note="OpenSim: flexion positive; locked (0) in this trial -> untracked"),
        MappingRow(f"wrist_dev_{s}", f"{P}Wrist_RadialUlnarDeviation", -1.0, "hinge",
                   note="OpenSim: ulnar deviation positive (range -25..35 deg); locked (0) -> untracked"),
    ]


def _build_table() -> tuple[MappingRow, ...]:
    rows = [
        MappingRow("pelvis_tx", "GT1", +1.0, "root_translation",
                   note="forward; + Rajagopal hip-centre offset rotated with the pelvis; path heading removed"),
        MappingRow("pelvis_tz", "GT2", -1.0, "root_translation", note="OpenSim z is right; stride mean removed"),
        MappingRow("pelvis_ty", "GT3", +1.0, "root_translation",
                   note="up; calibrated so the stride's lowest contact point is at z = 0"),
        MappingRow("pelvis_rotation", "GR1", +1.0, "root_rotation", note="yaw; path heading removed"),
        MappingRow("pelvis_tilt", "GR2", -1.0, "root_rotation",
                   note="tilt is about OpenSim z (right) = -y_ros: negative tilt = anterior = our pitch > 0"),
        MappingRow("pelvis_list", "GR3", +1.0, "root_rotation", note="roll about x forward"),
    ]
    for level in SPINE_LEVELS:
        rows += [
            MappingRow("lumbar_extension", f"{level}_ExtensionFlexion", +0.25, "spine",
                       note="extension positive in both; a quarter per level"),
            MappingRow("lumbar_bending", f"{level}_LeftRightBend", -0.25, "spine",
                       note="OpenSim: bending to the right positive; a quarter per level"),
            MappingRow("lumbar_rotation", f"{level}_RightLeftRotation", -0.25, "spine",
                       note="OpenSim: about y up, i.e. turning left positive; a quarter per level"),
        ]
    rows += _side_rows("right") + _side_rows("left")
    return tuple(rows)


MAPPING_TABLE: tuple[MappingRow, ...] = _build_table()
IGNORED_COORDINATES = ("knee_angle_r_beta", "knee_angle_l_beta")
NO_COUNTERPART_DOFS: tuple[str, ...] = tuple(
    n for n in J.DOF_NAMES if n not in {r.dof for r in MAPPING_TABLE}
)

# OpenSim ball joints: (coordinate, axis in OpenSim axes) in the model file's rotation order.
_OSIM_BALL = {
    "hip_r": (("hip_flexion_r", Z), ("hip_adduction_r", X), ("hip_rotation_r", Y)),
    "hip_l": (("hip_flexion_l", Z), ("hip_adduction_l", NX), ("hip_rotation_l", NY)),
    "acromial_r": (("arm_flex_r", Z), ("arm_add_r", X), ("arm_rot_r", Y)),
    "acromial_l": (("arm_flex_l", Z), ("arm_add_l", NX), ("arm_rot_l", NY)),
    "back": (("lumbar_extension", Z), ("lumbar_bending", X), ("lumbar_rotation", Y)),
    "ground_pelvis": (("pelvis_tilt", Z), ("pelvis_list", X), ("pelvis_rotation", Y)),
}
# Our DOFs of the same joints, in kinematic-chain order.
_OUR_BALL = {
    "hip_r": ("RightHip_AbductionAdduction", "RightHip_FlexionExtension", "RightHip_ExternalRotationInternalRotation"),
    "hip_l": ("LeftHip_AbductionAdduction", "LeftHip_FlexionExtension", "LeftHip_ExternalRotationInternalRotation"),
    "acromial_r": ("RightShoulder_AbductionAdduction", "RightShoulder_ExtensionForwardFlexion",
                   "RightShoulder_InternalRotationExternalRotation"),
    "acromial_l": ("LeftShoulder_AbductionAdduction", "LeftShoulder_ExtensionForwardFlexion",
                   "LeftShoulder_InternalRotationExternalRotation"),
    "ground_pelvis": ("GR1", "GR2", "GR3"),
}


def _axes(dofs: tuple[str, ...]) -> list[tuple[float, float, float]]:
    return [J.DOFS[J.DOF_INDEX[n]].axis for n in dofs]


def _osim_rotation(trial: MocapTrial, joint: str) -> np.ndarray:
    spec = _OSIM_BALL[joint]
    return compose([ax for _, ax in spec], [trial[c] for c, _ in spec])


@dataclass(frozen=True, eq=False)
class MappedMotion:
    """The trial frame by frame in our 55 DOFs (lab-fixed: heading and height not yet normalised)."""

    time_s: np.ndarray
    q: np.ndarray  # (n_frames, 55)
    tracked: np.ndarray  # (55,) bool
    untracked_reason: Mapping[str, str] = field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("time_s", "q", "tracked"):
            a = np.array(getattr(self, name))
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "untracked_reason", MappingProxyType(dict(self.untracked_reason)))


def hip_centre_offset_osim(hip_half_width_m: float | None = None) -> np.ndarray:
    """Mid-hip point in the OpenSim pelvis frame, scaled to our model's hip width when given."""
    x, y, z = RAJAGOPAL_HIP_IN_PELVIS_M
    k = 1.0 if hip_half_width_m is None else hip_half_width_m / z
    return k * np.array([x, y, 0.0])


def model_hip_half_width(human) -> float:
    """Half the distance between our model's hip joint centres (from its joint placements)."""
    jid = J.DOF_INDEX["LeftHip_AbductionAdduction"] + 1
    return float(abs(human.model.jointPlacements[jid].translation[1]))


def map_trial(trial: MocapTrial, hip_half_width_m: float | None = None) -> MappedMotion:
    """Every frame of ``trial`` as our 55-DOF configuration (see the module docstring for the rules).

    GT is the mid-hip point (our pelvis origin) in the REP-103 lab frame: the OpenSim pelvis origin plus
    the Rajagopal hip-centre offset (scaled to ``hip_half_width_m``, our model's pelvis) rotated with the
    pelvis. Heading and height are left as in the lab; ``stride.normalise_stride`` aligns and calibrates.
    """
    missing = sorted({r.coordinate for r in MAPPING_TABLE} - set(trial.names))
    if missing:
        raise KeyError(f"{trial.source or 'trial'} lacks the coordinates {missing}")
    n = trial.n_rows
    q = np.zeros((n, J.NDOF))
    I = J.DOF_INDEX

    for r in MAPPING_TABLE:
        if r.method == "hinge":
            q[:, I[r.dof]] = r.sign * trial[r.coordinate] + r.offset_rad

    for joint, dofs in _OUR_BALL.items():
        r_ros = osim_to_ros(_osim_rotation(trial, joint))
        q[:, [I[d] for d in dofs]] = extract(r_ros, _axes(dofs))

    r_back = osim_to_ros(_osim_rotation(trial, "back"))
    w = rotation_log(r_back)
    # Shares of one rotation vector are rotations about one axis: they commute and compose back exactly.
    for level, share in zip(SPINE_LEVELS, SPINE_SHARES, strict=True):
        dofs = (f"{level}_LeftRightBend", f"{level}_ExtensionFlexion", f"{level}_RightLeftRotation")
        q[:, [I[d] for d in dofs]] = extract(rotation_exp(w * share), _axes(dofs))

    r_pelvis = _osim_rotation(trial, "ground_pelvis")
    p = np.stack([trial["pelvis_tx"], trial["pelvis_ty"], trial["pelvis_tz"]], axis=-1)
    mid_hip = p + r_pelvis @ hip_centre_offset_osim(hip_half_width_m)
    q[:, [I["GT1"], I["GT2"], I["GT3"]]] = mid_hip @ OSIM_TO_ROS.T

    tracked = np.ones(J.NDOF, dtype=bool)
    reason: dict[str, str] = {}
    for name in NO_COUNTERPART_DOFS:
        tracked[I[name]] = False
        q[:, I[name]] = 0.0
        reason[name] = "no counterpart in the Rajagopal model"
    for r in MAPPING_TABLE:
        if r.method == "hinge" and trial.is_constant(r.coordinate):
            tracked[I[r.dof]] = False
            q[:, I[r.dof]] = 0.0
            reason[r.dof] = f"{r.coordinate} is constant (locked in the IK)"
    return MappedMotion(time_s=trial.time_s, q=q, tracked=tracked, untracked_reason=reason, source=trial.source)
