"""The ROS node ``planner_node`` as a user runs it: real rclpy, every participant in its own process.

The node is started as ``ros2 run`` would (``.venv/bin/planner_node --ros-args -p bag_dir:=<tmp> ...``); a
client process (``CLIENT`` below, driven over stdin/stdout with JSON lines) publishes tasks / cancels and
reports every status event with its CLOCK_MONOTONIC receive time. Each test gets its own random
ROS_DOMAIN_ID in 50..99 and localhost-only discovery (IDs above 101 put Fast DDS's ports in Linux's
ephemeral range, 32768 and up, which the ROS docs warn against), every wait is bounded, and every process is
terminated in a ``finally``.

A real solve goes through the node end to end in test_the_thesis_task_succeeds_through_the_node_into_a_bag
(from the session's cached solution: one stage). The node's success path is also tested on its own
(test_publication_path_...): a Motion built from the real human model (a standing posture; torques from
pinocchio's RNEA minus the ground reaction, half the weight under each sole) goes through
``MotionOutput.deliver`` -- the function the node calls on success -- into a subscriber in another process and
into a bag read back with rosbags.
"""
from __future__ import annotations

import json
import os
import queue
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from jog_msgs_py import topics as T
from jog_msgs_py.task import thesis_task_path
from jog_prediction.model.joints import DOF_NAMES
from jog_prediction.reference import load_reference_stride

BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[1]
FAST_SOLVE = {"nodes": 5, "control_points": 6}  # a real but small stride problem, where size does not matter

# ---- helper processes --------------------------------------------------------------------------------------
CLIENT = r'''
import json, sys, threading, time
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy
from std_msgs.msg import String
from jog_msgs_py import topics as T

motion = "--motion" in sys.argv
planner = "--planner" in sys.argv  # a planner node is on the other side: wait until it hears our tasks too
rclpy.init()
node = rclpy.create_node("test_client")
lock = threading.Lock()

def out(obj):
    with lock:
        sys.stdout.write(json.dumps(obj) + "\n")
        sys.stdout.flush()

deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000, reliability=ReliabilityPolicy.RELIABLE)
node.create_subscription(String, T.STATUS.name, lambda m: out({"status": json.loads(m.data), "t": time.monotonic()}),
                         deep)
got = {}
if motion:
    from geometry_msgs.msg import PointStamped, WrenchStamped
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory
    from visualization_msgs.msg import MarkerArray
    latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    def keep(topic):
        def cb(m):
            with lock:
                got.setdefault(topic, []).append(m)
        return cb
    for topic, typ, qos in ((T.ROBOT_DESCRIPTION, String, latched), (T.TRAJECTORY, JointTrajectory, latched),
                            (T.RESULT, String, latched), (T.JOINT_STATES, JointState, deep),
                            (T.GRF_LEFT, WrenchStamped, deep), (T.GRF_RIGHT, WrenchStamped, deep),
                            (T.ZMP, PointStamped, deep), (T.SKELETON, MarkerArray, deep)):
        node.create_subscription(typ, topic.name, keep(topic.name), qos)
task_pub = node.create_publisher(String, T.TASK.name, T.qos_profile(T.TASK))
cancel_pub = node.create_publisher(String, T.CANCEL.name, T.qos_profile(T.CANCEL))
ex = SingleThreadedExecutor()
ex.add_node(node)
threading.Thread(target=ex.spin, daemon=True).start()

deadline = time.monotonic() + 40  # a planner node warms up (1-5 s) before it subscribes
if motion:
    ready = lambda: (node.count_publishers(T.ZMP.name) > 0 and node.count_publishers(T.STATUS.name) > 0
                     and (not planner or task_pub.get_subscription_count() > 0))
else:
    ready = lambda: (task_pub.get_subscription_count() > 0 and cancel_pub.get_subscription_count() > 0
                     and node.count_publishers(T.STATUS.name) > 0)
while not ready() and time.monotonic() < deadline:
    time.sleep(0.05)
out({"ready": bool(ready())})

def stamp(m):
    return m.header.stamp.sec * 10**9 + m.header.stamp.nanosec

for line in sys.stdin:
    cmd = json.loads(line)
    op = cmd["op"]
    if op == "task":
        task_pub.publish(String(data=cmd["data"]))
        out({"sent": "task", "t": time.monotonic()})
    elif op == "burst":
        for data in cmd["data"]:
            task_pub.publish(String(data=data))
        out({"sent": "burst", "n": len(cmd["data"]), "t": time.monotonic()})
    elif op == "cancel":
        t = time.monotonic()
        cancel_pub.publish(String(data=cmd["id"]))
        out({"sent": "cancel", "id": cmd["id"], "t": t})
    elif op == "report":
        with lock:
            rep = {k: len(v) for k, v in got.items()}
            js = got.get(T.JOINT_STATES.name, [])
            traj = got.get(T.TRAJECTORY.name, [])
            extra = {
                "joint_states_stamps": [stamp(m) for m in js],
                "joint_states_position": [list(m.position) for m in js],
                "joint_states_effort": [list(m.effort) for m in js],
                "grf_left_fz": [m.wrench.force.z for m in got.get(T.GRF_LEFT.name, [])],
                "zmp_stamps": [stamp(m) for m in got.get(T.ZMP.name, [])],
                "skeleton_stamps": [sorted({stamp(x) for x in m.markers}) for m in got.get(T.SKELETON.name, [])],
                "trajectory_points": [len(m.points) for m in traj],
                "trajectory_stamp": [stamp(m) for m in traj],
                "robot_description": [m.data for m in got.get(T.ROBOT_DESCRIPTION.name, [])],
                "result": [m.data for m in got.get(T.RESULT.name, [])],
            }
        out({"report": rep, **extra})
    elif op == "quit":
        break
ex.shutdown()
node.destroy_node()
rclpy.shutdown()
'''

# Publishes a real-model Motion through the node's own publication path (MotionOutput.deliver).
PUBLISHER = r'''
import json, sys, time
import numpy as np
import pinocchio as pin
import rclpy
from jog_msgs_py import topics as T
from jog_msgs_py.events import Accepted, Progress
from jog_prediction.model import build_human_model
from jog_prediction.motion import Motion, SolveSummary
from jog_prediction.nodes.planner_node import MotionOutput, PlannerConfig, load_parameter_defaults

bag_dir, task_id, n, rate = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
human = build_human_model()
m = human.model
d = m.createData()
q0 = human.standing_configuration()
zero = np.zeros(m.nv)
tau = np.array(pin.rnea(m, d, q0, zero, zero))
pin.framesForwardKinematics(m, d, q0)
weight = -human.total_mass_kg * m.gravity.linear[2]
wrenches, soles = [], []
for frame in ("l_sole", "r_sole"):
    fid = m.getFrameId(frame)
    p = d.oMf[fid].translation.copy()
    f = np.array([0.0, 0.0, weight / 2])
    J = pin.computeFrameJacobian(m, d, q0, fid, pin.LOCAL_WORLD_ALIGNED)
    tau = tau - J[:3].T @ f
    wrenches.append(np.concatenate([f, np.cross(p, f)]))
    soles.append(p)
zmp = np.array([(soles[0][0] + soles[1][0]) / 2, (soles[0][1] + soles[1][1]) / 2, 0.0])
t = np.arange(n) / rate
summary = SolveSummary(task_id=task_id, success=True, message="", objective_terms={"tracking": 0.0, "effort": 0.0},
                       constraint_violation=0.0, iterations=0, wall_time_s=0.0)
motion = Motion(task_id=task_id, dof_names=tuple(human.dof_names), time_s=t, q=np.tile(q0, (n, 1)),
                qd=np.zeros((n, m.nv)), qdd=np.zeros((n, m.nv)), tau=np.tile(tau, (n, 1)),
                grf_left=np.tile(wrenches[0], (n, 1)), grf_right=np.tile(wrenches[1], (n, 1)),
                zmp=np.tile(zmp, (n, 1)), urdf=human.to_urdf(), body_weight_n=float(human.body_weight_n),
                summary=summary)
params = load_parameter_defaults()
params.update({"bag_dir": bag_dir, "record": True, "sample_rate_hz": rate})
rclpy.init()
node = rclpy.create_node("jog_planner")
from std_msgs.msg import String
status = node.create_publisher(String, T.STATUS.name, T.qos_profile(T.STATUS))
output = MotionOutput(node, PlannerConfig.from_parameters(params))
subs = (output.robot_description, output.trajectory, output.result, output.joint_states, output.grf_left,
        output.grf_right, output.zmp, output.skeleton, status)
deadline = time.monotonic() + 20
while min(p.get_subscription_count() for p in subs) == 0 and time.monotonic() < deadline:
    time.sleep(0.05)
events = [Accepted(id=task_id), Progress(id=task_id, iteration=0, objective=1.0, infeasibility=0.5, stage="x")]
succeeded, result = output.deliver(motion, events)
status.publish(succeeded.to_msg())
print(json.dumps({"result": result.to_dict(), "succeeded": succeeded.to_dict(),
                  "q0": list(q0), "tau0": list(tau), "urdf": motion.urdf}), flush=True)
sys.stdin.readline()  # stay alive (latched topics) until the test is done
node.destroy_node()
rclpy.shutdown()
'''


def _domain() -> int:
    return random.SystemRandom().randint(50, 99)  # test_play.py takes 1..49


def _env(domain: int) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_", "RMW_"))}
    env.update({"ROS_DOMAIN_ID": str(domain), "ROS_LOCALHOST_ONLY": "1", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                "PYTHONUNBUFFERED": "1"})
    return env


def _stop(proc: subprocess.Popen | None, grace_s: float = 5.0) -> None:
    if proc is None or proc.poll() is not None:
        return
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(grace_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


class Lines:
    """The stdout of a helper process, one decoded JSON line at a time, with bounded waits."""

    def __init__(self, proc: subprocess.Popen, node_log=None) -> None:
        self.proc = proc
        self.node_log = node_log  # () -> str: the planner node's output, shown when a wait fails
        self.q: queue.Queue = queue.Queue()
        self.seen: list[dict] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            line = line.strip()
            if line.startswith("{"):
                self.q.put(json.loads(line))

    def send(self, **cmd) -> None:
        self.proc.stdin.write(json.dumps(cmd) + "\n")
        self.proc.stdin.flush()

    def expect(self, pred, timeout: float, what: str) -> dict:
        """The next line satisfying ``pred`` (lines seen meanwhile are kept in ``seen``)."""
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"timeout after {timeout} s waiting for {what}; seen: {self.seen[-10:]}"
                                     + self._node_log_tail())
            try:
                item = self.q.get(timeout=min(left, 0.5))
            except queue.Empty:
                if self.proc.poll() is not None and self.q.empty():
                    raise AssertionError(f"helper exited ({self.proc.returncode}) waiting for {what}"
                                         + self._node_log_tail()) from None
                continue
            self.seen.append(item)
            if pred(item):
                return item

    def _node_log_tail(self, lines: int = 40) -> str:
        if self.node_log is None:
            return ""
        tail = "\n".join(self.node_log().splitlines()[-lines:])
        return f"\nthe planner node's last {lines} log lines:\n{tail}"

    def event(self, kind: str, task_id: str | None, timeout: float) -> dict:
        return self.expect(lambda x: "status" in x and x["status"]["event"] == kind and x["status"]["id"] == task_id,
                           timeout, f"{kind} of {task_id}")

    def events_of(self, task_id: str) -> list[str]:
        return [x["status"]["event"] for x in self.seen if "status" in x and x["status"]["id"] == task_id]


class Graph:
    """A planner node and a client in one fresh ROS domain."""

    def __init__(self, tmp_path: Path, *params: str, motion: bool = False) -> None:
        self.domain = _domain()
        self.env = _env(self.domain)
        self.bag_dir = tmp_path / "bags"
        self.node_log = open(tmp_path / "node.log", "w+")
        if not motion and not any(p.startswith("warm_up:=") for p in params):
            params = ("warm_up:=false", *params)  # ~2 s of CPU per node; the solving graph keeps the default
        self.node = subprocess.Popen([str(BIN / "planner_node"), "--ros-args", "-p", f"bag_dir:={self.bag_dir}",
                                      *[a for p in params for a in ("-p", p)]],
                                     env=self.env, cwd=tmp_path, stdout=self.node_log, stderr=subprocess.STDOUT)
        self.client = None
        try:
            self.client = subprocess.Popen([sys.executable, "-c", CLIENT, "--planner",
                                            *(["--motion"] if motion else [])], env=self.env, cwd=REPO, text=True,
                                           stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                           stderr=subprocess.DEVNULL)
            self.lines = Lines(self.client, self.log)
            ready = self.lines.expect(lambda x: "ready" in x, 50, "discovery")
            assert ready["ready"], f"client did not discover the node; node log:\n{self.log()}"
        except BaseException:
            self.close()
            raise

    def log(self) -> str:
        self.node_log.flush()
        return Path(self.node_log.name).read_text()

    def task(self, data) -> None:
        self.lines.send(op="task", data=data if isinstance(data, str) else json.dumps(data))

    def close(self) -> None:
        try:
            if self.client is not None and self.client.poll() is None:
                try:
                    self.lines.send(op="quit")
                    self.client.wait(3)
                except (BrokenPipeError, subprocess.TimeoutExpired, OSError):
                    pass
        finally:
            _stop(self.client)
            _stop(self.node)
            self.node_log.close()


@pytest.fixture
def graph_factory(tmp_path):
    made: list[Graph] = []

    def make(*params: str) -> Graph:
        g = Graph(tmp_path, *params)
        made.append(g)
        return g

    yield make
    for g in made:
        g.close()


def _files(root: Path) -> list[Path]:
    return [p for p in root.rglob("*")] if root.exists() else []


# ---- tests -------------------------------------------------------------------------------------------------
def test_malformed_tasks_are_rejected_naming_the_field_and_the_node_survives(graph_factory):
    g = graph_factory()
    g.task('{"id": "a", ')  # not JSON
    bad_json = g.lines.event("rejected", None, 10)["status"]
    assert bad_json["reason"].startswith("<message>:")
    g.task({"id": "u1", "bogus": 1})  # unknown field: addressed to its (valid) id
    unknown = g.lines.event("rejected", "u1", 10)["status"]
    assert unknown["reason"].startswith("bogus: unknown field")
    g.task({"id": "../x"})  # path-like id: no id to address, the reason names the field
    path_id = g.lines.event("rejected", None, 10)["status"]
    assert path_id["reason"].startswith("id:") and "../x" in path_id["reason"]
    g.task({"id": "s1", "subject": {"mass_kg": 500}})
    assert g.lines.event("rejected", "s1", 10)["status"]["reason"].startswith("subject.mass_kg:")
    # alive: the next (valid) task is answered
    g.task({"id": "next", "formulation": "step", "path": "cw"})
    g.lines.event("accepted", "next", 10)
    g.lines.event("failed", "next", 10)
    assert g.node.poll() is None
    assert _files(g.bag_dir) == []


def test_fuzz_each_malformed_message_gets_one_rejection(graph_factory):
    g = graph_factory()
    rng = random.Random(1234)
    samples = ['', 'null', '[]', '{', '{"id": 1}', '{"id": ""}', '{"id": "-x"}', '{"id": "a/b"}', '{"id": ".."}',
               '{"id": "ok", "speed_mps": "fast"}', '{"id": "ok", "speed_mps": NaN}', '{"id": "ok", "id": "ok"}',
               '{"id": "ok", "solver": {"nodes": 1e9}}', '{"id": "ok", "loads": []}', '"\\u0000"',
               '{"id": "' + "x" * 200 + '"}', '{"id": "ok", "path": "up"}', '{"id": "ok", "subject": 3}']
    msgs = []
    while len(msgs) < 210:
        s = rng.choice(samples)
        if rng.random() < 0.3:  # random garbage, bytes sliced out of a valid task
            base = json.dumps({"id": "f", "speed_mps": 2.0, "subject": {"mass_kg": 80}})
            i = rng.randrange(1, len(base) - 1)
            s = base[:i]
        msgs.append(s)
    msgs.append("{" * 100000)  # over 64 KiB
    sent_at = time.monotonic()
    for i in range(0, len(msgs), 10):  # bursts of the task topic's depth (10), as fast as the client can
        g.lines.send(op="burst", data=msgs[i:i + 10])
        g.lines.expect(lambda x: x.get("sent") == "burst", 10, "burst sent")
        target = min(i + 10, len(msgs))
        g.lines.expect(lambda x: sum(1 for y in g.lines.seen if "status" in y) >= target, 15,
                       f"{target} rejections")
    time.sleep(0.5)  # nothing more may come
    while not g.lines.q.empty():
        g.lines.seen.append(g.lines.q.get())
    statuses = [x["status"] for x in g.lines.seen if "status" in x]
    assert len(statuses) == len(msgs), (len(statuses), len(msgs))
    assert all(s["event"] == "rejected" and s["reason"] for s in statuses)
    print(f"{len(msgs)} malformed messages answered in {time.monotonic() - sent_at:.2f} s")
    g.task({"id": "alive", "formulation": "step", "path": "cw"})
    g.lines.event("failed", "alive", 10)
    assert g.node.poll() is None and _files(g.bag_dir) == []


def test_unimplemented_formulation_fails_with_not_implemented(graph_factory):
    g = graph_factory()
    g.task({"id": "curve", "formulation": "step", "path": "cw"})
    acc = g.lines.event("accepted", "curve", 10)["status"]
    assert acc["queue_position"] == 0
    failed = g.lines.event("failed", "curve", 10)["status"]
    assert "not implemented" in failed["reason"]
    assert g.lines.events_of("curve") == ["accepted", "failed"]
    assert _files(g.bag_dir) == []


def _motion_topics(n: int, zmp: int | None = None) -> dict[str, int]:
    """The messages a solved motion of ``n`` samples puts on each topic (``zmp``: the samples with a ZMP, default
    all of them)."""
    return {T.ROBOT_DESCRIPTION.name: 1, T.TRAJECTORY.name: 1, T.RESULT.name: 1, T.JOINT_STATES.name: n,
            T.GRF_LEFT.name: n, T.GRF_RIGHT.name: n, T.ZMP.name: n if zmp is None else zmp, T.SKELETON.name: n}


def _report_when_received(lines, want: dict[str, int], timeout_s: float) -> dict:
    """The subscriber's report once every topic of ``want`` has its count, or the last one at the deadline (the
    topics arrive independently: the joint states' count alone does not say the others are complete)."""
    deadline = time.monotonic() + timeout_s
    while True:
        lines.send(op="report")
        rep = lines.expect(lambda x: "report" in x, 10, "report")
        if all(rep["report"].get(k, 0) >= v for k, v in want.items()) or time.monotonic() > deadline:
            return rep
        time.sleep(0.2)


def test_the_thesis_task_succeeds_through_the_node_into_a_bag(solved, tmp_path):
    """accepted -> progress -> succeeded through the node with a real IPOPT run, the motion received by a
    subscriber in another process and the bag read back with rosbags. The task is the CLI's (the session's
    solve in conftest.py), so the node finds that solution in the solution cache and runs only the last stage
    from it; the bag is then audited with pinocchio like any other."""
    import yaml
    from rosbags.rosbag2 import Reader

    from jog_prediction.analysis.audit import audit_motion
    from jog_prediction.bag import read_motion

    cli_summary, cli_motion, _, _ = solved
    with open(thesis_task_path()) as fh:
        task = yaml.safe_load(fh)
    task["id"] = "node_thesis"
    g = Graph(tmp_path, motion=True)
    try:
        g.task(task)
        g.lines.event("accepted", "node_thesis", 10)
        prog = g.lines.event("progress", "node_thesis", 120)["status"]
        assert prog["stage"].endswith("(from a cached solution)"), prog
        done = g.lines.event("succeeded", "node_thesis", 900)["status"]
        n = len(cli_motion.time_s)
        # the bag is complete when the task has succeeded. A ZMP point exists where the feet carry more than 5 %
        # BW in all (jog_msgs_py/conversions.py): the node's re-solve had one sample at the transfer below that
        # (4.9 % BW), the GRFs say so independently of the ZMP topic.
        rec = read_motion(g.bag_dir / "node_thesis")
        fz = np.asarray(rec.grf_left)[:, 2] + np.asarray(rec.grf_right)[:, 2]
        want = _motion_topics(n, zmp=int(np.count_nonzero(fz > 0.05 * rec.body_weight_n)))
        assert want[T.ZMP.name] >= n - 2  # a jog's double support: at most a sample or two near zero load
        rep = _report_when_received(g.lines, want, 20)
    finally:
        g.close()
    bag = g.bag_dir / "node_thesis"
    assert done["bag_path"] == str(bag)
    node_log = Path(g.node_log.name).read_text()  # the default: the node prepared the default subject at start-up
    assert "warmed up in" in node_log, node_log
    kinds = g.lines.events_of("node_thesis")
    assert kinds[0] == "accepted" and kinds[-1] == "succeeded" and set(kinds[1:-1]) == {"progress"}
    assert rep["report"] == want
    result = json.loads(rep["result"][0])
    assert result["success"] is True and result["id"] == "node_thesis" and result["bag_path"] == str(bag)
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
    assert counts == {**want, T.STATUS.name: len(kinds)}
    assert types == {t: T.topic(t).msg_type for t in counts}
    # and with the mcap library and rclpy's own deserialisation
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    from jog_prediction.bag.writer import message_class

    (mcap_file,) = bag.glob("*.mcap")
    mcap_counts: dict[str, int] = {}
    with open(mcap_file, "rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages(log_time_order=True):
            deserialize_message(message.data, message_class(schema.name))
            mcap_counts[channel.topic] = mcap_counts.get(channel.topic, 0) + 1
    assert mcap_counts == counts
    # the node's motion is a solution of the same problem: it passes the audit and lies near the CLI's
    report = audit_motion(rec, periodicity="stride")
    assert report.passed, report.text()
    # on the tracked DOFs: the untracked ones (wrists, neck, clavicles: no counterpart in the trial) cost only
    # their small effort, a nearly flat direction the warm restart may move along (0.39 rad in a wrist, 13
    # iterations, a lower objective); the objective terms below cover them
    tracked_names = {n for n, t in zip(DOF_NAMES, load_reference_stride().tracked) if t}
    tracked = [i for i, n in enumerate(rec.dof_names) if n in tracked_names]
    assert len(tracked) > 30 and list(rec.dof_names) == list(cli_motion.dof_names)
    assert np.abs(np.asarray(rec.q) - np.asarray(cli_motion.q))[:, tracked].max() < 0.05
    assert result["objective_terms"]["tracking"] == pytest.approx(cli_summary["objective_terms"]["tracking"],
                                                                  rel=0.05)
    assert np.array_equal(np.array(rep["joint_states_stamps"]), result["start_stamp_ns"] + np.rint(
        np.asarray(rec.time_s) * 1e9).astype(np.int64))


def test_real_solve_reports_progress_and_the_time_limit(graph_factory):
    """A real solve through predict(): accepted -> progress... -> failed with IPOPT's time-limit reason."""
    g = graph_factory()
    # the thesis-size problem at another speed: no cached solution of it or of a task with its structure, so its
    # last stage starts from the thesis task's solution mapped onto 2.1 m/s (solver/speed_start.py), or the staged
    # solve from the reference: ~100 iterations or more either way (the thesis task's own cached solution
    # re-converged in 1 iteration, under 2 s)
    g.task({"id": "limited", "speed_mps": 2.1, "solver": {"max_time_s": 2}})
    g.lines.event("accepted", "limited", 10)
    prog = g.lines.event("progress", "limited", 30)["status"]
    assert prog["stage"] and prog["iteration"] >= 0 and prog["infeasibility"] is not None
    failed = g.lines.event("failed", "limited", 30)["status"]
    assert "time limit of 2 s" in failed["reason"], failed
    kinds = g.lines.events_of("limited")
    assert kinds[0] == "accepted" and kinds[-1] == "failed" and set(kinds[1:-1]) == {"progress"}
    # throttled: at most one progress event per 0.2 s (+ one per stage)
    stamps = [x["status"]["stamp_ns"] for x in g.lines.seen if x.get("status", {}).get("event") == "progress"]
    assert len(stamps) <= 3 + (stamps[-1] - stamps[0]) / 0.2e9
    assert _files(g.bag_dir) == []


def test_cancel_running_and_queued_tasks(graph_factory):
    g = graph_factory()
    g.task({"id": "long", "solver": {"max_time_s": 60, **FAST_SOLVE}})  # latency ~ one IPOPT iteration
    g.lines.event("accepted", "long", 10)
    g.lines.event("progress", "long", 30)
    g.task({"id": "waiting", "path": "straight"})
    assert g.lines.event("accepted", "waiting", 10)["status"]["queue_position"] == 1
    g.lines.send(op="cancel", id="waiting")
    sent = g.lines.expect(lambda x: x.get("sent") == "cancel", 5, "cancel sent")
    queued_latency = g.lines.event("cancelled", "waiting", 5)["t"] - sent["t"]
    g.lines.send(op="cancel", id="long")
    sent = g.lines.expect(lambda x: x.get("sent") == "cancel", 5, "cancel sent")
    running = g.lines.event("cancelled", "long", 10)
    latency = running["t"] - sent["t"]
    print(f"cancel latency: running task {latency:.3f} s, queued task {queued_latency:.3f} s")
    assert latency < 1.0, latency  # the issue: a cancelled task answers within 1 s
    assert queued_latency < 1.0, queued_latency
    time.sleep(0.5)
    assert g.lines.events_of("waiting") == ["accepted", "cancelled"]  # never started
    assert g.lines.events_of("long")[-1] == "cancelled"
    g.task({"id": "after", "formulation": "step", "path": "cw"})  # the worker is free again
    g.lines.event("failed", "after", 10)
    assert _files(g.bag_dir) == []


def test_queue_full_is_rejected(graph_factory):
    g = graph_factory("queue_size:=1")
    g.task({"id": "q0", "solver": {"max_time_s": 60, **FAST_SOLVE}})
    assert g.lines.event("accepted", "q0", 10)["status"]["queue_position"] == 0
    g.task({"id": "q1", "formulation": "step", "path": "cw"})
    assert g.lines.event("accepted", "q1", 10)["status"]["queue_position"] == 1
    g.task({"id": "q2", "formulation": "step", "path": "cw"})
    assert g.lines.event("rejected", "q2", 10)["status"]["reason"] == "queue full"
    g.task({"id": "q1", "formulation": "step", "path": "cw"})  # the same id again
    assert "already queued" in g.lines.event("rejected", "q1", 10)["status"]["reason"]
    g.lines.send(op="cancel", id="q0")
    g.lines.event("cancelled", "q0", 20)
    g.lines.event("failed", "q1", 10)  # then the queued one runs


def test_publication_path_of_a_solved_motion(tmp_path):
    """The node's success path on its own: the stride solve does not converge yet, so a Motion built from
    the real model (standing posture; tau = pinocchio RNEA minus J^T f of half the weight under each sole)
    is published through MotionOutput.deliver -- the function the node calls on success -- by a process
    named jog_planner, into a subscriber in another process and into a bag read back with rosbags: every
    topic with its type and count, as published, with the same stamps."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    n, rate = 101, 200.0
    env = _env(_domain())
    bag_dir = tmp_path / "bags"
    client = pub = None
    try:
        client = subprocess.Popen([sys.executable, "-c", CLIENT, "--motion"], env=env, cwd=REPO, text=True,
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        lines = Lines(client)
        pub = subprocess.Popen([sys.executable, "-c", PUBLISHER, str(bag_dir), "standing", str(n), str(rate)],
                               env=env, cwd=REPO, text=True, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE)
        assert lines.expect(lambda x: "ready" in x, 40, "discovery")["ready"]
        out = Lines(pub).expect(lambda x: "result" in x, 60, "publisher result")
        lines.event("succeeded", "standing", 10)
        want = _motion_topics(n)
        rep = _report_when_received(lines, want, 10)
    finally:
        for p in (client, pub):
            if p is not None and p.poll() is None:
                try:
                    p.stdin.write("{\"op\": \"quit\"}\n")
                    p.stdin.flush()
                except OSError:
                    pass
        for p in (client, pub):
            _stop(p)

    result, succeeded = out["result"], out["succeeded"]
    t0 = result["start_stamp_ns"]
    stamps = t0 + np.rint(np.arange(n) / rate * 1e9).astype(np.int64)
    bag = bag_dir / "standing"
    assert result["success"] is True and result["bag_path"] == str(bag) == succeeded["bag_path"]
    assert result["peak_grf_bw"]["left"] == pytest.approx(83.26 * 9.81 / 2 / (83.26 * 9.81))
    # the subscriber in another process got exactly what was published
    assert rep["report"] == want
    assert rep["joint_states_stamps"] == list(stamps) == rep["zmp_stamps"]
    assert rep["skeleton_stamps"] == [[int(s)] for s in stamps]
    np.testing.assert_array_equal(np.array(rep["joint_states_position"]), np.tile(out["q0"], (n, 1)))
    np.testing.assert_allclose(np.array(rep["joint_states_effort"])[0], out["tau0"])
    assert rep["trajectory_points"] == [n] and rep["trajectory_stamp"] == [t0]
    assert rep["robot_description"] == [out["urdf"]]
    assert [json.loads(r) for r in rep["result"]] == [result]
    # the bag holds the same
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert {t: c.msgcount for t, c in conns.items()} == {**want, T.STATUS.name: 3}
        assert {t: c.msgtype for t, c in conns.items()} == {t: T.topic(t).msg_type for t in conns}
        got: dict[str, list] = {}
        for c, ts, raw in reader.messages():
            got.setdefault(c.topic, []).append((ts, jazzy.deserialize_cdr(raw, c.msgtype)))
    assert [ts for ts, _ in got[T.JOINT_STATES.name]] == list(stamps)
    assert [ts for ts, _ in got[T.ZMP.name]] == list(stamps)
    assert [ts for ts, _ in got[T.SKELETON.name]] == list(stamps)
    np.testing.assert_array_equal(np.array([m.position for _, m in got[T.JOINT_STATES.name]]),
                                  np.tile(out["q0"], (n, 1)))
    np.testing.assert_array_equal(np.array([m.wrench.force.z for _, m in got[T.GRF_LEFT.name]]),
                                  np.array(rep["grf_left_fz"]))
    assert json.loads(got[T.RESULT.name][0][1].data) == result
    assert got[T.ROBOT_DESCRIPTION.name][0][1].data == out["urdf"]
    assert [json.loads(m.data)["event"] for _, m in got[T.STATUS.name]] == ["accepted", "progress", "succeeded"]
    assert json.loads(got[T.STATUS.name][-1][1].data) == succeeded


def test_jog_task_send_prints_the_events_and_exits_1_on_failure(graph_factory, tmp_path):
    g = graph_factory()
    r = subprocess.run([str(BIN / "jog-task"), "send", '{"id": "cli_step"}', "--set", "formulation=step", "--set", "path=cw", "--wait",
                        "--timeout", "20"], env=g.env, cwd=tmp_path, capture_output=True, text=True, timeout=40)
    assert r.returncode == 1, (r.stdout, r.stderr)
    lines = r.stdout.strip().splitlines()
    events = [json.loads(x) for x in lines if not x.startswith("result: ")]
    assert [e["event"] for e in events] == ["accepted", "failed"] and {e["id"] for e in events} == {"cli_step"}
    assert "not implemented" in events[-1]["reason"]
    result = json.loads(lines[-1][len("result: "):])
    assert result["id"] == "cli_step" and result["success"] is False
    bad = subprocess.run([str(BIN / "jog-task"), "send", '{"id": "x", "speed_mps": -1}', "--wait"], env=g.env,
                         capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2 and "speed_mps" in bad.stderr
    alone = _env((g.domain - 50 + 25) % 50 + 50)  # another domain, without a planner: timeout
    r = subprocess.run([str(BIN / "jog-task"), "send", '{"id": "nobody"}', "--wait", "--timeout", "2"], env=alone,
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 3, (r.stdout, r.stderr)


def test_parameters_come_from_planner_yaml_and_are_checked(tmp_path):
    """config/planner.yaml gives the defaults; --params-file and -p override them; an invalid value stops
    the node with a message (exit 2) instead of running with it."""
    env = _env(_domain())
    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    queue_size: 7\n    default_subject:\n      mass_kg: 70.0\n")
    log_path = tmp_path / "node.log"
    node = None
    try:
        with open(log_path, "w") as log:
            node = subprocess.Popen([str(BIN / "planner_node"), "--ros-args", "--params-file", str(params),
                                     "-p", "sample_rate_hz:=100", "-p", f"bag_dir:={tmp_path / 'b'}",
                                     "-p", "warm_up:=false"], env=env,
                                    cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT)
            deadline = time.monotonic() + 20
            while "ready:" not in log_path.read_text() and time.monotonic() < deadline and node.poll() is None:
                time.sleep(0.1)
    finally:
        _stop(node)
    text = log_path.read_text()
    assert "ready:" in text, text
    assert "queue_size=7" in text and "sample_rate_hz=100 " in text and "max_solve_time_s=1800" in text, text
    assert "'mass_kg': 70.0" in text and "'stature_m': 1.8" in text and "record=True" in text, text
    bad = subprocess.run([str(BIN / "planner_node"), "--ros-args", "-p", "sample_rate_hz:=50"], env=env,
                         cwd=tmp_path, capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2 and "sample_rate_hz must be >= 100" in bad.stderr, (bad.stdout, bad.stderr)
    assert "warm_up=False" in text and "warmed up" not in text, text
    bad = subprocess.run([str(BIN / "planner_node"), "--ros-args", "-p", "warm_up:=maybe"], env=env,
                         cwd=tmp_path, capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2 and "warm_up must be true or false" in bad.stderr, (bad.stdout, bad.stderr)
    assert "'strength_scale': 1.0" in text, text
    bad = subprocess.run([str(BIN / "planner_node"), "--ros-args", "-p", "default_subject.strength_scale:=9.0"],
                         env=env, cwd=tmp_path, capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2 and "default_subject.strength_scale" in bad.stderr, (bad.stdout, bad.stderr)


def test_a_partial_subject_takes_the_nodes_default_strength():
    """default_subject.strength_scale fills a task's subject like its other fields; the task's own value wins."""
    from jog_prediction.nodes.planner_node import PlannerConfig, load_parameter_defaults, parse_task

    values = load_parameter_defaults()
    values["default_subject.strength_scale"] = 1.5
    config = PlannerConfig.from_parameters(values)
    assert parse_task(json.dumps({"id": "a", "subject": {"mass_kg": 70.0}}), config).subject.strength_scale == 1.5
    assert parse_task(json.dumps({"id": "b"}), config).subject.strength_scale == 1.5
    task = parse_task(json.dumps({"id": "c", "subject": {"strength_scale": 2.0}}), config)
    assert task.subject.strength_scale == 2.0 and task.subject.mass_kg == pytest.approx(83.26)
    values["default_subject.strength_scale"] = 0.1
    with pytest.raises(ValueError, match="parameter default_subject.strength_scale"):
        PlannerConfig.from_parameters(values)
