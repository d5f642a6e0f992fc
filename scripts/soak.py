#!/usr/bin/env python3
"""Soak and fault run of slosh_node (issue 18, item 2), bounded in time, loopback-only.

    scripts/netns.sh .venv/bin/python scripts/soak.py [--minutes 60] [--dx 0.04] [--out DIR]

The node (target/release/slosh_node; the Molin tank of config/molin_roll.yaml at dx 0.04 m,
dt 0.004 s fixed (not the config's CFL step), 432 particles, athwartships as in
tests/rclpy/test_replay_node.py, recording to DIR/bag;
surface tension off unless --tension: the CCSF is 35-45 % of a step at this dx and the capillary
lengths, 1-3 mm, are far below dx; with it the node ran at a real-time factor of about 1 on two
shared cores and fell behind, `slosh bench` 1.25 against 2.0 without) is driven by
wall-clock-stamped poses at 100 Hz from a separate rclpy process (scripts/soak_peers.py), which
replays the JONSWAP sea-state bag in a loop. This process subscribes to the node's reliable outputs
and /diagnostics, samples the node's RSS from /proc every second and logs every minute (stdout,
DIR/minutes.csv, DIR/minutes.jsonl): RSS, lag (/diagnostics), output rates, messages lost, resets.

Faults, at logged times after the RSS baseline, each 1/5 of the remaining run apart:
  stall   SIGSTOP of the publisher process for --stall-s (10) s, then SIGCONT;
  burst   poses at --burst-hz (10 kHz) for --burst-s (5) s;
  kick    a sway acceleration of --kick-accel (45 m/s^2, 0.9 of input.max_linear_acceleration) for
          --kick-tau (0.01) s, then back to rest at 0.5 m/s^2: legal, violent, to force a divergence;
  stuck   a second rclpy process with a reliable keep-all /loads subscriber that is never spun,
          from its time to the end of the run; for the second half of that window the process is
          also stopped (SIGSTOP), so that not even its DDS threads acknowledge anything.
          --stuck-at and --stuck-freeze-at move both times (tests/rclpy/test_soak_stuck.py: from
          10 s, stopped at 320 s of 360, long enough to fill the node's writer window).
The node is then stopped with SIGINT and its bag is read with two readers. The pass criteria and
how the node answered each fault are computed by scripts/soak_check.py and written to
DIR/summary.json; the exit code is 0 only if every criterion passes. What was received is kept
(DIR/received.npz, DIR/run.json): `soak.py --recheck DIR` redoes the analysis.
"""

import argparse
import array
import csv
import datetime
import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
BINARY = ROOT / "target" / "release" / "slosh_node"
sys.path.insert(0, str(ROOT / "tests" / "rclpy"))
sys.path.insert(0, str(ROOT / "scripts"))
from replay import require_loopback_namespace  # noqa: E402

OUT_RATE = 50.0  # Hz, run.output_rate of the case (--output-rate)
OUTPUT_TOPICS = ["/interface_heights", "/loads", "/linear/interface_heights", "/linear/loads"]
MINUTE_FIELDS = ["minute", "t_s", "rss_mb", "rss_max_mb", "rss_anon_mb", "heap_mb", "heap_max_mb", "lag_mean_s", "lag_max_s", "rtf_median",
                 "rate_heights_hz", "rate_loads_hz", "rate_linear_heights_hz", "rate_linear_loads_hz",
                 "lost_gaps", "output_queue_dropped", "input_queue_dropped", "recorder_dropped",
                 "divergence_resets", "input_resets", "clamped", "rejected", "faults"]


def say(*s):
    print(*s, flush=True)


def node_params(out_dir, dx, tension):
    import yaml

    base = yaml.safe_load((ROOT / "config" / "molin_roll.yaml").read_text())["slosh_node"]["ros__parameters"]
    p = dict(base)
    if not tension:
        # the CCSF is 35-45 % of a step at dx 0.04 (`slosh bench`); the capillary lengths (1-3 mm)
        # are far below dx, so it changes nothing this run looks at, and costs the headroom
        p["layers"] = dict(base["layers"], surface_tension=[0.0] * len(base["layers"]["surface_tension"]))
    # the fixed step of the 60-min result (README), 0.002 s at 0.02 m scaled with dx, as `slosh bench`;
    # the CCSF as asked (the config file has it off)
    p["solver"] = dict(base["solver"], dx=dx, dt_mode="fixed", dt=0.002 * dx / 0.02, tension=tension)
    p["motion"] = {"pivot_x": 0.54, "pivot_z": 0.0}  # no prescribed motion: the poses drive it
    p["probes"] = {"names": ["left", "right"], "x": [0.04, 1.04]}
    p["run"] = dict(base["run"], output_rate=OUT_RATE)
    p["use_sim_time"] = False
    p["input"] = {"source": "pose_twist"}  # poses only are sent: velocities by differencing
    p["mount"] = {"xyz": [0.0, -0.54, 0.0], "rpy": [0.0, 0.0, math.pi / 2]}
    p["output"] = {"cloud_rate": 1.0}
    p["record"] = {"path": str(out_dir / "bag"), "chunk_interval": 1.0}
    f = out_dir / "params.yaml"
    f.write_text(yaml.safe_dump({"slosh_node": {"ros__parameters": p}}))
    return f


def read_status_kb(pid, key):
    try:
        for line in open(f"/proc/{pid}/status"):
            if line.startswith(key + ":"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def read_rss_kb(pid):
    return read_status_kb(pid, "VmRSS")


def read_rss_parts(pid):
    """(anonymous, file-backed) resident kB: the second is the binary's and the libraries' code
    pages, clean and shared, which grow when a code path first runs (a fault's handling), not
    with the data the node holds."""
    return read_status_kb(pid, "RssAnon"), read_status_kb(pid, "RssFile")


def read_cpu_s(pid):
    try:
        fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


class Peer:
    """A child process of this script (the publisher or the stuck reader), its stdout read as JSON
    lines by a thread."""

    def __init__(self, role, out_dir, *extra):
        self.role = role
        self.lines = []
        self.proc = subprocess.Popen([sys.executable, __file__, "--role", role, *extra], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=open(out_dir / f"{role}.log", "w"), text=True)
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        for line in self.proc.stdout:
            try:
                self.lines.append(json.loads(line))
            except ValueError:
                pass

    def wait_event(self, name, timeout_s):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for e in self.lines:
                if e.get("event") == name:
                    return e
            time.sleep(0.01)
        raise TimeoutError(f"{self.role}: no {name!r} within {timeout_s} s")

    def send(self, line):
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def stop(self, timeout_s=5.0):
        if self.proc.poll() is None:
            try:
                if self.role == "publisher":
                    self.proc.send_signal(signal.SIGCONT)
                    self.send("quit")
                else:
                    self.proc.kill()  # the stuck reader may be stopped: SIGKILL ends it even so
                self.proc.wait(timeout=timeout_s)
            except (subprocess.TimeoutExpired, BrokenPipeError, OSError):
                self.proc.kill()
                self.proc.wait()
        self.thread.join(2)


class Rx:
    """The soak's own rclpy subscriber: every output's stamp and receive time, /diagnostics."""

    def __init__(self, ctx):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import WrenchStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from slosh_msgs.msg import InterfaceHeights

        self.node = rclpy.create_node("soak_rx", context=ctx)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        # reliable, deep enough (20 s at 50 Hz) that this process's own pauses lose nothing
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.stamps = {t: array.array("q") for t in OUTPUT_TOPICS}
        self.rx = {t: array.array("d") for t in OUTPUT_TOPICS}
        self.nonfinite = {t: 0 for t in OUTPUT_TOPICS}
        self.loads = array.array("d")  # fx, fz, my of each /loads message, flat
        self.diags = []  # (rx monotonic, stamp ns, {status: {key: value}}, {status: (level, message)})
        for t, typ in zip(OUTPUT_TOPICS, [InterfaceHeights, WrenchStamped, InterfaceHeights, WrenchStamped]):
            self.node.create_subscription(typ, t, lambda m, t=t: self._on(t, m), qos)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, qos)

    @staticmethod
    def finite(m):
        if hasattr(m, "wrench"):
            f, q = m.wrench.force, m.wrench.torque
            return all(math.isfinite(v) for v in (f.x, f.y, f.z, q.x, q.y, q.z))
        return all(math.isfinite(e) for p in m.probes for e, ok in zip(p.elevation, p.found) if ok)

    def _on(self, topic, m):
        self.stamps[topic].append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
        self.rx[topic].append(time.monotonic())
        if not self.finite(m):
            self.nonfinite[topic] += 1
        if topic == "/loads":
            self.loads.extend((m.wrench.force.x, m.wrench.force.z, m.wrench.torque.y))

    def _on_diag(self, m):
        vals = {s.name: {kv.key: kv.value for kv in s.values} for s in m.status}
        lv = {s.name: (int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level), s.message)
              for s in m.status}
        self.diags.append((time.monotonic(), m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, vals, lv))

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while True:
            self.ex.spin_once(timeout_sec=max(0.0, min(0.01, end - time.monotonic())))
            if time.monotonic() >= end:
                return

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()


def diag_value(vals, status, key, cast=float):
    try:
        return cast(vals[status][key])
    except (KeyError, ValueError, TypeError):
        return None


def schedule(total_s):
    """RSS baseline end, and the fault times (s after the handshake)."""
    base = 300.0 if total_s >= 600 else total_s / 2
    slot = (total_s - base) / 5
    return base, {"stall": base + slot, "burst": base + 2 * slot, "kick": base + 3 * slot, "stuck": base + 4 * slot}


def minute_summary(k, t0, t1, rx, rss, events, t_start, rss_parts=()):
    import numpy as np

    from soak_check import count_gaps

    def in_win(t):
        return t_start + t0 <= t < t_start + t1

    d = [(vals, lv) for r, _, vals, lv in rx.diags if in_win(r)]
    last = rx.diags[-1][2] if rx.diags else {}
    lag = [v for v in (diag_value(vals, "slosh_node: solver", "lag_s") for vals, _ in d) if v is not None]
    rtf = sorted(v for v in (diag_value(vals, "slosh_node: solver", "real_time_factor") for vals, _ in d)
                 if v is not None and math.isfinite(v))
    rs = [kb for t, kb, _ in rss if t0 <= t < t1 and kb]
    anon = [a for t, a, _ in rss_parts if t0 <= t < t1 and a]
    # the live heap (the node's counting allocator): flat while RSS grows is allocator retention
    heap = [v for v in (diag_value(vals, "slosh_node: solver", "heap_live_mb") for vals, _ in d) if v is not None]

    def rate(topic):
        r = np.frombuffer(rx.rx[topic], dtype=np.float64) if len(rx.rx[topic]) else np.zeros(0)
        return round(float(np.sum((r >= t_start + t0) & (r < t_start + t1))) / (t1 - t0), 2)

    def total(status, key):
        return diag_value(last, status, key, int)

    def summed(status, key):
        return sum(int(diag_value(vals, status, key) or 0) for vals, _ in d)

    gaps = sum(count_gaps(rx, topic, 1.0 / OUT_RATE, until=t_start + t1)["unexplained"]
               for topic in OUTPUT_TOPICS[:2])
    return {
        "minute": k, "t_s": round(t1, 1),
        "rss_mb": round(rs[-1] / 1024, 2) if rs else None, "rss_max_mb": round(max(rs) / 1024, 2) if rs else None,
        "rss_anon_mb": round(anon[-1] / 1024, 2) if anon else None,
        "heap_mb": heap[-1] if heap else None, "heap_max_mb": max(heap) if heap else None,
        "lag_mean_s": round(sum(lag) / len(lag), 4) if lag else None, "lag_max_s": max(lag) if lag else None,
        "rtf_median": rtf[len(rtf) // 2] if rtf else None,
        "rate_heights_hz": rate("/interface_heights"), "rate_loads_hz": rate("/loads"),
        "rate_linear_heights_hz": rate("/linear/interface_heights"), "rate_linear_loads_hz": rate("/linear/loads"),
        "lost_gaps": gaps,
        "output_queue_dropped": total("slosh_node: input", "output_queue_dropped_total"),
        "input_queue_dropped": total("slosh_node: input", "input_queue_dropped_total"),
        "recorder_dropped": total("slosh_node: recording", "messages_dropped_total"),
        "divergence_resets": total("slosh_node: solver", "divergence_resets_total"),
        "input_resets": summed("slosh_node: input", "resets"),
        "clamped": summed("slosh_node: input", "clamped"), "rejected": summed("slosh_node: input", "rejected"),
        "faults": ";".join(e["event"] for e in events if t0 <= e["t_s"] < t1),
    }


def run(a):
    global OUT_RATE
    OUT_RATE = a.output_rate
    import rclpy

    # SIGTERM ends the run through the cleanup below (the node and the peers are stopped)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))

    total_s = a.minutes * 60.0
    base_s, faults = schedule(total_s)
    faults = {k: v for k, v in faults.items() if k in a.faults.split(",")}
    if a.stuck_at is not None and "stuck" in faults:
        faults["stuck"] = a.stuck_at
    out = pathlib.Path(a.out or ROOT / "out" / datetime.datetime.now(datetime.timezone.utc).strftime(
        "soak_%Y_%m_%d-%H_%M_%S")).resolve()
    out.mkdir(parents=True, exist_ok=False)
    domain = int(os.environ.get("ROS_DOMAIN_ID", "42"))
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    hard_deadline = time.monotonic() + total_s + 240  # the whole run, bounded
    say(f"soak: {a.minutes} min, dx {a.dx} m, domain {domain}, out {out}; RSS baseline at {base_s:.0f} s"
        f"{' (first half: run shorter than 10 min)' if total_s < 600 else ''}; faults at "
        + ", ".join(f"{k} {v:.0f} s" for k, v in faults.items()))
    events, rss, rss_parts = [], [], []
    node_log = open(out / "node.log", "w")
    node = subprocess.Popen([str(BINARY), "--ros-args", "--params-file", str(node_params(out, a.dx, a.tension))],
                            stdout=node_log, stderr=subprocess.STDOUT, cwd=out)
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=domain)
    rx = Rx(ctx)
    pub = stuck = None
    csv_f = open(out / "minutes.csv", "w", newline="")
    csv_w = csv.DictWriter(csv_f, MINUTE_FIELDS)
    csv_w.writeheader()
    jsonl = open(out / "minutes.jsonl", "w")
    minutes = []
    shutdown = {}
    t_start = None

    def event(name, **kw):
        e = dict(event=name, t_s=round(time.monotonic() - (t_start or time.monotonic()), 3),
                 wall_ns=time.time_ns(), **kw)
        events.append(e)
        say("event:", json.dumps(e))
        return e

    try:
        # the node's /diagnostics reach us before any input: its writers have matched our reader
        deadline = time.monotonic() + 60
        while len(rx.diags) < 2:
            if time.monotonic() > deadline or node.poll() is not None:
                raise RuntimeError("no /diagnostics from the node within 60 s:\n" + (out / "node.log").read_text())
            rx.spin(0.05)
        t0_ns = time.time_ns()
        pub = Peer("publisher", out, "--t0-ns", str(t0_ns))
        pub.wait_event("ready", 60)
        event("publisher_started", t0_ns=t0_ns, pid=pub.proc.pid)
        deadline = time.monotonic() + 60
        while not len(rx.stamps["/interface_heights"]):
            if time.monotonic() > deadline:
                raise RuntimeError("no heights within 60 s of the first pose")
            rx.spin(0.01)
        t_start = time.monotonic()
        event("handshake", first_heights_stamp_ns=rx.stamps["/interface_heights"][0])
        next_rss, next_minute, k = 0.0, 60.0, 1
        stall_end = freeze_at = None
        done = set()
        while True:
            t = time.monotonic() - t_start
            if t >= next_minute and next_minute <= total_s + 1e-6:
                m = minute_summary(k, next_minute - 60, next_minute, rx, rss, events, t_start, rss_parts)
                minutes.append(m)
                csv_w.writerow(m)
                csv_f.flush()
                jsonl.write(json.dumps(m) + "\n")
                jsonl.flush()
                say("minute:", json.dumps(m))
                next_minute += 60
                k += 1
            if t >= total_s:
                break
            if time.monotonic() > hard_deadline or node.poll() is not None:
                event("node_exited" if node.poll() is not None else "deadline", rc=node.poll())
                break
            if t >= next_rss:
                rss.append((round(t, 2), read_rss_kb(node.pid), read_cpu_s(node.pid)))
                rss_parts.append((round(t, 2), *read_rss_parts(node.pid)))
                next_rss += 1.0
            if "stall" not in done and t >= faults.get("stall", 1e18):
                done.add("stall")
                pub.proc.send_signal(signal.SIGSTOP)
                event("stall_start", signal="SIGSTOP", pid=pub.proc.pid)
                stall_end = t + a.stall_s
            if stall_end is not None and t >= stall_end:
                pub.proc.send_signal(signal.SIGCONT)
                event("stall_end", signal="SIGCONT", pid=pub.proc.pid)
                stall_end = None
            if "burst" not in done and t >= faults.get("burst", 1e18):
                done.add("burst")
                pub.send(f"burst {a.burst_hz} {a.burst_s}")
                event("burst_start", hz=a.burst_hz, seconds=a.burst_s)
            if "kick" not in done and t >= faults.get("kick", 1e18):
                done.add("kick")
                pub.send(f"kick {a.kick_accel} {a.kick_tau} 0.5")
                event("kick", accel_m_s2=a.kick_accel, tau_s=a.kick_tau, decel_m_s2=0.5)
            if "stuck" not in done and t >= faults.get("stuck", 1e18):
                done.add("stuck")
                stuck = Peer("stuck-reader", out)
                stuck.wait_event("ready", 30)
                deadline = time.monotonic() + 10
                while rx.node.count_subscribers("/loads") < 2 and time.monotonic() < deadline:
                    rx.spin(0.05)
                event("stuck_start", pid=stuck.proc.pid, loads_subscribers=rx.node.count_subscribers("/loads"))
                freeze_at = t + (total_s - t) / 2 if a.stuck_freeze_at is None else a.stuck_freeze_at
            if stuck and freeze_at is not None and t >= freeze_at:
                # the second half: its DDS threads stopped too, so it cannot acknowledge at all
                stuck.proc.send_signal(signal.SIGSTOP)
                event("stuck_frozen", signal="SIGSTOP", pid=stuck.proc.pid)
                freeze_at = None
            for e in pub.lines:
                if e.get("event") in ("burst_done", "kick_armed") and not e.get("_logged"):
                    e["_logged"] = True
                    event(e["event"], **{x: y for x, y in e.items() if x not in ("event", "_logged")})
            rx.spin(0.01)
        # --- shutdown: publisher first, let the solver catch up, then SIGINT the node
        rss.append((round(time.monotonic() - t_start, 2), read_rss_kb(node.pid), read_cpu_s(node.pid)))
        event("run_end")
        pub.stop()
        event("publisher_stopped", **{x: y for x, y in pub.lines[-1].items() if x != "event"})
        last_n, quiet_since = -1, time.monotonic()
        while time.monotonic() - quiet_since < 1.5 and time.monotonic() < hard_deadline:
            n = sum(len(s) for s in rx.stamps.values())
            if n != last_n:
                last_n, quiet_since = n, time.monotonic()
            rx.spin(0.05)
        if stuck:
            stuck.stop()
            event("stuck_stopped")
        shutdown["cut_wall_ns"] = time.time_ns()
        rx.spin(0.3)
        t_sig = time.monotonic()
        node.send_signal(signal.SIGINT)
        while node.poll() is None and time.monotonic() - t_sig < 15:
            rx.spin(0.05)
        if node.poll() is None:
            node.kill()
        shutdown.update(rc=node.wait(), shutdown_s=round(time.monotonic() - t_sig, 3))
        event("node_stopped", **shutdown)
    finally:
        for p in (pub, stuck):
            if p:
                p.stop()
        if node.poll() is None:
            node.kill()
            node.wait()
        csv_f.close()
        jsonl.close()
    run_info = {"t_start": t_start, "run_s": total_s, "rss": rss, "rss_parts": rss_parts, "events": events, "minutes": minutes,
                "shutdown": shutdown, "base_s": base_s, "args": vars(a)}
    save_received(out, rx, run_info)
    rx.close()
    ctx.try_shutdown()
    return report(out, rx, run_info)


def save_received(out, rx, info):
    """What the subscriber received and what the run logged, so `--recheck DIR` can redo the
    analysis without a new run."""
    import numpy as np

    arrays = {"loads": np.frombuffer(rx.loads, dtype=np.float64) if len(rx.loads) else np.zeros(0)}
    for i, t in enumerate(OUTPUT_TOPICS):
        arrays[f"stamps{i}"] = np.array(rx.stamps[t], dtype=np.int64)
        arrays[f"rx{i}"] = np.array(rx.rx[t], dtype=np.float64)
    np.savez_compressed(out / "received.npz", **arrays)
    (out / "run.json").write_text(json.dumps(dict(info, diags=rx.diags, nonfinite=rx.nonfinite)))


class Loaded:
    """The Rx of a finished run, from save_received."""

    def __init__(self, out):
        import numpy as np

        z = np.load(out / "received.npz")
        info = json.loads((out / "run.json").read_text())
        self.stamps = {t: array.array("q", z[f"stamps{i}"].tolist()) for i, t in enumerate(OUTPUT_TOPICS)}
        self.rx = {t: array.array("d", z[f"rx{i}"].tolist()) for i, t in enumerate(OUTPUT_TOPICS)}
        self.loads = array.array("d", z["loads"].tolist())
        self.diags = [tuple(d) for d in info.pop("diags")]
        self.nonfinite = info.pop("nonfinite")
        self.info = info


def report(out, rx, info):
    from soak_check import check

    a = argparse.Namespace(**info["args"])
    summary = check(out, rx, info, info["rss"], info["events"], info["minutes"], info["shutdown"], info["base_s"], a)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    for c in summary["criteria"]:
        say(f"{'PASS' if c['pass'] else 'FAIL'}  {c['name']}: {c['measured']}  ({c['threshold']})")
    for f in summary["faults"]:
        say(f"fault {f['fault']} at {f['t_s']} s: {f['node_response']}")
    say(f"summary: {out / 'summary.json'}; {'ALL PASS' if summary['pass'] else 'FAILED'}")
    return 0 if summary["pass"] else 1


def main():
    require_loopback_namespace()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=60.0, help="soak length after the handshake (default 60)")
    ap.add_argument("--dx", type=float, default=0.04, help="particle spacing, m (default 0.04: real time on 2 cores)")
    ap.add_argument("--output-rate", type=float, default=50.0,
                    help="run.output_rate, Hz (default 50); at most one output per step (250 Hz at dx 0.04)")
    ap.add_argument("--out", default=None, help="output directory (default out/soak_<UTC time>; must not exist)")
    ap.add_argument("--stall-s", type=float, default=10.0)
    ap.add_argument("--burst-hz", type=float, default=10000.0)
    ap.add_argument("--burst-s", type=float, default=5.0)
    ap.add_argument("--kick-accel", type=float, default=45.0, help="m/s^2 (the clamp is 50)")
    ap.add_argument("--kick-tau", type=float, default=0.01,
                    help="s (default 0.01; see README 'Soak and faults' for longer kicks)")
    ap.add_argument("--tension", action="store_true",
                    help="keep the layers' surface tension (default off: real-time headroom, see the docstring)")
    ap.add_argument("--faults", default="stall,burst,kick,stuck", help="the faults to inject (default all four)")
    ap.add_argument("--stuck-at", type=float, default=None,
                    help="s after the handshake the stuck reader starts (default: the schedule's, 4/5 of the way)")
    ap.add_argument("--stuck-freeze-at", type=float, default=None,
                    help="s after the handshake the stuck reader is SIGSTOPped (default: half its window)")
    ap.add_argument("--recheck", metavar="DIR", default=None,
                    help="redo the analysis of a finished run in DIR (its received.npz and run.json)")
    ap.add_argument("--role", choices=["conductor", "publisher", "stuck-reader"], default="conductor",
                    help=argparse.SUPPRESS)
    ap.add_argument("--t0-ns", type=int, default=0, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.role == "publisher":
        from soak_peers import publisher

        return publisher(a.t0_ns)
    if a.role == "stuck-reader":
        from soak_peers import stuck_reader

        return stuck_reader()
    if a.recheck:
        out = pathlib.Path(a.recheck)
        rx = Loaded(out)
        return report(out, rx, rx.info)
    if not BINARY.exists():
        sys.exit(f"{BINARY} missing: run `cargo build --release`")
    return run(a)


if __name__ == "__main__":
    sys.exit(main())
