"""The pass criteria of scripts/soak.py and what the node did under each fault.

Thresholds (stated; never loosened to get green):
- RSS growth: (RSS at the end - RSS at the baseline) / RSS at the baseline <= 5 %; the baseline is
  the RSS sample at 5 min (runs shorter than 10 min: at half the run). The largest sample after
  the baseline is reported too.
- No growing lag: the Theil-Sen slope (the median of the pairwise slopes) of /diagnostics lag_s
  against time, over the run outside the stall, burst and kick windows (each from its start to
  RECOVER_S after its end), times the analysed span, <= LAG_GROWTH_S = 0.2 s. Why this bound: a
  node that keeps up holds its lag at about one batch of steps (poses every 10 ms); one that falls
  behind real time by a fraction e grows it by e s per s, so 0.2 s (10 output intervals, below the
  node's own 0.5 s "behind" warning) over the span catches e >= 0.2 / span (0.11 % over 3 min,
  0.006 % over an hour). Why Theil-Sen and not least squares: on this shared 2-core machine other
  work starves the node for tens of seconds at a time (a lag excursion to 2.6 s that recovers);
  least squares lets one such excursion decide (a 3-min run of 2026-12-18: +0.43 s, while the
  medians of its first and last thirds were 0.004 and 0.008 s), the median of pairwise slopes
  ignores excursions covering under ~29 % of the samples and still equals the growth rate of a
  lag that grows steadily (a run that could not keep up: +15.6 s). Both are reported, with the
  largest lag and the time spent above 0.5 s.
- Zero lost outputs on the reliable topics (heights, loads, linear heights, linear loads): none
  in the node's bag that the subscriber did not receive (before the shutdown cut), no gap in the
  MPS outputs' 20 ms stamp grid that a reset does not explain (a /diagnostics reset, divergence or
  skip ahead of the catch-up rule, lag_skips, within 3 s), and output_queue_dropped_total = 0.
- The bag: the mcap reader (mcap-ros2-support decoder) and rosbags both decode every message,
  their per-topic counts equal each other and metadata.yaml, and every output the subscriber
  received is in the bag.
"""

import collections
import pathlib

import numpy as np
import yaml

LAG_GROWTH_S = 0.2
RSS_GROWTH = 0.05
RECOVER_S = 15.0
EXPLAIN_S = 3.0  # s, a reset in /diagnostics this close to a grid gap explains it


def stamp_of(decoded):
    h = getattr(decoded, "header", None)
    if h is not None:
        return h.stamp.sec * 1_000_000_000 + h.stamp.nanosec
    c = getattr(decoded, "clock", None)
    return None if c is None else c.sec * 1_000_000_000 + c.nanosec


def read_mcap(bag):
    """{topic: [(log ns, stamp ns)]} through the mcap reader and mcap-ros2-support, and the
    first decode error (None if every message decoded)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out, error = collections.defaultdict(list), None
    for f in sorted(pathlib.Path(bag).glob("*.mcap")):
        with open(f, "rb") as fh:
            try:
                reader = make_reader(fh, decoder_factories=[DecoderFactory()])
                for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
                    out[channel.topic].append((message.log_time, stamp_of(decoded)))
            except Exception as exc:  # reported, and the criterion fails
                error = f"{f.name}: {exc!r}"[:300]
    return out, error


def read_rosbags(bag):
    """{topic: [(log ns, stamp ns)]} through rosbags (types from the bag's own schemas), its
    connection counts, and the first decode error."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg

    store = get_typestore(Stores.EMPTY)
    out, counts, error = collections.defaultdict(list), {}, None
    try:
        with Reader(bag) as reader:
            types = {}
            for c in reader.connections:
                types.update(get_types_from_msg(c.msgdef.data, c.msgtype))
            store.register(types)
            for c, ts, raw in reader.messages():
                out[c.topic].append((ts, stamp_of(store.deserialize_cdr(raw, c.msgtype))))
            counts = {c.topic: c.msgcount for c in reader.connections}
    except Exception as exc:
        error = repr(exc)[:300]
    return out, counts, error


def reset_times(rx):
    """Receive times of the /diagnostics that report an input reset, a divergence reset or a skip
    ahead to the newest input (output.max_lag: the skipped interval has no outputs, by design)."""
    out = []
    for r, _, vals, _ in rx.diags:
        n = int(vals.get("slosh_node: input", {}).get("resets", 0) or 0)
        n += int(vals.get("slosh_node: solver", {}).get("divergence_resets", 0) or 0)
        n += int(vals.get("slosh_node: solver", {}).get("lag_skips", 0) or 0)
        if n:
            out.append(r)
    return np.array(out)


def count_gaps(rx, topic, out_dt, until=None):
    """Gaps in the stamp grid of an MPS output topic, split into those a reset explains and not."""
    st = np.frombuffer(rx.stamps[topic], dtype=np.int64) if len(rx.stamps[topic]) else np.zeros(0, np.int64)
    r = np.frombuffer(rx.rx[topic], dtype=np.float64) if len(rx.rx[topic]) else np.zeros(0)
    n = min(len(st), len(r))
    st, r = st[:n], r[:n]
    if until is not None:
        keep = r < until
        st, r = st[keep], r[keep]
    d = np.diff(st)
    resets = reset_times(rx)
    gaps = []
    for i in np.nonzero((d > 1.5 * out_dt * 1e9) | (d <= 0))[0]:
        near = bool(len(resets)) and bool(np.any(np.abs(resets - r[i + 1]) <= EXPLAIN_S))
        gaps.append({"after_stamp_ns": int(st[i]), "gap_s": float(d[i]) * 1e-9, "explained_by_reset": near})
    return {"gaps": gaps, "unexplained": sum(not g["explained_by_reset"] for g in gaps),
            "backwards": int(np.sum(d <= 0))}


def theil_sen(t, v, most=1500):
    """The median of the slopes between every pair of samples (at most `most` samples, evenly
    thinned)."""
    step = max(1, len(t) // most)
    t, v = np.asarray(t)[::step], np.asarray(v)[::step]
    i, j = np.triu_indices(len(t), 1)
    dt = t[j] - t[i]
    ok = dt > 0
    return float(np.median((v[j] - v[i])[ok] / dt[ok]))


def series(rx, t_start, status, key):
    """(t s after the handshake, value) of one /diagnostics entry."""
    out = []
    for r, _, vals, _ in rx.diags:
        try:
            v = float(vals[status][key])
        except (KeyError, ValueError):
            continue
        out.append((r - t_start, v))
    return out


def value_at(s, t, after=False):
    """The last value of series s at or before t (after=True: the first at or after t)."""
    if after:
        return next((v for tt, v in s if tt >= t), None)
    prev = None
    for tt, v in s:
        if tt > t:
            break
        prev = v
    return prev


def ev(events, name):
    return next((e for e in events if e["event"] == name), None)


def rate(rx, topic, t_start, t0, t1):
    r = np.frombuffer(rx.rx[topic], dtype=np.float64) - t_start if len(rx.rx[topic]) else np.zeros(0)
    return float(np.sum((r >= t0) & (r < t1)) / max(t1 - t0, 1e-9))


def criterion(name, ok, measured, threshold):
    return {"name": name, "pass": bool(ok), "measured": measured, "threshold": threshold}


def check(out, rx, rx_data, rss, events, minutes, shutdown, base_s, a):
    t_start, run_s = rx_data["t_start"], rx_data["run_s"]
    crit, faults = [], []
    if t_start is None:
        return {"pass": False, "criteria": [criterion("handshake", False, "no outputs", "first heights")],
                "faults": [], "events": events}
    # --- RSS
    samples = [(t, kb) for t, kb, _ in rss if kb]
    base = min(samples, key=lambda s: abs(s[0] - base_s)) if samples else (0, None)
    end = samples[-1] if samples else (0, None)
    peak = max((kb for t, kb in samples if t >= base[0]), default=None)
    growth = (end[1] - base[1]) / base[1] if base[1] else float("nan")
    # the same instants split into anonymous and file-backed (code) pages, where recorded
    parts = [(t, an, fi) for t, an, fi in rx_data.get("rss_parts", []) if an and fi]
    split = ""
    if parts and base[1]:
        # the part samples nearest to the baseline and to the end (the last RSS sample, taken at
        # shutdown, has none of its own)
        _, a0, f0 = min(parts, key=lambda p: abs(p[0] - base[0]))
        _, a1, f1 = min(parts, key=lambda p: abs(p[0] - end[0]))
        split = (f"; anonymous {a0 / 1024:.1f} -> {a1 / 1024:.1f} MB ({100 * (a1 - a0) / base[1]:+.2f} % of the "
                 f"baseline RSS), file-backed {f0 / 1024:.1f} -> {f1 / 1024:.1f} MB")
    crit.append(criterion("rss_growth", growth <= RSS_GROWTH,
                          f"{100 * growth:.2f} % ({base[1] / 1024:.1f} MB at {base[0]:.0f} s -> {end[1] / 1024:.1f} MB "
                          f"at {end[0]:.0f} s; largest after the baseline {peak / 1024:.1f} MB{split})",
                          f"<= {100 * RSS_GROWTH:.0f} % from the baseline at {base_s:.0f} s"
                          + (" (first half: run shorter than 10 min)" if run_s < 600 else "")))
    # --- lag
    windows = []
    for start, end_name, extra in [("stall_start", "stall_end", 0.0), ("burst_start", None, a.burst_s),
                                   ("kick", None, 1.0)]:
        e0 = ev(events, start)
        if e0:
            e1 = ev(events, end_name) if end_name else None
            windows.append((e0["t_s"], (e1["t_s"] if e1 else e0["t_s"] + extra) + RECOVER_S))
    lag = series(rx, t_start, "slosh_node: solver", "lag_s")
    kept = [(t, v) for t, v in lag if 0 <= t <= run_s and not any(w0 <= t <= w1 for w0, w1 in windows)]
    if len(kept) >= 3:
        tt, vv = np.array(kept).T
        slope, ls = theil_sen(tt, vv), float(np.polyfit(tt, vv, 1)[0])
        span = float(tt[-1] - tt[0])
        behind = sum(1 for _, v in lag if v > 0.5)
        lag_txt = (f"Theil-Sen slope {slope:.3e} s/s over {span:.0f} s ({len(kept)} samples) = {slope * span:+.4f} s "
                   f"(least squares {ls * span:+.4f} s); lag median {np.median(vv):.4f} s, max {vv.max():.4f} s "
                   f"outside the fault windows; max {max(v for _, v in lag):.3f} s overall, above 0.5 s in {behind} "
                   f"of {len(lag)} reports")
        crit.append(criterion("lag_not_growing", slope * span <= LAG_GROWTH_S, lag_txt,
                              f"Theil-Sen slope x span <= {LAG_GROWTH_S} s (fault windows + {RECOVER_S:.0f} s "
                              f"excluded)"))
    else:
        crit.append(criterion("lag_not_growing", False, f"{len(kept)} lag samples", "at least 3"))
    # --- bag, two readers
    bag = out / "bag"
    a_msgs, a_err = read_mcap(bag)
    b_msgs, b_counts, b_err = read_rosbags(bag)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    meta_counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    ca = {k: len(v) for k, v in a_msgs.items()}
    cb = {k: len(v) for k, v in b_msgs.items()}
    counts_agree = ca == cb == {k: v for k, v in meta_counts.items() if v} and b_counts == {
        k: v for k, v in meta_counts.items() if k in b_counts}
    # --- lost outputs
    cut = shutdown.get("cut_wall_ns", 2**62)
    lost, extra, edge = {}, {}, {}
    for topic in list(rx.stamps) + ["/diagnostics"]:
        got = collections.Counter(rx.stamps[topic]) if topic in rx.stamps else collections.Counter(
            s for _, s, _, _ in rx.diags)
        in_bag = collections.Counter(s for _, s in a_msgs.get(topic, []))
        cut_of = {s: lt for lt, s in a_msgs.get(topic, [])}
        missing = in_bag - got
        lost[topic] = sum(c for s, c in missing.items() if cut_of.get(s, 0) < cut)
        edge[topic] = sum(c for s, c in missing.items() if cut_of.get(s, 0) >= cut)
        extra[topic] = sum((got - in_bag).values())
    hz = getattr(a, "output_rate", 50.0)  # run.output_rate (soak.py --output-rate)
    gaps = {t: count_gaps(rx, t, 1.0 / hz) for t in ["/interface_heights", "/loads"]}
    last = rx.diags[-1][2] if rx.diags else {}
    outq = int(last.get("slosh_node: input", {}).get("output_queue_dropped_total", -1))
    n_lost = sum(lost.values()) + sum(g["unexplained"] for g in gaps.values()) + max(outq, 0)
    crit.append(criterion(
        "zero_lost_outputs", n_lost == 0 and outq == 0,
        f"in the bag, not received: {lost}; after the shutdown cut (edge, allowed): {edge}; unexplained grid gaps: "
        f"{ {t: g['unexplained'] for t, g in gaps.items()} } (explained by resets: "
        f"{ {t: len(g['gaps']) - g['unexplained'] for t, g in gaps.items()} }); output_queue_dropped_total {outq}",
        "all 0 on the four output topics and /diagnostics (before the cut)"))
    out_extra = {t: extra[t] for t in rx.stamps}
    crit.append(criterion(
        "bag_decodes_with_two_readers",
        a_err is None and b_err is None and counts_agree and not any(out_extra.values()),
        f"mcap {sum(ca.values())} / rosbags {sum(cb.values())} / metadata.yaml {meta['message_count']} messages; "
        f"errors mcap {a_err}, rosbags {b_err}; per-topic counts agree {counts_agree}; received but not in the "
        f"bag {out_extra}; per topic {dict(sorted(ca.items()))}",
        "both decode all, counts equal, every received output in the bag"))
    crit.append(criterion("node_exit", shutdown.get("rc") == 0, f"rc {shutdown.get('rc')} after SIGINT in "
                          f"{shutdown.get('shutdown_s')} s", "0"))
    nonfinite = dict(rx.nonfinite)
    # --- faults
    faults += fault_checks(rx, t_start, events, a, run_s, lost, a_msgs, nonfinite, last, out / "node.log")
    for f in faults:
        crit.append(criterion(f"fault_{f['fault']}", f["pass"], f["node_response"], f["threshold"]))
    recorder = {k: last.get("slosh_node: recording", {}).get(k) for k in
                ("messages_written", "messages_dropped_total", "messages_lost_to_errors")}
    return {"pass": all(c["pass"] for c in crit), "criteria": crit, "faults": faults, "events": events,
            "minutes": minutes, "bag_counts": ca, "recorder": recorder, "nonfinite_received": nonfinite,
            "dx": a.dx, "minutes_requested": a.minutes, "rss_samples": rss[:: max(1, len(rss) // 400)],
            "grid_gaps": gaps,
            "divergence_reports": [(round(t, 1), int(v)) for t, v in series(rx, t_start, "slosh_node: solver",
                                                                               "divergence_resets") if v > 0]}


def fault_checks(rx, t_start, events, a, run_s, lost, a_msgs, nonfinite, last, node_log):
    out = []
    S, I = "slosh_node: solver", "slosh_node: input"
    h_rx = np.frombuffer(rx.rx["/interface_heights"], dtype=np.float64) - t_start
    # stall: SIGSTOP / SIGCONT of the publisher process
    e0, e1 = ev(events, "stall_start"), ev(events, "stall_end")
    if e0 and e1:
        # the solver holds: nothing stamped past the last pose sent before SIGSTOP (from the bag)
        last_pose = max((st for lt, st in a_msgs.get("/platform/pose", []) if lt < e0["wall_ns"]), default=None)
        h_st = np.frombuffer(rx.stamps["/interface_heights"], dtype=np.int64)[: len(h_rx)]
        before = h_st[h_rx < e1["t_s"]]
        past = int(np.sum(before > last_pose)) if last_pose is not None else None
        behind = (last_pose - int(before.max())) * 1e-9 if last_pose is not None and len(before) else None
        late = int(np.sum((h_rx > e0["t_s"] + 1.0) & (h_rx < e1["t_s"])))
        warned = [lv[I][1] for r, _, _, lv in rx.diags if e0["t_s"] < r - t_start < e1["t_s"] + 0.5 and I in lv
                  and "no input" in lv[I][1]]
        diags_during = sum(1 for r, *_ in rx.diags if e0["t_s"] < r - t_start < e1["t_s"])
        resets = sum(v for t, v in series(rx, t_start, I, "resets") if e1["t_s"] <= t <= e1["t_s"] + 5)
        after = h_rx[h_rx > e1["t_s"]]
        resume = float(after[0] - e1["t_s"]) if len(after) else None
        ok = past == 0 and warned and resets == 1 and resume is not None and resume < 5.0
        out.append({"fault": "stall", "t_s": e0["t_s"], "pass": bool(ok),
                    "threshold": "no heights stamped past the last pose before SIGSTOP, a 'no input' WARN, one "
                                 "input reset after SIGCONT, heights again within 5 s",
                    "node_response": f"heights stamped past the last pose before SIGSTOP: {past}; the last heights "
                                     f"before SIGCONT {behind if behind is None else round(behind, 3)} s before that "
                                     f"pose; heights received from 1 s after SIGSTOP to SIGCONT: {late}; /diagnostics kept "
                                     f"coming ({diags_during} during the {e1['t_s'] - e0['t_s']:.1f} s), WARN "
                                     f"{warned[-1] if warned else None!r}; input resets after SIGCONT: {resets:.0f}; "
                                     f"first heights {resume if resume is None else round(resume, 3)} s after SIGCONT"})
    # burst: poses at 10 kHz
    e0, e1 = ev(events, "burst_start"), ev(events, "burst_done")
    if e0 and e1:
        t0, t1 = e0["t_s"], e0["t_s"] + e1["seconds"]
        acc = series(rx, t_start, I, "samples_accepted_total")
        inq = series(rx, t_start, I, "input_queue_dropped_total")
        a0, a1 = value_at(acc, t0 - 0.01), value_at(acc, t1 + 1.5, after=True)
        q0, q1 = value_at(inq, t0 - 0.01), value_at(inq, t1 + 1.5, after=True)
        rej = sum(v for t, v in series(rx, t_start, I, "rejected") if t0 <= t <= t1 + 1.5)
        clamped = sum(v for t, v in series(rx, t_start, I, "clamped") if t0 <= t <= t1 + 1.5)
        lag = series(rx, t_start, S, "lag_s")
        lag_max = max((v for t, v in lag if t0 <= t <= t1 + RECOVER_S), default=None)
        rec = next((t - t1 for t, v in lag if t >= t1 and v < 0.5), None)
        w0 = e0["wall_ns"]
        n_rec = sum(1 for lt, _ in a_msgs.get("/platform/pose", []) if w0 <= lt <= w0 + int(e1["seconds"] * 1e9))
        ok = rec is not None and rec <= RECOVER_S
        out.append({"fault": "burst", "t_s": t0, "pass": bool(ok),
                    "threshold": f"lag below 0.5 s again within {RECOVER_S:.0f} s of the burst's end",
                    "node_response": f"publisher sent {e1['sent']} poses in {e1['seconds']:.2f} s "
                                     f"({e1['rate_hz']:.0f} Hz achieved of {e1['requested_hz']:.0f}); the node "
                                     f"accepted {None if a0 is None or a1 is None else int(a1 - a0)} samples from "
                                     f"the burst's start to 1.5 s after it, input queue drops "
                                     f"{None if q0 is None or q1 is None else int(q1 - q0)}, rejected {rej:.0f}, "
                                     f"clamped {clamped:.0f}; heights during the burst "
                                     f"{rate(rx, '/interface_heights', t_start, t0, t1):.1f} Hz; lag max "
                                     f"{lag_max} s, below 0.5 s {None if rec is None else round(rec, 2)} s after "
                                     f"its end; poses recorded in the burst {n_rec}"})
    # kick: violent, legal input; expect exactly one divergence reset
    e0 = ev(events, "kick")
    if e0:
        t0 = e0["t_s"]
        div = series(rx, t_start, S, "divergence_resets_total")
        # the kick's divergence came 2.3-2.7 s after it (measured); spontaneous ones of the sea state
        # alone at this dx come minutes apart, so the window is the kick's RECOVER_S
        d0, d1 = value_at(div, t0 - 0.01), value_at(div, t0 + RECOVER_S, after=True)
        reset_t = next((t for t, v in series(rx, t_start, S, "divergence_resets") if t >= t0 and v > 0), None)
        clamped = sum(v for t, v in series(rx, t_start, I, "clamped") if t0 <= t <= t0 + 3)
        after = h_rx[h_rx > (reset_t or t0)]
        resume = float(after[0] - (reset_t or t0)) if len(after) else None
        ld = np.frombuffer(rx.loads, dtype=np.float64).reshape(-1, 3) if len(rx.loads) else np.zeros((0, 3))
        l_rx = np.frombuffer(rx.rx["/loads"], dtype=np.float64)[: len(ld)] - t_start
        sel = (l_rx > (reset_t or t0) + 2.0) & (l_rx < (reset_t or t0) + 6.0)
        fz = float(np.mean(ld[sel, 1])) if np.any(sel) else None
        st = {t: np.frombuffer(rx.stamps[t], dtype=np.int64) for t in ("/interface_heights", "/loads")}
        monotonic = all(bool(np.all(np.diff(s) > 0)) for s in st.values())
        finite = sum(nonfinite.values()) == 0 and int(last.get(S, {}).get("nonfinite_outputs_total", 1)) == 0
        n_div = None if d0 is None or d1 is None else int(d1 - d0)
        # each divergence the node logged is counted once in /diagnostics
        logged = node_log.read_text(errors="replace").count("solver diverged at t =")
        total = value_at(div, 1e9)
        ok = (n_div == 1 and total == logged and clamped == 0 and finite and monotonic and resume is not None
              and resume < 5.0)
        out.append({"fault": "kick", "t_s": t0, "pass": bool(ok),
                    "threshold": f"exactly 1 divergence reset within {RECOVER_S:.0f} s of the kick, as many "
                                 "counted as logged over the run, 0 clamped samples "
                                 "(inside the clamps), outputs "
                                 "finite, stamps increasing, heights again within 5 s",
                    "node_response": f"sway {a.kick_accel} m/s^2 for {a.kick_tau} s, then back to rest at 0.5 "
                                     f"m/s^2: divergence resets in the {RECOVER_S:.0f} s from the kick {n_div}; in the whole run {total:.0f} "
                                     f"counted and {logged} logged (the kick's reported {None if reset_t is None else round(reset_t - t0, 2)} s "
                                     f"after the kick), clamped samples {clamped:.0f}; outputs finite {finite}, stamps "
                                     f"increasing {monotonic}; heights {resume if resume is None else round(resume, 3)}"
                                     f" s after the reset report; loads F_z 2-6 s after: "
                                     f"{fz if fz is None else round(fz, 1)} N"})
    # stuck: a reliable /loads reader that never takes a sample
    e0, e1 = ev(events, "stuck_start"), ev(events, "stuck_frozen")
    if e0:
        t_mid = e1["t_s"] if e1 else run_s
        phases = {"never spun": (e0["t_s"] + 1.0, t_mid), "process stopped": (t_mid + 1.0, run_s),
                  "20 s before": (max(0.0, e0["t_s"] - 20), e0["t_s"])}
        rates = {k: {t.rsplit("/", 1)[-1] if "linear" not in t else "linear_" + t.rsplit("/", 1)[-1]:
                     round(rate(rx, t, t_start, w0, w1), 2) for t in rx.stamps}
                 for k, (w0, w1) in phases.items() if w1 > w0}
        worst = min(v for k, r in rates.items() if k != "20 s before" for v in r.values())
        outq = int(last.get(I, {}).get("output_queue_dropped_total", -1))
        # writers the node replaced because a reader left their window full (src/ros/out_pub.rs)
        renewals = int(last.get(I, {}).get("publisher_renewals_total", -1))
        matched = e0.get("loads_subscribers", 0)
        hz = getattr(a, "output_rate", 50.0)
        ok = matched >= 2 and worst >= 0.95 * hz and sum(lost.values()) == 0 and outq == 0
        out.append({"fault": "stuck", "t_s": e0["t_s"], "pass": bool(ok),
                    "threshold": "the stuck reader matched (2 /loads subscribers), every output topic still >= 95 % "
                                 f"of {hz:g} Hz at the other subscriber in both phases, none lost, "
                                 "output_queue_dropped_total 0",
                    "node_response": f"/loads subscribers seen when it started: {matched}; rates at the other "
                                     f"subscriber (Hz): {rates}; output queue drops {outq}; "
                                     f"writer renewals {renewals}", "renewals": renewals})
    return out
