//! Platform samples (pose, twist, odometry, IMU) → tank-frame kinematics (SPEC §3 "From
//! platform topics to tank motion"). Pure: no ROS types, no clocks; stamps (s) drive time.
//!
//! World frame: z up (REP-103), gravity (0, 0, −g). The tank frame is fixed in the platform
//! frame by `mount_xyz` / `mount_rpy` (tank origin and orientation in the platform frame).
//! The section is the tank's x–z plane; its normal is tank +y.
//!
//! Per accepted pose sample: velocities come from the matching twist (or odometry) when one
//! is within `twist_tolerance`, else from differencing poses; the tank origin's velocity is
//! v_P + ω × r; angular and linear accelerations are backward differences of those velocities
//! through a first-order causal low-pass at `cutoff_hz`; with a recent IMU sample the linear
//! acceleration is R f_b + g instead (f_b: specific force). Everything is rotated into the tank
//! frame and reduced to the plane; the out-of-plane parts are kept for diagnostics.

use crate::mps::Kinematics;
use std::collections::VecDeque;

type V3 = [f64; 3];
type M3 = [[f64; 3]; 3];

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn norm(a: V3) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}
fn mul(m: &M3, v: V3) -> V3 {
    [0, 1, 2].map(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}
fn mul_t(m: &M3, v: V3) -> V3 {
    [0, 1, 2].map(|i| m[0][i] * v[0] + m[1][i] * v[1] + m[2][i] * v[2])
}
fn matmul(a: &M3, b: &M3) -> M3 {
    let mut o = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            o[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    o
}

/// Rotation matrix of a unit quaternion (x, y, z, w).
pub fn quat_to_matrix(q: [f64; 4]) -> M3 {
    let [x, y, z, w] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// Rotation of fixed-axis roll, pitch, yaw (rad), R = Rz(yaw) Ry(pitch) Rx(roll) as in ROS.
pub fn rpy_to_matrix(rpy: V3) -> M3 {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

/// Quaternion (x, y, z, w) of fixed-axis roll, pitch, yaw.
pub fn rpy_to_quat(rpy: V3) -> [f64; 4] {
    let (sr, cr) = (0.5 * rpy[0]).sin_cos();
    let (sp, cp) = (0.5 * rpy[1]).sin_cos();
    let (sy, cy) = (0.5 * rpy[2]).sin_cos();
    [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]
}

/// Body-frame rotation vector taking q0 to q1 (q1 = q0 ⊗ exp(v/2)).
fn rotation_between(q0: [f64; 4], q1: [f64; 4]) -> V3 {
    // conj(q0) ⊗ q1
    let [ax, ay, az, aw] = [-q0[0], -q0[1], -q0[2], q0[3]];
    let [bx, by, bz, bw] = q1;
    let mut d = [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ];
    if d[3] < 0.0 {
        d = d.map(|v| -v); // shortest way round
    }
    let s = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if s < 1e-15 {
        return [2.0 * d[0], 2.0 * d[1], 2.0 * d[2]];
    }
    let angle = 2.0 * s.atan2(d[3]);
    [d[0] / s * angle, d[1] / s * angle, d[2] / s * angle]
}

/// Settings of the platform coupling (node parameters `mount.*` and `input.*`).
#[derive(Clone, Debug, PartialEq)]
pub struct PlatformConfig {
    /// m, tank-frame origin in the platform frame.
    pub mount_xyz: V3,
    /// rad, tank-frame orientation in the platform frame (fixed-axis roll, pitch, yaw).
    pub mount_rpy: V3,
    /// m/s²
    pub gravity: f64,
    /// Hz, cutoff of the first-order low-pass on differentiated accelerations; 0 = none.
    pub cutoff_hz: f64,
    /// Twist (TwistStamped) is expressed in the platform (body) frame; false = world frame.
    /// Odometry twist is always body (nav_msgs convention).
    pub twist_in_body: bool,
    /// s, a twist (or IMU) sample is used with a pose when their stamps differ by at most this.
    pub twist_tolerance: f64,
    /// m/s², s⁻²: accelerations beyond these are clamped to them.
    pub max_linear_acceleration: f64,
    pub max_angular_acceleration: f64,
    /// s, a larger gap between pose stamps clears the history and resets the solver.
    pub max_gap: f64,
    /// s, a stamp further back than this is a restart (bag replay): history cleared, solver
    /// reset; smaller steps back are rejected.
    pub restart_threshold: f64,
    /// Samples kept at most for interpolation; the user drops older ones with
    /// [`PlatformMotion::prune_before`] as the solver advances (a lagging solver keeps its inputs).
    pub max_samples: usize,
}

impl Default for PlatformConfig {
    fn default() -> Self {
        Self {
            mount_xyz: [0.0; 3],
            mount_rpy: [0.0; 3],
            gravity: 9.81,
            cutoff_hz: 5.0,
            twist_in_body: true,
            twist_tolerance: 0.02,
            max_linear_acceleration: 50.0,
            max_angular_acceleration: 50.0,
            max_gap: 1.0,
            restart_threshold: 1.0,
            max_samples: 200_000,
        }
    }
}

/// One platform sample. Quaternions are (x, y, z, w); twist and IMU vectors per their frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sample {
    Pose {
        t: f64,
        p: V3,
        q: [f64; 4],
    },
    /// linear velocity of the platform origin and angular velocity
    Twist {
        t: f64,
        v: V3,
        w: V3,
    },
    /// nav_msgs/Odometry: pose in the world, twist in the body frame
    Odometry {
        t: f64,
        p: V3,
        q: [f64; 4],
        v: V3,
        w: V3,
    },
    /// specific force f = a − g in the body (platform) frame, m/s²
    Imu {
        t: f64,
        f: V3,
    },
}

impl Sample {
    pub fn time(&self) -> f64 {
        match *self {
            Sample::Pose { t, .. } | Sample::Twist { t, .. } | Sample::Odometry { t, .. } | Sample::Imu { t, .. } => t,
        }
    }
}

/// What happened to a sample that was not simply accepted.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// dropped; the reason says why
    Rejected(String),
    /// used with an acceleration limited to its bound
    Clamped(String),
    /// history cleared: the solver must restart from rest at the new time
    Reset(String),
}

impl Event {
    pub fn reason(&self) -> &str {
        match self {
            Event::Rejected(r) | Event::Clamped(r) | Event::Reset(r) => r,
        }
    }
}

/// Out-of-plane magnitudes in the tank frame (dropped by the 2-D section): gravity and
/// origin acceleration along tank y (m/s²), angular velocity and acceleration about tank x
/// and z (rad/s, rad/s²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OutOfPlane {
    pub gravity: f64,
    pub acceleration: f64,
    pub omega: f64,
    pub alpha: f64,
}

#[derive(Clone, Copy, Debug)]
struct KinSample {
    t: f64,
    kin: Kinematics,
    oop: OutOfPlane,
}

#[derive(Clone, Copy, Debug)]
struct PoseState {
    t: f64,
    p: V3,
    q: [f64; 4],
    /// world velocity of the tank origin and world angular velocity
    v_tank: V3,
    omega: V3,
    /// filtered world accelerations
    a: V3,
    alpha: V3,
}

/// Platform samples → tank kinematics at any time up to the newest sample.
#[derive(Clone, Debug)]
pub struct PlatformMotion {
    pub cfg: PlatformConfig,
    r_pt: M3,
    history: VecDeque<KinSample>,
    last: Option<PoseState>,
    twist: Option<(f64, V3, V3, bool)>,
    imu: Option<(f64, V3)>,
    /// accepted pose samples since the start
    pub accepted: u64,
    /// pose samples that used an IMU acceleration
    pub imu_used: u64,
}

impl PlatformMotion {
    pub fn new(cfg: PlatformConfig) -> Self {
        Self {
            r_pt: rpy_to_matrix(cfg.mount_rpy),
            cfg,
            history: VecDeque::new(),
            last: None,
            twist: None,
            imu: None,
            accepted: 0,
            imu_used: 0,
        }
    }

    /// Changes the live settings (cutoff and bounds); the mount is fixed.
    pub fn set_filter(&mut self, cutoff_hz: f64, max_linear: f64, max_angular: f64) {
        self.cfg.cutoff_hz = cutoff_hz;
        self.cfg.max_linear_acceleration = max_linear;
        self.cfg.max_angular_acceleration = max_angular;
    }

    /// Forgets everything (after a reset the next pose starts from rest).
    pub fn clear(&mut self) {
        self.history.clear();
        self.last = None;
        self.twist = None;
        self.imu = None;
    }

    /// Drops samples no longer needed to interpolate at times ≥ t (keeps one before t). A
    /// history that has drained to a quarter of its capacity gives the rest back: a 5 s burst
    /// of poses at 10 kHz grew it to 16 384 samples (2.7 MB), held for the rest of the run
    /// (soak, 2026-12-18).
    pub fn prune_before(&mut self, t: f64) {
        while self.history.len() > 2 && self.history[1].t <= t {
            self.history.pop_front();
        }
        if self.history.capacity() > 4 * self.history.len().max(256) {
            self.history.shrink_to(2 * self.history.len().max(256));
        }
    }

    pub fn newest_time(&self) -> Option<f64> {
        self.history.back().map(|k| k.t)
    }
    pub fn oldest_time(&self) -> Option<f64> {
        self.history.front().map(|k| k.t)
    }

    /// Takes one sample; returns what was not plainly accepted.
    pub fn push(&mut self, s: Sample) -> Vec<Event> {
        let mut ev = vec![];
        let finite = |a: &[f64]| a.iter().all(|v| v.is_finite());
        match s {
            Sample::Twist { t, v, w } => {
                if !finite(&[t]) || !finite(&v) || !finite(&w) {
                    ev.push(Event::Rejected(format!("twist at t={t}: non-finite value")));
                } else if self.twist.is_some_and(|tw| t < tw.0) {
                    ev.push(Event::Rejected(format!(
                        "twist at t={t}: stamp before the previous twist"
                    )));
                } else {
                    self.twist = Some((t, v, w, self.cfg.twist_in_body));
                }
            }
            Sample::Imu { t, f } => {
                if !finite(&[t]) || !finite(&f) {
                    ev.push(Event::Rejected(format!("imu at t={t}: non-finite value")));
                } else if norm(f) > self.cfg.max_linear_acceleration + self.cfg.gravity {
                    ev.push(Event::Rejected(format!(
                        "imu at t={t}: specific force {:.3} m/s² beyond the bound {} + g",
                        norm(f),
                        self.cfg.max_linear_acceleration
                    )));
                } else {
                    self.imu = Some((t, f));
                }
            }
            Sample::Odometry { t, p, q, v, w } => {
                if !finite(&v) || !finite(&w) {
                    ev.push(Event::Rejected(format!(
                        "pose at t={t}: NaN or Inf in the odometry twist"
                    )));
                } else {
                    // the pose pairs with its own twist; a rejected sample keeps neither
                    let old = self.twist.replace((t, v, w, true));
                    let pose = self.push_pose(t, p, q);
                    if pose.iter().any(|e| matches!(e, Event::Rejected(_))) {
                        self.twist = old;
                    }
                    ev.extend(pose);
                }
            }
            Sample::Pose { t, p, q } => ev.extend(self.push_pose(t, p, q)),
        }
        ev
    }

    fn push_pose(&mut self, t: f64, p: V3, q: [f64; 4]) -> Vec<Event> {
        let mut ev = vec![];
        if !t.is_finite() || !p.iter().chain(q.iter()).all(|v| v.is_finite()) {
            return vec![Event::Rejected(format!(
                "pose at t={t}: NaN or Inf in stamp, position or orientation"
            ))];
        }
        let qn = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
        if qn < 1e-9 {
            return vec![Event::Rejected(format!("pose at t={t}: zero quaternion"))];
        }
        if (qn - 1.0).abs() > 1e-2 {
            return vec![Event::Rejected(format!(
                "pose at t={t}: non-unit quaternion (|q| = {qn:.4})"
            ))];
        }
        let q = q.map(|v| v / qn);
        // a reset clears the history (below, once the pose is known to be taken)
        let mut reset = false;
        if let Some(last) = self.last {
            let dt = t - last.t;
            if dt == 0.0 {
                return vec![Event::Rejected(format!("pose at t={t}: duplicated stamp"))];
            }
            if dt < 0.0 {
                if -dt > self.cfg.restart_threshold {
                    reset = true;
                    ev.push(Event::Reset(format!(
                        "time jumped back by {:.3} s (restarted bag?): history cleared, solver reset to rest",
                        -dt
                    )));
                } else {
                    return vec![Event::Rejected(format!(
                        "pose at t={t}: stamp {:.4} s behind the previous one",
                        -dt
                    ))];
                }
            } else if dt > self.cfg.max_gap {
                reset = true;
                ev.push(Event::Reset(format!(
                    "gap of {dt:.3} s between poses (> input.max_gap {} s): history cleared, solver reset to rest",
                    self.cfg.max_gap
                )));
            }
        }
        let (last, twist, imu) = if reset {
            (None, None, None)
        } else {
            (self.last, self.twist, self.imu)
        };
        let r_wp = quat_to_matrix(q);
        let r_w = mul(&r_wp, self.cfg.mount_xyz);
        let twist = twist.filter(|tw| (tw.0 - t).abs() <= self.cfg.twist_tolerance);
        let (v_p, omega) = match (twist, last) {
            (Some((_, v, w, body)), _) => {
                if body {
                    (mul(&r_wp, v), mul(&r_wp, w))
                } else {
                    (v, w)
                }
            }
            (None, Some(last)) => {
                let dt = t - last.t;
                let wb = scale(rotation_between(last.q, q), 1.0 / dt);
                (scale(sub(p, last.p), 1.0 / dt), mul(&r_wp, wb))
            }
            (None, None) => ([0.0; 3], [0.0; 3]),
        };
        let v_tank = add(v_p, cross(omega, r_w));
        let (mut a, mut alpha) = match last {
            Some(last) => {
                let dt = t - last.t;
                let k = if self.cfg.cutoff_hz > 0.0 {
                    1.0 - (-2.0 * std::f64::consts::PI * self.cfg.cutoff_hz * dt).exp()
                } else {
                    1.0
                };
                let a_raw = scale(sub(v_tank, last.v_tank), 1.0 / dt);
                let al_raw = scale(sub(omega, last.omega), 1.0 / dt);
                (
                    add(last.a, scale(sub(a_raw, last.a), k)),
                    add(last.alpha, scale(sub(al_raw, last.alpha), k)),
                )
            }
            None => ([0.0; 3], [0.0; 3]),
        };
        let g_w = [0.0, 0.0, -self.cfg.gravity];
        // the measured specific force replaces the differentiated acceleration (IMU at the
        // platform origin; the tank origin adds the rigid-body terms)
        let imu = imu.filter(|im| (im.0 - t).abs() <= self.cfg.twist_tolerance.max(0.05));
        let mut a_used = match imu {
            Some((_, f)) => {
                let a_p = add(mul(&r_wp, f), g_w);
                add(add(a_p, cross(alpha, r_w)), cross(omega, cross(omega, r_w)))
            }
            None => a,
        };
        // values beyond f64's range (a huge position differenced, a huge twist) would reach the
        // solver as NaN (an infinite acceleration "clamped" by inf × 0): the pose is dropped.
        // A finite norm also keeps the squares (the centripetal terms) finite.
        if ![v_tank, omega, a, alpha, a_used].iter().all(|v| norm(*v).is_finite()) {
            return vec![Event::Rejected(format!(
                "pose at t={t}: velocity or acceleration beyond the range of f64 (a huge position, twist or IMU value)"
            ))];
        }
        if reset {
            self.clear();
        }
        self.imu_used += imu.is_some() as u64;
        let na = norm(a_used);
        if na > self.cfg.max_linear_acceleration {
            ev.push(Event::Clamped(format!(
                "pose at t={t}: tank acceleration {na:.2} m/s² clamped to input.max_linear_acceleration {}",
                self.cfg.max_linear_acceleration
            )));
            a_used = scale(a_used, self.cfg.max_linear_acceleration / na);
            a = scale(a, (self.cfg.max_linear_acceleration / norm(a).max(1e-300)).min(1.0));
        }
        let nal = norm(alpha);
        if nal > self.cfg.max_angular_acceleration {
            ev.push(Event::Clamped(format!(
                "pose at t={t}: angular acceleration {nal:.2} rad/s² clamped to input.max_angular_acceleration {}",
                self.cfg.max_angular_acceleration
            )));
            alpha = scale(alpha, self.cfg.max_angular_acceleration / nal);
        }
        let r_wt = matmul(&r_wp, &self.r_pt);
        let (g_t, a_t, w_t, al_t) = (
            mul_t(&r_wt, g_w),
            mul_t(&r_wt, a_used),
            mul_t(&r_wt, omega),
            mul_t(&r_wt, alpha),
        );
        let kin = Kinematics {
            g: [g_t[0], g_t[2]],
            a_o: [a_t[0], a_t[2]],
            omega: w_t[1],
            alpha: al_t[1],
        };
        let oop = OutOfPlane {
            gravity: g_t[1].abs(),
            acceleration: a_t[1].abs(),
            omega: w_t[0].hypot(w_t[2]),
            alpha: al_t[0].hypot(al_t[2]),
        };
        self.last = Some(PoseState {
            t,
            p,
            q,
            v_tank,
            omega,
            a,
            alpha,
        });
        self.history.push_back(KinSample { t, kin, oop });
        while self.history.len() > self.cfg.max_samples.max(2) {
            self.history.pop_front();
        }
        self.accepted += 1;
        ev
    }

    fn bracket(&self, t: f64) -> Option<(usize, usize, f64)> {
        let n = self.history.len();
        if n == 0 {
            return None;
        }
        if t <= self.history[0].t {
            return Some((0, 0, 0.0));
        }
        if t >= self.history[n - 1].t {
            return Some((n - 1, n - 1, 0.0));
        }
        let k = self.history.partition_point(|s| s.t <= t) - 1;
        let (a, b) = (&self.history[k], &self.history[k + 1]);
        Some((k, k + 1, (t - a.t) / (b.t - a.t)))
    }

    /// Tank-frame kinematics at stamp t, linear between samples, held outside them; gravity
    /// only (upright, at rest) before any sample.
    pub fn kinematics_at(&self, t: f64) -> Kinematics {
        let Some((i, j, s)) = self.bracket(t) else {
            return Kinematics {
                g: [0.0, -self.cfg.gravity],
                ..Default::default()
            };
        };
        let (a, b) = (&self.history[i].kin, &self.history[j].kin);
        let l = |x: f64, y: f64| x + s * (y - x);
        Kinematics {
            g: [l(a.g[0], b.g[0]), l(a.g[1], b.g[1])],
            a_o: [l(a.a_o[0], b.a_o[0]), l(a.a_o[1], b.a_o[1])],
            omega: l(a.omega, b.omega),
            alpha: l(a.alpha, b.alpha),
        }
    }

    /// Out-of-plane magnitudes at stamp t (nearest earlier sample).
    pub fn out_of_plane_at(&self, t: f64) -> OutOfPlane {
        self.bracket(t).map(|(i, _, _)| self.history[i].oop).unwrap_or_default()
    }
}

#[cfg(test)]
#[path = "platform_tests.rs"]
mod tests;

#[cfg(test)]
#[path = "platform_proptests.rs"]
pub(crate) mod proptests;
