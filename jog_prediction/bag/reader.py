"""Read the bags :mod:`jog_prediction.bag.writer` produces (and other rosbag2/MCAP bags with ros2msg schemas).

:func:`read_bag` gives every message, deserialised with rclpy; :func:`read_motion` turns one of our bags
back into the arrays of the Motion it recorded, so that analysis can recompute the physics from the bag
alone. Both check the bag before trusting it: metadata.yaml must parse, the MCAP file must be complete
(end magic and footer reached, chunk CRCs valid) and hold as many messages per topic as metadata.yaml says.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from jog_msgs_py import topics as T

from ..motion import StrideTurn, TimeGrid
from .writer import FORMAT_KEY, STRIDE_TURN_KEY, message_class


class BagFormatError(ValueError):
    """The path is not a readable rosbag2/MCAP bag (or not one of ours), or the bag is truncated."""


@dataclass
class BagData:
    """Everything in a bag: ``messages[topic]`` is a list of (log_time_ns, message) in log-time order."""

    path: Path
    metadata: dict[str, Any]  # the rosbag2_bagfile_information mapping of metadata.yaml
    profile: str
    types: dict[str, str]  # topic -> ROS type name
    schema_encodings: dict[str, str]  # topic -> schema encoding ("ros2msg")
    message_encodings: dict[str, str]  # topic -> message encoding ("cdr")
    channel_metadata: dict[str, dict[str, str]]  # topic -> MCAP channel metadata
    messages: dict[str, list[tuple[int, Any]]] = field(default_factory=dict)

    def __getitem__(self, topic: str) -> list[tuple[int, Any]]:
        return self.messages[topic]

    def __contains__(self, topic: str) -> bool:
        return topic in self.messages

    @property
    def custom_data(self) -> dict[str, str]:
        return dict(self.metadata.get("custom_data") or {})


def _bag_dir(path: str | os.PathLike[str]) -> Path:
    p = Path(path)
    if p.is_file() and p.suffix == ".mcap":
        p = p.parent
    if not p.is_dir():
        raise BagFormatError(f"{p}: not a bag directory (it does not exist or is not a directory)")
    return p


def _load_metadata(bag: Path) -> dict[str, Any]:
    meta_path = bag / "metadata.yaml"
    if not meta_path.is_file():
        raise BagFormatError(f"{bag}: not a rosbag2 bag (no metadata.yaml)")
    try:
        doc = yaml.safe_load(meta_path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise BagFormatError(f"{meta_path}: unreadable metadata.yaml: {exc}") from None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagFormatError(f"{meta_path}: no rosbag2_bagfile_information mapping")
    if info.get("storage_identifier") != "mcap":
        raise BagFormatError(f"{bag}: storage {info.get('storage_identifier')!r} is not mcap")
    files = info.get("relative_file_paths") or []
    if len(files) != 1:
        raise BagFormatError(f"{bag}: expected exactly one storage file, metadata.yaml lists {files}")
    return info


def _read_mcap(file: Path) -> tuple[str, dict, dict, list]:
    """(profile, schemas by id, channels by id, messages) of a complete MCAP file."""
    from mcap.records import Channel, Footer, Header, Message, Schema
    from mcap.stream_reader import StreamReader

    profile = ""
    schemas: dict[int, Any] = {}
    channels: dict[int, Any] = {}
    messages: list[Any] = []
    footer = False
    try:
        with open(file, "rb") as f:
            for rec in StreamReader(f, validate_crcs=True).records:
                if isinstance(rec, Header):
                    profile = rec.profile
                elif isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    messages.append(rec)
                elif isinstance(rec, Footer):
                    footer = True
    except OSError as exc:
        raise BagFormatError(f"{file}: cannot read: {exc}") from None
    except Exception as exc:  # the mcap library signals a cut-off file with assorted exception types
        why = f"{type(exc).__name__}: {exc}" if str(exc) else "the file ends in the middle of a record"
        raise BagFormatError(f"{file}: truncated or corrupt MCAP file ({why})") from None
    if not footer:
        raise BagFormatError(f"{file}: truncated MCAP file (no footer)")
    return profile, schemas, channels, messages


def read_bag(path: str | os.PathLike[str]) -> BagData:
    """All messages of a rosbag2/MCAP bag (directory, or its .mcap file), deserialised with rclpy."""
    from rclpy.serialization import deserialize_message

    bag = _bag_dir(path)
    info = _load_metadata(bag)
    file = bag / Path(info["relative_file_paths"][0]).name
    if not file.is_file():
        raise BagFormatError(f"{bag}: storage file {file.name} is missing")
    profile, schemas, channels, records = _read_mcap(file)
    if profile != "ros2":
        raise BagFormatError(f"{file}: MCAP profile {profile!r} is not ros2")

    data = BagData(path=bag, metadata=info, profile=profile, types={}, schema_encodings={},
                   message_encodings={}, channel_metadata={})
    classes: dict[int, Any] = {}
    for cid, ch in channels.items():
        schema = schemas.get(ch.schema_id)
        if schema is None:
            raise BagFormatError(f"{file}: channel {ch.topic} has no schema")
        if ch.message_encoding != "cdr":
            raise BagFormatError(f"{file}: channel {ch.topic} has message encoding {ch.message_encoding!r}")
        data.types[ch.topic] = schema.name
        data.schema_encodings[ch.topic] = schema.encoding
        data.message_encodings[ch.topic] = ch.message_encoding
        data.channel_metadata[ch.topic] = dict(ch.metadata)
        data.messages[ch.topic] = []
        try:
            classes[cid] = message_class(schema.name)
        except (ImportError, AttributeError, ValueError) as exc:
            raise BagFormatError(f"{file}: message type {schema.name} is not installed ({exc})") from None

    for rec in records:
        ch = channels.get(rec.channel_id)
        if ch is None:
            raise BagFormatError(f"{file}: message on unknown channel {rec.channel_id}")
        try:
            msg = deserialize_message(rec.data, classes[rec.channel_id])
        except Exception as exc:
            raise BagFormatError(f"{file}: undecodable {ch.topic} message at {rec.log_time}: {exc}") from None
        data.messages[ch.topic].append((int(rec.log_time), msg))
    for lst in data.messages.values():
        lst.sort(key=lambda item: item[0])

    expected = {t["topic_metadata"]["name"]: int(t["message_count"])
                for t in info.get("topics_with_message_count") or []}
    actual = {topic: len(lst) for topic, lst in data.messages.items()}
    if expected != actual:
        raise BagFormatError(f"{bag}: metadata.yaml and {file.name} disagree on the messages per topic "
                             f"(metadata {expected}, file {actual}); the bag is incomplete")
    return data


@dataclass(frozen=True, eq=False)
class RecordedMotion(TimeGrid):
    """The arrays of a recorded Motion (same names and units as :class:`jog_prediction.motion.Motion`)."""

    task_id: str
    dof_names: tuple[str, ...]
    time_s: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    grf_left: np.ndarray
    grf_right: np.ndarray
    zmp: np.ndarray  # nan where no ZMP sample was recorded (flight)
    urdf: str
    result: dict[str, Any]
    status_events: tuple[dict[str, Any], ...]
    start_stamp_ns: int
    body_weight_n: float | None  # from the bag's custom_data (None for a bag that does not record it)
    path: Path
    stride_turn: StrideTurn | None = None  # a curved path's end rotation (custom_data); None: straight


_REQUIRED = (T.ROBOT_DESCRIPTION, T.TRAJECTORY, T.RESULT, T.JOINT_STATES, T.GRF_LEFT, T.GRF_RIGHT, T.ZMP)


def _last(data: BagData, topic: T.Topic):
    return data[topic.name][-1][1]


def read_motion(path: str | os.PathLike[str]) -> RecordedMotion:
    """The motion recorded in one of our bags, as arrays on the trajectory's time grid."""
    from jog_msgs_py import conversions as C

    data = read_bag(path)
    missing = [t.name for t in _REQUIRED if t.name not in data.types]
    if missing:
        raise BagFormatError(f"{data.path}: not a jog_prediction motion bag (missing topics {missing})")
    wrong = {t.name: data.types[t.name] for t in _REQUIRED if data.types[t.name] != t.msg_type}
    if wrong:
        raise BagFormatError(f"{data.path}: topics with unexpected types {wrong}")
    for t in (T.ROBOT_DESCRIPTION, T.TRAJECTORY, T.RESULT):
        if not data[t.name]:
            raise BagFormatError(f"{data.path}: no message on {t.name}")

    traj = C.trajectory_arrays(_last(data, T.TRAJECTORY))
    t0 = traj["start_stamp_ns"]
    grid = t0 + traj["time_offsets_ns"]

    js = C.joint_state_arrays(m for _, m in data[T.JOINT_STATES.name])
    if not np.array_equal(js["stamps_ns"], grid):
        raise BagFormatError(f"{data.path}: /joint_states samples do not match the trajectory's time grid")

    def grf(topic: T.Topic) -> np.ndarray:
        stamps, vals = C.wrench_array(m for _, m in data[topic.name])
        try:
            return C.align_to_stamps(grid, stamps, vals, topic.name)
        except ValueError as exc:
            raise BagFormatError(f"{data.path}: {exc}") from None

    try:
        zmp = C.zmp_from_points((m for _, m in data[T.ZMP.name]), grid)
    except ValueError as exc:
        raise BagFormatError(f"{data.path}: {exc}") from None

    try:
        result = json.loads(_last(data, T.RESULT).data)
        events = tuple(json.loads(m.data) for _, m in data[T.STATUS.name]) if T.STATUS.name in data else ()
    except json.JSONDecodeError as exc:
        raise BagFormatError(f"{data.path}: a JSON topic does not hold JSON: {exc}") from None

    custom = data.custom_data
    bw = custom.get("jog_prediction.body_weight_n")
    turn = None
    if STRIDE_TURN_KEY in custom:
        try:
            turn = StrideTurn.from_dict(json.loads(custom[STRIDE_TURN_KEY]))
        except (json.JSONDecodeError, KeyError, TypeError, ValueError, IndexError) as exc:
            raise BagFormatError(f"{data.path}: custom_data {STRIDE_TURN_KEY} is not a stride turn: {exc}") from None
    return RecordedMotion(
        task_id=custom.get("jog_prediction.task_id", data.path.name),
        dof_names=traj["dof_names"], time_s=traj["time_s"], q=traj["q"], qd=traj["qd"], qdd=traj["qdd"],
        tau=traj["tau"], grf_left=grf(T.GRF_LEFT), grf_right=grf(T.GRF_RIGHT), zmp=zmp,
        urdf=_last(data, T.ROBOT_DESCRIPTION).data, result=result, status_events=events,
        start_stamp_ns=t0, body_weight_n=float(bw) if bw is not None else None, path=data.path,
        stride_turn=turn)


def is_motion_bag(path: str | os.PathLike[str]) -> bool:
    """Cheap check (metadata.yaml only) that a directory is one of our bags."""
    try:
        info = _load_metadata(_bag_dir(path))
    except BagFormatError:
        return False
    return FORMAT_KEY in (info.get("custom_data") or {})
