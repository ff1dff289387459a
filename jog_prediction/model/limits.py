"""Joint angle limits, static torque limits and the dynamic strength model (thesis section 2.4, eqs. 2.7-2.10).

Everything here is in the DOF order and sign convention of :mod:`jog_prediction.model.joints`, in SI units
(radians, metres, N*m, rad/s). The numbers and their sources live in ``config/joint_limits.yaml``,
``config/torque_limits.yaml`` and ``config/strength.yaml``; this module validates and converts them.

Which torque constraint the formulation uses:

* DOFs listed in ``strength.yaml`` (spine, hip flexion/extension and ab/adduction, knee, elbow): the dynamic bound
  of eq. 2.8, ``StrengthModel.bounds(q, qd)``.
* Every other actuated DOF: eq. 2.9, ``tau^L <= tau <= tau^U``, posed as ``-1 <= scaled_static_torque <= 1``
  (an exact rewriting of eq. 2.9 with an O(1) constraint value). Eq. 2.10 as printed in the thesis is available
  as :func:`normalised_static_torque` but is not what the solver should bound, see its docstring.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from jog_prediction.model.joints import (
    ACTUATED_DOF_NAMES,
    DOF_INDEX,
    DOF_NAMES,
    DOFS,
    NDOF,
    ROOT_DOF_NAMES,
)
from jog_prediction.resources import config_path, read_parsed

try:  # CasADi is a hard dependency of the solver, but the limits are also useful without it
    import casadi as _ca
except ImportError:  # pragma: no cover - exercised only in environments without casadi
    _ca = None

__all__ = [
    "JointLimits",
    "TorqueLimits",
    "StrengthCurves",
    "StrengthModel",
    "load_joint_limits",
    "load_torque_limits",
    "load_strength_model",
    "check_strength_scale",
    "STRENGTH_SCALE_RANGE",
    "normalised_static_torque",
    "scaled_static_torque",
    "static_torque_bounds_satisfied",
]

_ANGLE_UNITS = {"deg": math.pi / 180.0, "rad": 1.0}
_TORQUE_UNITS = {"N*m", "N·m", "N m", "Nm"}
_LN2 = math.log(2.0)


# --------------------------------------------------------------------------------------------------------------
# boundary types
# --------------------------------------------------------------------------------------------------------------


def _frozen_array(values: Any, dtype: Any = float) -> np.ndarray:
    a = np.array(values, dtype=dtype)
    a.setflags(write=False)  # a frozen dataclass is only frozen if its arrays are too
    return a


@dataclass(frozen=True, eq=False)
class JointLimits:
    """Range of motion q^L <= q <= q^U (eq. 2.7) of all 55 DOFs, in ``joints.DOF_NAMES`` order.

    ``lower``/``upper`` are in radians for revolute DOFs and metres for GT1..GT3.
    """

    lower: np.ndarray
    upper: np.ndarray
    sources: tuple[str, ...]

    @property
    def dof_names(self) -> tuple[str, ...]:
        return DOF_NAMES

    def contains(self, q: Any, tol: float = 0.0) -> np.ndarray:
        """Whether each DOF of ``q`` (shape (..., 55)) lies within its range, widened by ``tol``."""
        q = np.asarray(q, dtype=float)
        return (q >= self.lower - tol) & (q <= self.upper + tol)


@dataclass(frozen=True, eq=False)
class TorqueLimits:
    """Static torque limits tau^L <= tau <= tau^U (eq. 2.9) of all 55 DOFs, N*m, ``joints.DOF_NAMES`` order.

    The root DOFs are unactuated (``actuated`` False): their entries are -inf / +inf, their generalised force is
    the residual that the ground reaction must cancel. ``abs_max`` is |tau|_max of eq. 2.4: the largest absolute
    value of all joint torque limits.
    """

    lower: np.ndarray
    upper: np.ndarray
    actuated: np.ndarray
    abs_max: float
    body_mass_kg: float
    reference_mass_kg: float
    scale: float  # the body-mass scaling of the file's reference values
    sources: tuple[str, ...]
    strength_scale: float = 1.0  # the subject's strength relative to a reference subject of this mass

    @property
    def dof_names(self) -> tuple[str, ...]:
        return DOF_NAMES

    @property
    def actuated_indices(self) -> np.ndarray:
        return np.flatnonzero(self.actuated)

    @property
    def effort_normaliser(self) -> float:
        """|tau|_max of the effort objective (eq. 2.4) for a subject of this mass at strength x 1: the thesis's
        normalisation with the body-mass scaling, but not the strength scale. A stronger subject's effort is then
        measured as the reference subject's is, and the objective's balance of tracking and effort (the stages'
        weights) does not move with the strength: with |tau|max x 2 the effort of the same torques fell 4x and a
        walk at 2 m/s took 2.15x the reference hip flexion strength (docs/model.md)."""
        return self.abs_max / self.strength_scale


@dataclass(frozen=True, eq=False)
class StrengthCurves:
    """Parameters of one torque direction for every strength DOF (arrays of equal length, SI units)."""

    tau_peak: np.ndarray       # N*m, > 0: the static limit's magnitude in this direction
    optimal_angle: np.ndarray  # rad
    half_width: np.ndarray     # rad, f_angle = 1/2 at optimal_angle +- half_width
    omega_max: np.ndarray      # rad/s, concentric velocity at which Hill's curve reaches 0
    curvature: np.ndarray      # Hill's a/T0
    eccentric_max: np.ndarray  # plateau of f_vel for fast lengthening, > 1
    sources: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class StrengthModel:
    """Dynamic strength tau^L(q, qd) <= tau <= tau^U(q, qd) (eq. 2.8) for a subset of the DOFs.

    ``tau_max = tau_peak * F(f_angle(q) * f_vel(x))`` for each direction, with the functions documented in
    ``config/strength.yaml``. ``tau_peak`` is taken from the static :class:`TorqueLimits` of the same subject,
    so at the optimal angle and zero velocity the dynamic bound equals the static one.
    """

    dof_indices: tuple[int, ...]
    dof_names: tuple[str, ...]
    positive: StrengthCurves
    negative: StrengthCurves
    floor_fraction: float
    floor_smoothing: float
    eccentric_smoothing_ratio: float
    body_mass_kg: float

    @property
    def size(self) -> int:
        return len(self.dof_indices)

    def bounds(self, q: Any, qd: Any, tau_peak: tuple[Any, Any] | None = None) -> tuple[Any, Any]:
        """(lower, upper) torque bounds of the strength DOFs, in ``dof_indices`` order.

        ``q``, ``qd``: full 55-DOF vectors. NumPy: shape (55,) or (n, 55) -> arrays (k,) or (n, k).
        CasADi (SX, MX or DM): 55 x 1 or 55 x n -> k x 1 or k x n expressions. lower < 0 < upper always.
        ``tau_peak``: (positive, negative) k x 1 CasADi expressions in place of the curves' peaks (the bounds are
        the peaks times shapes that do not depend on the subject), so that the peaks can be inputs.
        """
        if _is_casadi(q) or _is_casadi(qd):
            qs, qds = _rows(q, self.dof_indices), _rows(qd, self.dof_indices)
            ncol = qs.shape[1]
            par = lambda v: _ca.repmat(_ca.DM(v), 1, ncol)  # noqa: E731 - CasADi does not broadcast columns
            ops = _CASADI_OPS
        else:
            qs = np.asarray(q, dtype=float)[..., list(self.dof_indices)]
            qds = np.asarray(qd, dtype=float)[..., list(self.dof_indices)]
            par = lambda v: v  # noqa: E731
            ops = _NUMPY_OPS
        if tau_peak is not None and not (_is_casadi(q) or _is_casadi(qd)):
            raise TypeError("tau_peak expressions need CasADi q and qd")
        peaks = (None, None) if tau_peak is None else tuple(_ca.repmat(t, 1, ncol) for t in tau_peak)
        upper = self._direction(self.positive, qs, qds, par, ops, peaks[0])
        lower = -self._direction(self.negative, qs, -qds, par, ops, peaks[1])
        return lower, upper

    def scaled_torque(self, tau: Any, q: Any, qd: Any) -> Any:
        """(2 tau - (U + L)) / (U - L) for the strength DOFs: in [-1, 1] exactly when eq. 2.8 holds."""
        lower, upper = self.bounds(q, qd)
        if _is_casadi(tau) or _is_casadi(lower):
            t = _rows(tau, self.dof_indices)
        else:
            t = np.asarray(tau, dtype=float)[..., list(self.dof_indices)]
        return (2.0 * t - (upper + lower)) / (upper - lower)

    def casadi_function(self, name: str = "strength_bounds") -> Any:
        """``casadi.Function(name, [q(55), qd(55)], [lower(k), upper(k)])``, for ``.map`` over time nodes."""
        _require_casadi()
        q, qd = _ca.SX.sym("q", NDOF), _ca.SX.sym("qd", NDOF)
        lower, upper = self.bounds(q, qd)
        return _ca.Function(name, [q, qd], [lower, upper], ["q", "qd"], ["lower", "upper"])

    def _direction(self, c: StrengthCurves, qs: Any, x_vel: Any, par: Any, ops: Any, peak: Any = None) -> Any:
        # x_vel is the velocity that is concentric for this direction (qd for the positive, -qd for the negative).
        k = c.curvature
        cc = k * (c.eccentric_max - 1.0) / (c.eccentric_max + k)   # -s at infinite lengthening speed
        e = self.eccentric_smoothing_ratio * cc
        d = cc - e * e / (4.0 * cc)                                # smax(d, e) == cc, so s(0) == 0
        smax_d = 0.5 * (d + np.sqrt(d * d + e * e))  # same formula as s below: s(0) is 0 to the last bit
        m, df = self.floor_fraction, self.floor_smoothing
        f_one = m + 0.5 * ((1.0 - m) + math.sqrt((1.0 - m) ** 2 + df * df))

        z = (qs - par(c.optimal_angle)) / par(c.half_width)
        f_angle = ops.exp(-_LN2 * z * z)
        y = x_vel / par(c.omega_max) + par(d)
        s = 0.5 * (y + ops.sqrt(y * y + par(e * e))) - par(smax_d)
        f_vel = par(k * (1.0 + k)) / (par(k) + s) - par(k)
        g = f_angle * f_vel - m
        floor = (m + 0.5 * (g + ops.sqrt(g * g + df * df))) / f_one
        return (par(c.tau_peak) if peak is None else peak) * floor


class _Ops:
    def __init__(self, exp: Any, sqrt: Any) -> None:
        self.exp, self.sqrt = exp, sqrt


_NUMPY_OPS = _Ops(np.exp, np.sqrt)
_CASADI_OPS = _Ops(_ca.exp, _ca.sqrt) if _ca is not None else None


def _is_casadi(x: Any) -> bool:
    return _ca is not None and isinstance(x, (_ca.SX, _ca.MX, _ca.DM))


def _require_casadi() -> None:
    if _ca is None:  # pragma: no cover
        raise ImportError("casadi is required for symbolic evaluation of the limits")


def _rows(x: Any, indices: Any) -> Any:
    """Rows ``indices`` of a CasADi column vector/matrix (or of a NumPy vector, as a DM column)."""
    if not _is_casadi(x):
        x = _ca.DM(np.asarray(x, dtype=float).reshape(NDOF, -1))
    if x.shape[0] != NDOF:
        raise ValueError(f"expected {NDOF} rows (one per DOF), got shape {x.shape}")
    return x[[int(i) for i in indices], :]


# --------------------------------------------------------------------------------------------------------------
# static torque normalisations (eqs. 2.9, 2.10)
# --------------------------------------------------------------------------------------------------------------


def _actuated_static(tau: Any, limits: TorqueLimits) -> tuple[Any, Any, Any]:
    idx = limits.actuated_indices
    lo, up = limits.lower[idx], limits.upper[idx]
    if _is_casadi(tau):
        t = _rows(tau, idx)
        ncol = t.shape[1]
        return t, _ca.repmat(_ca.DM(lo), 1, ncol), _ca.repmat(_ca.DM(up), 1, ncol)
    return np.asarray(tau, dtype=float)[..., idx], lo, up


def normalised_static_torque(tau: Any, limits: TorqueLimits) -> Any:
    """Thesis eq. 2.10 exactly as printed: (tau - tau^L) / (tau^U - tau^L), for the 49 actuated DOFs.

    The thesis says this normalisation has minimum -1 and maximum +1 and bounds it to [-1, 1]. As printed it maps
    [tau^L, tau^U] onto [0, 1], not [-1, 1], so the bound [-1, 1] admits tau from tau^L - (tau^U - tau^L) up to
    tau^U: the lower side is looser than eq. 2.9 by a whole torque range. We implement the equation as printed for
    reference and comparison only; the formulation bounds :func:`scaled_static_torque` to [-1, 1] instead, which
    is eq. 2.9 exactly (the stated intent of eq. 2.10) with the same O(1) scaling.

    ``tau``: NumPy (..., 55) -> (..., 49); CasADi 55 x n -> 49 x n. Order: ``joints.ACTUATED_DOF_NAMES``.
    """
    t, lo, up = _actuated_static(tau, limits)
    return (t - lo) / (up - lo)


def scaled_static_torque(tau: Any, limits: TorqueLimits) -> Any:
    """(2 tau - (tau^U + tau^L)) / (tau^U - tau^L) for the 49 actuated DOFs: maps [tau^L, tau^U] onto [-1, 1].

    ``-1 <= scaled_static_torque(tau) <= 1`` is exactly eq. 2.9; this is the static torque constraint the
    solver uses. Shapes as in :func:`normalised_static_torque`.
    """
    t, lo, up = _actuated_static(tau, limits)
    return (2.0 * t - (up + lo)) / (up - lo)


def static_torque_bounds_satisfied(tau: Any, limits: TorqueLimits, tol: float = 0.0) -> np.ndarray:
    """Eq. 2.9, tau^L - tol <= tau <= tau^U + tol, per actuated DOF (NumPy; shape (..., 49))."""
    t, lo, up = _actuated_static(np.asarray(tau, dtype=float), limits)
    return (t >= lo - tol) & (t <= up + tol)


# --------------------------------------------------------------------------------------------------------------
# loading and validation
# --------------------------------------------------------------------------------------------------------------


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate mapping keys (PyYAML silently keeps the last one)."""


def _construct_unique_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    loader.flatten_mapping(node)
    seen: dict[Any, Any] = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark
            )
        seen[key] = loader.construct_object(value_node, deep=deep)
    return seen


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_unique_mapping)


def _read_yaml(path: Path) -> dict:
    try:
        data = read_parsed(path, lambda fh: yaml.load(fh, Loader=_UniqueKeyLoader), "strict yaml")  # noqa: S506
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping at the top level")
    return data


def _resolve(path: str | os.PathLike[str] | None, default_name: str) -> Path:
    return Path(path) if path is not None else config_path(default_name)


def _mapping(value: Any, where: str) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"{where}: expected a mapping, got {type(value).__name__}")
    return value


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _source(entry: dict, where: str) -> str:
    src = entry.get("source")
    if not isinstance(src, str) or not src.strip():
        raise ValueError(f"{where}: missing source (every value must say where it comes from)")
    return src.strip()


def _check_names(
    found: Any, expected: tuple[str, ...], path: Path, what: str, require_all: bool = True
) -> None:
    found = list(found)
    unknown = [n for n in found if n not in DOF_INDEX]
    if unknown:
        raise ValueError(f"{path}: unknown DOF(s) {', '.join(map(str, unknown))} (names must match joints.DOF_NAMES)")
    misplaced = [n for n in found if n not in expected]
    if misplaced:
        raise ValueError(f"{path}: DOF(s) {', '.join(misplaced)} do not belong in {what}")
    missing = [n for n in expected if n not in found]
    if missing and require_all:
        raise ValueError(f"{path}: missing DOF(s) {', '.join(missing)} in {what}")


STRENGTH_SCALE_RANGE = (0.25, 4.0)  # assumption: a quarter to four times the reference subject's strength


def check_strength_scale(strength_scale: Any) -> float:
    s = _number(strength_scale, "strength_scale")
    lo, hi = STRENGTH_SCALE_RANGE
    if not lo <= s <= hi:
        raise ValueError(f"strength_scale must be between {lo:g} and {hi:g}, got {s}")
    return s


def _check_body_mass(body_mass_kg: Any) -> float:
    m = _number(body_mass_kg, "body_mass_kg")
    if not 10.0 <= m <= 300.0:
        raise ValueError(f"body_mass_kg must be between 10 and 300 kg, got {m}")
    return m


def load_joint_limits(path: str | os.PathLike[str] | None = None) -> JointLimits:
    """Read ``config/joint_limits.yaml`` (or ``path``): all 55 DOFs, degrees and metres -> radians and metres."""
    path = _resolve(path, "joint_limits.yaml")
    data = _read_yaml(path)
    units = _mapping(data.get("units"), f"{path}: units")
    angle_unit, length_unit = units.get("angle"), units.get("length")
    if angle_unit not in _ANGLE_UNITS:
        raise ValueError(f"{path}: wrong units: angle must be one of {sorted(_ANGLE_UNITS)}, got {angle_unit!r}")
    if length_unit != "m":
        raise ValueError(f"{path}: wrong units: length must be 'm', got {length_unit!r}")
    to_rad = _ANGLE_UNITS[angle_unit]
    dofs = _mapping(data.get("dofs"), f"{path}: dofs")
    _check_names(dofs, DOF_NAMES, path, "the joint limits")

    lower, upper, sources = np.empty(NDOF), np.empty(NDOF), []
    for i, spec in enumerate(DOFS):
        where = f"{path}: {spec.name}"
        entry = _mapping(dofs[spec.name], where)
        lo, up = _number(entry.get("lower"), f"{where}.lower"), _number(entry.get("upper"), f"{where}.upper")
        if lo >= up:
            raise ValueError(f"{where}: lower ({lo}) must be < upper ({up})")
        factor = to_rad if spec.kind == "revolute" else 1.0
        lower[i], upper[i] = lo * factor, up * factor
        sources.append(_source(entry, where))
    return JointLimits(_frozen_array(lower), _frozen_array(upper), tuple(sources))


def load_torque_limits(body_mass_kg: float, path: str | os.PathLike[str] | None = None,
                       strength_scale: float = 1.0) -> TorqueLimits:
    """Read ``config/torque_limits.yaml`` (or ``path``) and scale it to a subject of ``body_mass_kg``.

    Scaling: tau = tau_ref * (body_mass_kg / reference mass) ** exponent * strength_scale, with the rule and
    exponent read from the file (body mass to the power 1 there, by geometric similarity; see the file).
    ``strength_scale`` (the task's ``subject.strength_scale``, 1 = the file's subject) makes the subject
    uniformly stronger or weaker than a reference subject of the same mass, every joint and direction alike.
    """
    mass = _check_body_mass(body_mass_kg)
    strength = check_strength_scale(strength_scale)
    path = _resolve(path, "torque_limits.yaml")
    data = _read_yaml(path)
    if data.get("units") not in _TORQUE_UNITS:
        raise ValueError(f"{path}: wrong units: expected N*m, got {data.get('units')!r}")
    ref = _mapping(data.get("reference_subject"), f"{path}: reference_subject")
    ref_mass = _number(ref.get("mass_kg"), f"{path}: reference_subject.mass_kg")
    if ref_mass <= 0:
        raise ValueError(f"{path}: reference_subject.mass_kg must be > 0")
    scaling = _mapping(data.get("scaling"), f"{path}: scaling")
    if scaling.get("rule") != "body_mass":
        raise ValueError(f"{path}: scaling.rule must be 'body_mass', got {scaling.get('rule')!r}")
    exponent = _number(scaling.get("exponent"), f"{path}: scaling.exponent")
    _source(scaling, f"{path}: scaling")
    unactuated = data.get("unactuated")
    if not isinstance(unactuated, list) or sorted(map(str, unactuated)) != sorted(ROOT_DOF_NAMES):
        raise ValueError(f"{path}: unactuated must list exactly the root DOFs {', '.join(ROOT_DOF_NAMES)}")
    dofs = _mapping(data.get("dofs"), f"{path}: dofs")
    _check_names(dofs, ACTUATED_DOF_NAMES, path, "the torque limits (the 49 actuated DOFs)")

    scale = (mass / ref_mass) ** exponent
    factor = scale * strength
    lower, upper = np.full(NDOF, -np.inf), np.full(NDOF, np.inf)
    actuated = np.zeros(NDOF, dtype=bool)
    sources = ["unactuated (root DOF)"] * NDOF
    for name in ACTUATED_DOF_NAMES:
        i, where = DOF_INDEX[name], f"{path}: {name}"
        entry = _mapping(dofs[name], where)
        lo, up = _number(entry.get("lower"), f"{where}.lower"), _number(entry.get("upper"), f"{where}.upper")
        if lo >= up:
            raise ValueError(f"{where}: lower ({lo}) must be < upper ({up})")
        if not lo < 0.0 < up:
            raise ValueError(f"{where}: lower must be < 0 and upper > 0 (a joint is strong in both directions)")
        lower[i], upper[i], actuated[i] = lo * factor, up * factor, True
        sources[i] = _source(entry, where)
    abs_max = float(max(np.abs(lower[actuated]).max(), np.abs(upper[actuated]).max()))
    return TorqueLimits(
        _frozen_array(lower), _frozen_array(upper), _frozen_array(actuated, bool), abs_max,
        mass, ref_mass, float(scale), tuple(sources), strength,
    )


_CURVE_KEYS = ("optimal_angle", "half_width", "omega_max", "curvature", "eccentric_max")


def load_strength_model(
    body_mass_kg: float,
    path: str | os.PathLike[str] | None = None,
    torque_limits: TorqueLimits | None = None,
) -> StrengthModel:
    """Read ``config/strength.yaml`` (or ``path``); peaks come from ``torque_limits`` (default: the config file
    scaled to ``body_mass_kg``), so they are the static limits of the same subject."""
    mass = _check_body_mass(body_mass_kg)
    if torque_limits is None:
        torque_limits = load_torque_limits(mass)
    elif not math.isclose(torque_limits.body_mass_kg, mass):
        raise ValueError(
            f"torque_limits are for {torque_limits.body_mass_kg} kg but body_mass_kg is {mass} kg"
        )
    path = _resolve(path, "strength.yaml")
    data = _read_yaml(path)
    units = _mapping(data.get("units"), f"{path}: units")
    angle_unit, velocity_unit = units.get("angle"), units.get("angular_velocity")
    if angle_unit not in _ANGLE_UNITS:
        raise ValueError(f"{path}: wrong units: angle must be one of {sorted(_ANGLE_UNITS)}, got {angle_unit!r}")
    if velocity_unit != "rad/s":
        raise ValueError(f"{path}: wrong units: angular_velocity must be 'rad/s', got {velocity_unit!r}")
    to_rad = _ANGLE_UNITS[angle_unit]
    shape = _mapping(data.get("shape"), f"{path}: shape")
    floor_fraction = _number(shape.get("floor_fraction"), f"{path}: shape.floor_fraction")
    floor_smoothing = _number(shape.get("floor_smoothing"), f"{path}: shape.floor_smoothing")
    ecc_ratio = _number(shape.get("eccentric_smoothing_ratio"), f"{path}: shape.eccentric_smoothing_ratio")
    if not 0.0 < floor_fraction < 1.0:
        raise ValueError(f"{path}: shape.floor_fraction must be in (0, 1)")
    if not 0.0 < floor_smoothing <= 0.5:
        raise ValueError(f"{path}: shape.floor_smoothing must be in (0, 0.5]")
    if not 0.0 < ecc_ratio < 2.0:  # d = c (1 - ratio^2 / 4) must stay > 0, i.e. s'(0) close to 1
        raise ValueError(f"{path}: shape.eccentric_smoothing_ratio must be in (0, 2)")
    dofs = _mapping(data.get("dofs"), f"{path}: dofs")
    names = list(dofs)
    if not names:
        raise ValueError(f"{path}: dofs is empty")
    _check_names(names, ACTUATED_DOF_NAMES, path, "the strength model (actuated DOFs only)", require_all=False)
    names.sort(key=DOF_INDEX.__getitem__)

    cols: dict[str, dict[str, list]] = {d: {k: [] for k in (*_CURVE_KEYS, "source")} for d in ("positive", "negative")}
    for name in names:
        entry = _mapping(dofs[name], f"{path}: {name}")
        for direction in ("positive", "negative"):
            where = f"{path}: {name}.{direction}"
            curve = _mapping(entry.get(direction), where)
            vals = {k: _number(curve.get(k), f"{where}.{k}") for k in _CURVE_KEYS}
            for k in ("half_width", "omega_max", "curvature"):
                if vals[k] <= 0:
                    raise ValueError(f"{where}.{k} must be > 0, got {vals[k]}")
            if vals["eccentric_max"] <= 1.0:
                raise ValueError(f"{where}.eccentric_max must be > 1 (eccentric strength exceeds isometric)")
            vals["optimal_angle"] *= to_rad
            vals["half_width"] *= to_rad
            for k in _CURVE_KEYS:
                cols[direction][k].append(vals[k])
            cols[direction]["source"].append(_source(curve, where))

    idx = [DOF_INDEX[n] for n in names]
    peaks = {"positive": torque_limits.upper[idx], "negative": -torque_limits.lower[idx]}
    curves = {
        d: StrengthCurves(
            tau_peak=_frozen_array(peaks[d]),
            **{k: _frozen_array(cols[d][k]) for k in _CURVE_KEYS},
            sources=tuple(cols[d]["source"]),
        )
        for d in ("positive", "negative")
    }
    return StrengthModel(
        tuple(idx), tuple(names), curves["positive"], curves["negative"],
        floor_fraction, floor_smoothing, ecc_ratio, mass,
    )
