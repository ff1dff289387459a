"""``jog-play``: a bag replayed onto ROS topics, checked by a subscriber in another process.

The bag is a synthetic Motion of the real human model (55 DOFs, 1.6 s at 25 Hz, a ZMP gap during a
"flight" window) recorded with write_motion_bag, as in test_bag.py. ``jog-play`` runs as a user runs it
(``.venv/bin/jog-play BAG ...``); the subscriber (``SUBSCRIBER`` below, driven over stdin/stdout with JSON
lines) records every message's key (header stamp, or a hash of a String's data) with its CLOCK_MONOTONIC
receive time. Each test gets its own random ROS_DOMAIN_ID (1..49, apart from test_planner_node's 50..99)
and localhost-only discovery; every wait is bounded and every process is stopped in a ``finally``.
"""
from __future__ import annotations

import hashlib
import json
import os
import queue
import random
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from jog_msgs_py import topics as T

BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[1]
T0_NS = 1_700_000_000_000_000_000
RATE_HZ = 25.0
N = 41  # 1.6 s at 25 Hz
FLIGHT = slice(15, 20)  # samples without a ZMP
LATCHED = (T.ROBOT_DESCRIPTION.name, T.TRAJECTORY.name, T.RESULT.name)

SUBSCRIBER = r"""
import hashlib, json, sys, threading, time
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy
from jog_prediction.bag.writer import message_class

topics = json.loads(sys.argv[1])  # [[name, type, latched], ...]
rclpy.init()
node = rclpy.create_node("play_test_subscriber")
lock = threading.Lock()
got = {}

def out(obj):
    with lock:
        sys.stdout.write(json.dumps(obj) + "\n")
        sys.stdout.flush()

def keep(topic):
    def cb(m):
        t = time.monotonic()
        k = hashlib.sha1(repr(m).encode()).hexdigest()  # every field (CDR padding bytes are not defined)
        with lock:
            got.setdefault(topic, []).append([k, t])
    return cb

for name, typ, latched in topics:  # what a user's subscriber asks for: latched topics transient_local
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1 if latched else 5000,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
    node.create_subscription(message_class(typ), name, keep(name), qos)
ex = SingleThreadedExecutor()
ex.add_node(node)
threading.Thread(target=ex.spin, daemon=True).start()
out({"ready": True})

for line in sys.stdin:
    op = json.loads(line)["op"]
    if op == "report":
        qos = {}
        for name, _, _ in topics:
            infos = node.get_publishers_info_by_topic(name)
            qos[name] = [[i.qos_profile.reliability.name.lower(), i.qos_profile.durability.name.lower(),
                            i.qos_profile.depth] for i in infos]
        with lock:
            copy = {k: list(v) for k, v in got.items()}
        out({"got": copy, "qos": qos})
    elif op == "quit":
        break
ex.shutdown()
node.destroy_node()
rclpy.shutdown()
"""


# ---- the bag -------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    from jog_prediction.bag import write_motion_bag
    from jog_prediction.model import build_human_model
    from jog_prediction.motion import Motion, SolveSummary

    human = build_human_model()
    t = np.arange(N) / RATE_HZ
    nd = len(human.dof_names)
    k = np.arange(1, nd + 1)[None, :]
    w = 2 * np.pi * 1.4
    q = 0.3 * np.sin(w * t[:, None] + 0.1 * k)
    grf = np.stack([np.sin(w * t + i) * (100 + 10 * i) for i in range(6)], axis=1)
    zmp = np.stack([0.1 + t, 0.05 * np.sin(w * t), np.zeros_like(t)], axis=1)
    zmp[FLIGHT] = np.nan
    summary = SolveSummary(task_id="play_test", success=True, message="", objective_terms={"tracking": 0.5},
                           constraint_violation=0.0, iterations=3, wall_time_s=1.25)
    motion = Motion(task_id="play_test", dof_names=tuple(human.dof_names), time_s=t, q=q, qd=np.cos(q),
                    qdd=-q, tau=10.0 * q + k, grf_left=grf, grf_right=-grf, zmp=zmp, urdf=human.to_urdf(),
                    body_weight_n=float(human.body_weight_n), summary=summary)
    events = [{"id": "play_test", "event": "accepted"}, {"id": "play_test", "event": "succeeded"}]
    return write_motion_bag(motion, tmp_path_factory.mktemp("bags"), T0_NS, result_json={"id": "play_test"},
                            status_events=events)


@pytest.fixture(scope="module")
def recorded(bag):
    from jog_prediction.bag import read_bag

    return read_bag(bag)


@pytest.fixture(scope="module")
def expected(recorded) -> dict[str, list]:
    """topic -> [(log_time_ns, key)] as the bag holds them (key: the subscriber's hash of every field)."""
    return {t: [(ts, hashlib.sha1(repr(m).encode()).hexdigest()) for ts, m in lst]
            for t, lst in recorded.messages.items()}


@pytest.fixture(scope="module")
def topics(recorded) -> list:
    """[name, type, latched] of every topic in the bag, for the subscriber."""
    return [[t, typ, t in LATCHED] for t, typ in recorded.types.items()]


# ---- processes -----------------------------------------------------------------------------------------------
def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_", "RMW_"))}
    env.update({"ROS_DOMAIN_ID": str(random.SystemRandom().randint(1, 49)),
                "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PYTHONUNBUFFERED": "1"})
    return env


def _stop(proc: subprocess.Popen | None) -> None:
    if proc is None or proc.poll() is not None:
        return
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


class Subscriber:
    def __init__(self, env: dict[str, str], topics: list) -> None:
        self.proc = subprocess.Popen([sys.executable, "-c", SUBSCRIBER, json.dumps(topics)], env=env, cwd=REPO,
                                     text=True,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        self.q: queue.Queue = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()
        self._next(lambda x: "ready" in x, 20, "subscriber ready")

    def _read(self) -> None:
        for line in self.proc.stdout:
            if line.startswith("{"):
                self.q.put(json.loads(line))

    def _next(self, pred, timeout: float, what: str) -> dict:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                item = self.q.get(timeout=0.5)
            except queue.Empty:
                assert self.proc.poll() is None, f"subscriber exited ({self.proc.returncode}) waiting for {what}"
                continue
            if pred(item):
                return item
        raise AssertionError(f"timeout after {timeout} s waiting for {what}")

    def report(self) -> dict:
        self.proc.stdin.write('{"op": "report"}\n')
        self.proc.stdin.flush()
        return self._next(lambda x: "got" in x, 10, "report")

    def wait_for(self, pred, timeout: float, what: str) -> dict:
        """Poll reports until ``pred(report)``; the last report either way."""
        deadline = time.monotonic() + timeout
        while True:
            rep = self.report()
            if pred(rep) or time.monotonic() > deadline:
                return rep
            time.sleep(0.2)

    def close(self) -> None:
        try:
            if self.proc.poll() is None:
                self.proc.stdin.write('{"op": "quit"}\n')
                self.proc.stdin.flush()
                self.proc.wait(3)
        except (BrokenPipeError, OSError, subprocess.TimeoutExpired):
            pass
        finally:
            _stop(self.proc)


class Player:
    def __init__(self, env: dict[str, str], tmp_path: Path, *args: str) -> None:
        self.err_path = tmp_path / f"play_{time.monotonic_ns()}.err"
        self.err = open(self.err_path, "w")
        self.proc = subprocess.Popen([str(BIN / "jog-play"), *args], env=env, cwd=tmp_path,
                                     stdout=subprocess.DEVNULL, stderr=self.err)

    def stderr(self) -> str:
        self.err.flush()
        return self.err_path.read_text()

    def wait_stderr(self, text: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while text not in self.stderr():
            assert self.proc.poll() is None, f"jog-play exited ({self.proc.returncode}):\n{self.stderr()}"
            assert time.monotonic() < deadline, f"no {text!r} on jog-play's stderr:\n{self.stderr()}"
            time.sleep(0.05)

    def wait(self, timeout: float) -> int:
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"jog-play still running after {timeout} s:\n{self.stderr()}") from None

    def close(self) -> None:
        _stop(self.proc)
        self.err.close()


@pytest.fixture
def procs():
    made: list = []
    yield made
    for p in reversed(made):
        p.close()


def _counts(rep: dict) -> dict[str, int]:
    return {t: len(v) for t, v in rep["got"].items()}


def _clean(stderr: str) -> None:
    assert "Traceback" not in stderr and "Error" not in stderr, stderr


# ---- tests ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("rate", [1.0, 2.0])
def test_every_message_in_order_with_the_recorded_timing_and_qos(bag, expected, topics, procs, tmp_path, rate):
    env = _env()
    sub = Subscriber(env, topics)
    procs.append(sub)
    player = Player(env, tmp_path, str(bag), "--rate", f"{rate:g}", "--wait-for-subscribers", "--delay", "0.3")
    procs.append(player)
    span_s = (N - 1) / RATE_HZ / rate
    assert player.wait(span_s + 20) == 0, player.stderr()
    want = {t: len(v) for t, v in expected.items()}
    rep = sub.wait_for(lambda r: _counts(r) == want, 5, "every message")
    assert _counts(rep) == want, player.stderr()
    for topic, items in expected.items():  # every message, in the recorded order
        assert [k for k, _ in rep["got"][topic]] == [k for _, k in items], topic

    recorded = np.array([ts for ts, _ in expected[T.JOINT_STATES.name]]) / 1e9 / rate
    arrived = np.array([t for _, t in rep["got"][T.JOINT_STATES.name]])
    got_span, want_span = arrived[-1] - arrived[0], recorded[-1] - recorded[0]
    got_gap, want_gap = np.median(np.diff(arrived)), np.median(np.diff(recorded))
    print(f"rate {rate:g}: span {got_span:.4f} s (recorded/rate {want_span:.4f} s), "
          f"median gap {got_gap * 1e3:.2f} ms (recorded/rate {want_gap * 1e3:.2f} ms)")
    assert abs(got_span / want_span - 1) < 0.10
    assert abs(got_gap / want_gap - 1) < 0.10
    # the other streams follow the same clock: their last sample arrives with the last joint state
    for topic in (T.GRF_LEFT.name, T.GRF_RIGHT.name, T.ZMP.name):
        assert abs(rep["got"][topic][-1][1] - arrived[-1]) < 0.1 * want_span, topic

    _clean(player.stderr())
    lines = player.stderr().strip().splitlines()
    assert lines[0].startswith("jog-play: ") and f"{len(expected)} topics" in lines[0]
    assert f"{sum(want.values())} messages" in lines[0] and f"{(N - 1) / RATE_HZ:.3f} s" in lines[0]
    assert lines[-1].startswith("jog-play: done: ")


def test_a_late_subscriber_still_gets_the_latched_topics(bag, recorded, expected, topics, procs, tmp_path):
    env = _env()
    player = Player(env, tmp_path, str(bag), "--rate", "4", "--delay", "0", "--hold")
    procs.append(player)
    player.wait_stderr("holding", 20)  # every message is published, to nobody
    sub = Subscriber(env, topics)  # joins after the end of the playback
    procs.append(sub)
    rep = sub.wait_for(lambda r: all(t in r["got"] for t in LATCHED), 10, "the latched topics")
    assert _counts(rep) == {t: 1 for t in LATCHED}, rep["got"].keys()
    for t in LATCHED:  # the last recorded message of each
        assert rep["got"][t][0][0] == expected[t][-1][1]
    # the player offers what the bag recorded: latched topics reliable + transient_local, the rest volatile
    # (the depth is not part of what discovery tells a remote participant)
    for name, _, latched in topics:
        (offer,) = rep["qos"][name]
        (recorded_offer,) = yaml.safe_load(recorded.channel_metadata[name]["offered_qos_profiles"])
        assert offer[:2] == [recorded_offer["reliability"], recorded_offer["durability"]], name
        assert offer[:2] == ["reliable", "transient_local" if latched else "volatile"], name
    player.proc.send_signal(signal.SIGINT)  # Ctrl-C ends a completed, holding playback normally
    assert player.wait(10) == 0
    _clean(player.stderr())


def test_topics_filter(bag, expected, topics, procs, tmp_path):
    env = _env()
    sub = Subscriber(env, topics)
    procs.append(sub)
    chosen = [T.JOINT_STATES.name, T.ROBOT_DESCRIPTION.name]
    player = Player(env, tmp_path, str(bag), "--rate", "4", "--topics", *chosen, "--wait-for-subscribers",
                    "--delay", "0.3")
    procs.append(player)
    assert player.wait(20) == 0, player.stderr()
    want = {t: len(expected[t]) for t in chosen}
    rep = sub.wait_for(lambda r: _counts(r) == want, 5, "the chosen topics")
    time.sleep(0.3)
    rep = sub.report()
    assert _counts(rep) == want
    assert [k for k, _ in rep["got"][T.JOINT_STATES.name]] == [k for _, k in expected[T.JOINT_STATES.name]]
    assert "2 topics" in player.stderr().splitlines()[0]
    _clean(player.stderr())


def test_loop_repeats_until_sigint_which_exits_cleanly(bag, expected, topics, procs, tmp_path):
    env = _env()
    sub = Subscriber(env, topics)
    procs.append(sub)
    player = Player(env, tmp_path, str(bag), "--rate", "4", "--loop", "--topics", T.JOINT_STATES.name,
                    "--wait-for-subscribers", "--delay", "0.3")
    procs.append(player)
    player.wait_stderr("pass 2 done", 20)
    rep = sub.wait_for(lambda r: len(r["got"].get(T.JOINT_STATES.name, [])) >= 2 * N, 5, "two passes")
    keys = [k for k, _ in rep["got"][T.JOINT_STATES.name]]
    one = [k for _, k in expected[T.JOINT_STATES.name]]
    assert keys[:2 * N] == one + one  # the whole bag, then the whole bag again
    assert player.proc.poll() is None  # still looping
    player.proc.send_signal(signal.SIGINT)
    assert player.wait(10) == 130
    err = player.stderr()
    _clean(err)
    assert err.strip().splitlines()[-1].startswith("jog-play: interrupted: ")


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "jog-play"), *args], env=_env(), cwd=cwd, capture_output=True, text=True,
                          timeout=30)


def _one_line_error(r: subprocess.CompletedProcess, *fragments: str) -> None:
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("jog-play: "), r.stderr
    assert "Traceback" not in r.stderr
    for f in fragments:
        assert f in lines[0], lines[0]


def test_not_a_bag_and_a_truncated_bag_give_a_one_line_error(bag, tmp_path):
    empty = tmp_path / "not_a_bag"
    empty.mkdir()
    (empty / "notes.txt").write_text("hello")
    _one_line_error(_run(str(empty), cwd=tmp_path), "not a rosbag2 bag")
    _one_line_error(_run(str(tmp_path / "missing"), cwd=tmp_path), "not a bag directory")
    cut = tmp_path / "cut"
    shutil.copytree(bag, cut)
    mcap = next(cut.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    _one_line_error(_run(str(cut), cwd=tmp_path), "truncated")
    _one_line_error(_run(str(bag), "--topics", "/nope", cwd=tmp_path), "/nope", "not in")
    bad_rate = _run(str(bag), "--rate", "0", cwd=tmp_path)
    assert bad_rate.returncode == 2 and "--rate" in bad_rate.stderr and "Traceback" not in bad_rate.stderr
