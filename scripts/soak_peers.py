"""The peers of scripts/soak.py, each run as its own process (so it can be stopped with SIGSTOP).

    soak.py --role publisher --t0-ns NS     poses at 100 Hz; commands on stdin, reports on stdout
    soak.py --role stuck-reader             a reliable /loads subscriber whose executor never spins

Motion: the JONSWAP sea-state bag (tests/data/jonswap_roll_sway, read with tests/rclpy/replay.py's
reader), roll phi about base_link x and sway y along odom y, 50 Hz samples with their rates (the
twist), interpolated to any time by cubic Hermite polynomials (phi' = twist angular.x,
y' = twist linear.y / cos phi; the bag's conventions are in scripts/make_sea_state_bags.py). The
bag starts at rest (its ramp); to loop without a jump the last RAMP s are faded out with a
half-cosine, so every 120 s loop ends at rest where the next begins (C1 at the seam).

Publisher: each pose is stamped with the wall clock when it is sent and carries the motion at that
stamp, (stamp - t0) modulo the loop, plus the kick offset. The 100 Hz schedule is re-anchored when
the process falls more than 50 ms behind (after SIGSTOP / SIGCONT it does not send a backlog, as a
driver would not). Commands (one a line): `burst HZ SECONDS` (poses as fast as HZ allows, for
SECONDS), `kick ACCEL TAU DECEL` (sway acceleration ACCEL m/s^2 for TAU s, then back to rest at
DECEL m/s^2: `Kick`), `quit`. Each command is answered with a JSON line on stdout.
"""

import bisect
import json
import math
import os
import pathlib
import sys
import threading
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
BAG = ROOT / "tests" / "data" / "jonswap_roll_sway"
sys.path.insert(0, str(ROOT / "tests" / "rclpy"))
import replay  # noqa: E402

FADE_S = 2 * 2 * math.pi / 1.83  # the bag's own ramp (metadata custom_data slosh.motion.ramp_s)


class SeaState:
    """phi(t), y(t) of the bag, looped with the end faded to rest."""

    def __init__(self, bag=BAG):
        from geometry_msgs.msg import PoseStamped, TwistStamped
        from rclpy.serialization import deserialize_message

        _, msgs = replay.read_bag(bag)
        poses, twists = {}, {}
        for m in msgs:
            if m.topic == "/platform/pose":
                p = deserialize_message(m.data, PoseStamped)
                poses[m.log_time] = (p.pose.position.y, 2 * math.atan2(p.pose.orientation.x, p.pose.orientation.w))
            elif m.topic == "/platform/twist":
                t = deserialize_message(m.data, TwistStamped)
                twists[m.log_time] = (t.twist.linear.y, t.twist.angular.x)
        stamps = sorted(set(poses) & set(twists))
        t0 = stamps[0]
        self.t = [(s - t0) * 1e-9 for s in stamps]
        self.y = [poses[s][0] for s in stamps]
        self.phi = [poses[s][1] for s in stamps]
        self.dy = [twists[s][0] / math.cos(poses[s][1]) for s in stamps]
        self.dphi = [twists[s][1] for s in stamps]
        self.period = self.t[-1]
        assert abs(self.y[0]) < 1e-12 and abs(self.phi[0]) < 1e-12, "the bag should start at rest"

    def at(self, t):
        """(y m, phi rad) at time t s (looped)."""
        t = t % self.period
        i = min(max(bisect.bisect_right(self.t, t) - 1, 0), len(self.t) - 2)
        h = self.t[i + 1] - self.t[i]
        s = (t - self.t[i]) / h
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        herm = lambda v, d: h00 * v[i] + h10 * h * d[i] + h01 * v[i + 1] + h11 * h * d[i + 1]  # noqa: E731
        y, phi = herm(self.y, self.dy), herm(self.phi, self.dphi)
        u = t - (self.period - FADE_S)
        if u > 0:
            f = 0.5 * (1 + math.cos(math.pi * u / FADE_S))
            y, phi = f * y, f * phi
        return y, phi


class Kick:
    """A sway offset: `accel` m/s^2 for `tau` s from `t_start` (the violent part), then back to
    rest at `decel` m/s^2; the offset it leaves stays. Piecewise quadratic, so the accelerations a
    pose differencer sees never exceed `accel`."""

    def __init__(self):
        self.t_start, self.base = None, 0.0

    def arm(self, t_start, accel, tau, decel=0.5):
        self.base = self.offset(t_start)  # what earlier kicks left (a finished kick's offset)
        self.t_start, self.accel, self.tau, self.decel = t_start, accel, tau, decel
        self.v_peak = accel * tau
        self.t_end = t_start + tau + self.v_peak / decel
        self.p_end = self.offset(self.t_end)
        return self

    def offset(self, t):
        if self.t_start is None or t <= self.t_start:
            return self.base
        u = t - self.t_start
        if u <= self.tau:
            return self.base + 0.5 * self.accel * u * u
        w = min(u - self.tau, self.v_peak / self.decel)
        return self.base + 0.5 * self.accel * self.tau**2 + self.v_peak * w - 0.5 * self.decel * w * w


def publisher(t0_ns, rate_hz=100.0):
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    sea = SeaState()
    kick = Kick()
    rclpy.init()
    node = rclpy.create_node("soak_pose_publisher")
    # best effort, as a sensor driver offers (the node's subscription is best effort, depth 5)
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
    pub = node.create_publisher(PoseStamped, "/platform/pose", qos)
    msg = PoseStamped()
    msg.header.frame_id = "odom"
    state = {"sent": 0, "last_ns": 0, "reanchored": 0}
    commands = []
    lock = threading.Lock()

    def say(**kw):
        print(json.dumps(kw), flush=True)

    def send():
        now = time.time_ns()
        if now <= state["last_ns"]:
            now = state["last_ns"] + 1  # strictly increasing stamps
        state["last_ns"] = now
        t = (now - t0_ns) * 1e-9
        y, phi = sea.at(t)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 1_000_000_000)
        msg.pose.position.y = y + kick.offset(t)
        msg.pose.orientation.x, msg.pose.orientation.w = math.sin(phi / 2), math.cos(phi / 2)
        pub.publish(msg)
        state["sent"] += 1

    def read_commands():
        for line in sys.stdin:
            with lock:
                commands.append(line.split())
        with lock:
            commands.append(["quit"])

    threading.Thread(target=read_commands, daemon=True).start()
    say(event="ready", pid=os.getpid(), period_s=sea.period, fade_s=FADE_S)
    period = 1.0 / rate_hz
    next_t = time.monotonic()
    try:
        while True:
            with lock:
                cmd = commands.pop(0) if commands else None
            if cmd and cmd[0] == "quit":
                break
            if cmd and cmd[0] == "burst":
                hz, secs = float(cmd[1]), float(cmd[2])
                n0, w0 = state["sent"], time.monotonic()
                k = 0
                while time.monotonic() - w0 < secs:
                    target = w0 + k / hz
                    while time.monotonic() < target:
                        pass
                    send()
                    k += 1
                w1 = time.monotonic()
                n = state["sent"] - n0
                say(event="burst_done", requested_hz=hz, seconds=w1 - w0, sent=n, rate_hz=n / (w1 - w0))
                next_t = time.monotonic()
            elif cmd and cmd[0] == "kick":
                accel, tau, decel = float(cmd[1]), float(cmd[2]), float(cmd[3])
                t_start = (time.time_ns() - t0_ns) * 1e-9 + 0.05
                kick.arm(t_start, accel, tau, decel)
                say(event="kick_armed", t_motion_s=t_start, stamp_ns=t0_ns + int(t_start * 1e9), accel=accel,
                    tau=tau, decel=decel, peak_velocity=kick.v_peak, settle_s=kick.t_end - t_start,
                    offset_m=kick.p_end)
            now = time.monotonic()
            if now >= next_t:
                send()
                next_t += period
                if now - next_t > 0.05:  # stopped or starved: no backlog, re-anchor
                    next_t = now + period
                    state["reanchored"] += 1
            else:
                time.sleep(min(next_t - now, 0.002))
    finally:
        say(event="quit", sent=state["sent"], reanchored=state["reanchored"])
        node.destroy_node()
        rclpy.try_shutdown()


def stuck_reader():
    """A reliable, keep-all /loads subscriber that is never spun: no callback ever takes a sample,
    so its reader cache fills and stops acknowledging once the rmw's resource limits are reached."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    rclpy.init()
    node = rclpy.create_node("soak_stuck_reader")
    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(WrenchStamped, "/loads", lambda m: None, qos)
    print(json.dumps({"event": "ready", "pid": os.getpid()}), flush=True)
    while True:  # no executor, no spin: the subscription is never read
        time.sleep(1.0)
