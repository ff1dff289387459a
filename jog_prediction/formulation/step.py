"""The one-step formulation's boundary conditions (thesis ch. 3): how a step's ends are tied to each other
(the left step) or to the step before it (the right step), and the left step's position-symmetry objective.

A step runs from one foot's strike to the other's, T = L / v. The left step is solved first:
- eq. 3.9: its velocities and accelerations at T are those at 0 mirrored left <-> right (Table 3.1: 1 keeps the
  value, -1 mirrors it; ``model.joints.mirror_matrix``) for every DOF but GT1 (Table 3.1: 0) and the arms and
  shoulders (clavicles, shoulders, elbows, wrists: "excluded to maintain asymmetry in the arm motion");
- eq. 3.4: f3 = sum (q_L(0) - q_R(T))^2 over the same DOFs, the positions' symmetry as an objective term, since
  the task (a load in the left hand) is not symmetric.
The right step follows (eq. 3.16): it starts at the left step's end posture and ends at its start posture, so
that the two joined are one stride that repeats. Eq. 3.16 ties positions only, and so do these rows: the
joined stride's velocities change abruptly where the steps meet (the result's
``junction_velocity_jump`` reports by how much). Tying the velocities too made the right step infeasible: a step's clamped spline puts its
second control point at q + q' dt / 3, and with the left step's end velocities that point lay outside the
joint limits for 11 DOFs (arms, which eq. 3.9 leaves free, but also the right knee and the lower spine's
bending), so the right step's kinematic stage stopped at "Infeasible_Problem_Detected". The thesis solves the
steps one after the other; a joint solve of both would be a stride (ch. 4).

Mirroring is about the path's line through the start along the heading h (the marker's direction): the
pelvis's lateral offset d = -sin h GT1 + cos h GT2 changes sign, and the yaw GR1 becomes 2 h - GR1. On the
thesis's +x heading these are Table 3.1's GT2 and GR1 rows exactly.

Every row here is linear in the control points: ``A x = b`` (or within bounds) with x the NLP's control-point
vector (each DOF's n control points contiguous, as ``StrideProblem.control_points`` reads them).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..model.joints import DOF_INDEX, DOF_NAMES, NDOF, mirror_matrix
from .bspline import BSplineBasis
from .settings import FormulationSettings

_ARM_PARTS = ("Clavicle", "Shoulder", "Elbow", "Wrist")


def symmetry_dofs() -> tuple[int, ...]:
    """The DOFs eq. 3.4 and eq. 3.9 apply to: Table 3.1's +-1 entries, i.e. all but GT1 and the arms and
    shoulders (thesis sec. 3.1.4-3.1.5)."""
    return tuple(i for i, name in enumerate(DOF_NAMES)
                 if name != "GT1" and not any(part in name for part in _ARM_PARTS))


@dataclass(frozen=True)
class StepBoundary:
    """Which step a problem is and, for the right step, the left step's end postures it is joined to.

    ``left_start_q`` and ``left_end_q``: (55,) q of the solved left step at t = 0 and t = T.
    """

    step: str  # "left" | "right"
    left_start_q: np.ndarray | None = None
    left_end_q: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.step not in ("left", "right"):
            raise ValueError(f"step must be 'left' or 'right', got {self.step!r}")
        if self.step == "right":
            for name in ("left_start_q", "left_end_q"):
                value = getattr(self, name)
                if value is None or np.shape(value) != (NDOF,):
                    raise ValueError(f"the right step needs {name}, the left step's ({NDOF},) posture")

    def key(self) -> bytes:
        """The numbers that make two boundaries equal (for the solution cache's key)."""
        parts = [self.step.encode()]
        for arr in (self.left_start_q, self.left_end_q):
            if arr is not None:
                parts.append(np.ascontiguousarray(arr, dtype=float).tobytes())
        return b"\0".join(parts)


def _end_values(basis: BSplineBasis, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Basis rows of the ``order``-th derivative at t = 0 and t = T: (n,), (n,)."""
    E = basis.matrices(np.array([0.0, basis.duration_s]))[order]
    return np.asarray(E[0], dtype=float), np.asarray(E[1], dtype=float)


def mirror_rows(basis: BSplineBasis, heading_rad: float, order: int,
                dofs: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(A, b), one row per DOF of ``dofs``: A x - b = q^(order)(T) - mirror(q^(order)(0)) for that DOF, with the
    mirror of Table 3.1 about the path's line (module docstring). A: (len(dofs), 55 n)."""
    n = basis.n_ctrl
    e0, eT = _end_values(basis, order)
    S = mirror_matrix()
    i1, i2, iy = DOF_INDEX["GT1"], DOF_INDEX["GT2"], DOF_INDEX["GR1"]
    sh, ch = math.sin(heading_rad), math.cos(heading_rad)
    A = np.zeros((len(dofs), NDOF, n))
    b = np.zeros(len(dofs))
    for r, i in enumerate(dofs):
        if i == i2:  # the lateral offset from the path's line changes sign: d(T) + d(0) = 0
            A[r, i1] = -sh * (eT + e0)
            A[r, i2] = ch * (eT + e0)
        elif i == iy:  # the yaw about the heading changes sign: GR1(T) + GR1(0) = 2 h
            A[r, iy] = eT + e0
            b[r] = 2.0 * heading_rad if order == 0 else 0.0
        else:
            A[r, i] += eT
            for j in np.flatnonzero(S[i]):
                A[r, j] -= S[i, j] * e0
    return A.reshape(len(dofs), NDOF * n), b


def symmetry_objective(basis: BSplineBasis, heading_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, b) of eq. 3.4: f3 = ||A x - b||^2 = sum over ``symmetry_dofs`` of (q(T) - mirror(q(0)))^2."""
    return mirror_rows(basis, heading_rad, 0, symmetry_dofs())


def left_step_rows(basis: BSplineBasis, heading_rad: float,
                   acceleration_epsilon: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, lb, ub) of eq. 3.9: velocities mirrored exactly, accelerations mirrored within +-epsilon (0: the
    thesis's equality)."""
    dofs = symmetry_dofs()
    Av, bv = mirror_rows(basis, heading_rad, 1, dofs)
    Aa, ba = mirror_rows(basis, heading_rad, 2, dofs)
    eps = float(acceleration_epsilon)
    return (np.vstack([Av, Aa]), np.concatenate([bv, ba - eps]), np.concatenate([bv, ba + eps]))


def right_step_rows(basis: BSplineBasis, heading_rad: float, boundary: StepBoundary,
                    end_tolerance: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, lb, ub) joining the right step to the left one (eq. 3.16): q at 0 equals the left step's at T, and at T
    the left step's at 0, but GT1 at T (free, as in Table 3.1 / eq. 4.8: the stride moves on) and GT2 at T,
    whose lateral offset from the path is what returns. ``end_tolerance``: the end posture within +- this
    (rad or m) of the left step's start; the start is exact (it is the same instant as the left step's end)."""
    n = basis.n_ctrl
    i1, i2 = DOF_INDEX["GT1"], DOF_INDEX["GT2"]
    e0, eT = _end_values(basis, 0)
    start = np.zeros((NDOF, NDOF, n))
    start[np.arange(NDOF), np.arange(NDOF)] = e0
    end = np.zeros((NDOF, NDOF, n))
    end[np.arange(NDOF), np.arange(NDOF)] = eT
    target = np.array(boundary.left_start_q, dtype=float)
    # the lateral offset d = -sin h GT1 + cos h GT2 in GT2's row; GT1's row dropped
    sh, ch = math.sin(heading_rad), math.cos(heading_rad)
    end[i2, i1], end[i2, i2] = -sh * eT, ch * eT
    target[i2] = -sh * target[i1] + ch * target[i2]
    keep = np.arange(NDOF) != i1
    A = np.vstack([start.reshape(NDOF, -1), end.reshape(NDOF, -1)[keep]])
    mid = np.concatenate([boundary.left_end_q, target[keep]])
    slack = np.concatenate([np.zeros(NDOF), np.full(NDOF - 1, float(end_tolerance))])
    return A, mid - slack, mid + slack


def boundary_rows(basis: BSplineBasis, heading_rad: float, boundary: StepBoundary,
                  settings: FormulationSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The step's linear rows on its control points (the stride's continuity rows' counterpart): the left
    step's accelerations within ``settings.step_acceleration_epsilon`` (eq. 3.9)."""
    if boundary.step == "left":
        return left_step_rows(basis, heading_rad, settings.step_acceleration_epsilon)
    return right_step_rows(basis, heading_rad, boundary, settings.step_end_tolerance)


def constrained_fit(basis: BSplineBasis, t: np.ndarray, y: np.ndarray, A: np.ndarray,
                    b: np.ndarray) -> np.ndarray:
    """Least-squares control points (n, 55) for y(t) (n_t, 55) subject to A x = b (x as in the module docstring):
    the step's initial guess, which meets its boundary rows (as equalities) before the clip into the limits."""
    n = basis.n_ctrl
    B = basis.matrices(np.asarray(t, dtype=float))[0]
    H = np.kron(np.eye(NDOF), B.T @ B)
    g = (B.T @ np.asarray(y, dtype=float)).T.reshape(-1)  # DOF-major, like x
    m = A.shape[0]
    K = np.block([[H, A.T], [A, np.zeros((m, m))]])
    sol = np.linalg.lstsq(K, np.concatenate([g, b]), rcond=None)[0]
    return sol[:NDOF * n].reshape(NDOF, n).T


def per_step(count_per_stride: int, spans: bool = False) -> int:
    """A stride's count of control points (``spans``: n - 3 knot spans) or of time nodes (n - 1 intervals) for
    one step at the same spacing: the thesis's 9 control points per stride are its 6 per step (sec. 3.1)."""
    k = 3 if spans else 1
    return int(math.ceil((int(count_per_stride) - k) / 2.0)) + k


def step_settings(settings: FormulationSettings, step: str) -> FormulationSettings:
    """The settings of one step: its control points and nodes at the stride's spacing (``per_step``) and its
    own stages (config/solver.yaml ``step``), named after the step so that progress says which is running."""
    stages = settings.step_left_stages if step == "left" else settings.step_right_stages
    if not stages:
        raise ValueError(f"config/solver.yaml: step.{step}_stages lists no stages")
    stages = tuple(dataclasses.replace(st, name=f"{step} step {st.name}",
                                       nodes=None if st.nodes is None else per_step(st.nodes)) for st in stages)
    return dataclasses.replace(settings, control_points=per_step(settings.control_points, spans=True),
                               nodes=per_step(settings.nodes), stages=stages, **dict(settings.step_formulation))


def end_states(basis: BSplineBasis, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(3, 55) q, q', q'' at t = 0 and at t = T of control points P (n, 55): a solved step's ends (the right step
    is joined to the left step's postures; the velocities measure the jump where they meet)."""
    q, qd, qdd = basis.evaluate(P, np.array([0.0, basis.duration_s]))
    return np.stack([q[0], qd[0], qdd[0]]), np.stack([q[1], qd[1], qdd[1]])


def mirror_posture(q: np.ndarray, heading_rad: float, shift_m: float) -> np.ndarray:
    """q (..., 55) mirrored left <-> right about the path's line (Table 3.1, the module docstring) and moved
    ``shift_m`` along it: the left step's motion mirrored and moved one step on is where the right step would be
    if the task were symmetric, its initial guess (from the reference instead, the right step's kinematic and
    ground stages took 295 and 543 iterations against the left step's 46 and 205)."""
    q = np.asarray(q, dtype=float)
    out = q @ mirror_matrix().T
    i1, i2, iy = DOF_INDEX["GT1"], DOF_INDEX["GT2"], DOF_INDEX["GR1"]
    c, s = math.cos(2.0 * heading_rad), math.sin(2.0 * heading_rad)
    x, y = q[..., i1], q[..., i2]
    out[..., i1] = c * x + s * y + shift_m * math.cos(heading_rad)
    out[..., i2] = s * x - c * y + shift_m * math.sin(heading_rad)
    out[..., iy] = 2.0 * heading_rad - q[..., iy]
    return out
