"""Synthetic joint motions shared by the tests that need a Motion without a solve."""
from __future__ import annotations

import numpy as np


def sine_joint_motion(n_dof: int, n_samples: int, rate_hz: float = 100.0):
    """(t, q, q', q'', tau): every DOF a 1.4 Hz sine with its own phase, exact derivatives."""
    t = np.arange(n_samples) / rate_hz
    k = np.arange(1, n_dof + 1)[None, :]
    w = 2 * np.pi * 1.4
    phase = 0.1 * k
    q = 0.3 * np.sin(w * t[:, None] + phase)
    qd = 0.3 * w * np.cos(w * t[:, None] + phase)
    qdd = -0.3 * w * w * np.sin(w * t[:, None] + phase)
    tau = 10.0 * np.cos(w * t[:, None] + 0.05 * k) + k
    return t, q, qd, qdd, tau
