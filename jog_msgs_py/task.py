"""The task request of the planner: a typed, validated schema with its JSON codec, ``--set`` overrides and
loading from a file or an inline string (interfaces.md, "Task request").

A task travels as JSON in a ``std_msgs/String`` on ``/jog_planner/task``. Every field is optional except
``id``; the defaults reproduce the thesis's straight one-stride jog (thesis ch. 4: gait "jog", formulation
"stride", path "straight", 2 m/s, Bruderlin-Calvert step length, SANTOS: 816.78 N = 83.26 kg, no load).
``schema_table()`` lists every field with its type, default, range and source; config/tasks/straight_stride.yaml
spells the default task out.

Limits are not invented here: speed (per gait), skill level, stature and step length (as fractions of stature)
come from config/gait.yaml through the gait plan's own loader; defaults of the solver block from
config/solver.yaml; the subject defaults from config/model_geometry.yaml ``reference``; the id rule is the bag
writer's ``validate_bag_id``. The subject mass (10..300 kg, ``model/anthropometry.py``), the strength scale
(0.25..4, ``model/limits.py``) and the load masses (0..100 kg, ``model/builder.py`` ``Loads``) are mirrored,
because importing the model would import pinocchio; test/test_task_schema.py checks that they agree. The few
ranges that are the schema's own (marker, radius, solver block) are marked "assumption" in ``schema_table()``.

Note on loads: the thesis's SANTOS jogs with a gun in his left hand (sec. 3.1, 4.1, 5.1) whose mass the thesis
does not state, so ``loads.left_hand_kg`` defaults to 0 (no hand load) and the default task is the unloaded
jog; give the mass explicitly to model a carried object.

Validation is strict: unknown fields at any level, duplicate keys, wrong types (a bool is not a number; an int
is accepted for a float, not a float for an int), NaN / infinity (JSON's ``NaN`` / ``Infinity`` literals
included), out-of-range values and messages over 64 KiB raise :class:`TaskValidationError`, whose ``field`` is
the dotted path of the offending field (``"subject.mass_kg"``) or ``"<message>"`` when the input cannot be
parsed into an object at all, and whose ``str`` is ``"<field>: <message>"``.

This module imports neither rclpy nor any message package (the core and the command-line tools use it);
``JogTask.to_msg`` imports ``std_msgs`` only when called. jog_prediction modules (the gait configuration, the
bag id rule) are imported lazily, on first use, so that importing ``jog_msgs_py`` never creates an import cycle
with the core.
"""
from __future__ import annotations

import json
import math
import numbers
import os
import re
from dataclasses import MISSING, dataclass, field, fields
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import yaml

MAX_MESSAGE_BYTES = 64 * 1024  # a task (or any JSON message of this package) larger than this is refused
MESSAGE_FIELD = "<message>"  # the "field" of an error about the message as a whole (unparseable, too large)
OVERRIDE_FIELD = "--set"  # the "field" of a malformed override (no key=value)

# Mirrored from jog_prediction/model (importing it would import pinocchio); the tests check they agree.
SEXES = ("male", "female")  # model/anthropometry.py Sex
MASS_RANGE_KG = (10.0, 300.0)  # model/anthropometry.py segment_table
LOAD_RANGE_KG = (0.0, 100.0)  # model/builder.py Loads
STRENGTH_SCALE_RANGE = (0.25, 4.0)  # model/limits.py STRENGTH_SCALE_RANGE
# The schema's own ranges (assumptions, documented in schema_table()).
MARKER_ABS_MAX_M = 1000.0
RADIUS_RANGE_M = (0.5, 100.0)
MAX_TIME_RANGE_S = (0.0, 86400.0)  # (exclusive, inclusive]
TOLERANCE_RANGE = (1e-12, 1e-3)
CONTROL_POINTS_RANGE = (6, 20)
NODES_RANGE = (5, 200)
CURVED_PATHS = ("cw", "ccw")
_SKILL_TOL = 1e-12  # the gait plan's tolerance on the skill level bounds
_MIN_MARKER_DISTANCE_M = 1e-6  # the gait plan's "marker at the start point" threshold
_MAX_TEXT = 64  # enum-like strings and ids are short; longer ones are shown truncated in messages


# ---- errors ----------------------------------------------------------------------------------------------
class SchemaError(ValueError):
    """A message of this package that does not follow its schema.

    ``field``: dotted path of the offending field (never empty; ``"<message>"`` for the whole message),
    ``message``: what is wrong, ``task_id``: the task's id when it could be read (else None), so that a
    rejection can still be addressed to the sender.
    """

    def __init__(self, field: str, message: str, task_id: str | None = None) -> None:
        self.field = field or MESSAGE_FIELD
        self.message = message
        self.task_id = task_id
        super().__init__(f"{self.field}: {message}")

    def prefixed(self, prefix: str) -> "SchemaError":
        if not prefix:
            return self
        inner = "" if self.field == MESSAGE_FIELD else self.field
        return type(self)(f"{prefix}.{inner}" if inner else prefix, self.message, self.task_id)

    def __reduce__(self):
        return (type(self), (self.field, self.message, self.task_id))


class TaskValidationError(SchemaError):
    """A task request that is malformed, of the wrong type or out of range (see the module doc)."""


# ---- describing values in messages ------------------------------------------------------------------------
class _NonFinite:
    """What a JSON ``NaN`` / ``Infinity`` / ``-Infinity`` literal decodes to: kept as a marker so that the
    error names the field it was given for (json.loads would otherwise accept it as a float)."""

    __slots__ = ("literal",)

    def __init__(self, literal: str) -> None:
        self.literal = literal

    def __repr__(self) -> str:
        return self.literal


class _Obj(dict):
    """A decoded JSON/YAML object that remembers the keys it had more than once."""

    __slots__ = ("duplicates",)


def _json_pairs(pairs: list[tuple[Any, Any]]) -> _Obj:
    out = _Obj()
    dups = []
    for k, v in pairs:
        if k in out:
            dups.append(k)
        out[k] = v
    out.duplicates = tuple(dups)
    return out


def _truncate(text: str, n: int = _MAX_TEXT) -> str:
    return text if len(text) <= n else text[:n] + f"... ({len(text)} characters)"


def _describe(v: Any) -> str:
    """A short, safe rendering of a value for an error message (never recursive, never huge)."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true (a boolean)" if v else "false (a boolean)"
    if isinstance(v, _NonFinite):
        return v.literal
    if isinstance(v, numbers.Integral):
        v = int(v)
        if v.bit_length() > 100:  # str() of a huge int is slow, or refused beyond 4300 digits
            return f"an integer of about {int(v.bit_length() * 0.30103) + 1} digits"
        return str(v)
    if isinstance(v, numbers.Real):
        return repr(float(v))
    if isinstance(v, str):
        return "the string " + repr(_truncate(v))
    if isinstance(v, Mapping):
        return "an object"
    if isinstance(v, (list, tuple)):
        return f"an array of {len(v)}"
    return f"a value of type {type(v).__name__}"


def _key_name(k: Any) -> str:
    """A key as it appears in a field path: itself when it is a plain name, else its (truncated) repr."""
    if isinstance(k, str) and k and k.isprintable() and len(k) <= _MAX_TEXT and "." not in k:
        return k
    if isinstance(k, str):
        return repr(_truncate(k))
    return repr(k) if isinstance(k, (int, float, bool, type(None))) and len(repr(k)) <= _MAX_TEXT \
        else f"<key of type {type(k).__name__}>"


def _join(path: str, name: str) -> str:
    return f"{path}.{name}" if path else name


def _fmt(x: float) -> str:
    return f"{x:g}"


# ---- value checks (field names relative to the dataclass being built) -----------------------------------------
def _number(name: str, v: Any) -> float:
    """A finite real number (int accepted, bool not), as float."""
    if isinstance(v, _NonFinite):
        raise TaskValidationError(name, f"must be a finite number, got {_describe(v)}")
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise TaskValidationError(name, f"must be a number, got {_describe(v)}")
    if isinstance(v, numbers.Integral):
        try:
            return float(int(v))
        except OverflowError:
            return math.inf if v > 0 else -math.inf  # fails the range check, which describes the integer
    f = float(v)
    if not math.isfinite(f):
        raise TaskValidationError(name, f"must be a finite number, got {_describe(v)}")
    return f


def _integer(name: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise TaskValidationError(name, f"must be an integer, got {_describe(v)}")
    return int(v)


def _ranged(name: str, v: Any, lo: float, hi: float, unit: str = "", *, lo_open: bool = False,
            hi_open: bool = False, what: str = "") -> float:
    """A number within lo..hi (bounds inclusive unless *_open); the error states the range and the unit."""
    x = _number(name, v)
    ok_lo = x > lo if lo_open else x >= lo
    ok_hi = x < hi if hi_open else x <= hi
    if not (ok_lo and ok_hi):
        raise TaskValidationError(name, f"must be {_range_text(lo, hi, unit, lo_open, hi_open)}{what}, "
                                        f"got {_describe(v)}")
    return x


def _range_text(lo: float, hi: float, unit: str = "", lo_open: bool = False, hi_open: bool = False) -> str:
    u = f" {unit}" if unit else ""
    if not lo_open and not hi_open:
        return f"within {_fmt(lo)}..{_fmt(hi)}{u}"
    return f"{'>' if lo_open else '>='} {_fmt(lo)} and {'<' if hi_open else '<='} {_fmt(hi)}{u}"


def _int_ranged(name: str, v: Any, lo: int, hi: int) -> int:
    n = _integer(name, v)
    if not lo <= n <= hi:
        raise TaskValidationError(name, f"must be an integer within {lo}..{hi}, got {_describe(v)}")
    return n


def _string(name: str, v: Any) -> str:
    if not isinstance(v, str):
        raise TaskValidationError(name, f"must be a string, got {_describe(v)}")
    return v


def _choice(name: str, v: Any, choices: tuple[str, ...]) -> str:
    s = _string(name, v)
    if s not in choices:
        raise TaskValidationError(name, f"must be one of {', '.join(repr(c) for c in choices)}, "
                                        f"got {_describe(v)}")
    return s


def _task_id(v: Any) -> str:
    """The bag writer's rule (the id names the bag directory): reused, not duplicated."""
    from jog_prediction.bag.writer import validate_bag_id

    if not isinstance(v, str):
        raise TaskValidationError("id", f"must be a string, got {_describe(v)}")
    try:
        return validate_bag_id(v)
    except ValueError as e:
        text = str(e)
        text = text[len("id: "):] if text.startswith("id: ") else text
        if len(v) > _MAX_TEXT:  # the writer quotes the whole id: keep the message short
            text = f"{_describe(v)} is too long for a bag id (at most 64 characters)"
        raise TaskValidationError("id", text) from None


# ---- limits and defaults, from the project's configuration -------------------------------------------------
@dataclass(frozen=True)
class TaskLimits:
    """Allowed values and defaults of the task fields, read once from config/ (see the module doc)."""

    gaits: tuple[str, ...]
    formulations: tuple[str, ...]
    paths: tuple[str, ...]
    max_speed_mps: tuple[tuple[str, float], ...]
    skill_level: tuple[float, float]
    stature_m: tuple[float, float]
    step_length_H: tuple[float, float]
    walk_step_length_m: float
    gait_config: Any  # jog_prediction.gait.plan.GaitConfig
    sources: tuple[tuple[str, str], ...]
    default_gait: str
    default_formulation: str
    default_path: str
    default_speed_mps: float
    default_skill_level: float
    default_marker_xy_m: tuple[float, float]
    default_stature_m: float
    default_mass_kg: float
    default_sex: str
    default_max_time_s: float
    default_tolerance: float
    default_control_points: int
    default_nodes: int

    def max_speed(self, gait: str) -> float:
        return dict(self.max_speed_mps)[gait]

    def source(self, key: str) -> str:
        return dict(self.sources)[key]


@lru_cache(maxsize=1)
def task_limits() -> TaskLimits:
    from jog_prediction.gait.path import PATHS, PLANNED_PATHS
    from jog_prediction.gait.plan import FORMULATIONS, GAITS, load_gait_config
    from jog_prediction.resources import config_path

    gc = load_gait_config()
    with open(config_path("solver.yaml")) as fh:
        solver = yaml.safe_load(fh)
    with open(config_path("model_geometry.yaml")) as fh:
        subject = yaml.safe_load(fh)["reference"]
    return TaskLimits(
        gaits=tuple(GAITS), formulations=tuple(FORMULATIONS), paths=tuple(PATHS) + tuple(PLANNED_PATHS),
        max_speed_mps=gc.max_speed_mps, skill_level=gc.skill_level_range, stature_m=gc.stature_range_m,
        step_length_H=gc.step_length_range_H, walk_step_length_m=gc.walk_step_length_m, gait_config=gc,
        sources=gc.sources,
        default_gait=gc.default_gait, default_formulation=gc.default_formulation, default_path=gc.default_path,
        default_speed_mps=gc.default_speed_mps, default_skill_level=gc.default_skill_level,
        default_marker_xy_m=gc.default_marker_xy_m,
        default_stature_m=float(subject["stature_m"]), default_mass_kg=float(subject["mass_kg"]),
        default_sex=str(subject["sex"]),
        default_max_time_s=float(solver["ipopt"]["max_wall_time_s"]),
        default_tolerance=float(solver["ipopt"]["tol"]),
        default_control_points=int(solver["formulation"]["control_points"]),
        default_nodes=int(solver["formulation"]["nodes"]),
    )


def _default(getter: Callable[[TaskLimits], Any], doc: str, rng: str, source: str, type_: str):
    """A dataclass field whose default comes from the configuration, with its documentation."""
    return field(default_factory=lambda: getter(task_limits()),
                 metadata={"doc": doc, "range": rng, "source": source, "type": type_})


def _fixed(value: Any, doc: str, rng: str, source: str, type_: str):
    return field(default=value, metadata={"doc": doc, "range": rng, "source": source, "type": type_})


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


# ---- the schema ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MarkerSpec:
    """Where the jogger heads for, in ``world`` (only its direction matters to one stride)."""

    x: float = _default(lambda c: c.default_marker_xy_m[0], "marker x in world", f"|x| <= {MARKER_ABS_MAX_M:g} m",
                        "config/gait.yaml defaults.marker_xy_m (assumption: the thesis gives no distance); "
                        "range: assumption", "number (m)")
    y: float = _default(lambda c: c.default_marker_xy_m[1], "marker y in world", f"|y| <= {MARKER_ABS_MAX_M:g} m",
                        "config/gait.yaml defaults.marker_xy_m; range: assumption", "number (m)")

    def __post_init__(self) -> None:
        for name in ("x", "y"):
            _set(self, name, _ranged(name, getattr(self, name), -MARKER_ABS_MAX_M, MARKER_ABS_MAX_M, "m"))


@dataclass(frozen=True)
class SubjectSpec:
    """Who jogs (jog_prediction.model.Subject)."""

    stature_m: float = _default(lambda c: c.default_stature_m, "stature",
                                lambda c: f"{_fmt(c.stature_m[0])}..{_fmt(c.stature_m[1])} m "
                                          "(gait.yaml limits.stature_m)",
                                "config/model_geometry.yaml reference (the normalising height of eq. 3.1 / 4.1)",
                                "number (m)")
    mass_kg: float = _default(lambda c: c.default_mass_kg, "body mass", "10..300 kg",
                              "thesis sec. 3.2.1: body weight 816.78 N / 9.81 (config/model_geometry.yaml); "
                              "range: model/anthropometry.py", "number (kg)")
    sex: str = _default(lambda c: c.default_sex, "de Leva table", "'male' | 'female'",
                        "config/model_geometry.yaml reference (SANTOS)", "string")
    strength_scale: float = _fixed(1.0, "joint strength relative to a reference subject of this mass: every "
                                        "torque limit x this factor",
                                   f"{_fmt(STRENGTH_SCALE_RANGE[0])}..{_fmt(STRENGTH_SCALE_RANGE[1])}",
                                   "1: config/torque_limits.yaml's strengths (the thesis states none); range: "
                                   "model/limits.py", "number")

    def __post_init__(self) -> None:
        lim = task_limits()
        _set(self, "stature_m", _ranged("stature_m", self.stature_m, *lim.stature_m, "m"))
        _set(self, "mass_kg", _ranged("mass_kg", self.mass_kg, *MASS_RANGE_KG, "kg"))
        _set(self, "sex", _choice("sex", self.sex, SEXES))
        _set(self, "strength_scale", _ranged("strength_scale", self.strength_scale, *STRENGTH_SCALE_RANGE))


@dataclass(frozen=True)
class LoadsSpec:
    """External loads carried as rigid bodies (jog_prediction.model.Loads)."""

    backpack_kg: float = _fixed(0.0, "backpack mass", "0..100 kg",
                                "thesis ch. 3 / 4: no load (studies: 40 lb = 18.14 kg, 80 lb = 36.29 kg); "
                                "range: model/builder.py Loads", "number (kg)")
    left_hand_kg: float = _fixed(0.0, "mass held in the left hand", "0..100 kg",
                                 "0: the thesis's gun in the left hand has no stated mass; range: "
                                 "model/builder.py Loads", "number (kg)")

    def __post_init__(self) -> None:
        for name in ("backpack_kg", "left_hand_kg"):
            _set(self, name, _ranged(name, getattr(self, name), *LOAD_RANGE_KG, "kg"))


@dataclass(frozen=True)
class SolverSpec:
    """Solver settings a task may choose (the rest live in config/solver.yaml)."""

    max_time_s: float = _default(lambda c: c.default_max_time_s, "wall-clock limit of the solve",
                                 f"> 0 and <= {MAX_TIME_RANGE_S[1]:g} s",
                                 "config/solver.yaml ipopt.max_wall_time_s; range: assumption (one day)",
                                 "number (s)")
    tolerance: float = _default(lambda c: c.default_tolerance, "IPOPT tol (optimality)",
                                f"{TOLERANCE_RANGE[0]:g}..{TOLERANCE_RANGE[1]:g}",
                                "config/solver.yaml ipopt.tol; upper bound: the thesis's 1e-3 (SNOPT) is the "
                                "loosest allowed", "number")
    control_points: int = _default(lambda c: c.default_control_points, "B-spline control points per DOF",
                                   f"integer {CONTROL_POINTS_RANGE[0]}..{CONTROL_POINTS_RANGE[1]}",
                                   "thesis ch. 2.2: nine (config/solver.yaml formulation.control_points); "
                                   "range: assumption", "integer")
    nodes: int = _default(lambda c: c.default_nodes, "time nodes of the constraints",
                          f"integer {NODES_RANGE[0]}..{NODES_RANGE[1]}",
                          "config/solver.yaml formulation.nodes (assumption there); range: assumption", "integer")

    def __post_init__(self) -> None:
        _set(self, "max_time_s", _ranged("max_time_s", self.max_time_s, *MAX_TIME_RANGE_S, "s", lo_open=True))
        _set(self, "tolerance", _ranged("tolerance", self.tolerance, *TOLERANCE_RANGE))
        _set(self, "control_points", _int_ranged("control_points", self.control_points, *CONTROL_POINTS_RANGE))
        _set(self, "nodes", _int_ranged("nodes", self.nodes, *NODES_RANGE))


_GROUPS: dict[str, type] = {"marker": MarkerSpec, "subject": SubjectSpec, "loads": LoadsSpec, "solver": SolverSpec}


@dataclass(frozen=True)
class JogTask:
    """One task request. Build it with keyword arguments, :meth:`from_dict`, :meth:`from_json` or
    :func:`load_task`; any instance is valid (construction validates, ints become floats where a float is
    meant)."""

    id: str = _fixed(MISSING, "task id, echoed in every event and naming the bag", "1-64 of A-Z a-z 0-9 _ -, "
                     "not starting with '-'", "required; rule: jog_prediction/bag/writer.py validate_bag_id",
                     "string")
    gait: str = _default(lambda c: c.default_gait, "gait model", "'jog' | 'walk'", "config/gait.yaml defaults",
                         "string")
    formulation: str = _default(lambda c: c.default_formulation, "one stride (T = 2L/v) or one left step (T = L/v)",
                                "'stride' | 'step'", "config/gait.yaml defaults (thesis ch. 4)", "string")
    path: str = _default(lambda c: c.default_path, "straight, or curved clockwise / counter-clockwise",
                         "'straight' | 'cw' | 'ccw'", "config/gait.yaml defaults (thesis ch. 3-4; cw/ccw: ch. 5)",
                         "string")
    speed_mps: float = _default(lambda c: c.default_speed_mps, "jogging speed",
                                lambda c: "> 0 and <= " + ", ".join(f"{_fmt(v)} m/s ({g})" for g, v in c.max_speed_mps)
                                + " (gait.yaml limits.speed_mps)",
                                "thesis sec. 3.1.2 / 4.1.2 (config/gait.yaml defaults)", "number (m/s)")
    step_length_m: float | None = _fixed(None, "step length; null = Bruderlin-Calvert eq. 4.1 (walk: 0.5 m)",
                                         lambda c: f"null or {_fmt(c.step_length_H[0])}..{_fmt(c.step_length_H[1])}"
                                         " x subject.stature_m (gait.yaml limits.step_length_H; the eq. 4.1 value "
                                         "must lie there too)",
                                         "thesis eq. 3.1 / 4.1 (Bruderlin & Calvert 1996)", "number (m) or null")
    skill_level: float = _default(lambda c: c.default_skill_level, "'level' of eq. 4.1",
                                  lambda c: f"{_fmt(c.skill_level[0])}..{_fmt(c.skill_level[1])}",
                                  "thesis eq. 3.1 (config/gait.yaml)", "number")
    radius_m: float = _fixed(1.5, "curve radius (cw / ccw paths only)",
                             f"{RADIUS_RANGE_M[0]:g}..{RADIUS_RANGE_M[1]:g} m, and > step length / 2 on a curve",
                             "thesis ch. 5.1 / 5.2: R = 1.5 m; range: assumption (eq. 5.2 needs L < 2R)",
                             "number (m)")
    marker: MarkerSpec = field(default_factory=MarkerSpec, metadata={"type": "object"})
    subject: SubjectSpec = field(default_factory=SubjectSpec, metadata={"type": "object"})
    loads: LoadsSpec = field(default_factory=LoadsSpec, metadata={"type": "object"})
    solver: SolverSpec = field(default_factory=SolverSpec, metadata={"type": "object"})

    def __post_init__(self) -> None:
        lim = task_limits()
        _set(self, "id", _task_id(self.id))
        try:
            self._validate(lim)
        except TaskValidationError as e:
            e.task_id = self.id
            raise

    def _validate(self, lim: TaskLimits) -> None:
        for name in ("gait", "formulation", "path"):
            _set(self, name, _choice(name, getattr(self, name), getattr(lim, name + "s")))
        for name, cls in _GROUPS.items():
            if not isinstance(getattr(self, name), cls):
                raise TaskValidationError(name, f"must be an object ({cls.__name__}), "
                                                f"got {_describe(getattr(self, name))}")
        vmax = lim.max_speed(self.gait)
        _set(self, "speed_mps", _ranged("speed_mps", self.speed_mps, 0.0, vmax, "m/s", lo_open=True,
                                        what=f" for gait {self.gait!r}"))
        lo, hi = lim.skill_level
        level = _number("skill_level", self.skill_level)
        if not lo - _SKILL_TOL <= level <= hi + _SKILL_TOL:
            raise TaskValidationError("skill_level", f"must be within {_fmt(lo)}..{_fmt(hi)}, "
                                                     f"got {_describe(self.skill_level)}")
        _set(self, "skill_level", level)
        _set(self, "radius_m", _ranged("radius_m", self.radius_m, *RADIUS_RANGE_M, "m"))

        H = self.subject.stature_m
        lo_H, hi_H = lim.step_length_H
        L_lo, L_hi = lo_H * H, hi_H * H
        if self.step_length_m is not None:
            L = _number("step_length_m", self.step_length_m)
            if not L_lo <= L <= L_hi:
                raise TaskValidationError(
                    "step_length_m", f"must be null or within {_fmt(lo_H)}..{_fmt(hi_H)} x subject.stature_m = "
                                     f"{L_lo:.3f}..{L_hi:.3f} m, got {_describe(self.step_length_m)}")
            _set(self, "step_length_m", L)
        else:
            L = self.effective_step_length_m()
            if not L_lo <= L <= L_hi:
                how = (f"the Bruderlin-Calvert step length (eq. 4.1) at speed_mps={_fmt(self.speed_mps)}, "
                       f"subject.stature_m={_fmt(H)}, skill_level={_fmt(self.skill_level)}"
                       if self.gait == "jog" else "the walking step length")
                raise TaskValidationError(
                    "step_length_m", f"is null and {how} is {L:.4f} m, outside {_fmt(lo_H)}..{_fmt(hi_H)} x "
                                     f"subject.stature_m = {L_lo:.3f}..{L_hi:.3f} m; give step_length_m or "
                                     "change the speed")
        if self.path in CURVED_PATHS and not L < 2.0 * self.radius_m:
            raise TaskValidationError("radius_m", f"must exceed half the step length ({L:.3f} m) on a curved "
                                                  f"path (eq. 5.2: theta = 2 asin(L / 2R)), got "
                                                  f"{_describe(self.radius_m)}")
        if math.hypot(self.marker.x, self.marker.y) < _MIN_MARKER_DISTANCE_M:
            raise TaskValidationError("marker", "must not be at the start point (0, 0): the jogging direction "
                                                "would be undefined")

    # ---- derived -----------------------------------------------------------------------------------------
    def effective_step_length_m(self) -> float:
        """The step length the gait plan will use: the given one, eq. 4.1 (jog) or the walking default."""
        if self.step_length_m is not None:
            return float(self.step_length_m)
        lim = task_limits()
        if self.gait == "jog":
            from jog_prediction.gait.plan import bruderlin_calvert_step_length_m

            return bruderlin_calvert_step_length_m(self.speed_mps, self.subject.stature_m, self.skill_level,
                                                   lim.gait_config)
        return lim.walk_step_length_m

    def gait_plan_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``jog_prediction.gait.make_gait_plan`` for this task."""
        return {"gait": self.gait, "formulation": self.formulation, "path": self.path,
                "speed_mps": self.speed_mps, "stature_m": self.subject.stature_m,
                "skill_level": self.skill_level, "step_length_m": self.step_length_m,
                "marker": {"x": self.marker.x, "y": self.marker.y}, "sex": self.subject.sex,
                "radius_m": self.radius_m}

    # ---- codec ---------------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Every field spelled out (plain JSON types)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = {g.name: getattr(v, g.name) for g in fields(v)} if f.name in _GROUPS else v
        return out

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), allow_nan=False, separators=(",", ":"))

    def to_msg(self):
        """A ``std_msgs/msg/String`` carrying :meth:`to_json` (imports std_msgs here, only here)."""
        from std_msgs.msg import String

        return String(data=self.to_json())

    @classmethod
    def from_dict(cls, data: Any) -> "JogTask":
        """Validate a decoded task (a mapping of JSON types); raises TaskValidationError."""
        tid = peek_task_id(data)
        try:
            if not isinstance(data, Mapping):
                raise TaskValidationError(MESSAGE_FIELD, f"a task must be an object, got {_describe(data)}")
            if "id" not in data:
                _check_keys(cls, data, "")
                raise TaskValidationError("id", "required field missing")
            return _build(cls, data, "")
        except TaskValidationError as e:
            e.task_id = tid
            raise

    @classmethod
    def from_json(cls, text: str | bytes) -> "JogTask":
        return cls.from_dict(decode_json_object(text, "task"))

    @classmethod
    def from_msg(cls, msg: Any) -> "JogTask":
        """From a ``std_msgs/String`` (anything with a str ``data``)."""
        return cls.from_json(_msg_data(msg))


def _msg_data(msg: Any) -> str:
    data = getattr(msg, "data", None)
    if not isinstance(data, str):
        raise TaskValidationError(MESSAGE_FIELD, f"expected a std_msgs/String, got {type(msg).__name__}")
    return data


def _check_keys(cls: type, data: Mapping, path: str) -> None:
    known = [f.name for f in fields(cls)]
    for k in data:
        if not isinstance(k, str) or k not in known:
            raise TaskValidationError(_join(path, _key_name(k)), f"unknown field (known: {', '.join(known)})")
    for k in getattr(data, "duplicates", ()):
        raise TaskValidationError(_join(path, _key_name(k)), "given more than once")


def _build(cls: type, data: Any, path: str):
    if not isinstance(data, Mapping):
        raise TaskValidationError(path or MESSAGE_FIELD, f"must be an object, got {_describe(data)}")
    _check_keys(cls, data, path)
    kwargs: dict[str, Any] = {}
    if cls is JogTask:
        kwargs["id"] = _task_id(data["id"])  # first, so that later errors can carry it
    for f in fields(cls):
        if f.name in data and f.name not in kwargs:
            v = data[f.name]
            kwargs[f.name] = _build(_GROUPS[f.name], v, _join(path, f.name)) if cls is JogTask and \
                f.name in _GROUPS else v
    try:
        return cls(**kwargs)
    except TaskValidationError as e:
        raise e.prefixed(path) from None


def peek_task_id(data: Any) -> str | None:
    """The id of a decoded task if it has a valid one (for addressing a rejection), else None."""
    if isinstance(data, Mapping) and "id" in data:
        try:
            return _task_id(data["id"])
        except TaskValidationError:
            return None
    return None


# ---- JSON / YAML decoding ------------------------------------------------------------------------------
def _as_text(raw: str | bytes | bytearray | memoryview, error: type[SchemaError]) -> str:
    if isinstance(raw, (bytes, bytearray, memoryview)):
        raw = bytes(raw)
        if len(raw) > MAX_MESSAGE_BYTES:
            raise error(MESSAGE_FIELD, f"message is {len(raw)} bytes, more than {MAX_MESSAGE_BYTES} (64 KiB)")
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError as e:
            raise error(MESSAGE_FIELD, f"not UTF-8 text: {e.reason} at byte {e.start}") from None
    if not isinstance(raw, str):
        raise error(MESSAGE_FIELD, f"expected JSON text, got {type(raw).__name__}")
    if len(raw) > MAX_MESSAGE_BYTES or len(raw.encode("utf-8", "surrogatepass")) > MAX_MESSAGE_BYTES:
        raise error(MESSAGE_FIELD, f"message is more than {MAX_MESSAGE_BYTES} bytes (64 KiB)")
    return raw


def decode_json_object(raw: str | bytes, what: str = "task",
                       error: type[SchemaError] = TaskValidationError) -> dict[str, Any]:
    """Strictly decode one JSON object: size limit, no NaN/Infinity (kept as markers for the field check),
    duplicate keys remembered; everything else raises ``error`` with field ``"<message>"``."""
    text = _as_text(raw, error)
    try:
        obj = json.loads(text, object_pairs_hook=_json_pairs, parse_constant=_NonFinite)
    except RecursionError:
        raise error(MESSAGE_FIELD, "invalid JSON: nested too deeply") from None
    except ValueError as e:  # JSONDecodeError, and ints beyond Python's digit limit
        raise error(MESSAGE_FIELD, f"invalid JSON: {_truncate(str(e), 200)}") from None
    if not isinstance(obj, dict):
        raise error(MESSAGE_FIELD, f"a {what} must be a JSON object, got {_describe(obj)}")
    return obj


class _StrictYamlLoader(yaml.SafeLoader):
    """yaml.SafeLoader that remembers duplicate keys and reads 1e-4 as a float (YAML 1.2), not a string."""


_StrictYamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


def _yaml_map(loader: yaml.SafeLoader, node: yaml.MappingNode):
    data = _Obj()
    data.duplicates = ()
    yield data
    explicit = [loader.construct_object(k, deep=True) for k, _ in node.value
                if k.tag != "tag:yaml.org,2002:merge"]
    seen: set = set()
    dups = []
    for k in explicit:
        try:
            if k in seen:
                dups.append(k)
            seen.add(k)
        except TypeError:
            raise yaml.constructor.ConstructorError(None, None, "found an unhashable key", node.start_mark) \
                from None
    loader.flatten_mapping(node)
    for k_node, v_node in node.value:
        k = loader.construct_object(k_node, deep=False)
        try:
            hash(k)
        except TypeError:
            raise yaml.constructor.ConstructorError(None, None, "found an unhashable key", node.start_mark) \
                from None
        data[k] = loader.construct_object(v_node, deep=False)
    data.duplicates = tuple(dups)


_StrictYamlLoader.add_constructor("tag:yaml.org,2002:map", _yaml_map)


def _load_yaml(text: str, error: type[SchemaError] = TaskValidationError) -> Any:
    try:
        return yaml.load(text, Loader=_StrictYamlLoader)  # noqa: S506 - a SafeLoader subclass
    except RecursionError:
        raise error(MESSAGE_FIELD, "invalid YAML: nested too deeply") from None
    except yaml.YAMLError as e:
        raise error(MESSAGE_FIELD, f"invalid YAML: {_truncate(' '.join(str(e).split()), 200)}") from None


# ---- loading a TASK argument ------------------------------------------------------------------------------
def read_task_source(source: str | os.PathLike[str]) -> dict[str, Any]:
    """The undecoded-to-dataclass task of a ``TASK`` argument: a path to a YAML/JSON file (``.json``: JSON,
    otherwise YAML), or an inline JSON string. Only parses; :func:`load_task` validates."""
    if not isinstance(source, (str, os.PathLike)):
        raise TaskValidationError(MESSAGE_FIELD, f"a task source must be a path or a JSON string, "
                                                 f"got {type(source).__name__}")
    text = os.fspath(source)
    if isinstance(source, str) and text.lstrip()[:1] in ("{", "["):
        return decode_json_object(text, "task")
    path = Path(text)
    try:
        is_file = path.is_file()
    except (OSError, ValueError):  # e.g. a NUL byte or a name too long for the file system
        is_file = False
    if not is_file:
        raise TaskValidationError(MESSAGE_FIELD, f"{_truncate(text, 200)!r} is neither a task file nor inline "
                                                 "JSON (an object in braces)")
    with open(path, "rb") as fh:
        raw = fh.read(MAX_MESSAGE_BYTES + 1)
    if len(raw) > MAX_MESSAGE_BYTES:
        raise TaskValidationError(MESSAGE_FIELD, f"task file {path} is more than {MAX_MESSAGE_BYTES} bytes (64 KiB)")
    if path.suffix.lower() == ".json":
        return decode_json_object(raw, "task")
    obj = _load_yaml(_as_text(raw, TaskValidationError))
    if not isinstance(obj, dict):
        raise TaskValidationError(MESSAGE_FIELD, f"a task file must hold an object, got {_describe(obj)}")
    return obj


def load_task(source: str | os.PathLike[str], overrides: Iterable[str] = ()) -> JogTask:
    """A ``TASK`` argument (file path or inline JSON) with ``--set key=value`` overrides applied, validated."""
    return JogTask.from_dict(apply_overrides(read_task_source(source), overrides))


def thesis_task_path(name: str = "straight_stride") -> Path:
    """config/tasks/<name>.yaml, the thesis cases (``straight_stride`` is the default jog)."""
    from jog_prediction.resources import config_path

    return config_path(f"tasks/{name}.yaml")


# ---- --set key=value ---------------------------------------------------------------------------------------
_STRING_LEAVES = {"id", "gait", "formulation", "path", "subject.sex"}


def _override_value(key: str, text: str) -> Any:
    if key in _STRING_LEAVES:
        return text.strip()  # as typed: "id=007" or "gait=yes" must not become a number / a boolean
    try:
        value = _load_yaml(text) if text.strip() else None
    except TaskValidationError as e:
        raise TaskValidationError(key, e.message) from None
    if isinstance(value, (dict, list)):
        raise TaskValidationError(key, f"--set takes a scalar value, got {_describe(value)}")
    return value


def _copy_obj(m: Mapping[str, Any]) -> _Obj:
    """A shallow copy that keeps the duplicate keys the decoder saw (so that they are still reported)."""
    out = _Obj(m)
    out.duplicates = getattr(m, "duplicates", ())
    return out


def apply_overrides(task: Mapping[str, Any] | JogTask, overrides: Iterable[str]) -> dict[str, Any]:
    """``task`` (a decoded task or a JogTask) with each ``key=value`` applied, as a new dict.

    Keys are dotted field paths (``loads.backpack_kg``); values are YAML scalars (``2.5``, ``1e-4``, ``null``,
    ``cw``; string fields take the text as typed). The result is validated like any task (TaskValidationError
    naming the field); the input is not modified.
    """
    base = task.to_dict() if isinstance(task, JogTask) else task
    if not isinstance(base, Mapping):
        raise TaskValidationError(MESSAGE_FIELD, f"a task must be an object, got {_describe(base)}")
    if isinstance(overrides, (str, bytes)):
        raise TypeError("overrides must be a list of 'key=value' strings, not one string")
    out: dict[str, Any] = _copy_obj(base)
    for item in overrides:
        if not isinstance(item, str) or "=" not in item:
            raise TaskValidationError(OVERRIDE_FIELD, f"expected key=value, got {_describe(item)}")
        key, _, text = item.partition("=")
        key = key.strip()
        parts = key.split(".")
        if not key or any(not p for p in parts):
            raise TaskValidationError(OVERRIDE_FIELD, f"expected key=value with a field path as key, "
                                                      f"got {_describe(item)}")
        top = parts[0]
        if top not in {f.name for f in fields(JogTask)}:
            raise TaskValidationError(_key_name(top), "unknown field (known: "
                                      + ", ".join(f.name for f in fields(JogTask)) + ")")
        if len(parts) == 1:
            if top in _GROUPS:
                raise TaskValidationError(top, f"--set needs a field of {top}, e.g. "
                                               f"{top}.{fields(_GROUPS[top])[0].name}=...")
            out[top] = _override_value(key, text)
            continue
        if top not in _GROUPS:
            raise TaskValidationError(top, "has no sub-fields")
        if len(parts) > 2 or parts[1] not in {f.name for f in fields(_GROUPS[top])}:
            raise TaskValidationError(_join(top, ".".join(_key_name(p) for p in parts[1:])),
                                      "unknown field (known: " + ", ".join(f.name for f in fields(_GROUPS[top]))
                                      + ")")
        group = out.get(top, {})
        if isinstance(group, (MarkerSpec, SubjectSpec, LoadsSpec, SolverSpec)):
            group = {g.name: getattr(group, g.name) for g in fields(group)}
        if not isinstance(group, Mapping):
            raise TaskValidationError(top, f"must be an object, got {_describe(group)}")
        group = _copy_obj(group)
        group[parts[1]] = _override_value(key, text)
        out[top] = group
    JogTask.from_dict(out)
    return out


# ---- documentation ---------------------------------------------------------------------------------------
def schema_table() -> list[dict[str, str]]:
    """One row per leaf field: path, type, default, range, source (the table of the interface docs)."""
    rows = []

    def add(cls: type, prefix: str, instance: Any) -> None:
        for f in fields(cls):
            path = _join(prefix, f.name)
            if prefix == "" and f.name in _GROUPS:
                add(_GROUPS[f.name], f.name, getattr(instance, f.name))
                continue
            default = "(required)" if f.name == "id" and not prefix else json.dumps(getattr(instance, f.name))
            rng = f.metadata.get("range", "")
            rows.append({"field": path, "type": f.metadata.get("type", ""), "default": default,
                         "range": rng(task_limits()) if callable(rng) else rng, "source": f.metadata.get("source", ""),
                         "doc": f.metadata.get("doc", "")})

    add(JogTask, "", JogTask(id="defaults"))
    return rows
