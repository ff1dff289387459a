"""``jog-play BAG [--rate R] [--loop] [--topics T ...]``: republish a bag's messages on their ROS topics.

The messages go out in log-time order at the recorded pace (log time; in our bags log time = the message's
stamp), scaled by ``--rate`` (2 plays twice as fast), with the QoS each topic was recorded with (the bag's
``offered_qos_profiles``: the latched topics /robot_description, /jog_planner/trajectory and
/jog_planner/result are published reliable + transient_local, so a subscriber that joins later still gets
their last message while the player runs). Messages are republished unchanged (header stamps as recorded;
no /clock). ``--loop`` replays until interrupted, ``--topics`` plays only the topics named, ``--hold`` keeps
the latched topics available after the end of the playback until Ctrl-C.

It reads any rosbag2 MCAP bag with ``ros2msg``/``cdr`` messages whose types are installed, through
:func:`jog_prediction.bag.read_bag` (which checks that the bag is complete before anything is played).

Progress and the summary go to stderr. Exit status: 0 played (or stopped with Ctrl-C while holding after a
complete playback); 2 usage, not a bag, truncated bag, unknown topic; 130 / 143 interrupted by SIGINT /
SIGTERM during the playback (no traceback).
"""
from __future__ import annotations

import argparse
import heapq
import math
import os
import signal
import sys
import time
from dataclasses import dataclass
from typing import Any

EXIT_OK, EXIT_USAGE = 0, 2
PROG = "jog-play"
ACK_TIMEOUT_S = 1.0  # at the end: how long (in all) to wait for reliable subscribers to acknowledge the tail
MAX_SLEEP_S = 0.1  # sleep in slices so that a signal is noticed promptly


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="Republish a bag's messages on their ROS topics with "
                                "the recorded timing and QoS.")
    p.add_argument("bag", help="bag directory (bags/<task id>/) or its .mcap file")
    p.add_argument("--rate", type=float, default=1.0, metavar="R",
                   help="playback speed factor (2 = twice as fast; default 1)")
    p.add_argument("--loop", action="store_true", help="play the bag again and again until interrupted")
    p.add_argument("--topics", nargs="+", metavar="T", help="play only these topics (default: all)")
    p.add_argument("--delay", type=float, default=0.5, metavar="S",
                   help="wait S seconds after creating the publishers before the first message, so that "
                        "subscribers already running are matched by discovery (default 0.5)")
    p.add_argument("--wait-for-subscribers", action="store_true",
                   help="before playing, wait until every topic played has at least one subscriber")
    p.add_argument("--hold", action="store_true",
                   help="after the playback, keep the node (and so the latched topics) alive until Ctrl-C")
    return p


# ---- QoS -----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PlayQos:
    """The policies a topic is republished with (rmw policy names)."""

    reliability: str
    durability: str
    history: str
    depth: int

    def describe(self) -> str:
        return f"{self.reliability}/{self.durability}/{self.history}({self.depth})"


# rosbag2 metadata version <= 8 stores the policies as rmw enum integers.
_INT_POLICIES = {
    "history": {0: "system_default", 1: "keep_last", 2: "keep_all"},
    "reliability": {0: "system_default", 1: "reliable", 2: "best_effort", 4: "best_available"},
    "durability": {0: "system_default", 1: "transient_local", 2: "volatile", 4: "best_available"},
}
_DEFAULT_DEPTH = 10


def _policy(entry: dict, name: str) -> str:
    v = entry.get(name, "system_default")
    if isinstance(v, bool):
        return "system_default"
    if isinstance(v, int):
        return _INT_POLICIES[name].get(v, "system_default")
    return str(v).strip().lower()


def _offers(value: Any) -> list[dict]:
    """The list of offered QoS dicts of a channel/topic (YAML text or an already parsed list)."""
    import yaml

    if isinstance(value, str):
        try:
            value = yaml.safe_load(value) if value.strip() else None
        except yaml.YAMLError:
            return []
    if isinstance(value, dict):
        value = [value]
    return [v for v in value or [] if isinstance(v, dict)]


def recorded_qos(topic: str, channel_metadata: dict[str, str], bag_metadata: dict[str, Any]) -> PlayQos:
    """The QoS to republish ``topic`` with, adapted from the offers recorded in the bag like ``ros2 bag
    play`` does: reliable only if every recorded publisher offered reliable, transient_local only if every
    one offered transient_local. Looked up in the MCAP channel metadata, then metadata.yaml, then our own
    topic table (jog_msgs_py.topics); a topic recorded without any gets reliable/volatile, depth 10."""
    offers = _offers(channel_metadata.get("offered_qos_profiles"))
    if not offers:
        for t in bag_metadata.get("topics_with_message_count") or []:
            md = t.get("topic_metadata") or {}
            if md.get("name") == topic:
                offers = _offers(md.get("offered_qos_profiles"))
    if not offers:
        from jog_msgs_py import topics as T

        known = T.TOPICS.get(topic)
        if known is None:
            return PlayQos("reliable", "volatile", "keep_last", _DEFAULT_DEPTH)
        q = known.qos
        return PlayQos(q.reliability, q.durability, q.history, q.depth)
    rel = [_policy(o, "reliability") for o in offers]
    dur = [_policy(o, "durability") for o in offers]
    hist = [_policy(o, "history") for o in offers]
    depths = [o.get("depth") for o in offers]
    depth = max((int(d) for d in depths if isinstance(d, int) and not isinstance(d, bool) and d > 0),
                default=_DEFAULT_DEPTH)
    return PlayQos(
        reliability="reliable" if all(r in ("reliable", "system_default") for r in rel) else "best_effort",
        durability="transient_local" if all(d == "transient_local" for d in dur) else "volatile",
        history="keep_all" if all(h == "keep_all" for h in hist) else "keep_last",
        depth=depth)


def qos_profile(q: PlayQos):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy[q.history.upper()], depth=q.depth,
                      reliability=ReliabilityPolicy[q.reliability.upper()],
                      durability=DurabilityPolicy[q.durability.upper()])


# ---- the schedule --------------------------------------------------------------------------------------------
def schedule(data, topics: list[str]) -> list[tuple[int, str, bytes]]:
    """(log_time_ns, topic, CDR bytes) of the chosen topics in log-time order; ties keep the order of the
    bag's channels (for our bags: the order in which the writer wrote them). The messages are serialised
    here, once, so that publishing a big message (the trajectory, the URDF) costs no time on the clock."""
    from rclpy.serialization import serialize_message

    rank = {t: i for i, t in enumerate(data.messages)}
    streams = [[(ts, rank[t], i, t, m) for i, (ts, m) in enumerate(data.messages[t])] for t in topics]
    return [(ts, t, serialize_message(m)) for ts, _, _, t, m in heapq.merge(*streams)]


class _Stop:
    """SIGINT/SIGTERM set a flag (a second one exits at once); the loops poll it."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum, _frame) -> None:
        if self.signum is not None:
            os._exit(128 + signum)
        self.signum = signum

    def __bool__(self) -> bool:
        return self.signum is not None

    def install(self) -> None:
        signal.signal(signal.SIGINT, self)
        signal.signal(signal.SIGTERM, self)


def _sleep_until(deadline: float, stop: _Stop) -> bool:
    """Sleep until time.monotonic() >= deadline; False when interrupted."""
    while not stop:
        left = deadline - time.monotonic()
        if left <= 0:
            return True
        time.sleep(min(left, MAX_SLEEP_S))
    return False


def _n(count: int, noun: str) -> str:
    return f"{count} {noun}{'' if count == 1 else 's'}"


def _say(text: str) -> None:
    print(f"{PROG}: {text}", file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    from .task_client import _ros_split

    argv = list(sys.argv[1:] if argv is None else argv)
    ours, ros_args = _ros_split(argv)
    parser = _parser()
    args = parser.parse_args(ours)
    if not (math.isfinite(args.rate) and args.rate > 0):
        parser.error(f"--rate must be a positive number, got {args.rate:g}")
    if not (math.isfinite(args.delay) and args.delay >= 0):
        parser.error(f"--delay must be >= 0, got {args.delay:g}")

    stop = _Stop()
    stop.install()
    from ..bag import BagFormatError, read_bag

    try:
        data = read_bag(args.bag)
    except (BagFormatError, OSError) as exc:
        _say(f"{exc}")
        return EXIT_USAGE
    if stop:
        return 128 + stop.signum

    topics = list(data.messages)
    if args.topics:
        unknown = [t for t in args.topics if t not in data.messages]
        if unknown:
            _say(f"--topics: {' '.join(unknown)} not in {data.path} (its topics: {' '.join(topics)})")
            return EXIT_USAGE
        topics = [t for t in topics if t in set(args.topics)]
    plan = schedule(data, topics)
    span_ns = plan[-1][0] - plan[0][0] if plan else 0
    qos = {t: recorded_qos(t, data.channel_metadata.get(t, {}), data.metadata) for t in topics}
    latched = [t for t in topics if qos[t].durability == "transient_local"]
    _say(f"{data.path}: {_n(len(topics), 'topic')}, {_n(len(plan), 'message')}, {span_ns / 1e9:.3f} s"
         f" at rate {args.rate:g}{' (loop)' if args.loop else ''}"
         + (f"; latched: {' '.join(latched)}" if latched else ""))

    import rclpy
    from rclpy.duration import Duration
    from rclpy.signals import SignalHandlerOptions

    from ..bag.writer import message_class

    rclpy.init(args=[PROG] + ros_args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = rclpy.create_node("jog_play")
        pubs = {t: node.create_publisher(message_class(data.types[t]), t, qos_profile(qos[t])) for t in topics}
        if args.wait_for_subscribers:
            waiting = True
            while not stop and waiting:
                waiting = any(p.get_subscription_count() == 0 for p in pubs.values())
                if waiting:
                    time.sleep(0.05)
        if not _sleep_until(time.monotonic() + args.delay, stop):
            _say("interrupted before the first message")
            return 128 + stop.signum

        started = time.monotonic()
        sent, passes = 0, 0
        while True:
            wall0 = time.monotonic()
            t0 = plan[0][0] if plan else 0
            for ts, topic, raw in plan:
                if not _sleep_until(wall0 + (ts - t0) / 1e9 / args.rate, stop):
                    break
                pubs[topic].publish(raw)  # rclpy publishes bytes as an already serialised message
                sent += 1
            if stop:
                break
            passes += 1
            if args.loop:
                _say(f"pass {passes} done ({sent} messages in {time.monotonic() - started:.3f} s)")
                if span_ns == 0 and not _sleep_until(time.monotonic() + 1.0 / args.rate, stop):
                    break
                continue
            break
        elapsed = time.monotonic() - started
        if stop:
            done = f"{passes} complete passes" if args.loop else f"of {len(plan)}"
            _say(f"interrupted: {sent} messages ({done}) in {elapsed:.3f} s")
            return 128 + stop.signum
        # Let reliable subscribers receive the tail before the writers go away (bounded: an ACK can take
        # up to the DDS heartbeat period; the samples themselves are normally delivered already).
        ack_deadline = time.monotonic() + ACK_TIMEOUT_S
        for t, p in pubs.items():
            left = ack_deadline - time.monotonic()
            if qos[t].reliability == "reliable" and left > 0 and not stop:
                p.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
        _say(f"done: {_n(sent, 'message')} on {_n(len(topics), 'topic')} in {elapsed:.3f} s")
        if args.hold:
            _say("holding the latched topics; Ctrl-C to exit")
            while not stop:
                time.sleep(MAX_SLEEP_S)
        return EXIT_OK
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
