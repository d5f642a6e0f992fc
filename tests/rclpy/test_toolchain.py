"""Proves the Python / ROS 2 toolchain that scripts/setup_test_env.sh builds.

Run only through scripts/netns.sh (loopback-only `unshare -n` namespace with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST); conftest.py refuses to run anywhere else.

- rclpy (PyPI wheels) + Fast DDS run, and the locally built slosh_msgs type support works:
  an InterfaceHeights goes out on a reliable publisher and comes back on a subscription of the
  same process, every field intact (NaN included).
- The MCAP readers used to check recordings import.
"""

import math
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from slosh_msgs.msg import InterfaceHeights, ProbeHeights

TOPIC = "/toolchain_test/interface_heights"
RELIABLE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
NAN = float("nan")

# Two probes, three interfaces each (free surface, then downward); one interface not found.
PROBES = [
    dict(
        name="left",
        x=0.05,
        interfaces=["free_surface", "cyclohexane/water", "water/heavy"],
        elevation=[0.3125, NAN, 0.1],
        found=[True, False, True],
        rest_level=[0.3, 0.2, 0.1],
    ),
    dict(
        name="right",
        x=0.95,
        interfaces=["free_surface", "cyclohexane/water", "water/heavy"],
        elevation=[0.2875, 0.2015625, 0.099],
        found=[True, True, True],
        rest_level=[0.3, 0.2, 0.1],
    ),
]


def make_message():
    msg = InterfaceHeights()
    msg.header.stamp.sec = 12
    msg.header.stamp.nanosec = 500_000_000
    msg.header.frame_id = "tank"
    msg.probes = [ProbeHeights(**p) for p in PROBES]
    return msg


def spin_until(executor, predicate, timeout_s, on_idle=None, idle_period_s=0.5):
    """Spin until predicate() holds or timeout_s passes; call on_idle every idle_period_s."""
    deadline = time.monotonic() + timeout_s
    next_idle = time.monotonic()
    while not predicate():
        now = time.monotonic()
        if now > deadline:
            return False
        if on_idle is not None and now >= next_idle:
            on_idle()
            next_idle = now + idle_period_s
        executor.spin_once(timeout_sec=0.05)
    return True


def test_interface_heights_round_trip(rclpy_context, ros_domain_id):
    node = rclpy.create_node("slosh_toolchain_test", context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    try:
        received = []
        node.create_subscription(InterfaceHeights, TOPIC, received.append, RELIABLE)
        pub = node.create_publisher(InterfaceHeights, TOPIC, RELIABLE)

        # Publish only once the endpoints have matched (a reliable writer drops nothing after that).
        assert spin_until(executor, lambda: pub.get_subscription_count() >= 1, 10.0), (
            f"publisher never matched its subscription on domain {ros_domain_id}"
        )
        sent = make_message()
        pub.publish(sent)
        assert spin_until(executor, lambda: len(received) >= 1, 10.0), "message never arrived"

        # The graph names our own type, i.e. the locally built type support is the one in use.
        types = dict(node.get_topic_names_and_types())
        assert types[TOPIC] == ["slosh_msgs/msg/InterfaceHeights"]
    finally:
        executor.remove_node(node)
        executor.shutdown()
        node.destroy_node()

    got = received[0]
    assert got.header.stamp.sec == 12
    assert got.header.stamp.nanosec == 500_000_000
    assert got.header.frame_id == "tank"
    assert len(got.probes) == len(PROBES)
    for probe, want in zip(got.probes, PROBES):
        assert probe.name == want["name"]
        assert probe.x == want["x"]
        assert list(probe.interfaces) == want["interfaces"]
        assert list(probe.found) == want["found"]
        assert list(probe.rest_level) == want["rest_level"]
        assert len(probe.elevation) == len(want["elevation"])
        for value, expected, found in zip(probe.elevation, want["elevation"], want["found"]):
            if math.isnan(expected):
                assert math.isnan(value), f"{probe.name}: NaN did not survive ({value})"
                assert not found
            else:
                assert value == expected  # float64 through CDR is bit-exact


def test_mcap_readers_import():
    import mcap.reader  # noqa: F401
    import mcap_ros2.decoder  # noqa: F401
    import mcap_ros2.writer  # noqa: F401
    import rosbags.rosbag2  # noqa: F401
    import rosbags.typesys  # noqa: F401

    from mcap_ros2.decoder import DecoderFactory
    from rosbags.rosbag2 import Reader

    assert callable(DecoderFactory)
    assert callable(Reader)
