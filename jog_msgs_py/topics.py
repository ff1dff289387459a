"""Topic names, message types and QoS of the planner's interface, defined once (see interfaces.md).

Plain data, so that the core (the bag writer, the command-line tools) can use the names and the QoS without
importing rclpy; :func:`qos_profile` builds the ``rclpy.qos.QoSProfile`` for the ROS adapters and imports
rclpy only when called.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

RELIABILITIES = ("reliable", "best_effort")
DURABILITIES = ("volatile", "transient_local")
HISTORIES = ("keep_last", "keep_all")


@dataclass(frozen=True)
class QosSpec:
    """The policies our publishers offer; the rest stay at the RMW defaults (deadline, lifespan,
    liveliness unspecified), which is also what a subscriber needs to match them."""

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 10

    def __post_init__(self) -> None:
        for field_name, value, allowed in (("reliability", self.reliability, RELIABILITIES),
                                           ("durability", self.durability, DURABILITIES),
                                           ("history", self.history, HISTORIES)):
            if value not in allowed:
                raise ValueError(f"QosSpec.{field_name} must be one of {allowed}, got {value!r}")
        if self.depth < 1:
            raise ValueError(f"QosSpec.depth must be >= 1, got {self.depth}")

    @property
    def latched(self) -> bool:
        return self.durability == "transient_local"

    def as_rosbag2_dict(self) -> dict[str, Any]:
        """One entry of rosbag2's ``offered_qos_profiles`` (metadata version 9: policies as the rmw
        strings, durations as {sec, nsec}; {0, 0} is RMW's "unspecified/default")."""
        zero = {"sec": 0, "nsec": 0}
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": dict(zero),
            "lifespan": dict(zero),
            "liveliness": "system_default",
            "liveliness_lease_duration": dict(zero),
            "avoid_ros_namespace_conventions": False,
        }


@dataclass(frozen=True)
class Topic:
    name: str
    msg_type: str  # ROS 2 type name as rosbag2 records it, e.g. "std_msgs/msg/String"
    qos: QosSpec
    description: str = ""


# Sampled streams get a deep queue: a whole motion may be published in one burst and a reliable
# keep_last writer drops what does not fit in its history.
_SAMPLED = QosSpec(reliability="reliable", durability="volatile", depth=100)
# Latched topics keep only the last value: a late subscriber wants the current motion/model/result.
_LATCHED = QosSpec(reliability="reliable", durability="transient_local", depth=1)

TASK = Topic("/jog_planner/task", "std_msgs/msg/String", QosSpec(depth=10), "JSON task request (in)")
CANCEL = Topic("/jog_planner/cancel", "std_msgs/msg/String", QosSpec(depth=10), "task id to cancel (in)")
STATUS = Topic("/jog_planner/status", "std_msgs/msg/String", QosSpec(depth=50),
               "JSON events: accepted, progress, succeeded, failed, cancelled")
RESULT = Topic("/jog_planner/result", "std_msgs/msg/String", _LATCHED,
               "JSON summary of the last finished task")
TRAJECTORY = Topic("/jog_planner/trajectory", "trajectory_msgs/msg/JointTrajectory", _LATCHED,
                   "the whole motion, all DOFs: positions, velocities, accelerations, effort")
JOINT_STATES = Topic("/joint_states", "sensor_msgs/msg/JointState", _SAMPLED,
                     "the motion as samples (position, velocity, effort = joint torque)")
GRF_LEFT = Topic("/jog_planner/grf/left", "geometry_msgs/msg/WrenchStamped", _SAMPLED,
                 "ground reaction on the left foot, frame world, moment about the world origin")
GRF_RIGHT = Topic("/jog_planner/grf/right", "geometry_msgs/msg/WrenchStamped", _SAMPLED,
                  "ground reaction on the right foot, frame world, moment about the world origin")
ZMP = Topic("/jog_planner/zmp", "geometry_msgs/msg/PointStamped", _SAMPLED,
            "zero moment point, frame world (no sample while the feet carry no vertical load)")
SKELETON = Topic("/jog_planner/skeleton", "visualization_msgs/msg/MarkerArray", _SAMPLED,
                 "stick figure per sample: segments, joints, GRF arrows at the feet, ZMP (frame world)")
ROBOT_DESCRIPTION = Topic("/robot_description", "std_msgs/msg/String", _LATCHED,
                          "URDF of the exact model solved")

ALL_TOPICS: tuple[Topic, ...] = (TASK, CANCEL, STATUS, RESULT, TRAJECTORY, JOINT_STATES, GRF_LEFT, GRF_RIGHT,
                                 ZMP, SKELETON, ROBOT_DESCRIPTION)
TOPICS: dict[str, Topic] = {t.name: t for t in ALL_TOPICS}
# A bag holds every output topic; the inputs (task, cancel) are not needed to recompute the motion.
BAG_TOPICS: tuple[Topic, ...] = (ROBOT_DESCRIPTION, STATUS, TRAJECTORY, RESULT, JOINT_STATES, GRF_LEFT,
                                 GRF_RIGHT, ZMP, SKELETON)

WORLD_FRAME = "world"


def topic(name: str) -> Topic:
    try:
        return TOPICS[name]
    except KeyError:
        raise KeyError(f"unknown topic {name!r}; known: {sorted(TOPICS)}") from None


def qos_profile(spec: Topic | QosSpec | str):
    """The ``rclpy.qos.QoSProfile`` of a topic (given as Topic, name or QosSpec)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if isinstance(spec, str):
        spec = topic(spec)
    if isinstance(spec, Topic):
        spec = spec.qos
    return QoSProfile(
        history=HistoryPolicy[spec.history.upper()],
        depth=spec.depth,
        reliability=ReliabilityPolicy[spec.reliability.upper()],
        durability=DurabilityPolicy[spec.durability.upper()],
    )
