//! Tank motion → tank-frame body force (SPEC §3).
//!
//! A motion is the world pose of the tank origin, X(t), Z(t), and the rotation Θ(t) about the
//! section normal +y (REP-103 right-handed: a positive Θ turns +z toward +x). World position
//! of a tank point r is `O + R(Θ) r` with `R = [[cos, sin], [−sin, cos]]` acting on (x, z).
//! The solver needs, in the tank frame: gravity Rᵀg, the origin's acceleration Rᵀ Ö, ω = Θ̇,
//! α = Θ̈ ([`Kinematics`]); the five terms of `f` are assembled by
//! [`Kinematics::force`].

pub mod platform;

use crate::config::{HarmonicConfig, MotionConfig};
use crate::mps::Kinematics;

/// World pose of the tank: origin position (m) and rotation about +y (rad).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    pub x: f64,
    pub z: f64,
    pub theta: f64,
}

/// A source of tank kinematics.
pub trait Motion: Send + Sync {
    fn pose(&self, t: f64) -> Pose;
    /// Tank-frame kinematics at t. The default differentiates `pose` numerically (central
    /// differences, step 1e-4 s: truncation error ~1e-9 relative for sea-state frequencies).
    fn kinematics(&self, t: f64) -> Kinematics {
        let h = 1e-4;
        let (pm, p0, pp) = (self.pose(t - h), self.pose(t), self.pose(t + h));
        let acc = |a: f64, b: f64, c: f64| (a - 2.0 * b + c) / (h * h);
        let (ax, az) = (acc(pm.x, p0.x, pp.x), acc(pm.z, p0.z, pp.z));
        let omega = (pp.theta - pm.theta) / (2.0 * h);
        let alpha = acc(pm.theta, p0.theta, pp.theta);
        let g = self.gravity();
        let (s, c) = p0.theta.sin_cos();
        // Rᵀ v = (c vx − s vz, s vx + c vz)
        let rt = |vx: f64, vz: f64| [c * vx - s * vz, s * vx + c * vz];
        Kinematics {
            g: rt(0.0, -g),
            a_o: rt(ax, az),
            omega,
            alpha,
        }
    }
    /// m/s²
    fn gravity(&self) -> f64;
}

/// Smooth fade-in 0 → 1 over `ramp` seconds (C¹ smoothstep); 1 when ramp = 0.
fn ramp_factor(t: f64, ramp: f64) -> f64 {
    if ramp <= 0.0 || t >= ramp {
        return 1.0;
    }
    if t <= 0.0 {
        return 0.0;
    }
    let s = t / ramp;
    s * s * (3.0 - 2.0 * s)
}

fn harmonic(h: &HarmonicConfig, t: f64) -> f64 {
    h.amplitude * (h.frequency * t + h.phase_deg.to_radians()).sin()
}

/// Prescribed motion: constant tilt + harmonic roll about a pivot + sway + heave.
#[derive(Clone, Debug, PartialEq)]
pub struct Prescribed {
    pub cfg: MotionConfig,
}

impl Motion for Prescribed {
    fn pose(&self, t: f64) -> Pose {
        let c = &self.cfg;
        let r = ramp_factor(t, c.ramp_time);
        let theta = c.tilt_deg.to_radians() + r * harmonic(&c.roll, t).to_radians();
        // the pivot is fixed in the world at its rest position (pivot_x, pivot_z)
        let (s, co) = theta.sin_cos();
        let (px, pz) = (c.pivot_x, c.pivot_z);
        let rx = co * px + s * pz;
        let rz = -s * px + co * pz;
        Pose {
            x: px - rx + r * harmonic(&c.sway, t),
            z: pz - rz + r * harmonic(&c.heave, t),
            theta,
        }
    }
    fn gravity(&self) -> f64 {
        self.cfg.gravity
    }
}

/// A motion table (t, x, z, θ), interpolated by cubic Hermite segments with Catmull-Rom
/// slopes (C¹, so accelerations are piecewise linear); held constant outside its range.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    pub t: Vec<f64>,
    pub pose: Vec<Pose>,
    pub gravity: f64,
}

impl Table {
    /// Reads `t,x,z,theta` CSV (a header line and `#` comments are skipped).
    pub fn from_csv(text: &str, gravity: f64) -> Result<Self, String> {
        let mut t = vec![];
        let mut pose = vec![];
        for (ln, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let f: Result<Vec<f64>, _> = line.split(',').map(|s| s.trim().parse::<f64>()).collect();
            match f {
                Ok(v) if v.len() == 4 && v.iter().all(|x| x.is_finite()) => {
                    if let Some(&last) = t.last() {
                        if v[0] <= last {
                            return Err(format!("line {}: time {} is not after {}", ln + 1, v[0], last));
                        }
                    }
                    t.push(v[0]);
                    pose.push(Pose {
                        x: v[1],
                        z: v[2],
                        theta: v[3],
                    });
                }
                Ok(v) => {
                    return Err(format!(
                        "line {}: expected 4 finite numbers t,x,z,theta, got {}",
                        ln + 1,
                        v.len()
                    ))
                }
                Err(_) if t.is_empty() && pose.is_empty() => continue, // header
                Err(e) => return Err(format!("line {}: {e}", ln + 1)),
            }
        }
        if t.len() < 2 {
            return Err("a motion table needs at least two rows".into());
        }
        Ok(Self { t, pose, gravity })
    }

    fn slope(&self, k: usize, f: impl Fn(&Pose) -> f64) -> f64 {
        let n = self.t.len();
        let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
        (f(&self.pose[b]) - f(&self.pose[a])) / (self.t[b] - self.t[a])
    }
}

impl Motion for Table {
    fn pose(&self, t: f64) -> Pose {
        let n = self.t.len();
        if t <= self.t[0] {
            return self.pose[0];
        }
        if t >= self.t[n - 1] {
            return self.pose[n - 1];
        }
        let k = self.t.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.t[k], self.t[k + 1]);
        let h = t1 - t0;
        let s = (t - t0) / h;
        let (h00, h10, h01, h11) = (
            2.0 * s * s * s - 3.0 * s * s + 1.0,
            s * s * s - 2.0 * s * s + s,
            -2.0 * s * s * s + 3.0 * s * s,
            s * s * s - s * s,
        );
        let interp = |f: &dyn Fn(&Pose) -> f64| {
            h00 * f(&self.pose[k])
                + h10 * h * self.slope(k, f)
                + h01 * f(&self.pose[k + 1])
                + h11 * h * self.slope(k + 1, f)
        };
        Pose {
            x: interp(&|p| p.x),
            z: interp(&|p| p.z),
            theta: interp(&|p| p.theta),
        }
    }
    fn gravity(&self) -> f64 {
        self.gravity
    }
}

/// Builds the configured motion (the table wins when one is given).
pub fn from_config(cfg: &MotionConfig) -> Result<Box<dyn Motion>, String> {
    if cfg.table.is_empty() {
        Ok(Box::new(Prescribed { cfg: cfg.clone() }))
    } else {
        let text = std::fs::read_to_string(&cfg.table).map_err(|e| format!("motion.table `{}`: {e}", cfg.table))?;
        Ok(Box::new(
            Table::from_csv(&text, cfg.gravity).map_err(|e| format!("motion.table `{}`: {e}", cfg.table))?,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roll_cfg(amp_deg: f64, w: f64, px: f64, pz: f64) -> MotionConfig {
        MotionConfig {
            roll: HarmonicConfig {
                amplitude: amp_deg,
                frequency: w,
                phase_deg: 0.0,
            },
            pivot_x: px,
            pivot_z: pz,
            ..Default::default()
        }
    }

    #[test]
    fn static_tilt_rotates_gravity() {
        let m = Prescribed {
            cfg: MotionConfig {
                tilt_deg: 4.0,
                ..Default::default()
            },
        };
        let k = m.kinematics(1.0);
        let th = 4f64.to_radians();
        assert!((k.g[0] - 9.81 * th.sin()).abs() < 1e-12 && (k.g[1] + 9.81 * th.cos()).abs() < 1e-12);
        assert!(k.a_o[0].abs() < 1e-6 && k.a_o[1].abs() < 1e-6 && k.omega.abs() < 1e-9 && k.alpha.abs() < 1e-6);
    }

    /// Pure roll about a pivot: a tank point at the pivot feels only gravity; elsewhere the
    /// Euler and centripetal terms are those of a rotation about the pivot.
    #[test]
    fn roll_about_pivot_gives_tilt_euler_and_centripetal_terms() {
        let (amp, w) = (5.0, 1.3);
        let (px, pz) = (0.54, 0.3);
        let m = Prescribed {
            cfg: roll_cfg(amp, w, px, pz),
        };
        let a = amp.to_radians();
        for &t in &[0.0, 0.4, 1.7, 3.1] {
            let k = m.kinematics(t);
            let th = a * (w * t).sin();
            let om = a * w * (w * t).cos();
            let al = -a * w * w * (w * t).sin();
            assert!((k.omega - om).abs() < 1e-8 && (k.alpha - al).abs() < 1e-5, "{t}");
            assert!((k.g[0] - 9.81 * th.sin()).abs() < 1e-10);
            // at the pivot: f = Rᵀg exactly (its world position is fixed)
            let f = k.force(px, pz, 0.0, 0.0);
            assert!(
                (f[0] - k.g[0]).abs() < 1e-5 && (f[1] - k.g[1]).abs() < 1e-5,
                "{f:?} {:?}",
                k.g
            );
            // one metre above the pivot: Euler −α×r gives −α·dz in x, centripetal +ω²·dz in z
            let f = k.force(px, pz + 1.0, 0.0, 0.0);
            assert!((f[0] - (k.g[0] - al)).abs() < 1e-5 && (f[1] - (k.g[1] + om * om)).abs() < 1e-5);
            // Coriolis on a particle moving along x at 1 m/s: +2ω in z
            let f2 = k.force(px, pz, 1.0, 0.0);
            assert!((f2[1] - f[1] + om * om - 2.0 * om).abs() < 1e-5);
        }
    }

    #[test]
    fn sway_gives_minus_origin_acceleration() {
        let cfg = MotionConfig {
            sway: HarmonicConfig {
                amplitude: 0.01,
                frequency: 3.62,
                phase_deg: 0.0,
            },
            ..Default::default()
        };
        let m = Prescribed { cfg };
        for &t in &[0.1, 0.9, 2.2] {
            let k = m.kinematics(t);
            let ax = -0.01 * 3.62f64.powi(2) * (3.62 * t).sin();
            let f = k.force(0.3, 0.2, 0.0, 0.0);
            assert!((f[0] + ax).abs() < 1e-6 && (f[1] + 9.81).abs() < 1e-6, "{f:?}");
        }
    }

    #[test]
    fn table_reproduces_smooth_motion() {
        let mut csv = String::from("t,x,z,theta\n");
        for k in 0..=2000 {
            let t = k as f64 * 0.005;
            csv += &format!("{t},{},{},{}\n", 0.01 * (2.0 * t).sin(), 0.0, 0.02 * (1.5 * t).sin());
        }
        let tab = Table::from_csv(&csv, 9.81).unwrap();
        let k = tab.kinematics(3.3);
        assert!((k.omega - 0.03 * (1.5 * 3.3f64).cos()).abs() < 1e-6);
        let th = 0.02 * (1.5 * 3.3f64).sin();
        let ax = -0.04 * (2.0 * 3.3f64).sin();
        assert!((k.a_o[0] - th.cos() * ax).abs() < 2e-4, "{} {}", k.a_o[0], ax);
        assert!(Table::from_csv("t,x,z,theta\n0,0,0,0\n0,1,1,1\n", 9.81).is_err());
    }
}
