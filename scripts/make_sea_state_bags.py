#!/usr/bin/env python3
"""Writes the sea-state test bags in tests/data/ (rosbag2 directories: one MCAP file with
zstd-compressed chunks plus metadata.yaml, version 9), with the `rosbags` writer.

Run with the test venv (scripts/setup_test_env.sh):   .venv/bin/python scripts/make_sea_state_bags.py
Deterministic: the same script gives the same message contents (fixed seed, no BLAS; see
the note above ramp()). Each bag < 1 MB.

Conventions (REP-103 / REP-105)
-------------------------------
- /platform/pose   geometry_msgs/msg/PoseStamped: header.frame_id "odom" (world-fixed, z up);
  the pose of the platform frame "base_link" (x forward, y to port, z up) in odom.
- /platform/twist  geometry_msgs/msg/TwistStamped: header.frame_id "base_link": linear and angular
  velocity of base_link relative to odom, EXPRESSED IN base_link (as nav_msgs/Odometry's twist).
- Motion: roll phi about base_link x and sway y along odom y, as an FPSO in beam seas; no heave,
  pitch, yaw or surge. Pose: position (0, y, 0), orientation q = (sin(phi/2), 0, 0, cos(phi/2)).
  Twist in base_link: angular (dphi/dt, 0, 0), linear R(phi)^T (0, dy/dt, 0)
  = (0, cos(phi) dy/dt, -sin(phi) dy/dt).
- The node's default tank mounting puts the tank section in the base_link y-z plane (athwartships),
  so roll about x tilts the section and sway moves it along its length.
- Time: header stamps from T0 (below); the bag's log time is the time the sample was "received",
  equal to the stamp here except where bag (c) injects bad stamps. Both topics at RATE_HZ.

Bags
----
(a) harmonic_roll:  phi = A r(t) sin(w t), A = 1 deg, w = 1.83 rad/s (the Molin tank's first in-phase
    internal mode); r(t) a half-cosine ramp over RAMP_S so the motion starts at rest. y = 0.
(b) jonswap_roll_sway: irregular beam sea, JONSWAP spectrum (Hs, Tp, gamma below, sigma 0.07/0.09,
    Goda's normalisation 1 - 0.287 ln gamma) sampled at N_COMP random frequencies in [W_MIN, W_MAX]
    (one per equal bin, uniform jitter, random phases, SEED); deep-water wave number k = w^2/g.
    Platform RAOs (simple, stated, not a real hull):
      roll  phi_i = k a_i * H_roll(w),   H_roll = 1/sqrt((1-r^2)^2 + (2 zeta r)^2), r = w/W_ROLL,
            phase lag atan2(2 zeta r, 1 - r^2), W_ROLL = 0.5 rad/s (12.6 s roll period), zeta = 0.1;
      sway  y_i = a_i * exp(-k D_SWAY), phase +90 deg (a wave particle's horizontal displacement),
            D_SWAY = 10 m (depth at which the hull "feels" the orbital motion).
    A ramp of RAMP_S at the start as in (a).
(c) bad_samples: the motion of (a), with these faults (t from the start, both topics unless said):
      2.0 s  NaN in pose position.y          2.5 s  NaN in twist angular.x
      3.0 s  +Inf in twist linear.y          4.0 s  zero quaternion (0, 0, 0, 0)
      4.5 s  non-unit quaternion (norm 1.5)  6.0 s  one stamp 0.1 s backwards
      7.0 s  one stamp duplicated (the same stamp sent twice)
      8.0-9.5 s  gap: nothing sent          12.0 s  stamps jump back 10 s (source restarted) and go on
      14.0 s  one twist sample with a 5 rad/s roll-rate spike (an acceleration far beyond bounds)
    The list is also stored in metadata.yaml custom_data["slosh.faults"].
"""

import json
import math
import pathlib
import shutil
import sys

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_typestore

# ---- parameters --------------------------------------------------------------------------------
OUT = pathlib.Path(__file__).resolve().parents[1] / "tests" / "data"
T0 = 1_800_000_000  # s, first stamp (2027-01-15 08:00 UTC); not 0, which ROS reads as "no time"
RATE_HZ = 50.0
RAMP_S = 2 * 2 * math.pi / 1.83  # two periods of the harmonic roll, ~6.9 s
G = 9.81

A_ROLL_DEG, W_ROLL_A = 1.0, 1.83  # (a)
DUR_A = 120.0  # s

HS, TP, GAMMA = 2.5, 7.0, 3.3  # (b) m, s, -
N_COMP, W_MIN, W_MAX, SEED = 200, 0.3, 3.0, 20261213
W_ROLL, ZETA_ROLL, D_SWAY = 0.5, 0.1, 10.0
DUR_B = 120.0

DUR_C = 20.0
MAX_BYTES = 1_000_000

POSE, TWIST = "/platform/pose", "/platform/twist"
STORE = get_typestore(Stores.ROS2_KILTED)
T = STORE.types
INF = QosTime(9_223_372_036, 854_775_807)
# what a typical driver offers: reliable, keep last 10
QOS = Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE, INF, INF,
          QosLiveliness.AUTOMATIC, INF, False)


# The arithmetic below is plain Python floats and the `math` module, one sample at a time, with
# each sum over the JONSWAP components taken by math.fsum (correctly rounded, so independent of
# the order of the terms). No BLAS: the matrix-vector products this used to take with numpy `@`
# go through OpenBLAS, whose kernel (chosen at run time per CPU) orders the sum differently, so
# the bag differed in the last bits from machine to machine. numpy is used only for the seeded
# random numbers (PCG64, bit-exact everywhere), np.linspace / np.arange (elementwise IEEE
# products and sums) and as the container. What can still differ between machines is libm's
# last bit in sin/cos/exp/pow (glibc picks FMA or non-FMA variants at run time), so
# tests/rclpy/test_sea_state_bags.py compares the regenerated floats with a stated tolerance and
# everything else exactly.


def ramp(t):
    if t >= RAMP_S:
        return 1.0
    return 0.5 * (1 - math.cos(math.pi * max(t, 0.0) / RAMP_S))


def dramp(t):
    if t >= RAMP_S:
        return 0.0
    return 0.5 * math.pi / RAMP_S * math.sin(math.pi * max(t, 0.0) / RAMP_S)


def harmonic(t):
    """(phi, dphi, y, dy) of bag (a)."""
    a = math.radians(A_ROLL_DEG)
    phi, dphi = [], []
    for tk in np.asarray(t, dtype=float).tolist():
        s, c = math.sin(W_ROLL_A * tk), math.cos(W_ROLL_A * tk)
        r, dr = ramp(tk), dramp(tk)
        phi.append(a * r * s)
        dphi.append(a * (dr * s + r * W_ROLL_A * c))
    z = np.zeros(len(phi))
    return np.array(phi), np.array(dphi), z, z


def jonswap(w):
    wp = 2 * math.pi / TP
    sigma = 0.07 if w <= wp else 0.09
    r = math.exp(-((w - wp) ** 2) / (2 * sigma**2 * wp**2))
    return ((1 - 0.287 * math.log(GAMMA)) * 5 / 16 * HS**2 * wp**4 * w**-5
            * math.exp(-1.25 * (wp / w) ** 4) * GAMMA**r)


def components():
    rng = np.random.default_rng(SEED)
    edges = np.linspace(W_MIN, W_MAX, N_COMP + 1).tolist()  # i * step + W_MIN, elementwise
    dw = edges[1] - edges[0]
    jitter = rng.uniform(0, 1, N_COMP).tolist()
    phases = rng.uniform(0, 2 * math.pi, N_COMP).tolist()
    cols = []
    for i in range(N_COMP):
        w = edges[i] + jitter[i] * dw
        amp = math.sqrt(2 * jonswap(w) * dw)
        k = w**2 / G
        rr = w / W_ROLL
        h_roll = 1 / math.sqrt((1 - rr**2) ** 2 + (2 * ZETA_ROLL * rr) ** 2)
        lag = math.atan2(2 * ZETA_ROLL * rr, 1 - rr**2)
        cols.append((w, amp, k * amp * h_roll, phases[i] - lag, amp * math.exp(-k * D_SWAY),
                     phases[i] + math.pi / 2))
    return tuple(np.array(c) for c in zip(*cols))


def irregular(t):
    """(phi, dphi, y, dy) of bag (b)."""
    w, _, ra, rp, sa, sp = (c.tolist() for c in components())
    rw = [a * wi for a, wi in zip(ra, w)]
    sw = [a * wi for a, wi in zip(sa, w)]
    fsum, sin, cos = math.fsum, math.sin, math.cos
    phi, dphi, y, dy = [], [], [], []
    for tk in np.asarray(t, dtype=float).tolist():
        tw = [tk * wi for wi in w]
        arg_r = [x + p for x, p in zip(tw, rp)]
        arg_s = [x + p for x, p in zip(tw, sp)]
        phi0 = fsum([a * sin(x) for a, x in zip(ra, arg_r)])
        dphi0 = fsum([a * cos(x) for a, x in zip(rw, arg_r)])
        y0 = fsum([a * sin(x) for a, x in zip(sa, arg_s)])
        dy0 = fsum([a * cos(x) for a, x in zip(sw, arg_s)])
        r, dr = ramp(tk), dramp(tk)
        phi.append(r * phi0)
        dphi.append(dr * phi0 + r * dphi0)
        y.append(r * y0)
        dy.append(dr * y0 + r * dy0)
    return np.array(phi), np.array(dphi), np.array(y), np.array(dy)


def stamp(sec_float):
    ns = int(round(sec_float * 1e9))
    return T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), ns


def pose_msg(st, y, q):
    Header, Pose = T["std_msgs/msg/Header"], T["geometry_msgs/msg/Pose"]
    return T["geometry_msgs/msg/PoseStamped"](
        header=Header(stamp=st, frame_id="odom"),
        pose=Pose(position=T["geometry_msgs/msg/Point"](x=0.0, y=float(y), z=0.0),
                  orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])))


def twist_msg(st, lin, ang):
    V = T["geometry_msgs/msg/Vector3"]
    return T["geometry_msgs/msg/TwistStamped"](
        header=T["std_msgs/msg/Header"](stamp=st, frame_id="base_link"),
        twist=T["geometry_msgs/msg/Twist"](linear=V(x=lin[0], y=lin[1], z=lin[2]),
                                           angular=V(x=ang[0], y=ang[1], z=ang[2])))


def samples(t, phi, dphi, y, dy):
    """Per sample: (t, pose fields, twist fields) in the stated conventions."""
    for k in range(len(t)):
        p = float(phi[k])
        q = (math.sin(p / 2), 0.0, 0.0, math.cos(p / 2))
        lin = (0.0, math.cos(p) * float(dy[k]), -math.sin(p) * float(dy[k]))
        ang = (float(dphi[k]), 0.0, 0.0)
        yield float(t[k]), float(y[k]), q, lin, ang


def write_bag(name, events, custom=None):
    """events: (log_time_ns, topic, message) in log-time order."""
    path = OUT / name
    if path.exists():
        shutil.rmtree(path)
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    for key, value in (custom or {}).items():
        writer.set_custom_data(key, value)
    with writer:
        conns = {
            POSE: writer.add_connection(POSE, "geometry_msgs/msg/PoseStamped", typestore=STORE,
                                        offered_qos_profiles=[QOS]),
            TWIST: writer.add_connection(TWIST, "geometry_msgs/msg/TwistStamped", typestore=STORE,
                                         offered_qos_profiles=[QOS]),
        }
        n = 0
        for log_ns, topic, msg in events:
            writer.write(conns[topic], log_ns, STORE.serialize_cdr(msg, type(msg).__msgtype__))
            n += 1
    size = sum(f.stat().st_size for f in path.iterdir())
    print(f"{name}: {n} messages, {size / 1e3:.0f} kB")
    if size >= MAX_BYTES:
        sys.exit(f"{name} is {size} bytes, over the {MAX_BYTES} limit: lower RATE_HZ or the duration")
    return size


def clean_events(t, motion):
    for tk, y, q, lin, ang in samples(t, *motion(t)):
        st, ns = stamp(T0 + tk)
        yield ns, POSE, pose_msg(st, y, q)
        yield ns, TWIST, twist_msg(st, lin, ang)


FAULTS = [
    (2.0, "pose", "NaN in position.y"),
    (2.5, "twist", "NaN in angular.x"),
    (3.0, "twist", "+Inf in linear.y"),
    (4.0, "pose", "zero quaternion"),
    (4.5, "pose", "non-unit quaternion (norm 1.5)"),
    (6.0, "both", "stamp 0.1 s backwards"),
    (7.0, "both", "stamp duplicated"),
    (8.0, "both", "gap until 9.5 s"),
    (12.0, "both", "stamps jump back 10 s and continue"),
    (14.0, "twist", "roll-rate spike 5 rad/s"),
]


def bad_events():
    dt = 1 / RATE_HZ
    t = np.arange(0, DUR_C + 1e-9, dt)
    at = lambda tk, t0: abs(tk - t0) < dt / 2  # noqa: E731
    prev_stamp = None
    for tk, y, q, lin, ang in samples(t, *harmonic(t)):
        if 8.0 - dt / 2 <= tk < 9.5 - dt / 2:
            continue  # the gap
        log_ns = int(round((T0 + tk) * 1e9))
        st_t = T0 + tk - (10.0 if tk >= 12.0 - dt / 2 else 0.0)
        if at(tk, 6.0):
            st_t = T0 + tk - 0.1 - dt
        if at(tk, 7.0) and prev_stamp is not None:
            st_t = prev_stamp
        st, _ = stamp(st_t)
        prev_stamp = st_t
        p_y, p_q, t_lin, t_ang = y, q, list(lin), list(ang)
        if at(tk, 2.0):
            p_y = float("nan")
        if at(tk, 2.5):
            t_ang[0] = float("nan")
        if at(tk, 3.0):
            t_lin[1] = float("inf")
        if at(tk, 4.0):
            p_q = (0.0, 0.0, 0.0, 0.0)
        if at(tk, 4.5):
            p_q = tuple(1.5 * c for c in q)
        if at(tk, 14.0):
            t_ang[0] = 5.0
        yield log_ns, POSE, pose_msg(st, p_y, p_q)
        yield log_ns, TWIST, twist_msg(st, tuple(t_lin), tuple(t_ang))


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    dt = 1 / RATE_HZ
    params = dict(t0_s=T0, rate_hz=RATE_HZ, ramp_s=RAMP_S, frames="odom -> base_link (twist in base_link)")
    write_bag("harmonic_roll", clean_events(np.arange(0, DUR_A + 1e-9, dt), harmonic),
              {"slosh.motion": json.dumps(dict(params, roll_amplitude_deg=A_ROLL_DEG,
                                               roll_frequency_rad_s=W_ROLL_A, duration_s=DUR_A))})
    w, amp, ra, _, sa, _ = components()
    hs_check = 4 * math.sqrt(np.sum(amp**2) / 2)
    print(f"jonswap: Hs of the components {hs_check:.2f} m (target {HS}), "
          f"significant roll {math.degrees(2 * math.sqrt(np.sum(ra**2) / 2)):.2f} deg, "
          f"significant sway {2 * math.sqrt(np.sum(sa**2) / 2):.2f} m")
    write_bag("jonswap_roll_sway", clean_events(np.arange(0, DUR_B + 1e-9, dt), irregular),
              {"slosh.motion": json.dumps(dict(params, hs_m=HS, tp_s=TP, gamma=GAMMA, seed=SEED,
                                               n_components=N_COMP, w_range_rad_s=[W_MIN, W_MAX],
                                               roll_natural_rad_s=W_ROLL, roll_damping=ZETA_ROLL,
                                               sway_decay_depth_m=D_SWAY, duration_s=DUR_B))})
    write_bag("bad_samples", bad_events(),
              {"slosh.motion": json.dumps(dict(params, roll_amplitude_deg=A_ROLL_DEG,
                                               roll_frequency_rad_s=W_ROLL_A, duration_s=DUR_C)),
               "slosh.faults": json.dumps([dict(t_s=a, topic=b, fault=c) for a, b, c in FAULTS])})


if __name__ == "__main__":
    main()
