"""Cubic B-spline parameterisation of the joint profiles (thesis ch. 2.2, eq. 2.1).

Each DOF i is q_i(t) = sum_j N_j(t) p_ij on 0 <= t <= T, with m + 1 control points p_i0..p_im (6 for the
one-step formulation, 9 for the one-stride formulation) on a fixed knot vector t_0..t_s. de Boor's
consistency condition s = m + p + 1 ties the number of knots (s + 1) to the number of control points and the
degree p. The knot vector here is clamped (open uniform): p + 1 knots at 0, p + 1 at T, the interior ones
evenly spaced, so q(0) = P[0] and q(T) = P[-1] and the boundary conditions of the formulation (continuity,
symmetry, eq. 2.13 / 3.16) act on the first and last control points directly.

Because q, q' and q'' are linear in the control points, the basis is handed out as dense matrices at
chosen time points: with P of shape (n_ctrl, n_dof),

    q(t_k) = B0[k] @ P,   q'(t_k) = B1[k] @ P,   q''(t_k) = B2[k] @ P   (derivatives in 1/s, 1/s^2).

With CasADi symbols use ``casadi.mtimes(casadi.DM(B0), P)``: numpy's ``@`` does not know CasADi types.

The basis functions are evaluated with the Cox-de Boor recursion and their derivatives with de Boor's
derivative formula (de Boor 2001, A Practical Guide to Splines, ch. IX-X); no scipy needed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

# Control points per DOF used by the thesis (ch. 2.2).
STEP_N_CTRL = 6
STRIDE_N_CTRL = 9


class Quadrature(NamedTuple):
    """Nodes and weights with  integral_0^T f(t) dt ~= sum_k weights[k] * f(times_s[k])."""

    times_s: np.ndarray
    weights: np.ndarray

    def integrate(self, values: np.ndarray) -> np.ndarray:
        """Integral of sampled values (first axis = the nodes); other axes are kept."""
        return np.tensordot(self.weights, np.asarray(values, dtype=float), axes=(0, 0))


def clamped_uniform_knots(n_ctrl: int, duration_s: float, degree: int = 3) -> tuple[float, ...]:
    """Open uniform knot vector on [0, duration_s]: s + 1 = n_ctrl + degree + 1 knots."""
    n_spans = n_ctrl - degree
    if n_spans < 1:
        raise ValueError(f"n_ctrl must be at least degree + 1 = {degree + 1}, got {n_ctrl}")
    interior = [duration_s * k / n_spans for k in range(1, n_spans)]
    return tuple([0.0] * (degree + 1) + interior + [float(duration_s)] * (degree + 1))


def _safe_ratio(num: float, den: float) -> float:
    # 0/0 := 0 is the usual convention: a basis of degree k-1 on an empty span contributes nothing.
    return 0.0 if den == 0.0 else num / den


@dataclass(frozen=True)
class BSplineBasis:
    """B-spline basis of one profile; the same basis is used for every DOF."""

    n_ctrl: int
    degree: int
    duration_s: float
    knots: tuple[float, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.degree, int) or self.degree < 1:
            raise ValueError(f"degree must be an integer >= 1, got {self.degree!r}")
        if not isinstance(self.n_ctrl, int) or self.n_ctrl < self.degree + 1:
            raise ValueError(f"n_ctrl must be an integer >= degree + 1 = {self.degree + 1}, got {self.n_ctrl!r}")
        if not (isinstance(self.duration_s, (int, float)) and math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ValueError(f"duration_s must be a finite number > 0, got {self.duration_s!r}")
        k = tuple(float(v) for v in self.knots)
        object.__setattr__(self, "knots", k)
        # de Boor's consistency condition: s = m + p + 1 with knots t_0..t_s and control points p_0..p_m.
        s, m, p = len(k) - 1, self.n_ctrl - 1, self.degree
        if s != m + p + 1:
            raise ValueError(f"knots: {len(k)} knots for {self.n_ctrl} control points of degree {p}; "
                             f"the consistency condition s = m + p + 1 needs {self.n_ctrl + p + 1}")
        if any(b < a for a, b in zip(k, k[1:])):
            raise ValueError("knots must be non-decreasing")
        if any(v != 0.0 for v in k[: p + 1]) or any(v != float(self.duration_s) for v in k[-(p + 1):]):
            raise ValueError(f"knots must be clamped: {p + 1} knots at 0 and {p + 1} at duration_s")
        for v in set(k[p + 1: -(p + 1)]):
            if not 0.0 < v < self.duration_s:
                raise ValueError(f"knots: interior knot {v} outside (0, duration_s)")
            if k.count(v) > p:
                raise ValueError(f"knots: interior knot {v} repeated more than degree = {p} times")

    @classmethod
    def clamped_uniform(cls, n_ctrl: int, duration_s: float, degree: int = 3) -> "BSplineBasis":
        return cls(n_ctrl, degree, float(duration_s), clamped_uniform_knots(n_ctrl, duration_s, degree))

    # ---- geometry of the knot vector ---------------------------------------------------------------
    @property
    def spans(self) -> tuple[tuple[float, float], ...]:
        """The knot spans of non-zero length, in order (n_ctrl - degree of them for simple knots)."""
        k = self.knots
        return tuple((a, b) for a, b in zip(k, k[1:]) if b > a)

    def greville_abscissae(self) -> np.ndarray:
        """Knot averages: one time per control point, where each basis function peaks roughly.

        Sampling at these satisfies the Schoenberg-Whitney condition, so a fit there is well posed.
        """
        k, p = np.asarray(self.knots), self.degree
        return np.array([k[j + 1: j + p + 1].mean() for j in range(self.n_ctrl)])

    # ---- evaluation --------------------------------------------------------------------------------
    def _times(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.ndim != 1:
            raise ValueError("t must be a scalar or a 1-D array of times")
        tol = 1e-9 * self.duration_s
        if np.any(~np.isfinite(t)) or np.any(t < -tol) or np.any(t > self.duration_s + tol):
            raise ValueError(f"t must lie within [0, duration_s = {self.duration_s}] s")
        return np.clip(t, 0.0, self.duration_s)

    def _basis(self, t: np.ndarray, degree: int, derivative: int) -> np.ndarray:
        """Derivative ``derivative`` of the degree-``degree`` basis on self.knots, shape (n_t, n_knots-degree-1)."""
        k = self.knots
        n = len(k) - degree - 1
        if derivative > degree:
            return np.zeros((t.size, n))
        if derivative == 0:
            # Degree 0: indicator of the half-open span [k_i, k_{i+1}); t = T belongs to the last non-empty
            # span, otherwise every basis would vanish at the right end.
            N = np.zeros((t.size, len(k) - 1))
            for i in range(len(k) - 1):
                if k[i + 1] > k[i]:
                    N[:, i] = (k[i] <= t) & (t < k[i + 1])
            last = max(i for i in range(len(k) - 1) if k[i + 1] > k[i])
            N[t >= k[last + 1], last] = 1.0
            for d in range(1, degree + 1):
                M = np.zeros((t.size, len(k) - d - 1))
                for i in range(len(k) - d - 1):
                    a = _safe_ratio(1.0, k[i + d] - k[i])
                    b = _safe_ratio(1.0, k[i + d + 1] - k[i + 1])
                    M[:, i] = a * (t - k[i]) * N[:, i] + b * (k[i + d + 1] - t) * N[:, i + 1]
                N = M
            return N
        # de Boor: N'_{i,p} = p/(k_{i+p}-k_i) N_{i,p-1} - p/(k_{i+p+1}-k_{i+1}) N_{i+1,p-1}, applied recursively.
        lower = self._basis(t, degree - 1, derivative - 1)
        p = degree
        D = np.zeros((t.size, n))
        for i in range(n):
            D[:, i] = (_safe_ratio(p, k[i + p] - k[i]) * lower[:, i]
                       - _safe_ratio(p, k[i + p + 1] - k[i + 1]) * lower[:, i + 1])
        return D

    def basis(self, t, derivative: int = 0) -> np.ndarray:
        """d^derivative N_j / dt^derivative at the times t, shape (n_times, n_ctrl)."""
        if not isinstance(derivative, int) or derivative < 0:
            raise ValueError(f"derivative must be an integer >= 0, got {derivative!r}")
        return self._basis(self._times(t), self.degree, derivative)

    def interior_knots(self) -> np.ndarray:
        """The distinct knots strictly inside (0, T): where q'' has its kinks."""
        k = np.unique(np.asarray(self.knots, dtype=float))
        return k[(k > k[0]) & (k < k[-1])]

    def matrices(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(B0, B1, B2): values and 1st and 2nd time derivatives of the basis, each (n_times, n_ctrl)."""
        tt = self._times(t)
        return tuple(self._basis(tt, self.degree, d) for d in range(3))  # type: ignore[return-value]

    def evaluate(self, P: np.ndarray, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q', q'') at the times t for control points P (n_ctrl,) or (n_ctrl, n_dof)."""
        P = np.asarray(P, dtype=float)
        if P.shape[0] != self.n_ctrl:
            raise ValueError(f"P must have n_ctrl = {self.n_ctrl} rows, got shape {P.shape}")
        B0, B1, B2 = self.matrices(t)
        return B0 @ P, B1 @ P, B2 @ P

    # ---- fitting and integration ---------------------------------------------------------------
    def fit(self, t, y) -> np.ndarray:
        """Least-squares control points for samples y(t): shape (n_ctrl,) or (n_ctrl, n_dof) like y.

        The initial guess of the optimisation comes from fitting the reference motion this way; a spline of
        this basis (e.g. any polynomial up to the degree) is reproduced exactly.
        """
        tt = self._times(t)
        y = np.asarray(y, dtype=float)
        if y.shape[0] != tt.size:
            raise ValueError(f"y must have one row per time ({tt.size}), got shape {y.shape}")
        if not np.all(np.isfinite(y)):
            raise ValueError("y must be finite")
        B0 = self._basis(tt, self.degree, 0)
        P, _, rank, _ = np.linalg.lstsq(B0, y, rcond=None)
        if rank < self.n_ctrl:
            # Schoenberg-Whitney: some basis function has too few samples under its support.
            raise ValueError(f"t: the {tt.size} sample times leave {self.n_ctrl - rank} control points "
                             "undetermined; sample every knot span (e.g. at greville_abscissae())")
        return P

    def quadrature(self, n_per_span: int = 3, rule: str = "gauss") -> Quadrature:
        """Nodes and weights for integrals over [0, T], applied span by span.

        ``rule="gauss"``: Gauss-Legendre with n_per_span nodes in each knot span, exact for piecewise
        polynomials of degree <= 2 n_per_span - 1 (the squared tracking error of a cubic is degree 6: 4 nodes).
        ``rule="simpson"``: composite Simpson with n_per_span (even) sub-intervals per span, nodes at the span
        ends included, exact up to degree 3; useful when the integrand is only known on a grid with the knots.
        """
        if not isinstance(n_per_span, int) or n_per_span < 1:
            raise ValueError(f"n_per_span must be an integer >= 1, got {n_per_span!r}")
        times: list[np.ndarray] = []
        weights: list[np.ndarray] = []
        if rule == "gauss":
            x, w = np.polynomial.legendre.leggauss(n_per_span)
            for a, b in self.spans:
                h = 0.5 * (b - a)
                times.append(a + h * (x + 1.0))
                weights.append(h * w)
            return Quadrature(np.concatenate(times), np.concatenate(weights))
        if rule == "simpson":
            if n_per_span % 2:
                raise ValueError(f"n_per_span must be even for Simpson's rule, got {n_per_span}")
            acc: dict[float, float] = {}
            for a, b in self.spans:
                h = (b - a) / n_per_span
                w = np.ones(n_per_span + 1)
                w[1:-1:2], w[2:-1:2] = 4.0, 2.0
                for j in range(n_per_span + 1):
                    tj = b if j == n_per_span else a + j * h  # shared span ends must be the same float
                    acc[tj] = acc.get(tj, 0.0) + w[j] * h / 3.0
            ts = np.array(sorted(acc))
            return Quadrature(ts, np.array([acc[v] for v in ts]))
        raise ValueError(f"rule must be 'gauss' or 'simpson', got {rule!r}")


def stride_basis(duration_s: float) -> BSplineBasis:
    """The thesis's one-stride basis: 9 control points per DOF."""
    return BSplineBasis.clamped_uniform(STRIDE_N_CTRL, duration_s)


def step_basis(duration_s: float) -> BSplineBasis:
    """The thesis's one-step basis: 6 control points per DOF."""
    return BSplineBasis.clamped_uniform(STEP_N_CTRL, duration_s)
