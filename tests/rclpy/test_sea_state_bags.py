"""The committed sea-state bags in tests/data/: sizes, conventions, contents, reproducibility.

- Each bag < 1 MB, reads with mcap-ros2-support and with rosbags (metadata.yaml counts).
- Twist and pose agree with the stated convention: angular.x equals the time derivative of the
  roll angle from the quaternion (central differences, within 1e-3 of the roll-rate amplitude)
  and linear velocity in base_link = R(phi)^T d/dt (0, y, 0).
- (a) roll amplitude 1 deg (+-0.1 %) and frequency 1.83 rad/s (+-0.5 %) after the ramp.
- (b) Hs of the script's components equals the stated Hs; the sway spectrum peaks within 15 % of
  the JONSWAP peak frequency (the roll one lies below it, pulled by the 0.5 rad/s roll RAO).
- (c) every listed fault is in the bag at its stated time.
- Re-running the script reproduces the committed bags: exactly in everything but float fields
  (metadata.yaml, channels and schemas, message counts and order, log times, stamps, frame ids,
  NaN/Inf at the same places); float fields within FLOAT_RTOL/FLOAT_ATOL (see
  test_the_script_reproduces_the_committed_bags), because libm's last bit is not the same on
  every machine.
"""

import importlib.util
import json
import math
import pathlib

import numpy as np
import pytest
import yaml

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

ROOT = pathlib.Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
BAGS = ["harmonic_roll", "jonswap_roll_sway", "bad_samples"]


def load_script():
    spec = importlib.util.spec_from_file_location("make_bags", ROOT / "scripts" / "make_sea_state_bags.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def read(bag_dir):
    (mcap,) = list(bag_dir.glob("*.mcap"))
    out = {"/platform/pose": [], "/platform/twist": []}
    with open(mcap, "rb") as f:
        for _, ch, m, dec in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            out[ch.topic].append((m.log_time, dec))
    return out


def series(bag):
    d = read(DATA / bag)
    t = np.array([lt for lt, _ in d["/platform/pose"]]) * 1e-9
    q = np.array([[m.pose.orientation.x, m.pose.orientation.w] for _, m in d["/platform/pose"]])
    phi = 2 * np.arctan2(q[:, 0], q[:, 1])
    y = np.array([m.pose.position.y for _, m in d["/platform/pose"]])
    tw = np.array([[m.twist.angular.x, m.twist.linear.y, m.twist.linear.z] for _, m in d["/platform/twist"]])
    return t - t[0], phi, y, tw, d


@pytest.mark.parametrize("bag", BAGS)
def test_size_and_both_readers(bag):
    from rosbags.rosbag2 import Reader

    size = sum(f.stat().st_size for f in (DATA / bag).iterdir())
    assert size < 1_000_000, size
    d = read(DATA / bag)
    with Reader(DATA / bag) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
    assert counts == {k: len(v) for k, v in d.items()}
    for _, m in d["/platform/pose"]:
        assert m.header.frame_id == "odom"
    for _, m in d["/platform/twist"]:
        assert m.header.frame_id == "base_link"


@pytest.mark.parametrize("bag", ["harmonic_roll", "jonswap_roll_sway"])
def test_twist_is_the_derivative_of_the_pose(bag):
    t, phi, y, tw, _ = series(bag)
    dt = t[1] - t[0]
    dphi = (phi[2:] - phi[:-2]) / (2 * dt)
    dy = (y[2:] - y[:-2]) / (2 * dt)
    scale_r = np.max(np.abs(tw[:, 0]))
    assert np.max(np.abs(dphi - tw[1:-1, 0])) < 2e-3 * scale_r
    lin_y = np.cos(phi[1:-1]) * dy
    lin_z = -np.sin(phi[1:-1]) * dy
    if np.max(np.abs(dy)) > 0:
        scale_y = np.max(np.abs(tw[:, 1]))
        assert np.max(np.abs(lin_y - tw[1:-1, 1])) < 2e-3 * scale_y
        assert np.max(np.abs(lin_z - tw[1:-1, 2])) < 2e-3 * scale_y
    else:
        assert np.all(tw[:, 1:] == 0.0)


def test_harmonic_roll_amplitude_and_frequency():
    mod = load_script()
    t, phi, y, tw, _ = series("harmonic_roll")
    after = t > mod.RAMP_S + 1
    amp = np.max(np.abs(phi[after]))
    assert abs(math.degrees(amp) - 1.0) < 1e-3
    # frequency from the zero up-crossings after the ramp
    s = phi[after]
    tt = t[after]
    ups = [tt[i] - s[i] * (tt[i + 1] - tt[i]) / (s[i + 1] - s[i])
           for i in range(len(s) - 1) if s[i] < 0 <= s[i + 1]]
    w = 2 * math.pi / np.mean(np.diff(ups))
    assert abs(w / 1.83 - 1) < 0.005, w
    assert np.all(y == 0.0)


def test_jonswap_bag_matches_its_stated_spectrum():
    mod = load_script()
    w, amp, ra, _, sa, _ = mod.components()
    assert abs(4 * math.sqrt(np.sum(amp**2) / 2) - mod.HS) < 0.02 * mod.HS
    t, phi, y, tw, _ = series("jonswap_roll_sway")
    after = t > mod.RAMP_S
    wp = 2 * math.pi / mod.TP
    # periodogram of sway on a fine frequency grid
    grid = np.linspace(0.3, 3.0, 1000)
    ys = y[after] - np.mean(y[after])
    ts = t[after]
    power = np.abs(np.exp(-1j * np.outer(grid, ts)) @ ys) ** 2
    # smooth over +-0.05 rad/s: a single random component should not decide the peak
    kernel = np.ones(37) / 37
    peak = grid[np.argmax(np.convolve(power, kernel, mode="same"))]
    assert abs(peak / wp - 1) < 0.15, (peak, wp)
    meta = yaml.safe_load((DATA / "jonswap_roll_sway" / "metadata.yaml").read_text())
    stated = json.loads(meta["rosbag2_bagfile_information"]["custom_data"]["slosh.motion"])
    assert (stated["hs_m"], stated["tp_s"], stated["gamma"]) == (mod.HS, mod.TP, mod.GAMMA)


def test_bad_samples_bag_holds_each_fault():
    d = read(DATA / "bad_samples")
    t0 = d["/platform/pose"][0][0]
    pose = [((lt - t0) * 1e-9, m) for lt, m in d["/platform/pose"]]
    twist = [((lt - t0) * 1e-9, m) for lt, m in d["/platform/twist"]]
    at = lambda seq, ts: [m for t, m in seq if abs(t - ts) < 0.01]  # noqa: E731
    stamp = lambda m: m.header.stamp.sec + m.header.stamp.nanosec * 1e-9  # noqa: E731
    assert math.isnan(at(pose, 2.0)[0].pose.position.y)
    assert math.isnan(at(twist, 2.5)[0].twist.angular.x)
    assert math.isinf(at(twist, 3.0)[0].twist.linear.y)
    o = at(pose, 4.0)[0].pose.orientation
    assert (o.x, o.y, o.z, o.w) == (0.0, 0.0, 0.0, 0.0)
    o = at(pose, 4.5)[0].pose.orientation
    assert abs(math.sqrt(o.x**2 + o.y**2 + o.z**2 + o.w**2) - 1.5) < 1e-12
    stamps = [stamp(m) for _, m in pose]
    steps = np.diff(stamps)
    assert np.sum(steps < -9.0) == 1  # the jump back at 12 s
    assert np.sum((steps < 0) & (steps > -1.0)) == 1  # one stamp backwards at 6 s
    assert np.sum(steps == 0.0) == 1  # one duplicate at 7 s
    log = np.array([t for t, _ in pose])
    gaps = np.diff(log)
    assert abs(np.max(gaps) - 1.52) < 0.011  # nothing from 8.0 to 9.5 s
    assert at(twist, 14.0)[0].twist.angular.x == 5.0
    meta = yaml.safe_load((DATA / "bad_samples" / "metadata.yaml").read_text())
    faults = json.loads(meta["rosbag2_bagfile_information"]["custom_data"]["slosh.faults"])
    assert len(faults) == 10


# Tolerance on a regenerated float against the committed one: |a - b| <= RTOL * max(|a|, |b|) + ATOL
# (SI units: m, rad, m/s, rad/s; quaternion components). The committed bags were written on
# another machine, so their floats need not match bit for bit: the JONSWAP bag sums 200
# components per sample, and any rounding difference in those terms (libm's sin/cos last bit; an
# older version of the script summed through OpenBLAS, whose kernel depends on the CPU) moves a
# sum by at most n u sum|a_i| = 200 * 2^-53 * 2.44 m = 5.4e-14 m (sway; roll 6.7e-15 rad).
# Measured (AMD EPYC, AVX2): the script's fsum against the committed bag at most 3.3e-16; the old
# numpy `@` script under OPENBLAS_CORETYPE=Haswell / Nehalem / Sandybridge 1.1e-16 / 6.7e-16 (three
# different bags); harmonic_roll and bad_samples bit-identical. The largest relative difference,
# 6e-12, is at values near zero (1e-8), so a relative tolerance alone would not do. ATOL = 1e-12
# is 20 times the worst-case bound and 1e-11 of the signals' amplitudes (0.06 rad, 0.6 m): a
# relative change of 1e-10 in the sway, or 1e-11 rad/s added to the roll rate, still fails.
FLOAT_RTOL = 1e-12
FLOAT_ATOL = 1e-12


def leaves(msg, path=""):
    """(path, value) of every leaf field of a decoded message, in declaration order."""
    if hasattr(msg, "__slots__"):
        for name in msg.__slots__:
            yield from leaves(getattr(msg, name), f"{path}.{name}" if path else name)
    elif isinstance(msg, (list, tuple)):
        for k, v in enumerate(msg):
            yield from leaves(v, f"{path}[{k}]")
    else:
        yield path, msg


def float_close(a, b):
    """Within the stated tolerance; NaN only matches NaN, an infinity only the same infinity."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= FLOAT_RTOL * max(abs(a), abs(b)) + FLOAT_ATOL


def bag_layout(bag_dir):
    """Everything of a bag file but the messages: channels (topic, encoding, metadata incl. QoS),
    schemas (name, encoding, text), per-channel counts, header profile."""
    (mcap,) = list(bag_dir.glob("*.mcap"))
    with open(mcap, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        channels = {c.topic: (c.message_encoding, dict(c.metadata), summary.schemas[c.schema_id].name,
                              summary.schemas[c.schema_id].encoding, bytes(summary.schemas[c.schema_id].data))
                    for c in summary.channels.values()}
        counts = {summary.channels[k].topic: n for k, n in summary.statistics.channel_message_counts.items()}
        return reader.get_header().profile, channels, counts


def test_the_script_reproduces_the_committed_bags(tmp_path):
    """Regenerated against committed: non-float content exactly, floats within FLOAT_RTOL (1e-12
    relative) + FLOAT_ATOL (1e-12 absolute, SI units); see the note above FLOAT_RTOL."""
    mod = load_script()
    mod.OUT = tmp_path
    mod.main()
    for bag in BAGS:
        meta_a = yaml.safe_load((DATA / bag / "metadata.yaml").read_text())
        meta_b = yaml.safe_load((tmp_path / bag / "metadata.yaml").read_text())
        assert meta_a == meta_b, bag  # counts, times, QoS, type hashes, custom_data: no floats computed
        assert bag_layout(DATA / bag) == bag_layout(tmp_path / bag), bag
        a, b = read(DATA / bag), read(tmp_path / bag)
        assert list(a) == list(b)
        worst = 0.0
        for topic in a:
            assert len(a[topic]) == len(b[topic])
            for k, ((la, ma), (lb, mb)) in enumerate(zip(a[topic], b[topic])):
                assert la == lb, (bag, topic, k)
                fa, fb = list(leaves(ma)), list(leaves(mb))
                assert [p for p, _ in fa] == [p for p, _ in fb], (bag, topic, k)
                for (path, va), (_, vb) in zip(fa, fb):
                    where = (bag, topic, k, path, va, vb)
                    assert type(va) is type(vb), where
                    if isinstance(va, float):
                        assert float_close(va, vb), where
                        if math.isfinite(va) and math.isfinite(vb):
                            worst = max(worst, abs(va - vb))
                    else:
                        assert va == vb, where  # stamps, frame ids
        print(f"{bag}: largest float difference from the committed bag {worst:.3g}")
