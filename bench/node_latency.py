"""Through the ROS node: task published -> accepted -> first trajectory received, against the solve's own time.

    .venv/bin/python bench/node_latency.py [--speed 2.0] [--timeout-s 900]

Starts ``planner_node`` as ``ros2 run`` would (its own process, an empty solution cache, a private
ROS_DOMAIN_ID, localhost only), publishes the thesis task from this process and prints, on this process's
monotonic clock: publish -> ``accepted`` status, ``accepted`` -> first ``/jog_planner/trajectory`` message, the
solve time the node reports (``solve_time_s``: the staged IPOPT solve, set-up included), and the difference:
what the node adds around the solve (model, plan and problem build, sampling, the pinocchio audit, the
messages). The issue's target for that difference: 0.3 s. The task is published after the node's start-up
warm-up (``warm_up`` in config/planner.yaml), whose time is printed on its own.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

from jog_msgs_py.task import thesis_task_path

BIN = Path(sys.executable).parent


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--speed", type=float, default=None, help="the task's speed_mps (default: the thesis task's)")
    ap.add_argument("--timeout-s", type=float, default=900.0)
    args = ap.parse_args()

    domain = random.randint(100, 200)
    for k in [k for k in os.environ if k.startswith(("ROS_", "RMW_"))]:
        del os.environ[k]
    os.environ.update({"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String
    from trajectory_msgs.msg import JointTrajectory

    from jog_msgs_py import topics as T

    with open(thesis_task_path()) as fh:
        task = yaml.safe_load(fh)
    task["id"] = "latency"
    if args.speed is not None:
        task["speed_mps"] = args.speed

    work = Path(tempfile.mkdtemp(prefix="jog_latency_"))
    env = dict(os.environ, XDG_CACHE_HOME=str(work / "cache"), PYTHONUNBUFFERED="1")  # nothing cached: a full solve
    log = open(work / "node.log", "w+")
    node_proc = subprocess.Popen([str(BIN / "planner_node"), "--ros-args", "-p", f"bag_dir:={work / 'bags'}"],
                                 env=env, cwd=work, stdout=log, stderr=subprocess.STDOUT)
    rclpy.init()
    node = rclpy.create_node("latency_client")
    times: dict[str, float] = {}
    result: dict = {}
    done = threading.Event()

    def on_status(msg):
        ev = json.loads(msg.data)
        if ev.get("id") != "latency":
            return
        times.setdefault(ev.get("event", "?"), time.monotonic())
        if ev.get("event") in ("succeeded", "failed", "rejected", "cancelled"):
            result.update(ev)
            done.set()

    def on_trajectory(msg):
        times.setdefault("trajectory", time.monotonic())

    node.create_subscription(String, T.STATUS.name, on_status, T.qos_profile(T.STATUS))
    node.create_subscription(JointTrajectory, T.TRAJECTORY.name, on_trajectory, T.qos_profile(T.TRAJECTORY))
    pub = node.create_publisher(String, T.TASK.name, T.qos_profile(T.TASK))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spin = threading.Thread(target=executor.spin, daemon=True)
    spin.start()
    try:
        # its start-up warm-up compiles the node functions on a machine that has not yet (minutes, once)
        deadline = time.monotonic() + args.timeout_s
        while not (node.count_subscribers(T.TASK.name) > 0 and node.count_publishers(T.STATUS.name) > 0):
            if time.monotonic() > deadline or node_proc.poll() is not None:
                raise SystemExit(f"the node did not come up; its log:\n{open(work / 'node.log').read()}")
            time.sleep(0.1)
        time.sleep(1.0)  # let discovery of the latched topics settle
        # the node's start-up warm-up (config/planner.yaml warm_up) is start-up, not part of a request
        warm_line = None
        while warm_line is None:
            log.flush()
            text = open(work / "node.log").read()
            warm_line = next((ln for ln in text.splitlines() if "warmed up in" in ln or "warm-up failed" in ln), None)
            if warm_line is None and "warm_up=False" in text:
                warm_line = "warm-up off"
            if warm_line is None:
                if time.monotonic() > deadline or node_proc.poll() is not None:
                    raise SystemExit(f"the node did not warm up; its log:\n{text}")
                time.sleep(0.1)
        print(f"node start-up: {warm_line.split('] ')[-1]}")
        times["published"] = time.monotonic()
        pub.publish(String(data=json.dumps(task)))
        if not done.wait(args.timeout_s):
            raise SystemExit(f"no final status within {args.timeout_s:.0f} s")
        time.sleep(0.5)  # the trajectory is published before the final status; give it its callback
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown()
        if node_proc.poll() is None:
            node_proc.send_signal(signal.SIGINT)
            try:
                node_proc.wait(10)
            except subprocess.TimeoutExpired:
                node_proc.kill()

    print(f"task {task['id']} at {task.get('speed_mps')} m/s: final status {result.get('event')!r}"
          + (f" ({result.get('reason')})" if result.get("reason") else ""))
    if "accepted" in times:
        print(f"publish -> accepted: {times['accepted'] - times['published']:.3f} s")
    solve = result.get("solve_time_s")
    if "trajectory" in times and "accepted" in times:
        to_traj = times["trajectory"] - times["accepted"]
        print(f"accepted -> first trajectory: {to_traj:.3f} s")
        if solve is not None:
            print(f"solve time reported by the node: {float(solve):.3f} s; the node adds {to_traj - float(solve):.3f} s")
    else:
        print(f"no trajectory received; events: {sorted(times)}; node log: {work / 'node.log'}")


if __name__ == "__main__":
    main()
