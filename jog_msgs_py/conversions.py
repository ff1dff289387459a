"""Motion <-> ROS 2 messages.

Stamps are motion time: a sample at ``time_s[i]`` (seconds from the start of the motion) is stamped
``t0 + time_s[i]``, where ``t0`` is the start stamp the caller chooses (e.g. the wall clock at publication)
and which ``result`` reports. All stamps are computed in integer nanoseconds, so that a reader can match
samples of different topics by exact stamp equality.

ZMP where it is undefined: ``Motion.zmp`` is nan while the feet carry no vertical load (flight). Such
samples are *skipped* on ``/jog_planner/zmp``: a PointStamped has no validity flag and nan coordinates break
RViz and naive consumers. :func:`zmp_from_points` rebuilds the nan entries from the missing stamps.

Skeleton markers (``/jog_planner/skeleton``): :func:`skeleton_marker_arrays` draws a
``jog_prediction.analysis.skeleton.Skeleton`` as one MarkerArray per sample (see ``docs/skeleton.md``).
"""
from __future__ import annotations

import array
import json
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, PointStamped, WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Header, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from jog_msgs_py.topics import WORLD_FRAME

_NS = 1_000_000_000


# --- time -----------------------------------------------------------------------------------------------

def to_ns(stamp: Time | Duration | int) -> int:
    """Nanoseconds of a builtin_interfaces Time/Duration (an int passes through)."""
    if isinstance(stamp, (Time, Duration)):
        return int(stamp.sec) * _NS + int(stamp.nanosec)
    return int(stamp)


def time_from_ns(ns: int) -> Time:
    sec, nanosec = divmod(int(ns), _NS)
    return Time(sec=sec, nanosec=nanosec)


def duration_from_ns(ns: int) -> Duration:
    sec, nanosec = divmod(int(ns), _NS)
    return Duration(sec=sec, nanosec=nanosec)


def offsets_ns(time_s: np.ndarray) -> np.ndarray:
    """Integer nanoseconds of the motion's time grid (the one rounding every topic shares)."""
    return np.rint(np.asarray(time_s, dtype=np.float64) * _NS).astype(np.int64)


def sample_stamps_ns(time_s: np.ndarray, start_stamp: Time | int) -> np.ndarray:
    """Stamp (ns) of every sample: start stamp + time_s."""
    return to_ns(start_stamp) + offsets_ns(time_s)


def _doubles(values: np.ndarray) -> array.array:
    # array('d') is what the generated setters store; building it from bytes skips per-element checks.
    return array.array("d", np.ascontiguousarray(values, dtype=np.float64).tobytes())


def _header(stamp_ns: int, frame_id: str) -> Header:
    return Header(stamp=time_from_ns(stamp_ns), frame_id=frame_id)


# --- Motion -> messages ---------------------------------------------------------------------------------

def joint_trajectory(motion, start_stamp: Time | int, frame_id: str = WORLD_FRAME) -> JointTrajectory:
    """The whole motion as one JointTrajectory: header stamp = start stamp, time_from_start = time_s."""
    msg = JointTrajectory(header=_header(to_ns(start_stamp), frame_id), joint_names=list(motion.dof_names))
    offs = offsets_ns(motion.time_s)
    points = []
    for i, off in enumerate(offs):
        points.append(JointTrajectoryPoint(
            positions=_doubles(motion.q[i]), velocities=_doubles(motion.qd[i]),
            accelerations=_doubles(motion.qdd[i]), effort=_doubles(motion.tau[i]),
            time_from_start=duration_from_ns(int(off))))
    msg.points = points
    return msg


def joint_states(motion, start_stamp: Time | int) -> list[JointState]:
    """One JointState per sample: position q, velocity qd, effort tau (root entries = residual)."""
    names = list(motion.dof_names)
    out = []
    for i, stamp in enumerate(sample_stamps_ns(motion.time_s, start_stamp)):
        out.append(JointState(header=_header(int(stamp), ""), name=names, position=_doubles(motion.q[i]),
                              velocity=_doubles(motion.qd[i]), effort=_doubles(motion.tau[i])))
    return out


def wrench_stamped(wrench: Sequence[float], stamp_ns: int, frame_id: str = WORLD_FRAME) -> WrenchStamped:
    """(fx, fy, fz, mx, my, mz) -> WrenchStamped; torque is the moment about the frame's origin."""
    msg = WrenchStamped(header=_header(stamp_ns, frame_id))
    f = msg.wrench.force
    m = msg.wrench.torque
    f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in wrench)
    return msg


def wrenches(grf: np.ndarray, time_s: np.ndarray, start_stamp: Time | int) -> list[WrenchStamped]:
    """One WrenchStamped per sample of an (n, 6) world wrench array (e.g. ``motion.grf_left``)."""
    return [wrench_stamped(grf[i], int(s)) for i, s in enumerate(sample_stamps_ns(time_s, start_stamp))]


def zmp_points(zmp: np.ndarray, time_s: np.ndarray, start_stamp: Time | int) -> list[PointStamped]:
    """PointStamped per sample where the ZMP is defined; nan samples are skipped (see module doc)."""
    out = []
    for i, stamp in enumerate(sample_stamps_ns(time_s, start_stamp)):
        p = zmp[i]
        if not np.all(np.isfinite(p)):
            continue
        msg = PointStamped(header=_header(int(stamp), WORLD_FRAME))
        msg.point.x, msg.point.y, msg.point.z = float(p[0]), float(p[1]), float(p[2])
        out.append(msg)
    return out


def string_message(text: str) -> String:
    return String(data=text)


def json_message(payload: Mapping[str, Any] | str) -> String:
    """std_msgs/String carrying JSON (a str is taken as already-encoded JSON and checked)."""
    if isinstance(payload, str):
        json.loads(payload)  # refuse to publish something consumers cannot parse
        return String(data=payload)
    return String(data=json.dumps(payload, allow_nan=False, separators=(",", ":")))


# --- skeleton -> markers --------------------------------------------------------------------------------

# Namespaces and ids of the skeleton markers: fixed, so that each sample's array replaces the previous one.
SKELETON_NS_SEGMENTS = "skeleton/segments"  # id 0, LINE_LIST: one line per segment
SKELETON_NS_JOINTS = "skeleton/joints"  # id 0, SPHERE_LIST: one sphere per anatomical joint
SKELETON_NS_GRF = "skeleton/grf"  # id 0 = left foot, id 1 = right foot, ARROW
SKELETON_NS_ZMP = "skeleton/zmp"  # id 0, SPHERE
GRF_MARKER_IDS = {"left": 0, "right": 1}
SEGMENT_WIDTH_M = 0.02  # LINE_LIST line width (scale.x)
JOINT_DIAMETER_M = 0.04  # SPHERE_LIST sphere diameter (scale.x = y = z)
GRF_SHAFT_DIAMETER_M = 0.015  # ARROW with two points: scale.x = shaft diameter,
GRF_HEAD_DIAMETER_M = 0.04  # scale.y = head diameter,
GRF_HEAD_LENGTH_M = 0.05  # scale.z = head length
ZMP_DIAMETER_M = 0.05
_COLOURS = {
    SKELETON_NS_SEGMENTS: (0.85, 0.85, 0.85, 1.0),
    SKELETON_NS_JOINTS: (0.2, 0.4, 1.0, 1.0),
    "left": (1.0, 0.25, 0.25, 0.9),  # port red
    "right": (0.25, 0.85, 0.25, 0.9),  # starboard green
    SKELETON_NS_ZMP: (1.0, 0.85, 0.0, 1.0),
}


def _colour(key: str) -> ColorRGBA:
    r, g, b, a = _COLOURS[key]
    return ColorRGBA(r=r, g=g, b=b, a=a)


def _points(xyz: np.ndarray) -> list[Point]:
    return [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in np.asarray(xyz, dtype=np.float64)]


def _marker(header: Header, ns: str, marker_id: int, marker_type: int) -> Marker:
    m = Marker(header=header, ns=ns, id=marker_id, type=marker_type, action=Marker.ADD)
    m.pose.orientation.w = 1.0  # identity: the points are world coordinates
    return m


def _deleted(header: Header, ns: str, marker_id: int, marker_type: int) -> Marker:
    return Marker(header=header, ns=ns, id=marker_id, type=marker_type, action=Marker.DELETE)


def skeleton_marker_arrays(skeleton, start_stamp: Time | int, frame_id: str = WORLD_FRAME, *,
                           metres_per_bw: float = 1.0) -> list[MarkerArray]:
    """One ``visualization_msgs/MarkerArray`` per sample of a Skeleton, every marker stamped start + t.

    Each array holds the same namespaces and ids, so a viewer replaces the previous sample's markers:

    - ``skeleton/segments`` id 0: LINE_LIST, two points per segment (parent, child), width
      ``SEGMENT_WIDTH_M`` (2 cm);
    - ``skeleton/joints`` id 0: SPHERE_LIST, one point per anatomical joint (``skeleton.joint_names``
      order), diameter ``JOINT_DIAMETER_M`` (4 cm);
    - ``skeleton/grf`` id 0 (left foot), id 1 (right foot): ARROW given by two points, from the foot's
      centre of pressure to COP + force * ``metres_per_bw`` / body weight: **1 m per body weight** by
      default (so a 2.5 BW running peak is a 2.5 m arrow); shaft 1.5 cm, head 4 cm wide and 5 cm long.
      While a foot is unloaded the array carries action DELETE for its id instead (nothing is drawn);
    - ``skeleton/zmp`` id 0: SPHERE of diameter ``ZMP_DIAMETER_M`` (5 cm) at the ZMP; action DELETE
      while the ZMP is undefined (nan).

    Poses are identity, points are in ``frame_id`` (``world``); lifetime 0 (until replaced).
    """
    if metres_per_bw <= 0.0:
        raise ValueError(f"metres_per_bw must be > 0, got {metres_per_bw}")
    scale = float(metres_per_bw) / float(skeleton.body_weight_n)
    joints = np.asarray(skeleton.joint_positions, dtype=np.float64)
    points = np.asarray(skeleton.points, dtype=np.float64)
    seg = np.asarray(skeleton.segments, dtype=int).reshape(-1, 2)
    out = []
    for k, stamp in enumerate(sample_stamps_ns(skeleton.time_s, start_stamp)):
        header = _header(int(stamp), frame_id)
        lines = _marker(header, SKELETON_NS_SEGMENTS, 0, Marker.LINE_LIST)
        lines.scale.x = SEGMENT_WIDTH_M
        lines.color = _colour(SKELETON_NS_SEGMENTS)
        lines.points = _points(points[k][seg.reshape(-1)])
        spheres = _marker(header, SKELETON_NS_JOINTS, 0, Marker.SPHERE_LIST)
        spheres.scale.x = spheres.scale.y = spheres.scale.z = JOINT_DIAMETER_M
        spheres.color = _colour(SKELETON_NS_JOINTS)
        spheres.points = _points(joints[k])
        markers = [lines, spheres]
        for foot in skeleton.feet:
            marker_id = GRF_MARKER_IDS[foot.side]
            cop = foot.cop[k]
            if not (foot.loaded[k] and np.all(np.isfinite(cop))):
                markers.append(_deleted(header, SKELETON_NS_GRF, marker_id, Marker.ARROW))
                continue
            arrow = _marker(header, SKELETON_NS_GRF, marker_id, Marker.ARROW)
            arrow.scale.x, arrow.scale.y, arrow.scale.z = (GRF_SHAFT_DIAMETER_M, GRF_HEAD_DIAMETER_M,
                                                           GRF_HEAD_LENGTH_M)
            arrow.color = _colour(foot.side)
            arrow.points = _points(np.stack([cop, cop + scale * np.asarray(foot.force[k], dtype=np.float64)]))
            markers.append(arrow)
        zmp = np.asarray(skeleton.zmp[k], dtype=np.float64)
        if np.all(np.isfinite(zmp)):
            ball = _marker(header, SKELETON_NS_ZMP, 0, Marker.SPHERE)
            ball.pose.position.x, ball.pose.position.y, ball.pose.position.z = (float(v) for v in zmp)
            ball.scale.x = ball.scale.y = ball.scale.z = ZMP_DIAMETER_M
            ball.color = _colour(SKELETON_NS_ZMP)
            markers.append(ball)
        else:
            markers.append(_deleted(header, SKELETON_NS_ZMP, 0, Marker.SPHERE))
        out.append(MarkerArray(markers=markers))
    return out


# --- messages -> arrays ---------------------------------------------------------------------------------

def trajectory_arrays(msg: JointTrajectory) -> dict[str, Any]:
    """JointTrajectory -> dict(start_stamp_ns, dof_names, time_s, q, qd, qdd, tau)."""
    n, nd = len(msg.points), len(msg.joint_names)

    def stack(attr: str) -> np.ndarray:
        out = np.full((n, nd), np.nan)
        for i, p in enumerate(msg.points):
            vals = getattr(p, attr)
            if len(vals):
                out[i] = np.frombuffer(vals, dtype=np.float64) if isinstance(vals, array.array) else vals
        return out

    offs = np.array([to_ns(p.time_from_start) for p in msg.points], dtype=np.int64)
    return {
        "start_stamp_ns": to_ns(msg.header.stamp),
        "dof_names": tuple(msg.joint_names),
        "time_offsets_ns": offs,
        "time_s": offs / _NS,
        "q": stack("positions"),
        "qd": stack("velocities"),
        "qdd": stack("accelerations"),
        "tau": stack("effort"),
    }


def joint_state_arrays(msgs: Iterable[JointState]) -> dict[str, Any]:
    """JointState samples -> dict(stamps_ns, names, position, velocity, effort) as (n, nd) arrays."""
    msgs = list(msgs)
    names = tuple(msgs[0].name) if msgs else ()
    for m in msgs:
        if tuple(m.name) != names:
            raise ValueError("JointState samples do not all carry the same joint names")
    return {
        "stamps_ns": np.array([to_ns(m.header.stamp) for m in msgs], dtype=np.int64),
        "names": names,
        "position": np.array([np.asarray(m.position) for m in msgs]).reshape(len(msgs), len(names)),
        "velocity": np.array([np.asarray(m.velocity) for m in msgs]).reshape(len(msgs), len(names)),
        "effort": np.array([np.asarray(m.effort) for m in msgs]).reshape(len(msgs), len(names)),
    }


def wrench_array(msgs: Iterable[WrenchStamped]) -> tuple[np.ndarray, np.ndarray]:
    """WrenchStamped samples -> (stamps_ns (n,), wrenches (n, 6) = force, torque)."""
    msgs = list(msgs)
    stamps = np.array([to_ns(m.header.stamp) for m in msgs], dtype=np.int64)
    vals = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                      m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z] for m in msgs],
                    dtype=np.float64).reshape(len(msgs), 6)
    return stamps, vals


def point_array(msgs: Iterable[PointStamped]) -> tuple[np.ndarray, np.ndarray]:
    """PointStamped samples -> (stamps_ns (n,), points (n, 3))."""
    msgs = list(msgs)
    stamps = np.array([to_ns(m.header.stamp) for m in msgs], dtype=np.int64)
    vals = np.array([[m.point.x, m.point.y, m.point.z] for m in msgs], dtype=np.float64).reshape(len(msgs), 3)
    return stamps, vals


def align_to_stamps(grid_ns: np.ndarray, stamps_ns: np.ndarray, values: np.ndarray,
                    what: str = "samples") -> np.ndarray:
    """Place stamped values on a stamp grid; grid entries without a sample are nan.

    Stamps must match the grid exactly (they were computed with the same integer rounding); a stamp that
    is not on the grid is an error rather than something to interpolate silently.
    """
    grid_ns = np.asarray(grid_ns, dtype=np.int64)
    out = np.full((len(grid_ns),) + values.shape[1:], np.nan)
    if len(stamps_ns) == 0:
        return out
    idx = np.searchsorted(grid_ns, stamps_ns)
    ok = (idx < len(grid_ns)) & (grid_ns[np.minimum(idx, len(grid_ns) - 1)] == stamps_ns)
    if not np.all(ok):
        bad = np.asarray(stamps_ns)[~ok][0]
        raise ValueError(f"{what}: stamp {bad} ns is not on the motion's time grid")
    out[idx] = values
    return out


def zmp_from_points(msgs: Iterable[PointStamped], grid_ns: np.ndarray) -> np.ndarray:
    """(n, 3) ZMP on the sample grid, nan where no point was published (flight)."""
    stamps, vals = point_array(msgs)
    return align_to_stamps(grid_ns, stamps, vals, "ZMP")
