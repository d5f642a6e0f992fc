"""rclpy tests of the ROS graph conventions slosh_node follows (issue 18, item 4): its log lines on
/rosout (rcl_interfaces/Log) and its parameter changes on /parameter_events
(rcl_interfaces/ParameterEvent), as rcl nodes publish them.

Run only through scripts/netns.sh (loopback-only namespace; conftest.py checks). Each test has its
own ROS_DOMAIN_ID and starts its own node with test_node.py's `node_process` fixture. Handshake on
the first outputs instead of sleeps.

Reference values: the node's own log lines, as its stderr shows them (the same tracing events):
logger name "slosh_node" (rcl's name for a node in the root namespace), levels 20 (INFO) and 30
(WARN), the source file and a line number; the values of accepted sets as sent, each in its own
event for SetParameters (as rclcpp does) and in one event for SetParametersAtomically; nothing for
a refused set.
"""

import pathlib
import sys
import time

import pytest
from rcl_interfaces.msg import Log, Parameter, ParameterEvent, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.typesys import Stores, get_typestore

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from test_node import (  # noqa: E402,F401  (node_process is a fixture used by name)
    Peer,
    _call,
    _double,
    _param_client,
    node_log,
    node_process,
)

# rcl's /rosout profile: a late subscriber still gets the start-up lines
ROSOUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
EVENTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)


class GraphPeer(Peer):
    def __init__(self, context, name):
        super().__init__(context, name)
        self.logs, self.events = [], []
        self.node.create_subscription(Log, "/rosout", self._on_log, ROSOUT)
        self.node.create_subscription(ParameterEvent, "/parameter_events", self._on_event, EVENTS)

    def _on_log(self, m):
        if m.name == "slosh_node":  # rclpy's own node logs here too
            self.logs.append(m)

    def _on_event(self, m):
        if m.node == "/slosh_node":  # and announces its own parameters
            self.events.append(m)

    def log_with(self, text):
        return [m for m in self.logs if text in m.msg]


def test_rosout_and_parameter_events(rclpy_context, node_process):
    proc = node_process("-p", "input.source:=prescribed")
    peer = GraphPeer(rclpy_context, "graph_peer")
    try:
        assert peer.spin_until(lambda: len(peer.heights) >= 3, 30), node_log(proc)
        # the start-up line, published before this subscriber matched (transient local)
        assert peer.spin_until(lambda: peer.log_with("/slosh_node running"), 10), (
            [m.msg for m in peer.logs], node_log(proc))
        (m,) = peer.log_with("/slosh_node running")
        assert m.level == Log.INFO and m.file.endswith("src/ros/node.rs") and m.line > 0, m
        assert m.function == "slosh::ros::node", m.function
        assert abs(m.stamp.sec + m.stamp.nanosec * 1e-9 - time.time()) < 120, m.stamp
        assert "/slosh_node running" in node_log(proc)  # the same line, on stderr
        assert peer.events == [], peer.events  # nothing changed yet

        # SetParameters: an event per accepted parameter, none for the refused one
        setp = _param_client(peer, SetParameters, "set_parameters")
        res = _call(peer, setp, SetParameters.Request(parameters=[
            Parameter(name="run.output_rate", value=_double(10.0)),
            Parameter(name="solver.dx", value=_double(0.01)),
            Parameter(name="linear.modes", value=ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=2)),
        ])).results
        assert [r.successful for r in res] == [True, False, True], [r.reason for r in res]
        assert peer.spin_until(lambda: len(peer.events) >= 2, 10), peer.events
        peer.spin_until(lambda: False, 0.5)  # any extra event would arrive now
        assert len(peer.events) == 2, peer.events
        for ev, (name, ty) in zip(peer.events, [("run.output_rate", ParameterType.PARAMETER_DOUBLE),
                                                 ("linear.modes", ParameterType.PARAMETER_INTEGER)]):
            assert not ev.new_parameters and not ev.deleted_parameters, ev
            assert [p.name for p in ev.changed_parameters] == [name] and ev.changed_parameters[0].value.type == ty
        assert peer.events[0].changed_parameters[0].value.double_value == 10.0
        assert peer.events[1].changed_parameters[0].value.integer_value == 2

        # the refusal is a WARN line with its reason, the accepted sets INFO lines
        assert peer.spin_until(lambda: peer.log_with("set solver.dx refused"), 10), [m.msg for m in peer.logs]
        (w,) = peer.log_with("set solver.dx refused")
        assert w.level == Log.WARN and "structural" in w.msg and w.file.endswith("param_services.rs"), w
        assert [m.level for m in peer.log_with("parameter run.output_rate set to 10")] == [Log.INFO]

        # SetParametersAtomically: one event with both; a refused atomic set publishes nothing
        atomic = _param_client(peer, SetParametersAtomically, "set_parameters_atomically")
        r = _call(peer, atomic, SetParametersAtomically.Request(parameters=[
            Parameter(name="run.output_rate", value=_double(20.0)),
            Parameter(name="linear.modes", value=ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=3)),
        ])).result
        assert r.successful, r.reason
        r = _call(peer, atomic, SetParametersAtomically.Request(parameters=[
            Parameter(name="run.output_rate", value=_double(30.0)),
            Parameter(name="solver.dx", value=_double(0.01)),
        ])).result
        assert not r.successful and "structural" in r.reason, r.reason
        assert peer.spin_until(lambda: len(peer.events) >= 3, 10), peer.events
        peer.spin_until(lambda: False, 0.5)
        assert len(peer.events) == 3, peer.events
        ch = peer.events[2].changed_parameters
        assert [(p.name, p.value.double_value, p.value.integer_value) for p in ch] == [
            ("run.output_rate", 20.0, 0), ("linear.modes", 0.0, 3)], ch
        stamps = [e.stamp.sec + e.stamp.nanosec * 1e-9 for e in peer.events]
        assert stamps == sorted(stamps) and abs(stamps[-1] - time.time()) < 120, stamps
    finally:
        peer.close()


def _rihs01(type_hash):
    """rclpy's TypeHash as the RIHS01 string ('' when the endpoint announced none)."""
    if type_hash.version == 0:
        return ""
    return f"RIHS{type_hash.version:02d}_" + bytes(type_hash.value).hex()


@pytest.mark.xfail(strict=True, reason="RustDDS 0.15.1 gives local endpoints no USER_DATA, so the node's "
                   "endpoints carry no RIHS01 hash in discovery (measured: rclpy reports version 0, '')")
def test_type_hashes_in_discovery(rclpy_context, node_process):
    """The RIHS01 hash of each endpoint's type, as rclpy reads it from discovery, against rosbags'
    independent computation."""
    proc = node_process("-p", "input.source:=prescribed")
    peer = GraphPeer(rclpy_context, "hash_peer")
    try:
        assert peer.spin_until(lambda: len(peer.heights) >= 3, 30), node_log(proc)
        store = get_typestore(Stores.ROS2_KILTED)
        info = [i for i in peer.node.get_publishers_info_by_topic("/loads") if i.node_name == "slosh_node"]
        assert len(info) == 1, info
        assert _rihs01(info[0].topic_type_hash) == store.hash_rihs01("geometry_msgs/msg/WrenchStamped")
    finally:
        peer.close()
