"""Reference loads and rotations for the node tests (test_node.py): hydrostatics of liquid that
moves rigidly with its tank, and the linear sloshing numbers that say how far "slow" motion is
from quasi-static. Plain functions of the case's numbers; no ROS.

Tank frame: x along the tank from its left wall, z up from its bottom, rotation θ about +y
(a positive θ turns +z toward +x, README "The ROS 2 node"); loads are what the liquid exerts on
the tank, per the breadth given in the mass.
"""

import math


def quat_mul(a, b):
    """Hamilton product of (x, y, z, w) quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def rotate_t(q, v):
    """Rᵀ v for the rotation of the unit quaternion q (x, y, z, w): world → body."""
    x, y, z, w = q
    r = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    return tuple(sum(r[i][k] * v[i] for i in range(3)) for k in range(3))


def first_mode(length, depth, g):
    """(ω1 in rad/s, m1/M) of the first sloshing mode of one layer in a rectangular tank (linear
    potential flow): ω1² = g k tanh(k h), k = π/L, and the mode's share of the liquid mass in
    the equivalent mechanical model, 8 tanh(k h) / (π² k h)."""
    k = math.pi / length
    return math.sqrt(g * k * math.tanh(k * depth)), 8 * math.tanh(k * depth) / (math.pi**2 * k * depth)


def quasi_static_excess(w, length, depth, g):
    """The relative excess of the horizontal load over −M a for harmonic sway at ω well below
    the first mode (steady state, first mode only): (m1/M) r² / (1 − r²), r = ω/ω1."""
    w1, share = first_mode(length, depth, g)
    r2 = (w / w1) ** 2
    return share * r2 / (1 - r2)


def quasi_static_roll_loads(t, amp, w, pivot, length, depth, mass, g):
    """(Fx, Fz) for the roll θ(t) = amp cos(w t) about the fixed pivot (tank-frame x, z): the
    liquid moving rigidly with the tank, M times the body force at its centroid r_c (the body
    force of a rigid motion is affine in r, so Σ m f = M f(r_c)): Rᵀg − Rᵀ r̈_c with r_c's world
    position p + R(θ)(r_c − p), i.e. (g sin θ, −g cos θ) − α (d_z, −d_x) + ω² d, d = r_c − p;
    r_c of the layer's surface tilted by θ (the trapezoid's centroid)."""
    th, om = amp * math.cos(w * t), -amp * w * math.sin(w * t)
    al = -w**2 * th
    s = math.tan(th)
    d = (length / 2 + s * length**2 / (12 * depth) - pivot[0], depth / 2 + s**2 * length**2 / (24 * depth) - pivot[1])
    return (mass * (g * math.sin(th) - al * d[1] + om**2 * d[0]),
            mass * (-g * math.cos(th) + al * d[0] + om**2 * d[1]))
