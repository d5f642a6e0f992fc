#!/usr/bin/env python3
"""replay.py: an rclpy player for rosbag2 MCAP bags (a bag directory or a bare .mcap file).

It publishes each message's raw CDR bytes (no decode / re-encode) on its recorded topic and type,
at the recorded log-time spacing divided by --rate, after waiting until every topic has the wanted
number of matched subscribers. With --clock it also publishes rosgraph_msgs/msg/Clock from bag time
(at --clock-hz, and right before every message, so a sim-time subscriber never sees data from its
future). --loop replays again from the start (the clock then jumps back, as `ros2 bag play --loop`).

Open DDS only inside the loopback-only namespace:
    scripts/netns.sh .venv/bin/python tests/rclpy/replay.py tests/data/harmonic_roll --clock \
        --wait-subscribers 1 --rate 1.0

Importable: `BagPlayer(...)` then `.play()` (blocking) or `.start()` / `.join()` / `.stop()`.
"""

from __future__ import annotations

import argparse
import heapq
import importlib
import os
import pathlib
import sys
import threading
import time
from dataclasses import dataclass, field

import yaml
from mcap.reader import make_reader


@dataclass
class BagMessage:
    topic: str
    type_name: str
    log_time: int  # ns
    data: bytes


@dataclass
class Topic:
    name: str
    type_name: str
    qos: dict = field(default_factory=dict)  # first offered profile, rosbag2 keys
    count: int = 0


def mcap_files(path: pathlib.Path) -> list[pathlib.Path]:
    """The MCAP files of a bag directory (per metadata.yaml when present) or the file itself."""
    if path.is_file():
        return [path]
    meta = path / "metadata.yaml"
    if meta.exists():
        info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
        return [path / pathlib.Path(p).name for p in info["relative_file_paths"]]
    return sorted(path.glob("*.mcap"))


def parse_qos(text: str | None) -> dict:
    """First profile of an `offered_qos_profiles` string (rosbag2 v8 integers or v9 names)."""
    if not text:
        return {}
    profiles = yaml.safe_load(text) if isinstance(text, str) else text
    if not profiles:
        return {}
    p = dict(profiles[0])
    ints = {"reliability": {1: "reliable", 2: "best_effort"},
            "durability": {1: "transient_local", 2: "volatile"},
            "history": {1: "keep_last", 2: "keep_all"}}
    for key, table in ints.items():
        if isinstance(p.get(key), int):
            p[key] = table.get(p[key], "system_default")
    return p


def read_bag(path: str | pathlib.Path) -> tuple[dict[str, Topic], list[BagMessage]]:
    """All messages of a bag in log-time order, and its topics with their recorded QoS."""
    topics: dict[str, Topic] = {}
    messages: list[BagMessage] = []
    for f in mcap_files(pathlib.Path(path)):
        with open(f, "rb") as stream:
            reader = make_reader(stream)
            for schema, channel, msg in reader.iter_messages(log_time_order=True):
                t = topics.get(channel.topic)
                if t is None:
                    t = topics[channel.topic] = Topic(
                        channel.topic, schema.name, parse_qos(channel.metadata.get("offered_qos_profiles")))
                t.count += 1
                messages.append(BagMessage(channel.topic, schema.name, msg.log_time, bytes(msg.data)))
    messages.sort(key=lambda m: m.log_time)  # stable: keeps file order for equal times
    return topics, messages


def message_class(type_name: str):
    """`pkg/msg/Type` → the generated Python class (needs the package's type support)."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def qos_profile(recorded: dict, reliability=None, durability=None, depth=None):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    rel = reliability or recorded.get("reliability", "reliable")
    dur = durability or recorded.get("durability", "volatile")
    hist = recorded.get("history", "keep_last")
    d = depth or int(recorded.get("depth") or 10)
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if hist == "keep_all" else HistoryPolicy.KEEP_LAST,
        depth=max(d, 1),
        reliability=ReliabilityPolicy.BEST_EFFORT if rel == "best_effort" else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if dur == "transient_local" else DurabilityPolicy.VOLATILE,
    )


class BagPlayer:
    """Plays a bag through rclpy publishers.

    rate: playback speed factor (2.0 = twice as fast). loop: replay count, 1 = once, 0 = forever.
    start_offset / duration: s of bag time skipped at the start / played (None = to the end).
    clock: publish /clock (rosgraph_msgs/msg/Clock) from bag time at clock_hz and before each
    message. wait_subscribers: matched subscribers to wait for before starting, one number for
    every topic or {topic: n}; wait_timeout in s; the match must hold for match_settle s before
    playing, because DDS discovery is asymmetric: a writer can count a reader as matched before
    that reader has matched the writer, and a reliable, volatile reader drops samples from a
    writer it does not know yet. (A lost pose in CI, first blamed on this, was the last one, taken
    down with the exiting process: see `flush`.) reliability / durability / depth override the
    recorded QoS of every publisher. remap: {bag topic: published topic}. topics: only these.
    The player makes its own node in `context` (default: the global rclpy context).
    """

    def __init__(self, bag, *, rate=1.0, loop=1, start_offset=0.0, duration=None, clock=False,
                 clock_hz=100.0, wait_subscribers=0, wait_timeout=10.0, reliability=None,
                 durability=None, depth=None, remap=None, topics=None, context=None,
                 node_name="slosh_replay", match_settle=0.3):
        import rclpy
        from rclpy.qos import QoSProfile

        if rate <= 0:
            raise ValueError(f"rate = {rate}: expected > 0")
        self.rate, self.loop, self.clock_hz = rate, loop, clock_hz
        self.topics, all_messages = read_bag(bag)
        if not all_messages:
            raise ValueError(f"{bag}: no messages")
        self.t_first = all_messages[0].log_time
        start = self.t_first + int(start_offset * 1e9)
        end = None if duration is None else start + int(duration * 1e9)
        self.messages = [m for m in all_messages
                         if m.log_time >= start and (end is None or m.log_time < end)
                         and (topics is None or m.topic in topics)]
        self.t_start = start
        self.remap = remap or {}
        self.node = rclpy.create_node(node_name, context=context)
        self.publishers = {}
        for name, t in self.topics.items():
            if topics is not None and name not in topics:
                continue
            self.publishers[name] = self.node.create_publisher(
                message_class(t.type_name), self.remap.get(name, name),
                qos_profile(t.qos, reliability, durability, depth))
        self.clock_pub = None
        if clock:
            from rosgraph_msgs.msg import Clock

            # like `ros2 bag play --clock`: reliable, keep last 1... but deep enough for a burst
            self.clock_pub = self.node.create_publisher(Clock, "/clock", QoSProfile(depth=10))
            self._clock_msg = Clock()
        if isinstance(wait_subscribers, int):
            wait_subscribers = {name: wait_subscribers for name in self.publishers}
        self.wait_subscribers = wait_subscribers
        self.match_settle = match_settle
        self.wait_timeout = wait_timeout
        self.published = {name: 0 for name in self.publishers}
        self.clock_published = 0
        self.send_times: list[tuple[str, int, float]] = []  # (topic, log time, monotonic s)
        self._stop = threading.Event()
        self._thread = None

    # -- control -------------------------------------------------------------------------------
    def start(self):
        self._thread = threading.Thread(target=self.play, name="bag-player", daemon=True)
        self._thread.start()

    def join(self, timeout=None):
        if self._thread:
            self._thread.join(timeout)
        return not (self._thread and self._thread.is_alive())

    def stop(self):
        self._stop.set()

    def close(self):
        self.stop()
        self.join(5)
        self.node.destroy_node()

    # -- playing -------------------------------------------------------------------------------
    def wait_for_subscribers(self) -> bool:
        deadline = time.monotonic() + self.wait_timeout
        matched_since = None
        while not self._stop.is_set():
            missing = {t: n for t, n in self.wait_subscribers.items()
                       if t in self.publishers and self.publishers[t].get_subscription_count() < n}
            if missing:
                matched_since = None
            elif not any(self.wait_subscribers.values()):
                return True
            else:
                matched_since = matched_since or time.monotonic()
                if time.monotonic() - matched_since >= self.match_settle:
                    return True
            if time.monotonic() > deadline:
                raise TimeoutError(f"subscribers not matched after {self.wait_timeout} s: {missing}")
            time.sleep(0.01)
        return False

    def _publish_clock(self, bag_ns: int):
        self._clock_msg.clock.sec = bag_ns // 1_000_000_000
        self._clock_msg.clock.nanosec = bag_ns % 1_000_000_000
        self.clock_pub.publish(self._clock_msg)
        self.clock_published += 1

    @staticmethod
    def _sleep_until(target: float, stop: threading.Event):
        # sleep to just short of the target, then spin the last <= 0.3 ms: ~0.1 ms accuracy
        # without burning a core (Linux sleeps overshoot by ~0.1 ms)
        while True:
            left = target - time.monotonic()
            if left <= 0 or stop.is_set():
                return
            if left > 0.0003:
                time.sleep(left - 0.0002)

    def play(self):
        if not self.wait_for_subscribers():
            return
        n_loops = 0
        while not self._stop.is_set() and (self.loop == 0 or n_loops < self.loop):
            self._play_once()
            n_loops += 1
        self.flush()

    def flush(self, timeout=5.0) -> bool:
        """Waits until every matched reliable reader has acknowledged everything published.
        Without it a process that exits right after its last message can take that message with
        it: the last of 926 poses was lost in 4 of 17 runs of the CLI test (measured; 0 of 8 with this), a reliable
        writer being unable to repair a lost packet once it is gone."""
        from rclpy.duration import Duration

        pubs = list(self.publishers.values()) + ([self.clock_pub] if self.clock_pub else [])
        return all(p.wait_for_all_acked(Duration(seconds=timeout)) for p in pubs)

    def _play_once(self):
        wall0 = time.monotonic()
        to_wall = lambda ns: wall0 + (ns - self.t_start) / 1e9 / self.rate  # noqa: E731
        # one timeline of (wall time, order, kind, payload): messages and clock ticks
        events = [(to_wall(m.log_time), 1, i) for i, m in enumerate(self.messages)]
        if self.clock_pub is not None:
            t_end = self.messages[-1].log_time if self.messages else self.t_start
            step = int(1e9 / self.clock_hz)
            events += [(to_wall(ns), 0, -ns) for ns in range(self.t_start, t_end + 1, step)]
        heapq.heapify(events)
        last_clock = None
        while events and not self._stop.is_set():
            target, kind, payload = heapq.heappop(events)
            self._sleep_until(target, self._stop)
            if kind == 0:
                ns = -payload
                if last_clock is None or ns > last_clock:
                    self._publish_clock(ns)
                    last_clock = ns
                continue
            m = self.messages[payload]
            if self.clock_pub is not None and (last_clock is None or m.log_time > last_clock):
                self._publish_clock(m.log_time)
                last_clock = m.log_time
            self.publishers[m.topic].publish(m.data)
            self.published[m.topic] += 1
            self.send_times.append((m.topic, m.log_time, time.monotonic()))


def require_loopback_namespace():
    """Exit unless this process runs in a loopback-only network namespace (scripts/netns.sh) with
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: DDS traffic must never leave the machine."""
    import socket

    interfaces = sorted(name for _, name in socket.if_nameindex())  # this process's namespace
    if interfaces != ["lo"] or os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
        sys.exit(
            f"refusing to open DDS outside a loopback-only namespace (interfaces: {', '.join(interfaces)}); "
            "run through scripts/netns.sh"
        )


def main(argv=None):
    require_loopback_namespace()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("bag", help="bag directory (with metadata.yaml) or .mcap file")
    ap.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1)")
    ap.add_argument("--loop", action="store_true", help="replay forever")
    ap.add_argument("--loops", type=int, default=None, help="replay this many times")
    ap.add_argument("--start-offset", type=float, default=0.0, help="s of bag time to skip")
    ap.add_argument("--duration", type=float, default=None, help="s of bag time to play")
    ap.add_argument("--clock", action="store_true", help="publish /clock from bag time")
    ap.add_argument("--clock-hz", type=float, default=100.0, help="/clock rate (default 100 Hz)")
    ap.add_argument("--wait-subscribers", type=int, default=0,
                    help="wait until each topic has this many matched subscribers")
    ap.add_argument("--wait-timeout", type=float, default=30.0, help="s (default 30)")
    ap.add_argument("--topics", nargs="*", default=None, help="play only these topics")
    ap.add_argument("--reliability", choices=["reliable", "best_effort"], default=None)
    ap.add_argument("--durability", choices=["volatile", "transient_local"], default=None)
    ap.add_argument("--depth", type=int, default=None)
    ap.add_argument("--remap", nargs="*", default=[], metavar="FROM:=TO")
    ap.add_argument("--domain-id", type=int, default=None, help="default: ROS_DOMAIN_ID")
    args = ap.parse_args(argv)

    import rclpy

    rclpy.init(domain_id=args.domain_id) if args.domain_id is not None else rclpy.init()
    remap = dict(r.split(":=", 1) for r in args.remap)
    player = BagPlayer(args.bag, rate=args.rate, loop=0 if args.loop else (args.loops or 1),
                       start_offset=args.start_offset, duration=args.duration, clock=args.clock,
                       clock_hz=args.clock_hz, wait_subscribers=args.wait_subscribers,
                       wait_timeout=args.wait_timeout, reliability=args.reliability,
                       durability=args.durability, depth=args.depth, remap=remap, topics=args.topics)
    for t in player.topics.values():
        print(f"{t.name}  {t.type_name}  {t.count} messages  qos {t.qos.get('reliability', '?')}/"
              f"{t.qos.get('durability', '?')}/{t.qos.get('depth', '?')}", file=sys.stderr)
    try:
        player.play()
    except KeyboardInterrupt:
        pass
    except TimeoutError as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return 3
    finally:
        print(f"published {player.published}, /clock {player.clock_published}", file=sys.stderr)
        player.node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
