"""Inverse dynamics of a recorded sample with pinocchio, independently of the solver."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

WRENCH_FRAME = {"left": "l_sole", "right": "r_sole"}  # the frames the foot wrenches act on (model/builder.py)


def rnea_with_foot_wrenches(model, data, q, v, a, wrench_left, wrench_right) -> np.ndarray:
    """tau = RNEA(q, v, a) with the two recorded foot wrenches (world force and moment about the world origin)
    applied to their feet. ``data`` keeps the sample's kinematics and joint forces for the caller."""
    pin.forwardKinematics(model, data, q, v)
    pin.updateFramePlacements(model, data)
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    for side, W in (("left", wrench_left), ("right", wrench_right)):
        j = model.frames[model.getFrameId(WRENCH_FRAME[side])].parentJoint
        # the world wrench in the joint's local frame
        fext[j] = fext[j] + data.oMi[j].actInv(pin.Force(np.asarray(W[:3]), np.asarray(W[3:])))
    return pin.rnea(model, data, q, v, a, fext)
