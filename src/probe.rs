//! Reduced outputs of the particle state (SPEC §5): interface elevations at wave probes,
//! sloshing loads (momentum balance, and integrated wall pressure as a cross-check),
//! energy per layer.

use crate::mps::kernel::gauss;
use crate::mps::{Kinematics, Solver, StepStats};

/// Elevation (m above the tank bottom) of each interface at probe position `xp`: where the
/// Gaussian-smoothed colour of the two adjacent phases (Eq. 12 kernel, radius r_s) crosses
/// 0.5 along the vertical, scanning down from the top. For the free surface the colour is
/// the liquid fraction l0² Σ G. Particles near the side walls are mirrored so the strip is
/// complete there. `None` where no crossing is found.
pub fn elevations(s: &Solver, xp: f64) -> Vec<Option<f64>> {
    let p = &s.particles;
    let rs = s.consts.rs;
    let l0 = s.params.dx;
    let g = &s.geom;
    // particles (and side-wall mirrors) in the strip |x − xp| < r_s
    let mut strip: Vec<(f64, f64, u8)> = vec![];
    for i in 0..p.len() {
        let mut add = |x: f64| {
            if (x - xp).abs() < rs {
                strip.push((x, p.z[i], p.phase[i]));
            }
        };
        add(p.x[i]);
        if g.periodic_x {
            add(p.x[i] - g.length);
            add(p.x[i] + g.length);
        } else {
            add(-p.x[i]);
            add(2.0 * g.length - p.x[i]);
        }
    }
    let nphase = s.phases.len();
    let dz = 0.25 * l0;
    let nz = (g.height / dz).ceil() as usize + 1;
    // per sample height: Σ G over all liquid, and per phase
    let mut tot = vec![0.0; nz];
    let mut per = vec![vec![0.0; nz]; nphase];
    for &(x, z, ph) in &strip {
        let k0 = (((z - rs) / dz).floor().max(0.0)) as usize;
        let k1 = (((z + rs) / dz).ceil() as usize).min(nz - 1);
        for k in k0..=k1 {
            let zk = k as f64 * dz;
            let w = gauss((x - xp).powi(2) + (zk - z).powi(2), rs);
            tot[k] += w;
            per[ph as usize][k] += w;
        }
    }
    let crossing = |c: &dyn Fn(usize) -> Option<f64>| -> Option<f64> {
        // scanning down from the top, first sample where the colour reaches 0.5
        let mut prev: Option<(f64, f64)> = None;
        for k in (0..nz).rev() {
            let Some(v) = c(k) else {
                prev = None;
                continue;
            };
            let zk = k as f64 * dz;
            if v >= 0.5 {
                return Some(match prev {
                    Some((zp, vp)) if vp < 0.5 => zk + (zp - zk) * (v - 0.5) / (v - vp),
                    _ => zk,
                });
            }
            prev = Some((zk, v));
        }
        None
    };
    let mut out = vec![crossing(&|k| Some(l0 * l0 * tot[k]))];
    for i in 1..nphase {
        // interface on top of layer i: colour of phase i among phases i−1 and i
        let (a, b) = (&per[i - 1], &per[i]);
        out.push(crossing(&|k| {
            let d = a[k] + b[k];
            if d * l0 * l0 > 0.05 {
                Some(b[k] / d)
            } else {
                None
            }
        }));
    }
    out
}

/// Loads from the momentum balance of the liquid (SPEC §5): the force the liquid exerts on
/// the tank is `Σ m f − d/dt Σ m v` and its moment about the tank origin
/// `Σ m r×f − d/dt Σ m r×v` (tank frame, per metre of breadth). Averaged over each output
/// interval: body-force impulses are summed per step and the momentum change is taken
/// between the interval's ends.
#[derive(Clone, Debug, Default)]
pub struct LoadMeter {
    impulse: [f64; 3],
    t0: f64,
    mom0: [f64; 3],
}

impl LoadMeter {
    pub fn new(s: &Solver) -> Self {
        Self {
            impulse: [0.0; 3],
            t0: s.t,
            mom0: s.momentum(),
        }
    }
    /// Adds one step's body-force impulse.
    pub fn add(&mut self, st: &StepStats) {
        for k in 0..3 {
            self.impulse[k] += st.impulse[k];
        }
    }
    /// Mean load over the interval since the last call: [F_x, F_z, M_y] per metre
    /// (N/m, N/m, N·m/m). `None` when no time passed.
    pub fn take(&mut self, s: &Solver) -> Option<[f64; 3]> {
        let dt = s.t - self.t0;
        if dt <= 0.0 {
            return None;
        }
        let mom = s.momentum();
        let out = [0, 1, 2].map(|k| (self.impulse[k] - (mom[k] - self.mom0[k])) / dt);
        *self = Self {
            impulse: [0.0; 3],
            t0: s.t,
            mom0: mom,
        };
        Some(out)
    }
}

/// Force and moment from the pressure on the walls (per metre): each particle within one
/// spacing of a wall contributes its pressure extrapolated to the wall,
/// `P_w = P_i + ρ_i f·n d_i`, over a wall length l0 (one lattice column or row). A
/// cross-check of [`LoadMeter`] in quasi-static cases (viscous shear is not included).
pub fn wall_pressure_load(s: &Solver, kin: &Kinematics) -> [f64; 3] {
    let p = &s.particles;
    let g = &s.geom;
    let l0 = s.params.dx;
    let rho = s.smoothed_density();
    let mut out = [0.0; 3];
    for i in 0..p.len() {
        let f = kin.force(p.x[i], p.z[i], 0.0, 0.0);
        let r = if rho.len() == p.len() {
            rho[i]
        } else {
            s.phases[p.phase[i] as usize].density
        };
        // (distance to wall, outward normal, wall point)
        let mut walls: Vec<(f64, [f64; 2], [f64; 2])> = vec![
            (p.z[i], [0.0, -1.0], [p.x[i], 0.0]),
            (g.height - p.z[i], [0.0, 1.0], [p.x[i], g.height]),
        ];
        if !g.periodic_x {
            walls.push((p.x[i], [-1.0, 0.0], [0.0, p.z[i]]));
            walls.push((g.length - p.x[i], [1.0, 0.0], [g.length, p.z[i]]));
        }
        for (d, n, wpt) in walls {
            if d < l0 {
                let pw = (p.p[i] + r * (f[0] * n[0] + f[1] * n[1]) * d).max(0.0);
                let fx = pw * n[0] * l0;
                let fz = pw * n[1] * l0;
                out[0] += fx;
                out[1] += fz;
                out[2] += wpt[1] * fx - wpt[0] * fz;
            }
        }
    }
    out
}

/// Kinetic energy ½ Σ m v² and potential energy Σ m g z (z from the tank bottom, g the
/// gravity magnitude) per layer, J per metre of breadth.
pub fn energy(s: &Solver, gravity: f64) -> Vec<(f64, f64)> {
    let p = &s.particles;
    let mut out = vec![(0.0, 0.0); s.phases.len()];
    for i in 0..p.len() {
        let m = s.mass(i);
        let e = &mut out[p.phase[i] as usize];
        e.0 += 0.5 * m * (p.u[i] * p.u[i] + p.w[i] * p.w[i]);
        e.1 += m * gravity * p.z[i];
    }
    out
}
