"""Bag I/O: a Motion recorded by jog_prediction.bag is a valid rosbag2 (Jazzy, mcap) bag.

This is an I/O test: the Motion is synthetic (55 DOFs of the human model, 0.7 s at 100 Hz of smooth
sinusoids, a ZMP undefined during a "flight" window), not physically consistent; the physics tests live
elsewhere. The bag is read three ways: by `rosbags` (an independent implementation of rosbag2, with the
Jazzy type store and with types parsed from the bag's own schemas), by `mcap` + rclpy, and by our reader.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from synthetic import sine_joint_motion
import yaml

from jog_msgs_py import topics as T
from jog_prediction.bag import BagFormatError, read_bag, read_motion, validate_bag_id, write_motion_bag
from jog_prediction.bag.writer import message_definition
from jog_prediction.motion import Motion, SolveSummary

T0_NS = 1_700_000_000_123_456_789
N = 71  # 0.7 s at 100 Hz
FLIGHT = slice(30, 40)  # samples without a ZMP
EVENTS = [{"id": "io_test", "event": "accepted"},
          {"id": "io_test", "event": "progress", "iteration": 3, "objective": 1.5, "infeasibility": 1e-3},
          {"id": "io_test", "event": "succeeded"}]
RESULT = {"id": "io_test", "success": True, "solve_time_s": 1.25, "objective_terms": {"tracking": 0.5}}
LATCHED = {T.ROBOT_DESCRIPTION.name, T.TRAJECTORY.name, T.RESULT.name}


@pytest.fixture(scope="module")
def human():
    from jog_prediction.model import build_human_model

    return build_human_model()


@pytest.fixture(scope="module")
def motion(human) -> Motion:
    t, q, qd, qdd, tau = sine_joint_motion(len(human.dof_names), N)
    w = 2 * np.pi * 1.4
    grf_l = np.stack([np.sin(w * t + i) * (100 + 10 * i) for i in range(6)], axis=1)
    grf_r = np.stack([np.cos(w * t + i) * (200 + 10 * i) for i in range(6)], axis=1)
    zmp = np.stack([0.1 + t, 0.05 * np.sin(w * t), np.zeros_like(t)], axis=1)
    zmp[FLIGHT] = np.nan
    summary = SolveSummary(task_id="io_test", success=True, message="", objective_terms={"tracking": 0.5},
                           constraint_violation=0.0, iterations=3, wall_time_s=1.25)
    return Motion(task_id="io_test", dof_names=tuple(human.dof_names), time_s=t, q=q, qd=qd, qdd=qdd, tau=tau,
                  grf_left=grf_l, grf_right=grf_r, zmp=zmp, urdf=human.to_urdf(),
                  body_weight_n=float(human.body_weight_n), summary=summary)


@pytest.fixture(scope="module")
def bag(motion, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("bags")
    return write_motion_bag(motion, out, T0_NS, sample_rate_hz=100.0, result_json=RESULT,
                            status_events=EVENTS)


def _expected_counts() -> dict[str, int]:
    n_zmp = N - (FLIGHT.stop - FLIGHT.start)
    return {T.ROBOT_DESCRIPTION.name: 1, T.STATUS.name: len(EVENTS), T.TRAJECTORY.name: 1, T.RESULT.name: 1,
            T.JOINT_STATES.name: N, T.GRF_LEFT.name: N, T.GRF_RIGHT.name: N, T.ZMP.name: n_zmp,
            T.SKELETON.name: N}


def _stamps(motion) -> np.ndarray:
    return T0_NS + np.rint(motion.time_s * 1e9).astype(np.int64)


def test_layout_and_metadata_yaml(bag, motion):
    assert bag.name == "io_test"
    assert sorted(p.name for p in bag.parent.iterdir()) == ["io_test"]  # the temporary directory is gone
    assert sorted(p.name for p in bag.iterdir()) == ["io_test_0.mcap", "metadata.yaml"]
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["ros_distro"] == "jazzy"
    assert info["relative_file_paths"] == ["io_test_0.mcap"]
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert info["starting_time"]["nanoseconds_since_epoch"] == T0_NS
    assert info["duration"]["nanoseconds"] == 700_000_000
    assert info["message_count"] == sum(_expected_counts().values())
    assert info["files"][0]["path"] == "io_test_0.mcap"
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts == _expected_counts()
    for t in info["topics_with_message_count"]:
        md = t["topic_metadata"]
        assert md["serialization_format"] == "cdr"
        assert md["type"] == T.topic(md["name"]).msg_type
        assert md["type_description_hash"].startswith("RIHS01_")
        (qos,) = md["offered_qos_profiles"]
        assert set(qos) == {"history", "depth", "reliability", "durability", "deadline", "lifespan",
                            "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions"}
        assert qos["reliability"] == "reliable"
        # (3) the latched topics offer transient_local, the streams volatile
        assert qos["durability"] == ("transient_local" if md["name"] in LATCHED else "volatile")
    assert info["custom_data"]["jog_prediction.start_stamp_ns"] == str(T0_NS)


def test_rosbags_reads_the_bag(bag, motion):
    from rosbags.interfaces import QosDurability
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    jazzy = get_typestore(Stores.ROS2_JAZZY)
    own = get_typestore(Stores.EMPTY)  # types only from the bag's schemas: proves they are self-contained
    stamps = _stamps(motion)
    with Reader(bag) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert {t: c.msgcount for t, c in conns.items()} == _expected_counts()
        for name, c in conns.items():
            assert c.msgtype == T.topic(name).msg_type
            (qos,) = c.ext.offered_qos_profiles
            want = QosDurability.TRANSIENT_LOCAL if name in LATCHED else QosDurability.VOLATILE
            assert qos.durability == want
            assert c.msgdef.data == message_definition(c.msgtype)
            own.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        assert reader.message_count == sum(_expected_counts().values())
        got: dict[str, list] = {}
        for c, ts, raw in reader.messages():
            msg = jazzy.deserialize_cdr(raw, c.msgtype)
            again = own.deserialize_cdr(raw, c.msgtype)
            assert type(again).__name__ == type(msg).__name__
            got.setdefault(c.topic, []).append((ts, msg))

    js = got[T.JOINT_STATES.name]
    assert [ts for ts, _ in js] == list(stamps)
    assert list(js[0][1].name) == list(motion.dof_names)
    np.testing.assert_array_equal(np.array([m.position for _, m in js]), motion.q)
    np.testing.assert_array_equal(np.array([m.velocity for _, m in js]), motion.qd)
    np.testing.assert_array_equal(np.array([m.effort for _, m in js]), motion.tau)
    for topic, grf in ((T.GRF_LEFT.name, motion.grf_left), (T.GRF_RIGHT.name, motion.grf_right)):
        w = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                       m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z] for _, m in got[topic]])
        np.testing.assert_array_equal(w, grf)
        assert {m.header.frame_id for _, m in got[topic]} == {"world"}
    zmp_ok = np.all(np.isfinite(motion.zmp), axis=1)
    assert [ts for ts, _ in got[T.ZMP.name]] == list(stamps[zmp_ok])
    np.testing.assert_array_equal(np.array([[m.point.x, m.point.y, m.point.z] for _, m in got[T.ZMP.name]]),
                                  motion.zmp[zmp_ok])
    (_, traj), = got[T.TRAJECTORY.name]
    assert traj.header.stamp.sec * 10**9 + traj.header.stamp.nanosec == T0_NS
    np.testing.assert_array_equal(np.array([p.accelerations for p in traj.points]), motion.qdd)
    assert [p.time_from_start.sec * 10**9 + p.time_from_start.nanosec for p in traj.points] == \
        list(stamps - T0_NS)
    assert got[T.ROBOT_DESCRIPTION.name][0][1].data == motion.urdf
    assert json.loads(got[T.RESULT.name][0][1].data) == RESULT
    assert [json.loads(m.data) for _, m in got[T.STATUS.name]] == EVENTS


def test_mcap_and_rclpy_read_the_bag(bag, motion):
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    from jog_prediction.bag.writer import message_class

    counts: dict[str, int] = {}
    with open(bag / "io_test_0.mcap", "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        for ch in summary.channels.values():
            schema = summary.schemas[ch.schema_id]
            assert schema.encoding == "ros2msg" and ch.message_encoding == "cdr"
            assert schema.name == T.topic(ch.topic).msg_type
            assert schema.data.decode() == message_definition(schema.name)
            qos = yaml.safe_load(ch.metadata["offered_qos_profiles"])
            assert qos == [T.topic(ch.topic).qos.as_rosbag2_dict()]
            assert ch.metadata["topic_type_hash"].startswith("RIHS01_")
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert yaml.safe_load(meta["rosbag2"]["serialized_metadata"])["version"] == 9
        js = []
        for schema, ch, rec in reader.iter_messages(log_time_order=True):
            msg = deserialize_message(rec.data, message_class(schema.name))
            counts[ch.topic] = counts.get(ch.topic, 0) + 1
            assert rec.log_time == rec.publish_time
            if hasattr(msg, "header"):
                assert rec.log_time == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            elif hasattr(msg, "markers"):  # MarkerArray: every marker carries the sample's stamp
                assert {rec.log_time} == {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msg.markers}
            else:
                assert rec.log_time == T0_NS
            if ch.topic == T.JOINT_STATES.name:
                js.append(msg)
    assert counts == _expected_counts()
    np.testing.assert_array_equal(np.array([m.position for m in js]), motion.q)
    np.testing.assert_array_equal(np.array([m.effort for m in js]), motion.tau)


def test_our_reader_round_trip(bag, motion):
    data = read_bag(bag)
    assert data.profile == "ros2"
    assert set(data.schema_encodings.values()) == {"ros2msg"}
    assert set(data.message_encodings.values()) == {"cdr"}
    assert {t: len(v) for t, v in data.messages.items()} == _expected_counts()
    rec = read_motion(bag)
    assert rec.task_id == "io_test" and rec.dof_names == motion.dof_names
    assert rec.start_stamp_ns == T0_NS and rec.sample_rate_hz == pytest.approx(100.0)
    np.testing.assert_allclose(rec.time_s, motion.time_s, rtol=0, atol=1e-12)
    for name in ("q", "qd", "qdd", "tau", "grf_left", "grf_right"):
        np.testing.assert_array_equal(getattr(rec, name), getattr(motion, name), err_msg=name)
    np.testing.assert_array_equal(rec.zmp, motion.zmp)  # nan exactly where the ZMP was skipped
    assert rec.urdf == motion.urdf and rec.result == RESULT and list(rec.status_events) == EVENTS
    assert rec.body_weight_n == motion.body_weight_n


@pytest.mark.parametrize("bad", ["../x", "a/b", "", ".hidden", "x" * 100, "-x", "a b", ".."])
def test_unsafe_ids_are_rejected_and_nothing_is_written(motion, tmp_path, bad):
    out = tmp_path / "bags"
    with pytest.raises(ValueError, match="id"):
        validate_bag_id(bad)
    with pytest.raises(ValueError, match="id"):
        validate_bag_id(None)
    with pytest.raises(ValueError, match="id"):
        write_motion_bag(motion, out, T0_NS, bag_id=bad)
    assert list(tmp_path.iterdir()) == []  # not even the bag directory was created


def test_existing_bag_is_kept_unless_overwrite(motion, tmp_path):
    first = write_motion_bag(motion, tmp_path, T0_NS)
    before = (first / "metadata.yaml").read_text()
    with pytest.raises(FileExistsError):
        write_motion_bag(motion, tmp_path, T0_NS + 5)
    assert (first / "metadata.yaml").read_text() == before
    again = write_motion_bag(motion, tmp_path, T0_NS + 5, overwrite=True)
    assert again == first
    assert read_motion(again).start_stamp_ns == T0_NS + 5
    assert sorted(p.name for p in tmp_path.iterdir()) == ["io_test"]  # no .partial/.old left behind


def test_failed_write_leaves_nothing(motion, tmp_path):
    with pytest.raises(ValueError, match="sample_rate_hz"):
        write_motion_bag(motion, tmp_path, T0_NS, sample_rate_hz=200.0)
    with pytest.raises(json.JSONDecodeError):
        write_motion_bag(motion, tmp_path, T0_NS, result_json="{not json")
    assert list(tmp_path.iterdir()) == []


def test_writer_abort_leaves_nothing(tmp_path):
    from jog_prediction.bag import BagWriter
    from std_msgs.msg import String

    with pytest.raises(RuntimeError, match="boom"):
        with BagWriter(tmp_path, "aborted") as w:
            w.add_topic(T.STATUS)
            w.write(T.STATUS.name, String(data="{}"), T0_NS)
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_schema_text_follows_the_rosbag2_convention():
    text = message_definition("geometry_msgs/msg/WrenchStamped")
    assert not text.startswith("=")  # the top-level definition comes first, without a delimiter
    blocks = text.split("\n" + "=" * 80 + "\n")
    # dependencies depth-first, each once, named as the .msg files name them (pkg/Type)
    assert [b.splitlines()[0] for b in blocks[1:]] == [
        "MSG: geometry_msgs/Wrench", "MSG: geometry_msgs/Vector3", "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time"]


def test_truncated_bag_gives_a_clear_error(bag, tmp_path):
    cut = tmp_path / "io_test"
    shutil.copytree(bag, cut)
    f = cut / "io_test_0.mcap"
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagFormatError, match="truncated"):
        read_bag(cut)
    with pytest.raises(BagFormatError, match="truncated"):
        read_motion(cut)


def test_not_a_bag_gives_a_clear_error(tmp_path):
    with pytest.raises(BagFormatError, match="not a rosbag2 bag"):
        read_bag(tmp_path)
    with pytest.raises(BagFormatError, match="not a bag directory"):
        read_bag(tmp_path / "missing")
    (tmp_path / "metadata.yaml").write_text("just: [text")
    with pytest.raises(BagFormatError, match="metadata.yaml"):
        read_bag(tmp_path)


def test_topics_and_qos_profiles():
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    names = {t.name for t in T.ALL_TOPICS}
    assert names == {"/jog_planner/task", "/jog_planner/cancel", "/jog_planner/status", "/jog_planner/result",
                     "/jog_planner/trajectory", "/joint_states", "/jog_planner/grf/left",
                     "/jog_planner/grf/right", "/jog_planner/zmp", "/jog_planner/skeleton", "/robot_description"}
    assert names - {t.name for t in T.BAG_TOPICS} == {"/jog_planner/task", "/jog_planner/cancel"}
    assert T.STATUS.qos.depth == 50 and T.TASK.qos.depth == 10
    for t in T.ALL_TOPICS:
        p = T.qos_profile(t)
        assert p.reliability == ReliabilityPolicy.RELIABLE
        assert p.durability == (DurabilityPolicy.TRANSIENT_LOCAL if t.name in LATCHED
                                else DurabilityPolicy.VOLATILE)
        assert p.depth == t.qos.depth


def test_a_curved_strides_end_rotation_travels_in_the_bag(motion, tmp_path):
    """The audit's periodicity check of a curved path needs the stride's end rotation: custom_data carries it."""
    import dataclasses

    from jog_prediction.motion import StrideTurn

    turn = StrideTurn(0.9384522534690698, (0.0, 1.5))
    path = write_motion_bag(dataclasses.replace(motion, stride_turn=turn), tmp_path, T0_NS)
    assert read_motion(path).stride_turn == turn
    assert read_motion(write_motion_bag(motion, tmp_path / "straight", T0_NS)).stride_turn is None
