"""rclpy test of the catch-up rule that bounds slosh_node's lag (issue 15, item 4; README "Time").

Run only through scripts/netns.sh (loopback-only namespace; conftest.py checks). The node runs the
Molin roll (1 degree at 1.83 rad/s about the bottom centre) at dx 0.02, driven by platform poses at
100 Hz stamped with the wall clock (test_linear.py's peer), `output.max_lag` at its default 0.5 s.
The step is pinned to the fixed 0.002 s with the CCSF on (`solver.dt_mode:=fixed`,
`solver.tension:=true`), not the config's CFL step without it: the test needs a node that falls
behind. At that step this case runs at a real-time factor of 0.1-0.45 on the 2-core machine, so
without the rule its lag grows by seconds per ten seconds (README "Measured"); at the CFL step it
runs near real time, where skips would be rare.

Tolerances (stated):
- every /diagnostics `lag_s` <= max_lag + that report's step_time_max_ms + 0.3 s: the rule is
  applied before each step, so the lag can exceed max_lag by the input that arrives during one step,
  plus the I/O thread's and the scheduler's delay on a loaded 2-core machine;
- /loads latency (receipt - stamp, both the wall clock): median <= max_lag + 1.5 s. It tells a bounded
  lag from a growing one (without the rule the median was 8-11 s over such a window, README
  "Measured"); the rest is for DDS delivery and this peer's own scheduling, which on the loaded 2-core
  machine took up to 1.2 s at p90 while the node's lag stayed below 0.5 s. The latency figures are
  printed; the speed belongs to scripts/measure_node.py, not to this test;
- when the node reports a real-time factor below 0.9 in the window, it must have skipped: the skips
  are counted, their seconds add up, the last interval is stamped, the status WARNs with the reason.
- loads finite, stamps increasing and on the output grid (20 ms, to 2 us) through skips, a new grid
  only after an input reset (this peer stalled past input.max_gap once on the loaded machine);
- F_z, the spike criterion: no message departs from the mean of its two neighbours by more than
  SPIKE (1 %) of the weight. This is the fault a skip can bring: skipping to the input's own
  stamp, not on whole steps, left a short step whose pressure (the PPE's source scales with
  1/dt^2) put single spikes of 10-14 % of the weight into F_z. Offline (examples/skip_loads.rs,
  this case, a skip of 0.5 s after every 0.25 s simulated, as here at a real-time factor near
  1/3): 2.35 % with the 0.7 ms step that a skip of 0.5013 s leaves, 0.17 % on whole steps, 0.07 %
  without skips. Here, on whole steps, 0.08-0.50 % in 13 runs (2026-12-18): the liquid rings
  after each jump in the motion, and the sloshing grows (next item);
- F_z, the mean over the window within MEAN_FZ (0.25 %) of the weight (measured -0.04 to -0.06 %):
  the load meter starts again at each skip, so the momentum it differences never spans one.
  Single messages are not held to 1 % of the weight: the skips compress the motion's time line
  by the real-time factor r, so the liquid is rolled at about 1.83 / r rad/s, near the first
  free-surface mode (5.17 rad/s) for r near 1/3. The sloshing grows, and F_z + weight (the
  vertical acceleration of the centre of mass) with it: offline, F_x's largest value grew from
  178 to 376 N/m over 9 s of such skips (124-143 N/m without), and single |F_z + weight| reached
  1.33 % (0.19 % without). Here 0.65-1.22 % (0.14 % with output.max_lag 0, which never skips).
  The figures are printed; README "Time" says what the skips do to the sloshing.
"""

import math
import pathlib
import sys

from diagnostic_msgs.msg import DiagnosticStatus

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from test_linear import MOLIN, ROLL_AMP, ROLL_W, LinearPeer, pct  # noqa: E402
from test_node import node_log, node_process, stamp_s  # noqa: E402,F401  (node_process is a fixture)

SOLVER = "slosh_node: solver"
MAX_LAG = 0.5
# the Molin tank's liquid: (780 * 0.333 + 1000 * 0.149 + 1300 * 0.157) kg/m^2 * 1.08 m * 1 m * g
WEIGHT = (780 * 0.333 + 1000 * 0.149 + 1300 * 0.157) * 1.08 * 1.0 * 9.81
SPIKE, MEAN_FZ = 0.01, 0.0025  # of the weight (docstring)


def pct_w(f):
    """A force as a percentage of the weight, for the summary."""
    return f"{100 * f / WEIGHT:+.2f} %"


def solver_values(diags):
    """(message, level, {key: value}) of every solver status, in arrival order."""
    out = []
    for d in diags:
        for s in d.status:
            if s.name == SOLVER:
                out.append((s.message, s.level, {kv.key: kv.value for kv in s.values}))
    return out


def test_the_lag_stays_bounded_and_the_skips_are_reported(rclpy_context, node_process):
    proc = node_process("--params-file", str(MOLIN), "-p", "mount.xyz:=[-0.54,0.0,0.0]",
                        "-p", "linear.enabled:=false", "-p", "solver.dt_mode:=fixed", "-p", "solver.dt:=0.002",
                        "-p", "solver.tension:=true")
    peer = LinearPeer(rclpy_context, "lag_peer")
    roll = lambda t: ROLL_AMP * math.sin(ROLL_W * t)  # noqa: E731
    try:
        assert peer.run_at_100hz(lambda: len(peer.mps_loads) > 0, 60, roll), node_log(proc)
        n0, d0 = len(peer.mps_loads), len(peer.diags)
        assert peer.run_at_100hz(lambda: len(peer.diags) >= d0 + 12, 40, roll), node_log(proc)
        assert proc.poll() is None, node_log(proc)
        sv = solver_values(peer.diags[d0:])
        loads = peer.mps_loads[n0:]
        lat = [rx - stamp_s(m.header.stamp) for rx, m in loads]
        lags = [float(v["lag_s"]) for _, _, v in sv]
        fz = [m.wrench.force.z for _, m in loads]
        spike = max((abs(b - 0.5 * (a + c)) for a, b, c in zip(fz, fz[1:], fz[2:])), default=math.nan)
        mean_fz = sum(fz) / max(len(fz), 1)
        rtf = [float(v["real_time_factor"]) for _, _, v in sv if v["real_time_factor"].lower() != "nan"]
        last = sv[-1][2]
        summary = (f"{len(sv)} solver reports: lag_s max {max(lags):.3f} s, real-time factor median "
                   f"{sorted(rtf)[len(rtf) // 2] if rtf else None}; skips {last['lag_skips_total']}, "
                   f"{last['lag_skipped_total_s']} s, last [{last['lag_last_skip_from']}, {last['lag_last_skip_to']}]; "
                   f"{len(loads)} loads, latency p50 {1e3 * pct(lat, 0.5):.0f} ms, p90 {1e3 * pct(lat, 0.9):.0f} ms; "
                   f"F_z: |F_z + weight| max {pct_w(max((abs(f + WEIGHT) for f in fz), default=math.nan))}, "
                   f"mean {pct_w(mean_fz + WEIGHT)}, "
                   f"spike max {pct_w(spike)} of the weight")
        print(summary)
        assert last["max_lag_s"] == "0.5", summary
        for msg, _, v in sv:
            bound = MAX_LAG + 1e-3 * float(v["step_time_max_ms"]) + 0.3
            assert float(v["lag_s"]) <= bound, f"lag {v['lag_s']} s > {bound:.3f} s ({msg}); {summary}"
        assert len(loads) >= 20 and pct(lat, 0.5) <= MAX_LAG + 1.5, summary
        # the skips: counted, their totals increasing, the last interval stamped
        totals = [(int(v["lag_skips_total"]), float(v["lag_skipped_total_s"])) for _, _, v in sv]
        assert all(b[0] >= a[0] and b[1] >= a[1] - 1e-4 for a, b in zip(totals, totals[1:])), totals
        assert sum(int(v["lag_skips"]) for _, _, v in sv) == totals[-1][0] - (totals[0][0] - int(sv[0][2]["lag_skips"]))
        if any(r < 0.9 for r in rtf):
            assert totals[-1][0] > 0 and totals[-1][1] > 0, summary
            a, b = float(last["lag_last_skip_from"]), float(last["lag_last_skip_to"])
            # more than max_lag behind, less one step (skips are whole 2 ms steps) and the stamps' rounding
            assert MAX_LAG - 0.0021 < b - a < 10.0, summary
            skipping = [(msg, lvl) for msg, lvl, v in sv if int(v["lag_skips"]) > 0]
            assert all(lvl == DiagnosticStatus.WARN and "skipped ahead to the newest input" in msg for msg, lvl in skipping), skipping
            reasons = [s.message for d in peer.diags[d0:] for s in d.status if s.name == "slosh_node: input"]
            assert any("skipped ahead to the newest input" in r for r in reasons), reasons[-3:]
            log = pathlib.Path(proc.log_path).read_text()
            warned = log.count("more than output.max_lag")
            assert 1 <= warned <= len(peer.diags) + 1, f"{warned} warnings"
        # the loads: finite, stamps increasing on the output grid, F_z near the weight
        st = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in loads]
        assert all(b > a for a, b in zip(st, st[1:]))
        # the grid holds through skips; an input reset (this peer stalled past input.max_gap on the
        # loaded machine, seen once) starts a new time line and so a new grid
        inputs = [{kv.key: kv.value for kv in s.values} for d in peer.diags[d0:] for s in d.status if s.name == "slosh_node: input"]
        resets = sum(int(i["resets"]) for i in inputs)
        off = [(k, (b - a) * 1e-9) for k, (a, b) in enumerate(zip(st, st[1:]))
               if abs((b - a + 10**7) % (2 * 10**7) - 10**7) > 2000]
        assert len(off) <= resets, f"off the 20 ms grid: {off[:5]} of {len(st)}; input resets {resets}; {summary}"
        for _, m in loads:
            f, t = m.wrench.force, m.wrench.torque
            assert all(math.isfinite(x) for x in (f.x, f.y, f.z, t.x, t.y, t.z))
        assert spike <= SPIKE * WEIGHT, summary
        assert abs(mean_fz + WEIGHT) <= MEAN_FZ * WEIGHT, summary
    finally:
        peer.close()
