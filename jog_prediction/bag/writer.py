"""A rosbag2-compatible (ROS 2 Jazzy, storage ``mcap``) bag writer built on the ``mcap`` library.

There is no rosbag2 in this environment, so this module reproduces what Jazzy's rosbag2 writes, as read
in its sources (ros2/rosbag2, rosbag2_storage_mcap/src/mcap_storage.cpp, rosbag2_storage/src/.../qos.cpp,
rosbag2_storage/include/rosbag2_storage/yaml.hpp, rosbag2_cpp/.../local_message_definition_source.cpp):

* a directory ``<bag_dir>/<id>/`` with ``metadata.yaml`` and one file ``<id>_0.mcap``;
* MCAP profile ``ros2``; one schema per type, named like ``std_msgs/msg/String``, encoding ``ros2msg``, data =
  the type's .msg file followed by its dependencies, each as ``"\\n" + "=" * 80 + "\\nMSG: pkg/Name\\n" +``
  text, depth-first, dependencies of a file in sorted order, every type once;
* one channel per topic, message encoding ``cdr``, metadata ``offered_qos_profiles`` (YAML text of the list of
  QoS dicts, policies as strings since metadata version 9) and ``topic_type_hash`` (RIHS01 hash);
* messages with log_time = publish_time = the message's stamp (ns);
* a Metadata record ``rosbag2`` whose ``serialized_metadata`` is the bag metadata as YAML: rosbag2's mcap
  plugin reads the metadata version from it and, without it, decodes the QoS as version 8 (integers);
* ``metadata.yaml``: ``rosbag2_bagfile_information`` version 9, QoS as a nested list (not a string).

The bag is assembled in a hidden sibling directory and renamed into place when complete, so a reader
never sees a half-written bag under its final name.
"""
from __future__ import annotations

import importlib
import importlib.util
import json
import os
import re
import secrets
import shutil
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml

from jog_msgs_py import topics as T

METADATA_VERSION = 9  # what Jazzy's rosbag2_storage writes (BagMetadata::version)
ROS_DISTRO = "jazzy"
STORAGE_ID = "mcap"
FORMAT_KEY = "jog_prediction.bag_format"  # custom_data marker: "this is one of our bags"
STRIDE_TURN_KEY = "jog_prediction.stride_turn"  # JSON of motion.StrideTurn; absent on a straight path
FORMAT_VERSION = "1"

_BAG_ID = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]{0,63}")
_DELIMITER = "=" * 80 + "\n"
# rosbag2's MSG_FIELD_TYPE_REGEX: the type token at the start of each (non-comment) line.
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
                         "int32", "uint32", "int64", "uint64", "string", "wstring"})


def validate_bag_id(bag_id: object) -> str:
    """Return ``bag_id`` if it is a safe single path component, else raise ValueError naming ``id``."""
    if not isinstance(bag_id, str) or not _BAG_ID.fullmatch(bag_id):
        raise ValueError(
            f"id: {bag_id!r} is not a valid bag id (1-64 characters of A-Z a-z 0-9 _ -, not starting "
            "with '-' or '.'); it names the bag's directory and must stay inside the bag directory")
    return bag_id


# --- message definitions (as rosbag2's LocalMessageDefinitionSource builds them) ------------------------

def _split_type(type_name: str) -> tuple[str, str, str]:
    parts = type_name.split("/")
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    raise ValueError(f"not a ROS 2 type name: {type_name!r}")


@lru_cache(maxsize=None)
def _share_dirs(package: str) -> tuple[Path, ...]:
    """Candidate share/<package> directories: ament index first (what rosbag2 uses), then the prefix the
    package's Python module was installed into (pip wheels put share/ next to lib/), then sys.prefix."""
    out: list[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory

        out.append(Path(get_package_share_directory(package)))
    except Exception:  # no AMENT_PREFIX_PATH, or the package is not in the index
        pass
    spec = importlib.util.find_spec(package)
    if spec is not None and spec.origin:
        # <prefix>/lib/pythonX.Y/site-packages/<package>/__init__.py
        origin = Path(spec.origin).resolve()
        if len(origin.parents) > 4:
            out.append(origin.parents[4] / "share" / package)
    out.append(Path(sys.prefix) / "share" / package)
    return tuple(dict.fromkeys(out))


def _interface_file(type_name: str, suffix: str) -> Path | None:
    package, namespace, name = _split_type(type_name)
    for share in _share_dirs(package):
        p = share / namespace / f"{name}{suffix}"
        if p.is_file():
            return p
    return None


def _msg_text(type_name: str) -> str:
    p = _interface_file(type_name, ".msg")
    if p is None:
        package = _split_type(type_name)[0]
        raise FileNotFoundError(
            f"no .msg definition for {type_name}; looked in {[str(d) for d in _share_dirs(package)]}")
    return p.read_bytes().decode("utf-8")  # byte-exact, like rosbag2 (no newline translation)


def _msg_dependencies(text: str, package: str) -> list[str]:
    deps = set()
    for m in _MSG_FIELD_TYPE.finditer(text):
        t = m.group(1)
        if t in _PRIMITIVES:
            continue
        deps.add(t if "/" in t else f"{package}/{t}")
    return sorted(deps)


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text of a type, concatenated with its dependencies exactly as rosbag2 does."""
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise RuntimeError(f"message definition of {type_name} nests too deeply")
        text = _msg_text(name)
        out = text
        for dep in _msg_dependencies(text, _split_type(name)[0]):
            if dep not in seen:
                seen.add(dep)
                out += "\n" + _DELIMITER + f"MSG: {dep}\n" + append(dep, depth - 1)
        return out

    return append(type_name, 50)


@lru_cache(maxsize=None)
def type_description_hash(type_name: str) -> str:
    """RIHS01 type hash from the type's generated .json description ("" when not installed)."""
    package, namespace, name = _split_type(type_name)
    full = f"{package}/{namespace}/{name}"
    p = _interface_file(type_name, ".json")
    if p is None:
        return ""
    for entry in json.loads(p.read_text(encoding="utf-8")).get("type_hashes", []):
        if entry.get("type_name") == full:
            return str(entry.get("hash_string", ""))
    return ""


def message_class(type_name: str):
    package, namespace, name = _split_type(type_name)
    return getattr(importlib.import_module(f"{package}.{namespace}"), name)


# --- YAML in yaml-cpp's block style (what rosbag2's YAML::Dump produces) --------------------------------

def _scalar(value: Any) -> str:
    if value is None:
        return "~"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    s = str(value)
    if s and re.fullmatch(r"[A-Za-z0-9_/.\-]+", s) and yaml.safe_load(s) == s:
        return s
    return json.dumps(s)  # a JSON string is a valid YAML double-quoted scalar


def _emit(value: Any, indent: int) -> list[str]:
    pad = " " * indent
    lines: list[str] = []
    if isinstance(value, Mapping):
        for k, v in value.items():
            if isinstance(v, Mapping) and v:
                lines.append(f"{pad}{k}:")
                lines += _emit(v, indent + 2)
            elif isinstance(v, (list, tuple)) and v:
                lines.append(f"{pad}{k}:")
                lines += _emit(v, indent + 2)
            elif isinstance(v, (list, tuple)):
                lines.append(f"{pad}{k}: []")
            elif isinstance(v, Mapping):
                lines.append(f"{pad}{k}: {{}}")
            else:
                lines.append(f"{pad}{k}: {_scalar(v)}")
    else:
        for item in value:
            if isinstance(item, Mapping) and item:
                sub = _emit(item, indent + 2)
                sub[0] = f"{pad}- " + sub[0][indent + 2:]
                lines += sub
            else:
                lines.append(f"{pad}- {_scalar(item)}")
    return lines


def dump_yaml(value: Any) -> str:
    return "\n".join(_emit(value, 0))


def qos_yaml(qos: T.QosSpec) -> str:
    """Channel metadata ``offered_qos_profiles``: rosbag2's serialize_rclcpp_qos_vector (YAML::Dump)."""
    return dump_yaml([qos.as_rosbag2_dict()])


# --- the writer -----------------------------------------------------------------------------------------

@dataclass
class _Channel:
    topic: T.Topic
    channel_id: int
    count: int = 0


class BagWriter:
    """Writes one rosbag2/MCAP bag ``<bag_dir>/<bag_id>/``; :meth:`close` publishes it atomically.

    Use as a context manager: leaving the block with an exception removes the partial bag.
    """

    def __init__(self, bag_dir: str | os.PathLike[str], bag_id: str, *, overwrite: bool = False,
                 custom_data: Mapping[str, str] | None = None) -> None:
        from mcap.writer import CompressionType, Writer

        self.bag_id = validate_bag_id(bag_id)
        self.bag_dir = Path(bag_dir)
        self.final_path = self.bag_dir / bag_id
        self.overwrite = overwrite
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        if self.final_path.exists() and not overwrite:
            raise FileExistsError(f"bag {self.final_path} already exists (pass overwrite=True to replace it)")
        self.bag_dir.mkdir(parents=True, exist_ok=True)
        self.tmp_path = self.bag_dir / f".{bag_id}.{secrets.token_hex(4)}.partial"
        self.tmp_path.mkdir()
        self.file_name = f"{bag_id}_0.mcap"
        self._file = open(self.tmp_path / self.file_name, "wb")
        # rosbag2's defaults for the mcap plugin: chunked, uncompressed.
        self._mcap = Writer(self._file, compression=CompressionType.NONE)
        self._mcap.start(profile="ros2", library=f"jog_prediction (mcap-python {_mcap_version()})")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, _Channel] = {}
        self._t_min: int | None = None
        self._t_max: int | None = None
        self._closed = False

    def add_topic(self, topic: T.Topic) -> None:
        if topic.name in self._channels:
            return
        schema_id = self._schemas.get(topic.msg_type)
        if schema_id is None:
            schema_id = self._mcap.register_schema(
                name=topic.msg_type, encoding="ros2msg",
                data=message_definition(topic.msg_type).encode("utf-8"))
            self._schemas[topic.msg_type] = schema_id
        channel_id = self._mcap.register_channel(
            topic=topic.name, message_encoding="cdr", schema_id=schema_id,
            metadata={"offered_qos_profiles": qos_yaml(topic.qos),
                      "topic_type_hash": type_description_hash(topic.msg_type)})
        self._channels[topic.name] = _Channel(topic, channel_id)

    def write(self, topic_name: str, msg: Any, stamp_ns: int) -> None:
        from rclpy.serialization import serialize_message

        ch = self._channels.get(topic_name)
        if ch is None:
            raise KeyError(f"topic {topic_name!r} was not added to the bag")
        stamp_ns = int(stamp_ns)
        if stamp_ns < 0:
            raise ValueError(f"{topic_name}: negative stamp {stamp_ns}")
        self._mcap.add_message(channel_id=ch.channel_id, log_time=stamp_ns, publish_time=stamp_ns,
                               data=serialize_message(msg), sequence=ch.count)
        ch.count += 1
        self._t_min = stamp_ns if self._t_min is None else min(self._t_min, stamp_ns)
        self._t_max = stamp_ns if self._t_max is None else max(self._t_max, stamp_ns)

    def _metadata(self) -> dict[str, Any]:
        start = self._t_min or 0
        duration = (self._t_max - self._t_min) if self._t_min is not None else 0
        count = sum(c.count for c in self._channels.values())
        return {
            "version": METADATA_VERSION,
            "storage_identifier": STORAGE_ID,
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": c.topic.name, "type": c.topic.msg_type,
                                    "serialization_format": "cdr",
                                    "offered_qos_profiles": [c.topic.qos.as_rosbag2_dict()],
                                    "type_description_hash": type_description_hash(c.topic.msg_type)},
                 "message_count": c.count}
                for c in self._channels.values()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.file_name],
            "files": [{"path": self.file_name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": self.custom_data or None,
            "ros_distro": ROS_DISTRO,
        }

    def close(self) -> Path:
        """Finish the MCAP file, write metadata.yaml and move the bag to its final name."""
        if self._closed:
            return self.final_path
        try:
            info = self._metadata()
            self._mcap.add_metadata("rosbag2", {"serialized_metadata": dump_yaml(info)})
            self._mcap.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            meta = self.tmp_path / "metadata.yaml"
            with open(meta, "w", encoding="utf-8") as f:
                f.write(dump_yaml({"rosbag2_bagfile_information": info}) + "\n")
                f.flush()
                os.fsync(f.fileno())
            self._publish()
        except BaseException:
            self.abort()
            raise
        self._closed = True
        return self.final_path

    def _publish(self) -> None:
        old: Path | None = None
        if self.final_path.exists() or self.final_path.is_symlink():
            if not self.overwrite:
                raise FileExistsError(f"bag {self.final_path} appeared while writing; not overwriting it")
            old = self.bag_dir / f".{self.bag_id}.{secrets.token_hex(4)}.old"
            os.rename(self.final_path, old)
        try:
            os.rename(self.tmp_path, self.final_path)
        except BaseException:
            if old is not None:
                os.rename(old, self.final_path)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True) if old.is_dir() else old.unlink()
        _fsync_dir(self.bag_dir)

    def abort(self) -> None:
        """Drop the partial bag; the final name is left as it was."""
        self._closed = True
        try:
            if not self._file.closed:
                self._file.close()
        finally:
            shutil.rmtree(self.tmp_path, ignore_errors=True)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _mcap_version() -> str:
    try:
        from importlib.metadata import version

        return version("mcap")
    except Exception:
        return "unknown"


# --- a whole motion -------------------------------------------------------------------------------------

def _default_result(motion, start_stamp_ns: int) -> dict[str, Any]:
    s = motion.summary
    return {"id": motion.task_id, "success": bool(s.success), "message": s.message,
            "start_stamp_ns": int(start_stamp_ns), "solve_time_s": float(s.wall_time_s),
            "objective_terms": {k: float(v) for k, v in s.objective_terms.items()}}


def _status_items(events: Iterable[Any], start_stamp_ns: int) -> list[tuple[int, Any]]:
    out = []
    for ev in events:
        if isinstance(ev, tuple) and len(ev) == 2 and isinstance(ev[0], int):
            out.append((int(ev[0]), ev[1]))
        else:
            out.append((start_stamp_ns, ev))
    return out


def write_motion_bag(motion, bag_dir: str | os.PathLike[str], start_stamp_ns: int,
                     sample_rate_hz: float | None = None,
                     result_json: Mapping[str, Any] | str | None = None,
                     status_events: Sequence[Any] = (), *, bag_id: str | None = None,
                     overwrite: bool = False) -> Path:
    """Record a Motion as ``<bag_dir>/<bag_id>/`` (bag_id defaults to ``motion.task_id``); return its path.

    Topics: /robot_description, /jog_planner/status (``status_events``: JSON strings or dicts, stamped at
    the start stamp, or ``(stamp_ns, event)`` pairs), /jog_planner/trajectory, /jog_planner/result
    (``result_json``; a minimal summary of ``motion.summary`` when None), then every sample of
    /joint_states, /jog_planner/grf/left, /jog_planner/grf/right, /jog_planner/zmp (no sample where the
    ZMP is undefined) and /jog_planner/skeleton (one MarkerArray per sample, from
    :func:`jog_prediction.analysis.skeleton.skeleton_from_motion`). Samples are written at the motion's own
    rate: resampling is the caller's job, and a ``sample_rate_hz`` that disagrees with the motion is an
    error rather than a silent mismatch.
    """
    from jog_msgs_py import conversions as C
    from jog_prediction.analysis.skeleton import skeleton_from_motion

    bag_id = validate_bag_id(motion.task_id if bag_id is None else bag_id)
    start_stamp_ns = int(start_stamp_ns)
    if start_stamp_ns < 0:
        raise ValueError(f"start_stamp_ns must be >= 0, got {start_stamp_ns}")
    rate = motion.sample_rate_hz
    if sample_rate_hz is not None and abs(float(sample_rate_hz) - rate) > 1e-6 * max(1.0, rate):
        raise ValueError(f"sample_rate_hz={sample_rate_hz} but the motion is sampled at {rate:.6g} Hz; "
                         "resample the motion before recording it")
    if result_json is None:
        result_json = _default_result(motion, start_stamp_ns)

    t0 = start_stamp_ns
    stamps = C.sample_stamps_ns(motion.time_s, t0)
    msgs: list[tuple[int, str, Any]] = [(t0, T.ROBOT_DESCRIPTION.name, C.string_message(motion.urdf))]
    msgs += [(s, T.STATUS.name, C.json_message(ev)) for s, ev in _status_items(status_events, t0)]
    msgs.append((t0, T.TRAJECTORY.name, C.joint_trajectory(motion, t0)))
    msgs.append((t0, T.RESULT.name, C.json_message(result_json)))
    for topic, series in ((T.JOINT_STATES, C.joint_states(motion, t0)),
                          (T.GRF_LEFT, C.wrenches(motion.grf_left, motion.time_s, t0)),
                          (T.GRF_RIGHT, C.wrenches(motion.grf_right, motion.time_s, t0)),
                          (T.SKELETON, C.skeleton_marker_arrays(skeleton_from_motion(motion), t0))):
        msgs += [(int(s), topic.name, m) for s, m in zip(stamps, series)]
    msgs += [(C.to_ns(m.header.stamp), T.ZMP.name, m) for m in C.zmp_points(motion.zmp, motion.time_s, t0)]
    # Stable sort: one log-time-ordered file (what a recorder produces), ties kept in the order above.
    msgs.sort(key=lambda item: item[0])

    custom = {FORMAT_KEY: FORMAT_VERSION, "jog_prediction.task_id": motion.task_id,
              "jog_prediction.start_stamp_ns": str(t0), "jog_prediction.sample_rate_hz": repr(rate),
              "jog_prediction.body_weight_n": repr(float(motion.body_weight_n))}
    turn = getattr(motion, "stride_turn", None)
    if turn is not None:  # what the audit's periodicity check needs of a curved path (the task is not stored)
        custom[STRIDE_TURN_KEY] = json.dumps(turn.to_dict())
    with BagWriter(bag_dir, bag_id, overwrite=overwrite, custom_data=custom) as w:
        for topic in T.BAG_TOPICS:
            w.add_topic(topic)
        for stamp, name, msg in msgs:
            w.write(name, msg, stamp)
    return w.final_path
