"""rclpy tests of the linear modal model that slosh_node publishes beside the MPS (issue 16, item 3):
`linear/interface_heights` and `linear/loads`, and its rms difference from the MPS in /diagnostics.

Run only through scripts/netns.sh (loopback-only namespace; conftest.py checks). Each test has its
own ROS_DOMAIN_ID and starts its own node with test_node.py's `node_process` fixture; a second
`--params-file` (config/molin_roll.yaml) overrides the first one's keys, so those nodes run the
Molin tank at dx 0.02 m. Handshake on the first outputs instead of sleeps.

Reference values and tolerances:
- latency of linear/loads = receipt time - stamp (both the wall clock; poses stamped with it at
  100 Hz): p90 <= 20 ms over >= 10 s of messages (issue 16). The MPS loads of the same run are
  printed for comparison (they lag by seconds: the MPS cannot keep up at dx 0.02 on 2 cores).
- at rest: elevations = rest levels (sums of the configured thicknesses) to 1e-9 m; F_z =
  -(sum of rho_j h_j L) g B and M_y = -F_z L/2 to 1e-6 relative; F_x = 0 to 1e-9 of the weight.
"""

import math
import pathlib
import sys
import time

import rclpy
import yaml
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, ListParameters, SetParameters
from slosh_msgs.msg import InterfaceHeights

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from test_node import (  # noqa: E402,F401  (node_process is a fixture used by name)
    RELIABLE,
    SENSOR,
    ROOT,
    Peer,
    _call,
    _param_client,
    node_log,
    node_process,
    quat_about_y,
    stamp_s,
)

MOLIN = ROOT / "config" / "molin_roll.yaml"
ROLL_AMP, ROLL_W = math.radians(1.0), 1.83  # the Molin roll: 1 degree at 1.83 rad/s
LINEAR = "slosh_node: linear"
RMS_KEYS = ["linear rms diff free_surface [mm]", "linear rms diff cyclohexane/water [mm]",
            "linear rms diff water/dichloromethane [mm]", "linear rms diff fx [N]",
            "linear rms diff fz [N]", "linear rms diff my [N·m]"]


def molin_params():
    return yaml.safe_load(MOLIN.read_text())["slosh_node"]["ros__parameters"]


class LinearPeer(Peer):
    """test_node's Peer plus the linear topics and the MPS loads, each with its receipt time."""

    def __init__(self, context, name):
        super().__init__(context, name)
        self.lin_heights, self.lin_loads, self.mps_loads = [], [], []
        sub = self.node.create_subscription
        sub(InterfaceHeights, "/linear/interface_heights", lambda m: self.lin_heights.append((time.time(), m)), RELIABLE)
        sub(WrenchStamped, "/linear/loads", lambda m: self.lin_loads.append((time.time(), m)), RELIABLE)
        sub(WrenchStamped, "/loads", lambda m: self.mps_loads.append((time.time(), m)), RELIABLE)
        self.pose_pub = self.node.create_publisher(PoseStamped, "/platform/pose", SENSOR)
        self.t_first = None
        self.sent = set()

    def pose(self, roll):
        """Publishes the pose of now (wall clock): `roll(t)` rad about the section normal, t from the first."""
        now = self.node.get_clock().now()
        t = now.nanoseconds * 1e-9
        if self.t_first is None:
            self.t_first = t
        p = PoseStamped()
        p.header.stamp, p.header.frame_id = now.to_msg(), "base_link"
        q = quat_about_y(roll(t - self.t_first))
        p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z, p.pose.orientation.w = q
        self.pose_pub.publish(p)
        self.sent.add(now.nanoseconds)

    def run_at_100hz(self, predicate, timeout_s, roll):
        """Poses every 10 ms (on a fixed schedule) while spinning, until `predicate()`."""
        deadline = time.monotonic() + timeout_s
        next_pub = time.monotonic()
        while not predicate():
            now = time.monotonic()
            if now > deadline:
                return False
            if now >= next_pub:
                self.pose(roll)
                next_pub += 0.01
                if next_pub < now:
                    next_pub = now + 0.01
            self.executor.spin_once(timeout_sec=max(0.0, min(next_pub - time.monotonic(), 0.005)))
        return True

    def linear_status(self):
        st = [s for d in self.diags for s in d.status if s.name == LINEAR]
        return st[-1] if st else None


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def test_linear_loads_follow_the_newest_pose_within_20_ms(rclpy_context, node_process):
    """Molin roll from platform poses at 100 Hz stamped with the wall clock, the MPS at dx 0.02:
    linear/loads arrive with p90 latency <= 20 ms over >= 10 s of messages, at the output rate, each
    stamped with a sent pose's stamp; /diagnostics carries the rms differences to the MPS."""
    # the platform origin at the tank's bottom centre: the pose's rotation is the Molin roll
    proc = node_process("--params-file", str(MOLIN), "-p", "mount.xyz:=[-0.54,0.0,0.0]")
    peer = LinearPeer(rclpy_context, "linear_latency_peer")
    roll = lambda t: ROLL_AMP * math.sin(ROLL_W * t)  # noqa: E731
    try:
        assert peer.run_at_100hz(lambda: peer.lin_loads and peer.mps_loads, 30, roll), node_log(proc)
        n0, m0, t0 = len(peer.lin_loads), len(peer.mps_loads), time.time()
        assert peer.run_at_100hz(lambda: time.time() - t0 > 11.0, 30, roll), node_log(proc)
        # the diagnostics of the end of the run: one more period, and one whose window compared an
        # output. The MPS skips at this case's real-time factor (README "Time") and each skip
        # starts the window again, so a period that ends soon after a skip has compared none and
        # reports NaN (one CI run in several at the fixed step with the CCSF, real-time factor ~0.3:
        # skips every ~0.7 s, an MPS output every ~70 ms; at the config's CFL step, ~0.9, rarer)
        n_diag = len(peer.diags)

        def compared():
            st = peer.linear_status()
            v = {kv.key: kv.value for kv in st.values} if st else {}
            return len(peer.diags) > n_diag and int(v.get("linear_rms_compared_outputs", "0")) > 0

        assert peer.run_at_100hz(compared, 10, roll), node_log(proc)
        assert proc.poll() is None, node_log(proc)
        win = peer.lin_loads[n0:]
        span = stamp_s(win[-1][1].header.stamp) - stamp_s(win[0][1].header.stamp)
        lat = [rx - stamp_s(m.header.stamp) for rx, m in win]
        mps = [rx - stamp_s(m.header.stamp) for rx, m in peer.mps_loads[m0:]]
        st = peer.linear_status()
        vals = {kv.key: kv.value for kv in st.values} if st else {}
        summary = (f"linear/loads: {len(win)} over {span:.2f} s of stamps, latency p50 {1e3 * pct(lat, 0.5):.2f} ms, "
                   f"p90 {1e3 * pct(lat, 0.9):.2f} ms, max {1e3 * max(lat):.2f} ms; MPS loads: {len(mps)}, latency p50 "
                   f"{1e3 * pct(mps, 0.5):.0f} ms, p90 {1e3 * pct(mps, 0.9):.0f} ms; {LINEAR}: {st.message if st else None} "
                   f"{ {k: vals.get(k) for k in RMS_KEYS + ['linear_rms_compared_outputs', 'linear_rms_window_s']} }")
        print(summary)
        assert span >= 10.0 and len(win) >= 0.9 * 50 * span, summary
        assert pct(lat, 0.9) <= 0.020, summary
        # each is stamped with a pose the peer sent (the newest sample, not an interpolated time)
        assert all(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec in peer.sent for _, m in win)
        assert all(m.header.frame_id == "tank" for _, m in win)
        # the rms differences to the MPS: one entry per interface at the first probe and the loads,
        # numbers, over a 10 s window of compared MPS outputs
        assert st is not None, "no slosh_node: linear status"
        for k in RMS_KEYS:
            assert k in vals and math.isfinite(float(vals[k])), (k, vals)
        assert vals["linear_rms_window_s"] == "10" and int(vals["linear_rms_compared_outputs"]) > 0, vals
        assert vals["linear_rms_probe"] == "left" and vals["linear_nonfinite_outputs_total"] == "0", vals
    finally:
        peer.close()


def test_linear_outputs_at_rest_are_the_rest_state(rclpy_context, node_process):
    """An upright platform at rest: the linear heights are the rest levels (1e-9 m), with the MPS
    message's probe names, positions, interfaces, rest levels and frame; the loads are the weight
    (1e-6 relative) and its moment about the tank origin."""
    proc = node_process("--params-file", str(MOLIN))
    peer = LinearPeer(rclpy_context, "linear_rest_peer")
    p = molin_params()
    lay, tank = p["layers"], p["tank"]
    th = lay["thickness"]
    rest = [sum(th), sum(th[1:]), th[2]]
    mass = sum(r * h for r, h in zip(lay["density"], th)) * tank["length"] * tank["breadth"]
    weight = mass * 9.81
    try:
        assert peer.run_at_100hz(lambda: peer.lin_heights and peer.lin_loads and peer.heights, 30,
                                 lambda t: 0.0), node_log(proc)
        n0 = len(peer.lin_heights)
        assert peer.run_at_100hz(lambda: len(peer.lin_heights) >= n0 + 50, 30, lambda t: 0.0), node_log(proc)
        mps = peer.heights[-1]
        for _, m in peer.lin_heights:
            assert m.header.frame_id == mps.header.frame_id == "tank"
            assert [(q.name, q.x, list(q.interfaces)) for q in m.probes] == \
                   [(q.name, q.x, list(q.interfaces)) for q in mps.probes]
            for q, qm in zip(m.probes, mps.probes):
                assert list(q.rest_level) == list(qm.rest_level)
                assert all(q.found)
                for e, r, want in zip(q.elevation, q.rest_level, rest):
                    assert abs(e - want) < 1e-9 and abs(r - want) < 1e-9, (list(q.elevation), rest)
        for _, w in peer.lin_loads:
            f, t = w.wrench.force, w.wrench.torque
            assert abs(f.z + weight) <= 1e-6 * weight, (f.z, -weight)
            assert abs(t.y - weight * tank["length"] / 2) <= 1e-6 * weight * tank["length"] / 2, t.y
            assert abs(f.x) <= 1e-9 * weight and f.y == t.x == t.z == 0.0
        # the output rate (run.output_rate 50 Hz) from 100 Hz poses: every other one, on average
        s = [stamp_s(m.header.stamp) for _, m in peer.lin_heights[n0:]]
        gap = (s[-1] - s[0]) / (len(s) - 1)
        assert abs(gap - 0.02) < 0.002, gap
        # the MPS at rest against the exact rest state (printed, not asserted: the MPS's own error)
        st = peer.linear_status()
        print(f"{LINEAR} at rest: {st.message if st else None} "
              f"{ {kv.key: kv.value for kv in st.values if kv.key in RMS_KEYS} if st else {} }")
        assert proc.poll() is None
    finally:
        peer.close()


def test_linear_parameters_are_described_and_live(rclpy_context, node_process):
    """linear.enabled / modes / damping are listed, described and live: a new mode count and damping
    take effect, an out-of-range damping is refused naming it, off stops the linear topics and on
    restarts them. Prescribed motion (config/node_test_tilt.yaml): the linear stamps are the MPS's
    output grid (1 us)."""
    proc = node_process("-p", "input.source:=prescribed")
    peer = LinearPeer(rclpy_context, "linear_param_peer")
    try:
        assert peer.spin_until(lambda: len(peer.lin_heights) >= 5 and len(peer.heights) >= 5, 30), node_log(proc)
        names = _call(peer, _param_client(peer, ListParameters, "list_parameters"), ListParameters.Request()).result.names
        assert {"linear.enabled", "linear.modes", "linear.damping"} <= set(names)
        desc = _call(peer, _param_client(peer, DescribeParameters, "describe_parameters"),
                     DescribeParameters.Request(names=["linear.enabled", "linear.modes", "linear.damping"])).descriptors
        assert "linear/loads" in desc[0].description and "Default 4" in desc[1].description
        assert "[0, 1)" in desc[2].description and desc[2].type == ParameterType.PARAMETER_DOUBLE_ARRAY
        assert not any(d.read_only for d in desc)
        setp = _param_client(peer, SetParameters, "set_parameters")

        def set_(name, value):
            return _call(peer, setp, SetParameters.Request(parameters=[Parameter(name=name, value=value)])).results[0]

        dbl_arr = lambda v: ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=v)  # noqa: E731
        r = set_("linear.damping", dbl_arr([2.0]))
        assert not r.successful and "linear.damping[0]" in r.reason, r.reason
        assert set_("linear.modes", ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=2)).successful
        assert set_("linear.damping", dbl_arr([0.05])).successful
        n = len(peer.lin_heights)
        assert peer.spin_until(lambda: len(peer.lin_heights) >= n + 5, 10), node_log(proc)
        # off: the linear topics stop within a moment, the diagnostics say so
        assert set_("linear.enabled", ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=False)).successful
        peer.spin_until(lambda: False, 0.3)
        n, nd = len(peer.lin_heights), len(peer.diags)
        assert peer.spin_until(lambda: len(peer.diags) >= nd + 2, 10), node_log(proc)
        assert len(peer.lin_heights) == n
        assert peer.linear_status().message == "off (linear.enabled false)"
        assert set_("linear.enabled", ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=True)).successful
        assert peer.spin_until(lambda: len(peer.lin_heights) >= n + 5, 10), node_log(proc)
        # prescribed motion: the linear model publishes on the MPS's output grid
        grid = {round(stamp_s(m.header.stamp) * 1e6) for m in peer.heights}
        lin = [round(stamp_s(m.header.stamp) * 1e6) for _, m in peer.lin_heights]
        common = [s for s in lin if s in grid or s - 1 in grid or s + 1 in grid]
        assert len(common) >= 5, (lin[:5], sorted(grid)[:5])
        t0 = stamp_s(peer.heights[0].header.stamp)
        for _, m in peer.lin_heights:
            k = (stamp_s(m.header.stamp) - t0) / 0.02
            assert abs(k - round(k)) < 1e-4, k
        assert proc.poll() is None
    finally:
        peer.close()
