"""URDF export of the exact model solved (subject and loads included).

Every moving link carries the inertia the pinocchio model has; loads, soles and contact points are links on
fixed joints, which pinocchio's URDF parser merges back into their parent body, so loading the file gives
the same dynamics (tested). Joint frames are parallel to their parents at q = 0, so every origin has rpy 0.
"""
from __future__ import annotations

from typing import TYPE_CHECKING
from xml.sax.saxutils import quoteattr

import numpy as np

from . import joints as J

if TYPE_CHECKING:
    from .builder import HumanModel


def _f(x: float) -> str:
    return repr(float(x))  # shortest exact round-trip representation


def _vec(v: np.ndarray) -> str:
    return " ".join(_f(x) for x in v)


def _inertial(inertia) -> str:
    if inertia.mass <= 0.0:
        return ""
    I = inertia.inertia
    return (
        "    <inertial>\n"
        f"      <origin xyz={quoteattr(_vec(inertia.lever))} rpy=\"0 0 0\"/>\n"
        f"      <mass value={quoteattr(_f(inertia.mass))}/>\n"
        f"      <inertia ixx={quoteattr(_f(I[0, 0]))} ixy={quoteattr(_f(I[0, 1]))} ixz={quoteattr(_f(I[0, 2]))}"
        f" iyy={quoteattr(_f(I[1, 1]))} iyz={quoteattr(_f(I[1, 2]))} izz={quoteattr(_f(I[2, 2]))}/>\n"
        "    </inertial>\n"
    )


def model_to_urdf(human: "HumanModel") -> str:
    m = human.model
    s = human.subject
    out = [
        '<?xml version="1.0"?>',
        f"<!-- jog_prediction 55-DOF human: stature {s.stature_m} m, mass {s.mass_kg} kg, {s.sex};"
        + ("" if s.strength_scale == 1.0 else f" strength x {s.strength_scale} (effort limits included);") +
        f" backpack {human.loads.backpack_kg} kg, left hand {human.loads.left_hand_kg} kg."
        " Axes REP-103 (x forward, y left, z up). -->",
        '<robot name="jog_human">',
        '  <link name="world"/>',
    ]
    for link in human._links:
        out.append(f"  <link name={quoteattr(link.name)}>\n{_inertial(link.inertia)}  </link>")
    for link in human._links:
        if link.joint is None:
            out.append(
                f"  <joint name={quoteattr(link.name + '_joint')} type=\"fixed\">\n"
                f"    <parent link={quoteattr(link.parent_link)}/>\n    <child link={quoteattr(link.name)}/>\n"
                f"    <origin xyz={quoteattr(_vec(link.placement.translation))} rpy=\"0 0 0\"/>\n  </joint>"
            )
            continue
        i = J.DOF_INDEX[link.joint]
        spec = J.DOFS[i]
        jid = i + 1
        out.append(
            f"  <joint name={quoteattr(spec.name)} type=\"{spec.kind}\">\n"
            f"    <parent link={quoteattr(link.parent_link)}/>\n    <child link={quoteattr(link.name)}/>\n"
            f"    <origin xyz={quoteattr(_vec(m.jointPlacements[jid].translation))} rpy=\"0 0 0\"/>\n"
            f"    <axis xyz={quoteattr(_vec(spec.axis_array))}/>\n"
            f"    <limit lower={quoteattr(_f(m.lowerPositionLimit[i]))} upper={quoteattr(_f(m.upperPositionLimit[i]))}"
            f" effort={quoteattr(_f(m.effortLimit[i]))} velocity={quoteattr(_f(m.velocityLimit[i]))}/>\n  </joint>"
        )
    out.append("</robot>\n")
    return "\n".join(out)
