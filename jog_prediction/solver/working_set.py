"""A stage's working set: the bounded rows IPOPT sees, less the torque rows far inside their bounds at the start.

Why: the torque_static rows (|tau| <= (1 - margin) of the static limit) depend on every DOF of the chain through the
inverse dynamics, 91 Jacobian entries a row; at the unloaded stride's solution 2,357 of the last stage's 2,407 lie
more than 0.1 inside their bounds, and together they carry 219 k of its Jacobian's 747 k entries and their share
of every KKT factorisation (docs/formulation.md, "Speed (session 31)"). A row left out is checked at the stage's
solution: where every one holds there, that point is a KKT point of the whole problem as well (the rows left out
are inactive, their multipliers 0); where one is broken, the rows left out that lie within the margin there are
put back and the stage goes on from its primal-dual point. After ``MAX_ROUNDS`` such rounds every row is put back.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The blocks whose rows may be left out: the rows that weigh. The strength and effort-cap rows (5 and 1 Jacobian
# entries a row, on the lifted torques) cost little, and with them left out as well the load re-plan's solution
# broke them by 0.28 (session 30).
BLOCKS = ("torque_static",)
# rounds of putting rows back before every row is
MAX_ROUNDS = 2


def slack(g: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """How far each row lies inside its bounds (negative: outside), infinite for a row with none."""
    with np.errstate(invalid="ignore"):
        return np.minimum(np.where(np.isfinite(lb), g - lb, np.inf), np.where(np.isfinite(ub), ub - g, np.inf))


@dataclass(frozen=True)
class WorkingSet:
    """``rows``: the rows a stage bounds (indices into the full constraint vector, increasing); ``left_out``: those
    of them IPOPT does not see (a subset, increasing); ``rounds``: how often rows were put back."""

    rows: np.ndarray
    left_out: np.ndarray
    rounds: int = 0

    @property
    def kept(self) -> np.ndarray:
        return np.setdiff1d(self.rows, self.left_out, assume_unique=True)

    @classmethod
    def screen(cls, rows: np.ndarray, blocks: np.ndarray, g: np.ndarray, lb: np.ndarray, ub: np.ndarray,
               margin: float) -> "WorkingSet":
        """Leave out the rows of ``BLOCKS`` (``blocks``: each full row's block name) that lie more than ``margin``
        inside their bounds at the start's values ``g`` (full vector)."""
        rows = np.asarray(rows, dtype=np.int64)
        far = np.isin(blocks[rows], BLOCKS) & (slack(g[rows], lb[rows], ub[rows]) > margin)
        return cls(rows, rows[far])

    def broken(self, g: np.ndarray, lb: np.ndarray, ub: np.ndarray, tol: float) -> np.ndarray:
        """The rows left out that ``g`` (full vector, at a stage's solution) breaks by more than ``tol`` (the
        tolerance IPOPT holds the rows it sees to)."""
        lo = self.left_out
        return lo[slack(g[lo], lb[lo], ub[lo]) < -tol]

    def put_back(self, g: np.ndarray, lb: np.ndarray, ub: np.ndarray, margin: float) -> "WorkingSet":
        """The rows left out that lie within ``margin`` of their bounds at ``g`` (the broken ones among them) back
        in; after ``MAX_ROUNDS`` every row."""
        if self.rounds + 1 >= MAX_ROUNDS:
            return WorkingSet(self.rows, self.left_out[:0], self.rounds + 1)
        lo = self.left_out
        return WorkingSet(self.rows, lo[slack(g[lo], lb[lo], ub[lo]) > margin], self.rounds + 1)
