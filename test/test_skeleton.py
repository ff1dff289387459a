"""Skeleton markers (/jog_planner/skeleton): the stick figure is pinocchio FK of the motion's URDF, the GRF
arrows start at each foot's centre of pressure and scale with the force, the ZMP sphere is there only where
the ZMP is defined, every marker is stamped in motion time, and the bag carries one MarkerArray per sample,
readable by `rosbags` and by rclpy.

The motion is synthetic, built like test_bag.py's (sinusoidal joint angles of the real model, a ZMP
undefined during a "flight" window); the feet's wrenches are built from a chosen COP and force so that the
expected COP is known, and each foot is unloaded on its own window.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from synthetic import sine_joint_motion

from jog_msgs_py import conversions as C
from jog_msgs_py import topics as T
from jog_prediction.analysis.audit import dof_permutation, load_urdf_model
from jog_prediction.analysis.skeleton import skeleton_from_motion
from jog_prediction.bag import write_motion_bag
from jog_prediction.motion import Motion, SolveSummary

T0_NS = 1_700_000_000_123_456_789
N = 41  # 0.4 s at 100 Hz
FLIGHT = slice(15, 20)  # no ZMP
LEFT_OFF = slice(20, 41)  # left foot unloaded (Fz = 0)
RIGHT_OFF = slice(0, 15)  # right foot unloaded (pulling, Fz < 0: unloaded too)


def _wrench(cop: np.ndarray, force: np.ndarray, free_mz: np.ndarray) -> np.ndarray:
    """World wrench (force, moment about the origin) of a force at a ground point plus a free moment."""
    moment = np.cross(cop, force)
    moment[:, 2] += free_mz
    return np.concatenate([force, moment], axis=1)


@pytest.fixture(scope="module")
def human():
    from jog_prediction.model import build_human_model

    return build_human_model()


@pytest.fixture(scope="module")
def built(human) -> tuple[Motion, dict[str, np.ndarray]]:
    """The motion and the COP each foot's wrench was built from."""
    t, q, qd, qdd, tau = sine_joint_motion(len(human.dof_names), N)
    w = 2 * np.pi * 1.4
    bw = float(human.body_weight_n)
    cop_l = np.stack([0.3 + t, 0.1 + 0.02 * np.sin(w * t), np.zeros_like(t)], axis=1)
    cop_r = np.stack([0.5 + 2 * t, -0.1 + 0.01 * np.cos(w * t), np.zeros_like(t)], axis=1)
    f_l = np.stack([0.1 * bw * np.sin(w * t), 0.05 * bw * np.cos(w * t), bw * (1.0 + 0.5 * np.sin(w * t))], axis=1)
    f_r = np.stack([-0.2 * bw * np.cos(w * t), 0.02 * bw * np.ones_like(t), bw * (2.0 + np.cos(w * t))], axis=1)
    f_l[LEFT_OFF] = 0.0
    f_r[RIGHT_OFF, 2] = -5.0
    grf_l = _wrench(cop_l, f_l, 3.0 * np.sin(w * t))
    grf_r = _wrench(cop_r, f_r, -2.0 * np.cos(w * t))
    zmp = np.stack([0.1 + t, 0.05 * np.sin(w * t), np.zeros_like(t)], axis=1)
    zmp[FLIGHT] = np.nan
    summary = SolveSummary(task_id="skel_test", success=True, message="", objective_terms={"tracking": 0.5},
                           constraint_violation=0.0, iterations=3, wall_time_s=1.25)
    m = Motion(task_id="skel_test", dof_names=tuple(human.dof_names), time_s=t, q=q, qd=qd, qdd=qdd, tau=tau,
               grf_left=grf_l, grf_right=grf_r, zmp=zmp, urdf=human.to_urdf(), body_weight_n=bw,
               summary=summary)
    return m, {"left": cop_l, "right": cop_r}


@pytest.fixture(scope="module")
def motion(built) -> Motion:
    return built[0]


@pytest.fixture(scope="module")
def skeleton(motion):
    return skeleton_from_motion(motion)


@pytest.fixture(scope="module")
def arrays(skeleton):
    return C.skeleton_marker_arrays(skeleton, T0_NS)


def _markers(array, ns: str) -> dict[int, object]:
    out = {}
    for m in array.markers:
        if m.ns == ns:
            assert m.id not in out, f"duplicate marker {ns}/{m.id}"
            out[m.id] = m
    return out


def _xyz(points) -> np.ndarray:
    return np.array([[p.x, p.y, p.z] for p in points]).reshape(-1, 3)


def test_each_anatomical_joint_once_and_no_virtual_root_links(skeleton, human):
    names = skeleton.joint_names
    assert len(set(names)) == len(names)
    assert names[0] == "pelvis" and skeleton.joint_dofs[0] == ()
    for virtual in ("GT1", "GT2", "GT3", "GR1", "GR2", "GR3"):
        assert not any(virtual in n for n in names)
    # every non-root DOF belongs to exactly one group, and groups are what share one origin
    dofs = [d for g in skeleton.joint_dofs for d in g]
    assert sorted(dofs) == sorted(set(human.dof_names) - {"GT1", "GT2", "GT3", "GR1", "GR2", "GR3"})
    for expected in ("LeftHip", "LeftKnee", "LeftAnkle", "RightShoulder", "RightElbow", "RightWrist",
                     "SpineLow", "LowerNeck", "UpperNeck"):
        assert expected in names
    hip = skeleton.joint_dofs[names.index("LeftHip")]
    assert hip == ("LeftHip_AbductionAdduction", "LeftHip_FlexionExtension",
                   "LeftHip_ExternalRotationInternalRotation")
    # segments: a tree over the joints (each non-root joint has one parent), no zero-length segment
    seg = skeleton.segments
    n_joints = len(names)
    children = [c for _, c in seg if c < n_joints]
    assert sorted(children) == list(range(1, n_joints))
    lengths = np.linalg.norm(skeleton.points[:, seg[:, 0]] - skeleton.points[:, seg[:, 1]], axis=-1)
    assert lengths.min() > 0.02
    assert ("LeftHip", "LeftKnee") in skeleton.segment_names
    assert ("LeftAnkle", "l_heel") in skeleton.segment_names
    assert ("UpperNeck", "head_com") in skeleton.segment_names


def test_joint_positions_are_pinocchio_fk(skeleton, motion):
    model = load_urdf_model(motion.urdf)
    data = model.createData()
    perm = dof_permutation(model, motion.dof_names)
    for k in (0, 7, 23, N - 1):
        pin.forwardKinematics(model, data, motion.q[k, perm])
        pin.updateFramePlacements(model, data)
        for name, dofs, pos in zip(skeleton.joint_names, skeleton.joint_dofs, skeleton.joint_positions[k]):
            jid = model.getJointId(dofs[0] if dofs else "GR3")
            np.testing.assert_allclose(pos, data.oMi[jid].translation, rtol=0, atol=1e-9, err_msg=name)
            for d in dofs[1:]:  # the group's DOFs share its origin
                np.testing.assert_allclose(data.oMi[model.getJointId(d)].translation, pos, rtol=0, atol=1e-9)
        for site in ("l_heel", "r_toe", "l_sole"):
            i = skeleton.site_names.index(site)
            np.testing.assert_allclose(skeleton.site_positions[k, i],
                                       data.oMf[model.getFrameId(site)].translation, rtol=0, atol=1e-9)


def test_joint_spheres_and_segment_lines(arrays, skeleton):
    assert len(arrays) == N
    for k in (0, 7, 23, N - 1):
        (spheres,) = _markers(arrays[k], C.SKELETON_NS_JOINTS).values()
        assert spheres.type == spheres.SPHERE_LIST and spheres.action == spheres.ADD
        assert spheres.header.frame_id == "world"
        np.testing.assert_allclose(_xyz(spheres.points), skeleton.joint_positions[k], rtol=0, atol=1e-9)
        (lines,) = _markers(arrays[k], C.SKELETON_NS_SEGMENTS).values()
        assert lines.type == lines.LINE_LIST and len(lines.points) == 2 * len(skeleton.segments)
        pts = _xyz(lines.points)
        np.testing.assert_allclose(pts[0::2], skeleton.points[k][skeleton.segments[:, 0]], rtol=0, atol=1e-9)
        np.testing.assert_allclose(pts[1::2], skeleton.points[k][skeleton.segments[:, 1]], rtol=0, atol=1e-9)
        assert lines.scale.x == pytest.approx(C.SEGMENT_WIDTH_M)
        assert spheres.scale.x == pytest.approx(C.JOINT_DIAMETER_M)


def test_grf_arrows_start_at_the_cop_and_scale_with_the_force(arrays, skeleton, motion, built):
    bw = motion.body_weight_n
    off = {"left": np.zeros(N, bool), "right": np.zeros(N, bool)}
    off["left"][LEFT_OFF] = True
    off["right"][RIGHT_OFF] = True
    for side, grf in (("left", motion.grf_left), ("right", motion.grf_right)):
        foot = skeleton.foot(side)
        np.testing.assert_array_equal(foot.loaded, ~off[side])
        marker_id = C.GRF_MARKER_IDS[side]
        for k in range(N):
            arrow = _markers(arrays[k], C.SKELETON_NS_GRF)[marker_id]
            assert arrow.type == arrow.ARROW
            if off[side][k]:
                assert arrow.action == arrow.DELETE and not np.any(np.isfinite(foot.cop[k]))
                continue
            assert arrow.action == arrow.ADD
            fx, fy, fz, mx, my, _ = grf[k]
            cop = np.array([-my / fz, mx / fz, 0.0])
            np.testing.assert_allclose(cop, built[1][side][k], rtol=0, atol=1e-9)
            start, end = _xyz(arrow.points)
            np.testing.assert_allclose(start, cop, rtol=0, atol=1e-9)
            np.testing.assert_allclose(foot.cop[k], cop, rtol=0, atol=1e-9)
            # 1 m per body weight, along the force
            np.testing.assert_allclose(end - start, np.array([fx, fy, fz]) / bw, rtol=0, atol=1e-9)
    # a different scale stretches the arrows proportionally
    half = C.skeleton_marker_arrays(skeleton, T0_NS, metres_per_bw=0.5)
    k = 0
    a1 = _xyz(_markers(arrays[k], C.SKELETON_NS_GRF)[0].points)
    a2 = _xyz(_markers(half[k], C.SKELETON_NS_GRF)[0].points)
    np.testing.assert_allclose(a2[1] - a2[0], 0.5 * (a1[1] - a1[0]), rtol=0, atol=1e-12)


def test_zmp_sphere_only_where_defined(arrays, motion):
    ok = np.all(np.isfinite(motion.zmp), axis=1)
    assert not ok[FLIGHT].any() and ok.sum() == N - (FLIGHT.stop - FLIGHT.start)
    for k in range(N):
        (ball,) = _markers(arrays[k], C.SKELETON_NS_ZMP).values()
        if ok[k]:
            assert ball.type == ball.SPHERE and ball.action == ball.ADD
            np.testing.assert_array_equal([ball.pose.position.x, ball.pose.position.y, ball.pose.position.z],
                                          motion.zmp[k])
        else:  # no sphere is drawn: the previous one is removed
            assert ball.action == ball.DELETE


def test_stamps_are_motion_time_and_ids_are_stable(arrays, motion):
    stamps = T0_NS + np.rint(motion.time_s * 1e9).astype(np.int64)
    keys = None
    for k, array in enumerate(arrays):
        for m in array.markers:
            assert C.to_ns(m.header.stamp) == stamps[k]
            assert m.header.frame_id == "world"
        these = [(m.ns, m.id) for m in array.markers]
        assert len(set(these)) == len(these)
        keys = these if keys is None else keys
        assert these == keys  # every sample carries the same namespaces and ids (ADD or DELETE)
    assert sorted(keys) == sorted([(C.SKELETON_NS_SEGMENTS, 0), (C.SKELETON_NS_JOINTS, 0),
                                   (C.SKELETON_NS_GRF, 0), (C.SKELETON_NS_GRF, 1), (C.SKELETON_NS_ZMP, 0)])


def test_topic_definition():
    assert T.SKELETON.name == "/jog_planner/skeleton"
    assert T.SKELETON.msg_type == "visualization_msgs/msg/MarkerArray"
    assert T.SKELETON.qos == T.JOINT_STATES.qos and T.SKELETON in T.BAG_TOPICS
    assert T.topic("/jog_planner/skeleton") is T.SKELETON


def test_bag_holds_one_marker_array_per_sample(motion, arrays, tmp_path):
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    from visualization_msgs.msg import MarkerArray

    from jog_prediction.bag.writer import message_definition

    bag = write_motion_bag(motion, tmp_path, T0_NS, sample_rate_hz=100.0)
    stamps = T0_NS + np.rint(motion.time_s * 1e9).astype(np.int64)
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    own = get_typestore(Stores.EMPTY)
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == T.SKELETON.name]
        assert len(conns) == 1
        (conn,) = conns
        assert conn.msgtype == "visualization_msgs/msg/MarkerArray" and conn.msgcount == N
        assert conn.msgdef.data == message_definition(conn.msgtype)
        own.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))  # the schema is self-contained
        got = [(ts, raw) for c, ts, raw in reader.messages(connections=conns)]
    assert [ts for ts, _ in got] == list(stamps)
    for k, (ts, raw) in enumerate(got):
        msg = jazzy.deserialize_cdr(raw, conn.msgtype)
        again = own.deserialize_cdr(raw, conn.msgtype)
        assert len(again.markers) == len(msg.markers) == len(arrays[k].markers)
        for m, want in zip(msg.markers, arrays[k].markers):
            assert (m.ns, m.id, m.type, m.action) == (want.ns, want.id, want.type, want.action)
            assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == ts
            np.testing.assert_array_equal(np.array([[p.x, p.y, p.z] for p in m.points]).reshape(-1, 3),
                                          _xyz(want.points))
    # and rclpy deserialises the same bytes into the generated message class
    with open(bag / f"{bag.name}_0.mcap", "rb") as f:
        reader = make_reader(f)
        raw = [rec.data for _, ch, rec in reader.iter_messages(topics=[T.SKELETON.name], log_time_order=True)]
    assert len(raw) == N
    for k in (0, FLIGHT.start, N - 1):
        msg = deserialize_message(raw[k], MarkerArray)
        assert len(msg.markers) == len(arrays[k].markers)
        for m, want in zip(msg.markers, arrays[k].markers):  # what was converted, field by field
            assert (m.ns, m.id, m.type, m.action) == (want.ns, want.id, want.type, want.action)
            assert m.header == want.header and m.pose == want.pose and m.scale == want.scale
            np.testing.assert_array_equal(_xyz(m.points), _xyz(want.points))
            np.testing.assert_allclose([m.color.r, m.color.g, m.color.b, m.color.a],
                                       [want.color.r, want.color.g, want.color.b, want.color.a], atol=1e-7)
