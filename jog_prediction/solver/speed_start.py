"""A start for a straight stride at another speed, from a stored solution at a nearby one.

Another speed is another problem: the stride time, step length, footholds and time grid change, so neither the
stored point nor its multipliers fit the new NLP (solution_cache.py's loads-only start does not apply). What
carries over is the motion's shape over the stride: the stored solution's deviation from its own tracking
reference at the tracking quadrature's times. The spline has the same number of control points at every speed,
so those times lie at the same stride phases; the start is this speed's reference plus that deviation, fitted by
the spline with the stride's continuity (the same fit as the reference's initial guess).

From it the last stage runs alone, with the warm options and no multipliers (solver/ipopt.py ``MappedStart``):
the 2.2 m/s stride from the 2 m/s solution took 124 iterations (113 s) and passed the audit, against 554 (461 s)
for the staged solve from the reference (session 20; docs/formulation.md, "Speed (session 20)"); 1.8 m/s took 69
and passed; 2.4 m/s (+20 %), from 2 or 2.2 m/s, converged to motions that overload the right ankle's inversion and
fail the audit (session 21). A start that does not converge gives way to the staged solve, and one whose motion fails the audit to the solve from the reference (pipeline.predict), as a
cached start does. Only straight strides: on a curve the deviation of the pelvis's world position does not
follow the turn, and a step's problem depends on the other step's solution.
"""
from __future__ import annotations

import numpy as np

from ..formulation.stride import StrideProblem, periodic_fit


def mappable(problem: StrideProblem) -> bool:
    """Whether a start from another speed is defined for ``problem`` (a straight stride)."""
    return problem.boundary is None and problem.plan.turn == 0


def reference_deviation(problem: StrideProblem, x: np.ndarray) -> np.ndarray:
    """(n_track, 55): the motion of control points ``x`` minus the problem's tracking reference, at its tracking
    times (untracked DOFs, whose reference is 0: the motion itself)."""
    q = problem.basis.evaluate(problem.control_points(x[:problem.n_variables]), problem.tracking_times)[0]
    return q - problem.tracking_reference


def mapped_guess(problem: StrideProblem, deviation: np.ndarray) -> np.ndarray | None:
    """Control points for ``problem`` fitted to its reference plus ``deviation`` (another speed's, same phases),
    clipped into the joint limits like the reference's guess; None where the deviation has another layout (other
    control points or quadrature: other phases)."""
    deviation = np.asarray(deviation, dtype=float)
    if not mappable(problem) or deviation.shape != problem.tracking_reference.shape:
        return None
    P = periodic_fit(problem.basis, problem.tracking_times, problem.tracking_reference + deviation)
    return np.clip(P.T.reshape(-1), problem.lbx, problem.ubx)
