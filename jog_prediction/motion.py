"""The predicted motion: what a solve produces and every consumer (bag, ROS topics, analysis) reads.

All arrays are sampled on one time grid (seconds from the start of the motion), SI units, REP-103 world
axes, DOFs in Table 3.1 order. Wrenches are world-frame: force in N and moment about the world origin in
N*m (the convention of the GRF topics). The root entries of ``tau`` (GT1..GR3) are the residual generalised
forces the ground reaction wrenches leave unbalanced: ~0 for a physically consistent motion.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class SolveStage:
    """One IPOPT run (stage 1: tracking only; stage 2: tracking + effort)."""

    name: str
    weights: dict[str, float]
    success: bool
    return_status: str
    iterations: int
    wall_time_s: float
    objective: float
    constraint_violation: float


@dataclass(frozen=True)
class SolveSummary:
    """How the motion was obtained; the JSON result/summary is built from this."""

    task_id: str
    success: bool
    message: str  # solver's reason on failure, "" on success
    objective_terms: dict[str, float]  # e.g. {"tracking": f1, "effort": f2}
    constraint_violation: float
    iterations: int
    wall_time_s: float
    stages: tuple[SolveStage, ...] = ()
    n_variables: int = 0
    n_constraints: int = 0
    extra: dict[str, Any] = field(default_factory=dict)  # gait plan numbers etc., JSON-serialisable


@dataclass(frozen=True)
class StrideTurn:
    """How one stride on a curved path (cw / ccw) ends: as it began, rotated about +z by
    ``heading_change_rad`` (2 theta turn, the stride's change of heading) about ``turn_centre_xy_m``.

    The continuity rows of the formulation and the audit's periodicity check both read the stride's end
    through this one rotation (docs/formulation.md, "Curved paths").
    """

    heading_change_rad: float
    turn_centre_xy_m: tuple[float, float]

    def rotation(self) -> np.ndarray:
        """(2, 2) rotation of the horizontal plane by the heading change."""
        c, s = math.cos(self.heading_change_rad), math.sin(self.heading_change_rad)
        return np.array([[c, -s], [s, c]])

    def end_point(self, xy: np.ndarray) -> np.ndarray:
        """Where a start point (x, y) lies at the stride's end: rotated about the turn centre."""
        c = np.asarray(self.turn_centre_xy_m, dtype=float)
        return c + self.rotation() @ (np.asarray(xy, dtype=float) - c)

    def to_dict(self) -> dict[str, Any]:
        return {"heading_change_rad": float(self.heading_change_rad),
                "turn_centre_xy_m": [float(x) for x in self.turn_centre_xy_m]}

    @classmethod
    def from_dict(cls, data: Any) -> "StrideTurn":
        c = data["turn_centre_xy_m"]
        return cls(float(data["heading_change_rad"]), (float(c[0]), float(c[1])))


class TimeGrid:
    """Duration and rate of anything with a ``time_s`` sample grid (a Motion, a motion read from a bag)."""

    time_s: np.ndarray

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def sample_rate_hz(self) -> float:
        return float((len(self.time_s) - 1) / self.duration_s) if len(self.time_s) > 1 else 0.0


@dataclass(frozen=True, eq=False)
class Motion(TimeGrid):
    """A whole predicted motion, sampled at a fixed rate."""

    task_id: str
    dof_names: tuple[str, ...]
    time_s: np.ndarray  # (n,)
    q: np.ndarray  # (n, 55) rad / m
    qd: np.ndarray  # (n, 55)
    qdd: np.ndarray  # (n, 55)
    tau: np.ndarray  # (n, 55) N*m / N, root entries = residual
    grf_left: np.ndarray  # (n, 6) world wrench on the left foot (force, moment about origin)
    grf_right: np.ndarray  # (n, 6)
    zmp: np.ndarray  # (n, 3) on the ground; nan where the total vertical force is ~0
    urdf: str  # the exact model solved (subject and loads included)
    body_weight_n: float  # subject's weight (GRFs are reported in multiples of it)
    summary: SolveSummary
    stride_turn: StrideTurn | None = None  # a curved path's end rotation; None: straight (ends equal)

    def __post_init__(self) -> None:
        n = len(self.time_s)
        nd = len(self.dof_names)
        for name, shape in (("q", (n, nd)), ("qd", (n, nd)), ("qdd", (n, nd)), ("tau", (n, nd)),
                            ("grf_left", (n, 6)), ("grf_right", (n, 6)), ("zmp", (n, 3))):
            arr = getattr(self, name)
            if arr.shape != shape:
                raise ValueError(f"Motion.{name} has shape {arr.shape}, expected {shape}")
