"""Status events (``/jog_planner/status``) and the result summary (``/jog_planner/result``), as JSON in
``std_msgs/String`` (interfaces.md).

Every status event is one JSON object ``{"event": <kind>, "id": <task id or null>, "stamp_ns": <wall clock,
ns since the Unix epoch>, ...}``:

=========== ====================================================================================================
event       extra fields
=========== ====================================================================================================
accepted    ``queue_position`` (0: solving now, n: n tasks ahead of it)
progress    ``iteration`` (of the current stage), ``objective``, ``infeasibility`` (IPOPT inf_pr; both null
            when not finite), ``stage`` (config/solver.yaml stage name, e.g. "tracking+effort")
succeeded   ``bag_path`` (null when not recorded), ``solve_time_s``
failed      ``reason``
cancelled   ``reason`` ("" when cancelled on request)
rejected    ``reason`` (e.g. "queue full", or the TaskValidationError text); ``id`` is null when the task
            could not be parsed or its id is not a valid id
=========== ====================================================================================================

``id`` is null only for a task that could not be read; otherwise it follows the task id rule. The result
summary is the JSON of :class:`ResultSummary` (the same fields as ``jog-predict solve``'s last stdout line).

Decoding is as strict as the task's: unknown fields, wrong types, NaN/Infinity and messages over 64 KiB raise
:class:`EventValidationError` naming the field. Producers are forgiving where the solver is: a non-finite
objective becomes null, an over-long reason is truncated. No ROS import here except inside ``to_msg``.
"""
from __future__ import annotations

import json
import math
import time
from contextlib import contextmanager
from dataclasses import MISSING, dataclass, field, fields
from typing import Any, ClassVar, Iterator, Mapping

from .task import (
    MESSAGE_FIELD,
    SchemaError,
    TaskValidationError,
    _describe,
    _integer,
    _key_name,
    _number,
    _string,
    _task_id,
    decode_json_object,
)

MAX_REASON_CHARS = 4000  # longer reasons / messages are truncated by the producer (the message stays < 64 KiB)
MAX_TERMS = 32  # objective terms in a result
_STAMP_MAX_NS = 2 ** 63 - 1


class EventValidationError(SchemaError):
    """A status event or result summary that does not follow its schema."""


@contextmanager
def _as_event_error() -> Iterator[None]:
    try:
        yield
    except TaskValidationError as e:
        raise EventValidationError(e.field, e.message) from None


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


def _truncated(name: str, v: Any) -> str:
    s = _string(name, v)
    return s if len(s) <= MAX_REASON_CHARS else s[:MAX_REASON_CHARS - 3] + "..."


def _optional_float(name: str, v: Any) -> float | None:
    """None, or a float; non-finite floats become None (the solver may report inf / nan)."""
    if v is None:
        return None
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return _number(name, v)


def _non_negative(name: str, v: Any) -> float:
    x = _number(name, v)
    if x < 0.0:
        raise TaskValidationError(name, f"must be >= 0, got {_describe(v)}")
    return x


def _count(name: str, v: Any) -> int:
    n = _integer(name, v)
    if n < 0:
        raise TaskValidationError(name, f"must be an integer >= 0, got {_describe(v)}")
    return n


def _stamp(name: str, v: Any) -> int:
    n = _integer(name, v)
    if not 0 <= n <= _STAMP_MAX_NS:
        raise TaskValidationError(name, f"must be an integer within 0..2^63-1 ns, got {_describe(v)}")
    return n


def _optional_id(v: Any) -> str | None:
    return None if v is None else _task_id(v)


def _optional_path(name: str, v: Any) -> str | None:
    return None if v is None else _truncated(name, v)


def _check_keys(cls: type, data: Mapping, path: str, extra: tuple[str, ...] = ()) -> None:
    known = list(extra) + [f.name for f in fields(cls)]
    for k in data:
        if not isinstance(k, str) or k not in known:
            name = f"{path}.{_key_name(k)}" if path else _key_name(k)
            raise EventValidationError(name, f"unknown field (known: {', '.join(known)})")
    for k in getattr(data, "duplicates", ()):
        raise EventValidationError(_key_name(k), "given more than once")


def _required(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING)


def _dumps(payload: Mapping[str, Any]) -> str:
    return json.dumps(payload, allow_nan=False, separators=(",", ":"))


def _string_msg(text: str):
    from std_msgs.msg import String

    return String(data=text)


def _msg_data(msg: Any) -> str:
    data = getattr(msg, "data", None)
    if not isinstance(data, str):
        raise EventValidationError(MESSAGE_FIELD, f"expected a std_msgs/String, got {type(msg).__name__}")
    return data


# ---- status events ---------------------------------------------------------------------------------------
class _JsonMessage:
    """JSON text and a ``std_msgs/msg/String`` from ``to_dict()``, shared by events and the result."""

    def to_json(self) -> str:
        return _dumps(self.to_dict())  # type: ignore[attr-defined]

    def to_msg(self):
        """A ``std_msgs/msg/String`` carrying :meth:`to_json`."""
        return _string_msg(self.to_json())


@dataclass(frozen=True, kw_only=True)
class StatusEvent(_JsonMessage):
    """Base of the status events: the task id (None for an unparseable task) and a wall-clock stamp."""

    kind: ClassVar[str] = ""
    id: str | None
    stamp_ns: int = field(default_factory=time.time_ns)

    def __post_init__(self) -> None:
        if type(self) is StatusEvent:
            raise TypeError("StatusEvent is abstract: use Accepted, Progress, Succeeded, Failed, Cancelled, Rejected")
        with _as_event_error():
            _set(self, "id", _optional_id(self.id))
            _set(self, "stamp_ns", _stamp("stamp_ns", self.stamp_ns))
            self._validate()

    def _validate(self) -> None:  # the subclasses' own fields
        pass

    @property
    def stamp_s(self) -> float:
        return self.stamp_ns / 1e9

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"event": self.kind}
        out.update({f.name: getattr(self, f.name) for f in fields(self)})
        return out


    @classmethod
    def from_dict(cls, data: Any) -> "StatusEvent":
        """Decode an event; on the base class the ``event`` field picks the subclass."""
        if not isinstance(data, Mapping):
            raise EventValidationError(MESSAGE_FIELD, f"an event must be an object, got {_describe(data)}")
        if "event" not in data:
            raise EventValidationError("event", "required field missing")
        kind = data["event"]
        if not isinstance(kind, str) or kind not in EVENT_TYPES:
            raise EventValidationError("event", f"must be one of {', '.join(map(repr, EVENT_TYPES))}, "
                                                f"got {_describe(kind)}")
        target = EVENT_TYPES[kind]
        if cls is not StatusEvent and target is not cls:
            raise EventValidationError("event", f"must be {cls.kind!r}, got {kind!r}")
        _check_keys(target, data, "", extra=("event",))
        for name in ("id", "stamp_ns") + _required(target):
            if name not in data:
                raise EventValidationError(name, "required field missing")
        return target(**{k: v for k, v in data.items() if k != "event"})

    @classmethod
    def from_json(cls, text: str | bytes) -> "StatusEvent":
        return cls.from_dict(decode_json_object(text, "status event", EventValidationError))

    @classmethod
    def from_msg(cls, msg: Any) -> "StatusEvent":
        return cls.from_json(_msg_data(msg))


@dataclass(frozen=True, kw_only=True)
class Accepted(StatusEvent):
    """The task is valid and queued (queue_position 0: its solve starts now)."""

    kind: ClassVar[str] = "accepted"
    queue_position: int = 0

    def _validate(self) -> None:
        _set(self, "queue_position", _count("queue_position", self.queue_position))


@dataclass(frozen=True, kw_only=True)
class Progress(StatusEvent):
    """One solver iteration of one stage."""

    kind: ClassVar[str] = "progress"
    iteration: int
    objective: float | None
    infeasibility: float | None
    stage: str = ""

    def _validate(self) -> None:
        _set(self, "iteration", _count("iteration", self.iteration))
        _set(self, "objective", _optional_float("objective", self.objective))
        _set(self, "infeasibility", _optional_float("infeasibility", self.infeasibility))
        _set(self, "stage", _truncated("stage", self.stage))


@dataclass(frozen=True, kw_only=True)
class Succeeded(StatusEvent):
    """The solve converged (the result follows on /jog_planner/result)."""

    kind: ClassVar[str] = "succeeded"
    bag_path: str | None = None
    solve_time_s: float = 0.0

    def _validate(self) -> None:
        _set(self, "bag_path", _optional_path("bag_path", self.bag_path))
        _set(self, "solve_time_s", _non_negative("solve_time_s", self.solve_time_s))


@dataclass(frozen=True, kw_only=True)
class Failed(StatusEvent):
    """The solve ended without a solution (time limit, infeasible, error): ``reason`` says why."""

    kind: ClassVar[str] = "failed"
    reason: str

    def _validate(self) -> None:
        _set(self, "reason", _truncated("reason", self.reason))


@dataclass(frozen=True, kw_only=True)
class Cancelled(StatusEvent):
    """The task was cancelled (on /jog_planner/cancel, or at shutdown: ``reason``)."""

    kind: ClassVar[str] = "cancelled"
    reason: str = ""

    def _validate(self) -> None:
        _set(self, "reason", _truncated("reason", self.reason))


@dataclass(frozen=True, kw_only=True)
class Rejected(StatusEvent):
    """The task was not accepted: invalid (``reason`` = the validation error) or the queue is full."""

    kind: ClassVar[str] = "rejected"
    reason: str

    def _validate(self) -> None:
        _set(self, "reason", _truncated("reason", self.reason))

    @classmethod
    def for_error(cls, error: SchemaError, **kwargs: Any) -> "Rejected":
        """The rejection of a task that failed validation (addressed to its id when it had a valid one)."""
        return cls(id=error.task_id, reason=str(error), **kwargs)


EVENT_TYPES: dict[str, type[StatusEvent]] = {c.kind: c for c in (Accepted, Progress, Succeeded, Failed, Cancelled,
                                                                  Rejected)}
EVENT_KINDS: tuple[str, ...] = tuple(EVENT_TYPES)


def event_from_json(text: str | bytes) -> StatusEvent:
    """Decode any status event (the ``event`` field picks its class)."""
    return StatusEvent.from_json(text)


# ---- result summary ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PeakGrf:
    """Peak vertical ground reaction force of each foot, in multiples of the subject's body weight."""

    left: float | None = None
    right: float | None = None

    def __post_init__(self) -> None:
        with _as_event_error():
            for name in ("left", "right"):
                _set(self, name, _optional_float(name, getattr(self, name)))


@dataclass(frozen=True, kw_only=True)
class ResultSummary(_JsonMessage):
    """The summary of a finished task (``/jog_planner/result`` and ``jog-predict solve``'s last line).

    ``start_stamp_ns``: the stamp of the motion's first sample (motion time, see interfaces.md), null when no
    motion was produced; ``solve_time_s``: wall-clock time of all stages; ``objective_terms``: e.g.
    ``{"tracking": f1, "effort": f2}`` of the last stage; ``constraint_violation``: IPOPT's final
    constraint violation; ``peak_grf_bw``: peak vertical GRF per foot / body weight; ``n_variables`` /
    ``n_constraints``: the size of the problem solved (design variables: the B-spline control points; rows of
    the last stage's NLP), the figures the thesis reports with each result; 0 when no problem was built.
    """

    id: str
    success: bool
    message: str = ""
    bag_path: str | None = None
    solve_time_s: float = 0.0
    objective_terms: dict[str, float | None] = field(default_factory=dict)
    peak_grf_bw: PeakGrf = field(default_factory=PeakGrf)
    iterations: int = 0
    constraint_violation: float | None = None
    start_stamp_ns: int | None = None
    n_variables: int = 0
    n_constraints: int = 0

    def __post_init__(self) -> None:
        with _as_event_error():
            _set(self, "id", _task_id(self.id))
            if not isinstance(self.success, bool):
                raise TaskValidationError("success", f"must be a boolean, got {_describe(self.success)}")
            _set(self, "message", _truncated("message", self.message))
            _set(self, "bag_path", _optional_path("bag_path", self.bag_path))
            _set(self, "solve_time_s", _non_negative("solve_time_s", self.solve_time_s))
            terms = self.objective_terms
            if not isinstance(terms, Mapping):
                raise TaskValidationError("objective_terms", f"must be an object, got {_describe(terms)}")
            if len(terms) > MAX_TERMS:
                raise TaskValidationError("objective_terms", f"has {len(terms)} entries, at most {MAX_TERMS}")
            clean = {}
            for k, v in terms.items():
                if not isinstance(k, str) or not k or len(k) > 64:
                    raise TaskValidationError(f"objective_terms.{_key_name(k)}",
                                              "term names must be strings of 1-64 characters")
                clean[k] = _optional_float(f"objective_terms.{_key_name(k)}", v)
            _set(self, "objective_terms", clean)
            if not isinstance(self.peak_grf_bw, PeakGrf):
                raise TaskValidationError("peak_grf_bw", f"must be an object, got {_describe(self.peak_grf_bw)}")
            _set(self, "iterations", _count("iterations", self.iterations))
            _set(self, "constraint_violation", _optional_float("constraint_violation", self.constraint_violation))
            if self.start_stamp_ns is not None:
                _set(self, "start_stamp_ns", _stamp("start_stamp_ns", self.start_stamp_ns))
            _set(self, "n_variables", _count("n_variables", self.n_variables))
            _set(self, "n_constraints", _count("n_constraints", self.n_constraints))

    # ---- from the core's objects (duck-typed: no import of jog_prediction here) ---------------------------
    @classmethod
    def from_solve_summary(cls, summary: Any, *, bag_path: str | None = None,
                           peak_grf_bw: PeakGrf | None = None, start_stamp_ns: int | None = None) -> "ResultSummary":
        """From a ``jog_prediction.motion.SolveSummary``."""
        return cls(id=summary.task_id, success=bool(summary.success), message=summary.message or "",
                   bag_path=None if bag_path is None else str(bag_path), solve_time_s=float(summary.wall_time_s),
                   objective_terms={k: float(v) for k, v in summary.objective_terms.items()},
                   peak_grf_bw=peak_grf_bw or PeakGrf(), iterations=int(summary.iterations),
                   constraint_violation=float(summary.constraint_violation), start_stamp_ns=start_stamp_ns,
                   n_variables=int(getattr(summary, "n_variables", 0)),
                   n_constraints=int(getattr(summary, "n_constraints", 0)))

    @classmethod
    def from_motion(cls, motion: Any, *, start_stamp_ns: int, bag_path: str | None = None) -> "ResultSummary":
        """From a ``jog_prediction.motion.Motion`` (its summary, and the peak vertical GRF of each foot)."""
        bw = float(motion.body_weight_n)
        peak = PeakGrf(left=float(motion.grf_left[:, 2].max()) / bw, right=float(motion.grf_right[:, 2].max()) / bw)
        return cls.from_solve_summary(motion.summary, bag_path=bag_path, peak_grf_bw=peak,
                                      start_stamp_ns=int(start_stamp_ns))

    # ---- codec ---------------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["objective_terms"] = dict(self.objective_terms)
        out["peak_grf_bw"] = {"left": self.peak_grf_bw.left, "right": self.peak_grf_bw.right}
        return out


    @classmethod
    def from_dict(cls, data: Any) -> "ResultSummary":
        if not isinstance(data, Mapping):
            raise EventValidationError(MESSAGE_FIELD, f"a result must be an object, got {_describe(data)}")
        _check_keys(cls, data, "")
        for name in _required(cls):
            if name not in data:
                raise EventValidationError(name, "required field missing")
        kwargs = dict(data)
        if "peak_grf_bw" in kwargs:
            peak = kwargs["peak_grf_bw"]
            if not isinstance(peak, Mapping):
                raise EventValidationError("peak_grf_bw", f"must be an object, got {_describe(peak)}")
            _check_keys(PeakGrf, peak, "peak_grf_bw")
            try:
                kwargs["peak_grf_bw"] = PeakGrf(**peak)
            except EventValidationError as e:
                raise e.prefixed("peak_grf_bw") from None
        for k in getattr(data.get("objective_terms"), "duplicates", ()):
            raise EventValidationError(f"objective_terms.{_key_name(k)}", "given more than once")
        return cls(**kwargs)

    @classmethod
    def from_json(cls, text: str | bytes) -> "ResultSummary":
        return cls.from_dict(decode_json_object(text, "result", EventValidationError))

    @classmethod
    def from_msg(cls, msg: Any) -> "ResultSummary":
        return cls.from_json(_msg_data(msg))
