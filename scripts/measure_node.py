"""Measures slosh_node's real-time factor and input-to-output latency (README "The ROS 2 node").

Run inside the loopback-only namespace, after `cargo build --release`:
    scripts/netns.sh .venv/bin/python scripts/measure_node.py [--runs 3] [--seconds 15]

rtf:     config/molin_roll.yaml with input.source:=prescribed (the README command); the real-time
         factor and mean step time from /diagnostics, after the first 3 s.
latency: rclpy publishes a constant pose at 100 Hz stamped with the wall clock; for each
         InterfaceHeights with stamp S, latency = its receive time − the send time of the first
         pose stamped ≥ S (the sample that let the solver reach S). Medians per run. Also the
         loads latency = receipt time − stamp (both the wall clock), median and p90, after 3 s.

--max-lag A B ...: instead, the catch-up rule (output.max_lag, README "Time") on and off: the
         Molin roll (1 degree at 1.83 rad/s about the bottom centre) at dx 0.02 from 100 Hz
         wall-clock poses, one run per value per round (--runs rounds, values interleaved so
         they share the machine's load), with the loads latency, the largest /diagnostics
         lag_s after 3 s, and the skips the node reported (lag_skips_total, lag_skipped_total_s).

Every run also reports ppe_iterations (the median of /diagnostics' per-second means) and
cpu_share: each node thread's CPU (% of one core, from /proc/PID/task) and this process's, the
rclpy peer's, from 3 s to the end of the run (README "The ROS 2 node": why a node step costs
more than an offline one).
"""

import argparse
import bisect
import math
import os
import pathlib
import signal
import statistics
import subprocess
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from slosh_msgs.msg import InterfaceHeights

ROOT = pathlib.Path(__file__).resolve().parents[1]
BINARY = ROOT / "target" / "release" / "slosh_node"
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)
SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)


def stamp_s(s):
    return s.sec + s.nanosec * 1e-9


def thread_ticks(pid):
    """{tid: (name, user + system clock ticks)} of every thread of process `pid`."""
    out = {}
    try:
        tasks = list(pathlib.Path(f"/proc/{pid}/task").iterdir())
    except OSError:
        return out  # the process is gone
    for task in tasks:
        try:
            name = (task / "comm").read_text().strip()
            f = (task / "stat").read_text().rsplit(")", 1)[1].split()
            out[task.name] = (name, int(f[11]) + int(f[12]))
        except (OSError, IndexError, ValueError):
            pass  # the thread ended (its time is lost to the shares)
    return out


def cpu_shares(a, b, wall, own):
    """Per-thread CPU share (% of one core) of the node between snapshots `a` and `b`, largest
    first, and this process's (the rclpy peer's) as "peer"."""
    tck = os.sysconf("SC_CLK_TCK")
    # a thread started after the first snapshot counts from zero
    rows = [(name, 100.0 * (t - a.get(tid, (name, 0))[1]) / tck / wall) for tid, (name, t) in b.items()]
    rows.sort(key=lambda r: -r[1])
    rows.append(("peer", 100.0 * own / wall))
    return ", ".join(f"{n} {v:.0f}%" for n, v in rows if v >= 0.5)


def print_medians(label, runs):
    """The median over `runs` (dicts of run_once) of each numeric key (cpu_share is per run)."""
    for key in sorted({k for r in runs for k in r}):
        xs = [r[key] for r in runs if key in r]
        if all(isinstance(x, (int, float)) for x in xs):
            print(f"  {label}: median {key} = {statistics.median(xs):.4g} over {len(xs)} runs")


def run_once(domain, config, extra, seconds, publish_poses, roll=None):
    """`roll(t)`: the pose's rotation (rad) about the section normal, t from the first pose."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    log = open(f"/tmp/slosh_measure_{domain}.log", "w")
    proc = subprocess.Popen([str(BINARY), "--ros-args", "--params-file", str(config), *extra],
                            stdout=log, stderr=subprocess.STDOUT, env=env)
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("slosh_measure", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    heights, diags, sent, loads = [], [], [], []
    node.create_subscription(WrenchStamped, "/loads", lambda m: loads.append((m, time.time())), RELIABLE)
    node.create_subscription(InterfaceHeights, "/interface_heights", lambda m: heights.append((m, time.monotonic())), RELIABLE)
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diags.append((m, time.monotonic())), RELIABLE)
    pub = node.create_publisher(PoseStamped, "/platform/pose", SENSOR)
    t_start, wall_start = time.monotonic(), time.time()
    next_pub = t_start
    snap = None  # (node threads' ticks, wall, own CPU s) after the first 3 s
    try:
        while time.monotonic() - t_start < seconds:
            now = time.monotonic()
            if snap is None and now - t_start > 3.0:
                snap = (thread_ticks(proc.pid), now, sum(os.times()[:2]))
            if publish_poses and now >= next_pub:
                p = PoseStamped()
                p.header.stamp = node.get_clock().now().to_msg()
                if roll is None:
                    p.pose.orientation.w = 1.0
                else:
                    th = roll(now - t_start)
                    p.pose.orientation.y, p.pose.orientation.w = math.sin(th / 2), math.cos(th / 2)
                pub.publish(p)
                sent.append((stamp_s(p.header.stamp), time.monotonic()))
                next_pub = now + 0.01
            ex.spin_once(timeout_sec=0.002)
        exited_early = proc.poll() is not None
        if snap is not None:
            end = thread_ticks(proc.pid)
            wall = time.monotonic() - snap[1]
            cpu_share = cpu_shares(snap[0], end, wall, sum(os.times()[:2]) - snap[2])
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=10)
        ex.shutdown()
        node.destroy_node()
        ctx.try_shutdown()
    out = {}
    if snap is not None:
        out["cpu_share"] = cpu_share
    if exited_early:
        out["exited_early"] = 1  # the node ended before the run did: its figures are partial
    solver = [(m, t) for m, t in diags if t - t_start > 3.0]
    vals = lambda key: [float(kv.value) for m, _ in solver for s in m.status if s.name.endswith("solver")
                        for kv in s.values if kv.key == key and kv.value.lower() != "nan"]
    if vals("real_time_factor"):
        out["rtf"] = statistics.median(vals("real_time_factor"))
        out["step_ms"] = statistics.median(vals("step_time_mean_ms"))
        if vals("ppe_iterations_mean"):
            out["ppe_iterations"] = statistics.median(vals("ppe_iterations_mean"))
        out["lag_s"] = max(vals("lag_s"))
        out["resets"] = sum(vals("divergence_resets"))
        if vals("lag_skips_total"):
            out["skips"] = max(vals("lag_skips_total"))
            out["skipped_s"] = max(vals("lag_skipped_total_s"))
    late = [rx - stamp_s(m.header.stamp) for m, rx in loads if rx > wall_start + 3.0]
    if publish_poses and late:
        late.sort()
        out["loads_latency_ms_median"] = 1e3 * statistics.median(late)
        out["loads_latency_ms_p90"] = 1e3 * late[int(0.9 * len(late))]
        out["loads_n"] = len(late)
    if publish_poses and heights:
        st = [s for s, _ in sent]
        lat = []
        for m, rx in heights:
            i = bisect.bisect_left(st, stamp_s(m.header.stamp) - 1e-6)
            if i < len(sent):
                lat.append(rx - sent[i][1])
        if lat:
            out["latency_ms_median"] = 1e3 * statistics.median(lat)
            out["latency_ms_p90"] = 1e3 * sorted(lat)[int(0.9 * len(lat))]
            out["n"] = len(lat)
    return out


def main():
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "tests" / "rclpy"))
    from replay import require_loopback_namespace

    require_loopback_namespace()
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--max-lag", type=float, nargs="*", default=None,
                    help="output.max_lag values (s) to compare on the Molin roll from poses (0 = off)")
    a = ap.parse_args()
    domain = 60
    print("load average:", os.getloadavg())
    if a.max_lag:
        return compare_max_lag(a, domain)
    for label, cfg, extra, poses in [
        ("rtf molin_roll dx 0.02 prescribed", ROOT / "config/molin_roll.yaml", ["-p", "input.source:=prescribed"], False),
        ("latency node_test_tilt (300 particles) pose input", ROOT / "config/node_test_tilt.yaml", [], True),
        ("latency molin_roll dx 0.02 pose input", ROOT / "config/molin_roll.yaml", ["-p", "input.source:=pose_twist"], True),
    ]:
        res = []
        for _ in range(a.runs):
            res.append(run_once(domain, cfg, extra, a.seconds, poses))
            domain += 1
            print(label, res[-1], flush=True)
        print_medians(label, res)
    print("load average:", os.getloadavg())


def compare_max_lag(a, domain):
    molin = ROOT / "config/molin_roll.yaml"
    roll = lambda t: math.radians(1.0) * math.sin(1.83 * t)  # noqa: E731
    res = {v: [] for v in a.max_lag}
    for _ in range(a.runs):
        for v in a.max_lag:
            extra = ["-p", "input.source:=pose_twist", "-p", "mount.xyz:=[-0.54,0.0,0.0]", "-p", f"output.max_lag:={v}",
                     "-p", "record.enabled:=false"]
            res[v].append(run_once(domain, molin, extra, a.seconds, True, roll))
            domain += 1
            print(f"molin_roll dx 0.02 roll poses, output.max_lag {v}:", res[v][-1], "load average:", os.getloadavg(),
                  flush=True)
    for v, rs in res.items():
        print_medians(f"output.max_lag {v}", rs)
    print("load average:", os.getloadavg())


if __name__ == "__main__":
    sys.exit(main())
