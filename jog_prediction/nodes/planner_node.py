"""``planner_node``: the ROS 2 node ``jog_planner`` (interfaces.md, "Node planner_node").

A thin adapter over :func:`jog_prediction.pipeline.predict`:

* ``/jog_planner/task`` (std_msgs/String, JSON): each message is validated with :mod:`jog_msgs_py.task`; a
  malformed or hostile one is answered by one ``rejected`` event naming the field (nothing is written, the
  node keeps running). A valid task goes into a bounded FIFO queue (``queue_size`` tasks may wait behind the
  running one; one more is rejected ``"queue full"``) and is answered ``accepted`` with its queue position.
  A task without ``subject`` (or with a partial one) gets the node's ``default_subject``; a task's
  ``solver.max_time_s`` is capped at ``max_solve_time_s``.
* ONE worker thread runs ``predict()``, so the node stays responsive while a solve runs (the executor only
  runs the short subscription callbacks). Progress is published on ``/jog_planner/status`` throttled to the
  first iteration of each stage and then at most every 0.2 s; the solve ends with ``succeeded``, ``failed``
  (the solver's reason) or ``cancelled``.
* ``/jog_planner/cancel`` (std_msgs/String: a task id): a queued task is removed and answered ``cancelled``
  at once; for the running task the progress callback returns True, IPOPT stops at its next iteration and
  the node answers ``cancelled``.
* At start-up, before its subscriptions exist, the node warms up when ``warm_up`` is true
  (``pipeline.warm_up``: the default subject's model, node functions and derivatives), so that a request waits
  for its solve, not for set-up.
* On success (:meth:`MotionOutput.deliver`, the one publication path): ``/robot_description`` and
  ``/jog_planner/trajectory`` (transient_local) are published, then the bag ``<bag_dir>/<id>/`` is written
  with :func:`write_motion_bag` when ``record`` is true, then ``/jog_planner/result`` (transient_local), then
  ``/joint_states``, ``/jog_planner/grf/left|right``, ``/jog_planner/zmp`` and ``/jog_planner/skeleton``
  (MarkerArray) are streamed at the motion's pace with stamps in motion time (start =
  ``result.start_stamp_ns``, the same stamps as in the bag).
  ``/jog_planner/result`` is published for failed tasks as well (``success: false`` and the reason); a
  cancelled task has no result.

Parameters: config/planner.yaml (the defaults, read at start-up), overridable with ``--ros-args -p name:=value``
or ``--params-file FILE``.
"""
from __future__ import annotations

import dataclasses
import json
import math
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from jog_msgs_py import topics as T
from jog_msgs_py.events import (
    Accepted,
    Cancelled,
    Failed,
    Progress,
    Rejected,
    ResultSummary,
    StatusEvent,
    Succeeded,
)
from jog_msgs_py.task import (
    MESSAGE_FIELD,
    JogTask,
    SchemaError,
    SubjectSpec,
    TaskValidationError,
    decode_json_object,
)

NODE_NAME = "jog_planner"
MIN_SAMPLE_RATE_HZ = 100.0  # interfaces.md: samples at >= 100 Hz
PROGRESS_PERIOD_S = 0.2  # at most one progress event per 0.2 s (plus the first iteration of every stage)
SUBJECT_FIELDS = ("stature_m", "mass_kg", "sex", "strength_scale")
TERMINAL_EVENTS = ("succeeded", "failed", "cancelled", "rejected")


# ---- parameters --------------------------------------------------------------------------------------------
def _flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    if isinstance(value, Mapping):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    else:
        out[prefix] = value


def load_parameter_defaults(path: str | Path | None = None) -> dict[str, Any]:
    """The parameters of config/planner.yaml (a ROS parameter file), flattened to dotted names."""
    if path is None:
        from jog_prediction.resources import config_path

        path = config_path("planner.yaml")
    with open(path, encoding="utf-8") as fh:
        doc = yaml.safe_load(fh) or {}
    out: dict[str, Any] = {}
    for section in doc.values():  # "/**" (any node) or the node name
        if isinstance(section, Mapping) and "ros__parameters" in section:
            _flatten("", section["ros__parameters"], out)
    if not out:
        raise ValueError(f"{path}: no ros__parameters section")
    return out


@dataclass(frozen=True)
class PlannerConfig:
    """The node's validated parameters."""

    bag_dir: Path
    record: bool
    sample_rate_hz: float
    max_solve_time_s: float
    queue_size: int
    default_subject: dict[str, Any]
    warm_up: bool = True

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> "PlannerConfig":
        def number(name: str) -> float:
            v = values[name]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
                raise ValueError(f"parameter {name} must be a finite number, got {v!r}")
            return float(v)

        bag_dir = values["bag_dir"]
        if not isinstance(bag_dir, str) or not bag_dir.strip():
            raise ValueError(f"parameter bag_dir must be a non-empty path, got {bag_dir!r}")
        record = values["record"]
        if not isinstance(record, bool):
            raise ValueError(f"parameter record must be true or false, got {record!r}")
        rate = number("sample_rate_hz")
        if rate < MIN_SAMPLE_RATE_HZ:
            raise ValueError(f"parameter sample_rate_hz must be >= {MIN_SAMPLE_RATE_HZ:g} Hz "
                             f"(interfaces.md), got {rate:g}")
        max_time = number("max_solve_time_s")
        if max_time <= 0:
            raise ValueError(f"parameter max_solve_time_s must be > 0, got {max_time:g}")
        qsize = values["queue_size"]
        if isinstance(qsize, bool) or not isinstance(qsize, int) or qsize < 0:
            raise ValueError(f"parameter queue_size must be an integer >= 0, got {qsize!r}")
        warm = values.get("warm_up", True)
        if not isinstance(warm, bool):
            raise ValueError(f"parameter warm_up must be true or false, got {warm!r}")
        subject = {k: values[f"default_subject.{k}"] for k in SUBJECT_FIELDS}
        try:
            SubjectSpec(**subject)
        except TaskValidationError as e:
            raise ValueError(f"parameter default_subject.{e.field}: {e.message}") from None
        return cls(bag_dir=Path(bag_dir).expanduser().absolute(), record=record, sample_rate_hz=rate,
                   max_solve_time_s=max_time, queue_size=qsize, default_subject=subject, warm_up=warm)


def parse_task(text: Any, config: PlannerConfig) -> JogTask:
    """A task message's JSON -> a validated JogTask with the node's defaults (default subject, time cap).

    Raises TaskValidationError (naming the field, with the task id when it had a valid one)."""
    if not isinstance(text, str):
        raise TaskValidationError(MESSAGE_FIELD, f"expected a std_msgs/String, got {type(text).__name__}")
    data = decode_json_object(text, "task")
    if isinstance(data, dict):
        subject = data.get("subject")
        if "subject" not in data:
            data["subject"] = dict(config.default_subject)
        elif isinstance(subject, dict):  # partial subject: the node's defaults fill the rest
            for k, v in config.default_subject.items():
                subject.setdefault(k, v)
    task = JogTask.from_dict(data)
    if task.solver.max_time_s > config.max_solve_time_s:
        task = dataclasses.replace(task, solver=dataclasses.replace(task.solver,
                                                                    max_time_s=config.max_solve_time_s))
    return task


# ---- the publication path of a solved motion ----------------------------------------------------------------
class MotionOutput:
    """Publishers of a solved motion and its bag: the node's one publication path (also used by the test of
    the success path, which cannot run through a real solve until the stride solve converges)."""

    def __init__(self, node, config: PlannerConfig) -> None:
        from jog_msgs_py.topics import qos_profile
        from geometry_msgs.msg import PointStamped, WrenchStamped
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        from trajectory_msgs.msg import JointTrajectory
        from visualization_msgs.msg import MarkerArray

        self.node = node
        self.config = config
        pub = node.create_publisher
        self.robot_description = pub(String, T.ROBOT_DESCRIPTION.name, qos_profile(T.ROBOT_DESCRIPTION))
        self.trajectory = pub(JointTrajectory, T.TRAJECTORY.name, qos_profile(T.TRAJECTORY))
        self.result = pub(String, T.RESULT.name, qos_profile(T.RESULT))
        self.joint_states = pub(JointState, T.JOINT_STATES.name, qos_profile(T.JOINT_STATES))
        self.grf_left = pub(WrenchStamped, T.GRF_LEFT.name, qos_profile(T.GRF_LEFT))
        self.grf_right = pub(WrenchStamped, T.GRF_RIGHT.name, qos_profile(T.GRF_RIGHT))
        self.zmp = pub(PointStamped, T.ZMP.name, qos_profile(T.ZMP))
        self.skeleton = pub(MarkerArray, T.SKELETON.name, qos_profile(T.SKELETON))

    def publish_result(self, summary: ResultSummary) -> None:
        self.result.publish(summary.to_msg())

    def deliver(self, motion, status_events: Sequence[StatusEvent] = (), *,
                stop: Callable[[], bool] | None = None, pace: bool = True) -> tuple[Succeeded, ResultSummary]:
        """Publish a solved motion, record it (when ``record``) and stream its samples; return the ``succeeded``
        event (not yet published: the caller puts it on /jog_planner/status) and the result summary.

        Order: ``/robot_description`` and ``/jog_planner/trajectory`` (transient_local) first, as soon as the
        audited motion exists (what a controller waits for; the bag took ~0.2 s more before it); then the bag
        (written under a temporary name, renamed when complete; its status topic holds ``status_events`` + the
        succeeded event); then ``/jog_planner/result`` (with the bag's path); then every sample of
        joint_states / grf left / grf right / zmp / skeleton, paced at the motion's own time when ``pace`` (a
        whole stride is then played once, in real time), stamped start + time_s. A bag that cannot be written
        raises after the trajectory is out: the caller reports ``failed`` with the reason, no result.
        ``stop()`` returning True ends the stream early (node shutdown)."""
        from jog_msgs_py import conversions as C
        from jog_prediction.analysis.skeleton import skeleton_from_motion
        from jog_prediction.bag import write_motion_bag

        cfg = self.config
        t0 = time.time_ns()
        self.robot_description.publish(C.string_message(motion.urdf))
        self.trajectory.publish(C.joint_trajectory(motion, t0))
        bag_path = str(cfg.bag_dir / motion.task_id) if cfg.record else None
        summary = ResultSummary.from_motion(motion, start_stamp_ns=t0, bag_path=bag_path)
        succeeded = Succeeded(id=motion.task_id, bag_path=bag_path, solve_time_s=summary.solve_time_s)
        if cfg.record:
            written = write_motion_bag(motion, cfg.bag_dir, t0, result_json=summary.to_dict(),
                                       status_events=[ev.to_dict() for ev in (*status_events, succeeded)])
            if str(written) != bag_path:  # the writer's final path is the authority
                bag_path = str(written)
                summary = dataclasses.replace(summary, bag_path=bag_path)
                succeeded = Succeeded(id=motion.task_id, bag_path=bag_path, solve_time_s=summary.solve_time_s,
                                      stamp_ns=succeeded.stamp_ns)
        self.result.publish(summary.to_msg())
        states = C.joint_states(motion, t0)
        left = C.wrenches(motion.grf_left, motion.time_s, t0)
        right = C.wrenches(motion.grf_right, motion.time_s, t0)
        zmp = {C.to_ns(p.header.stamp): p for p in C.zmp_points(motion.zmp, motion.time_s, t0)}
        skeleton = C.skeleton_marker_arrays(skeleton_from_motion(motion), t0)
        stamps = C.sample_stamps_ns(motion.time_s, t0)
        wall0 = time.monotonic()
        for i, stamp in enumerate(stamps):
            if stop is not None and stop():
                break
            if pace:
                delay = wall0 + (int(stamp) - t0) / 1e9 - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            self.joint_states.publish(states[i])
            self.grf_left.publish(left[i])
            self.grf_right.publish(right[i])
            point = zmp.get(int(stamp))
            if point is not None:
                self.zmp.publish(point)
            self.skeleton.publish(skeleton[i])
        return succeeded, summary


# ---- the node -------------------------------------------------------------------------------------------
@dataclass
class _Job:
    task: JogTask
    cancel: threading.Event = dataclasses.field(default_factory=threading.Event)
    events: list = dataclasses.field(default_factory=list)  # this task's status events (for its bag)


def _declare(node, defaults: Mapping[str, Any]) -> dict[str, Any]:
    from rcl_interfaces.msg import ParameterDescriptor

    values = {}
    for name, default in defaults.items():
        # dynamic typing: `-p sample_rate_hz:=100` (an integer) must not be refused for a float default
        p = node.declare_parameter(name, default, ParameterDescriptor(dynamic_typing=True))
        values[name] = p.value
    return values


class PlannerNode:
    """The node ``jog_planner``: subscriptions, the bounded queue, the worker thread and the outputs."""

    def __init__(self, *, node_name: str = NODE_NAME, parameter_file: str | Path | None = None,
                 context=None) -> None:
        from rclpy.node import Node
        from std_msgs.msg import String

        from jog_msgs_py.topics import qos_profile

        self.node = Node(node_name, context=context)
        self.log = self.node.get_logger()
        self.config = PlannerConfig.from_parameters(_declare(self.node, load_parameter_defaults(parameter_file)))
        if self.config.warm_up:
            # Before the subscriptions exist, not in the worker: CasADi's graph building holds the GIL for
            # seconds at a time, and a task arriving meanwhile waited that long for its ``accepted``.
            self._warm_up()
        self._status_pub = self.node.create_publisher(String, T.STATUS.name, qos_profile(T.STATUS))
        self.output = MotionOutput(self.node, self.config)
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._queue: deque[_Job] = deque()
        self._running: _Job | None = None
        self._shutdown = threading.Event()
        self._status_lock = threading.Lock()
        self.node.create_subscription(String, T.TASK.name, self._on_task, qos_profile(T.TASK))
        self.node.create_subscription(String, T.CANCEL.name, self._on_cancel, qos_profile(T.CANCEL))
        self._worker = threading.Thread(target=self._work, name="jog_planner_worker", daemon=True)
        self._worker.start()
        c = self.config
        self.log.info(f"ready: bag_dir={c.bag_dir} record={c.record} sample_rate_hz={c.sample_rate_hz:g} "
                      f"max_solve_time_s={c.max_solve_time_s:g} queue_size={c.queue_size} warm_up={c.warm_up} "
                      f"default_subject={c.default_subject}")

    # ---- status --------------------------------------------------------------------------------------------
    def _publish_status(self, event: StatusEvent, job: _Job | None = None) -> None:
        with self._status_lock:
            self._status_pub.publish(event.to_msg())
        if job is not None:
            job.events.append(event)

    # ---- inputs --------------------------------------------------------------------------------------------
    def _on_task(self, msg) -> None:
        try:
            self._accept(msg)
        except Exception as exc:  # never let one message take the node down
            self.log.error(f"task message: internal error {type(exc).__name__}: {exc}")
            try:
                self._publish_status(Rejected(id=None, reason=f"{MESSAGE_FIELD}: internal error while reading "
                                                              f"the task ({type(exc).__name__})"))
            except Exception:
                pass

    def _accept(self, msg) -> None:
        try:
            task = parse_task(getattr(msg, "data", None), self.config)
        except SchemaError as e:
            self.log.warning(f"rejected task: {e}")
            self._publish_status(Rejected.for_error(e))
            return
        with self._lock:
            if self._running is not None and self._running.task.id == task.id or \
                    any(j.task.id == task.id for j in self._queue):
                reason = "id: a task with this id is already queued or running"
            elif self.config.record and (self.config.bag_dir / task.id).exists():
                reason = f"id: the bag {self.config.bag_dir / task.id} already exists (use another id)"
            else:
                reason = ""
            # tasks ahead of this one: the running task (or the one the worker is about to start) + the waiting
            position = len(self._queue) + (1 if self._running is not None else 0)
            if not reason and position > self.config.queue_size:  # queue_size may wait behind the running one
                reason = "queue full"
            if not reason:
                job = _Job(task)
                # published under the lock: "accepted" always precedes the worker's first event for the task
                self._publish_status(Accepted(id=task.id, queue_position=position), job)
                self._queue.append(job)
                self._wake.notify()
        if reason:
            self.log.warning(f"rejected task {task.id}: {reason}")
            self._publish_status(Rejected(id=task.id, reason=reason))
        else:
            self.log.info(f"accepted task {task.id} (queue position {position})")

    def _on_cancel(self, msg) -> None:
        try:
            task_id = getattr(msg, "data", "")
            task_id = task_id.strip() if isinstance(task_id, str) else ""
            with self._lock:
                queued = next((j for j in self._queue if j.task.id == task_id), None)
                if queued is not None:
                    self._queue.remove(queued)
                    self._publish_status(Cancelled(id=task_id, reason=""), queued)
                    self.log.info(f"cancelled queued task {task_id}")
                    return
                running = self._running if self._running is not None and self._running.task.id == task_id else None
                if running is not None:
                    running.cancel.set()  # the progress callback returns True at the next iteration
                    self.log.info(f"cancelling running task {task_id}")
                    return
            shown = task_id if len(task_id) <= 64 else task_id[:64] + "..."
            self.log.warning(f"cancel: no queued or running task {shown!r}")
        except Exception as exc:
            self.log.error(f"cancel message: internal error {type(exc).__name__}: {exc}")

    # ---- the worker ----------------------------------------------------------------------------------------
    def _warm_up(self) -> None:
        """Build, before the first request, what a solve first builds (IPOPT's plugin, the default subject's model,
        the node functions and their derivatives, which every subject and load shares: ~2 s, or the one-time
        compile on a new machine; formerly paid by the first task)."""
        try:
            from jog_prediction.pipeline import warm_up

            seconds = warm_up(parse_task(json.dumps({"id": "warm_up"}), self.config))
            self.log.info(f"warmed up in {seconds:.2f} s (model, node functions and derivatives, shared by every "
                          f"subject and load)")
        except Exception as exc:  # a failed warm-up costs the first task time, nothing else
            self.log.warning(f"warm-up failed ({type(exc).__name__}: {exc}); the first task builds everything")

    def _work(self) -> None:
        while not self._shutdown.is_set():
            with self._lock:
                while not self._queue and not self._shutdown.is_set():
                    self._wake.wait(0.5)
                if self._shutdown.is_set():
                    return
                job = self._queue.popleft()
                self._running = job
            try:
                self._run(job)
            except Exception as exc:  # the worker survives anything a task does
                self.log.error(f"task {job.task.id}: internal error {type(exc).__name__}: {exc}")
                try:
                    self._publish_status(Failed(id=job.task.id, reason=f"internal error: {type(exc).__name__}: "
                                                                       f"{exc}"), job)
                except Exception:
                    pass
            finally:
                with self._lock:
                    self._running = None

    def _stopping(self, job: _Job) -> bool:
        return job.cancel.is_set() or self._shutdown.is_set()

    def _run(self, job: _Job) -> None:
        from jog_prediction.pipeline import predict

        task = job.task
        if self._stopping(job):
            self._publish_status(Cancelled(id=task.id, reason=self._cancel_reason()), job)
            return
        last = {"stage": None, "t": -math.inf}

        def progress(p) -> bool:
            if self._stopping(job):
                return True
            now = time.monotonic()
            if p.stage != last["stage"] or now - last["t"] >= PROGRESS_PERIOD_S:
                last["stage"], last["t"] = p.stage, now
                self._publish_status(Progress(id=task.id, iteration=int(p.iteration), objective=float(p.objective),
                                              infeasibility=float(p.infeasibility), stage=str(p.stage)), job)
            return self._stopping(job)

        self.log.info(f"solving task {task.id} (max {task.solver.max_time_s:g} s)")
        # sampled at the node's rate inside predict(), so the published samples are the audited ones
        prediction = predict(task, progress, sample_rate_hz=self.config.sample_rate_hz)
        if self._stopping(job):
            self._publish_status(Cancelled(id=task.id, reason=self._cancel_reason()), job)
            self.log.info(f"task {task.id} cancelled")
            return
        if not prediction.success:
            reason = prediction.summary.message or "the solve failed without a reason"
            self.output.publish_result(ResultSummary.from_solve_summary(prediction.summary))
            self._publish_status(Failed(id=task.id, reason=reason), job)
            self.log.warning(f"task {task.id} failed: {reason}")
            return
        try:
            succeeded, _ = self.output.deliver(prediction.motion, job.events, stop=self._shutdown.is_set)
        except Exception as exc:
            reason = f"the motion was solved but could not be recorded/published: {type(exc).__name__}: {exc}"
            self._publish_status(Failed(id=task.id, reason=reason), job)
            self.log.error(f"task {task.id}: {reason}")
            return
        self._publish_status(succeeded, job)
        self.log.info(f"task {task.id} succeeded (bag: {succeeded.bag_path})")

    def _cancel_reason(self) -> str:
        return "node shutting down" if self._shutdown.is_set() else ""

    # ---- shutdown ------------------------------------------------------------------------------------------
    def shutdown(self, timeout_s: float = 3.0) -> None:
        """Stop the worker: queued tasks are answered ``cancelled`` ("node shutting down"), the running solve
        is stopped at its next iteration."""
        self._shutdown.set()
        with self._lock:
            queued = list(self._queue)
            self._queue.clear()
            self._wake.notify_all()
        for job in queued:
            try:
                self._publish_status(Cancelled(id=job.task.id, reason="node shutting down"), job)
            except Exception:
                pass
        self._worker.join(timeout_s)


def main(argv: list[str] | None = None) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    args = sys.argv if argv is None else argv
    rclpy.init(args=args)
    planner = None
    try:
        try:
            planner = PlannerNode()
        except ValueError as exc:  # invalid parameters
            print(f"planner_node: {exc}", file=sys.stderr)
            return 2
        executor = SingleThreadedExecutor()
        executor.add_node(planner.node)
        try:
            executor.spin()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        return 0
    finally:
        if planner is not None:
            planner.shutdown()
            try:
                planner.node.destroy_node()
            except Exception:
                pass
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
