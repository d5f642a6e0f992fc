//! Stage 1 of the step, the explicit prediction at rⁿ: density smoothing (Eq. 4), the body
//! force of the tank motion (SPEC §3), viscosity with the harmonic-mean pair viscosity (Eq. 8),
//! CCSF interface tension (Eqs. 10–16, [`super::tension`]), then `u* = uⁿ + Δt a` and
//! `r* = rⁿ + Δt u*`.

use super::kernel::weight;
use super::{par, tension, Kinematics, Solver, StepStats, DIM};

/// The predicted state r*, u* of stage 1 (fluid particles only).
pub(super) struct Star {
    pub x: Vec<f64>,
    pub z: Vec<f64>,
    pub u: Vec<f64>,
    pub w: Vec<f64>,
}

impl Solver {
    /// Stage 1 on the points and neighbour lists of rⁿ (built by the caller): fills the
    /// smoothed density, the body force and the accelerations, records the step's body-force
    /// impulse in `stats`, and returns r*, u*.
    pub(super) fn predict(&mut self, kin: &Kinematics, dt: f64, stats: &mut StepStats) -> Star {
        let nf = self.particles.len();
        let w = &mut self.w;
        w.rho.resize(nf, 0.0);
        w.fx.resize(nf, 0.0);
        w.fz.resize(nf, 0.0);
        w.acc.resize(nf, [0.0; 2]);
        self.smooth_density();
        self.body_force(kin, dt, stats);
        self.accelerations();
        self.advance(dt)
    }

    /// Eq. 4: the density of a particle with neighbours of another phase is the W-weighted
    /// mean of the phase densities within r_e (itself included); the others keep their own.
    fn smooth_density(&mut self) {
        let c = self.consts;
        let (w, phases, prm) = (&mut self.w, &self.phases, &self.params);
        let (ax, az, aph, nl) = (&w.ax, &w.az, &w.aphase, &w.nls);
        let w0v = weight(0.0, c.re);
        par::fill(&mut w.rho, |i| {
            let own = phases[aph[i] as usize].density;
            // only at an interface: a particle whose neighbours all share its phase keeps
            // its own density (the common case, tested without any kernel evaluation)
            if !prm.density_smoothing || nl.of(i).iter().all(|&j| aph[j as usize] == aph[i]) {
                return own;
            }
            let (mut num, mut den) = (own * w0v, w0v);
            for &j in nl.of(i) {
                let j = j as usize;
                let r = ((ax[j] - ax[i]).powi(2) + (az[j] - az[i]).powi(2)).sqrt();
                let wij = weight(r, c.re);
                if wij > 0.0 {
                    let rj = phases[aph[j] as usize].density;
                    num += rj * wij;
                    den += wij;
                }
            }
            num / den
        });
    }

    /// The body force per unit mass at rⁿ, vⁿ (SPEC §3), and its impulse over the step.
    fn body_force(&mut self, kin: &Kinematics, dt: f64, stats: &mut StepStats) {
        let nf = self.particles.len();
        let (w, p, phases) = (&mut self.w, &self.particles, &self.phases);
        let (x0, z0) = (&p.x, &p.z);
        for i in 0..nf {
            let f = kin.force(x0[i], z0[i], p.u[i], p.w[i]);
            w.fx[i] = f[0];
            w.fz[i] = f[1];
        }
        let m0 = self.params.dx * self.params.dx;
        let (fx, fz) = (&w.fx, &w.fz);
        let mass = |i: usize| phases[p.phase[i] as usize].density * m0;
        stats.impulse = [
            dt * par::sum(nf, |i| mass(i) * fx[i]),
            dt * par::sum(nf, |i| mass(i) * fz[i]),
            dt * par::sum(nf, |i| mass(i) * (z0[i] * fx[i] - x0[i] * fz[i])),
        ];
    }

    /// Explicit acceleration of every fluid particle: viscosity (Eq. 8 with the MPS Laplacian
    /// at the Laplacian's r_e; the pair viscosity is the harmonic mean 2μ_iμ_j/(μ_i+μ_j), plus
    /// `Params::artificial_viscosity`), the body force and the CCSF tension F_s/ρ_i.
    fn accelerations(&mut self) {
        let nf = self.particles.len();
        let c = self.consts;
        let l0 = self.params.dx;
        let (w, phases, prm, interfaces) = (&mut self.w, &self.phases, &self.params, &self.interfaces);
        let coef = 2.0 * DIM / (c.lambda_lap * c.n0_lap);
        let nu_a = prm.artificial_viscosity;
        let tension_on = prm.tension && interfaces.iter().any(|f| f.sigma != 0.0);
        if tension_on {
            // what is near each cell for the tension's cheap tests: the phases, and the
            // free-surface particles of the last pressure stage (all cells at a start)
            tension::near_masks(&w.grid, &w.aphase, &w.links, &w.surface, nf, &mut w.near_masks);
        }
        let (ax, az, au, aw, aph, nl, rho, fx, fz) =
            (&w.ax, &w.az, &w.au, &w.aw, &w.aphase, &w.nl, &w.rho, &w.fx, &w.fz);
        let (grid, near_masks) = (&w.grid, &w.near_masks);
        par::fill(&mut w.acc, |i| {
            let pi = aph[i];
            let mui = phases[pi as usize].viscosity;
            let (mut vx, mut vz) = (0.0, 0.0);
            for &j in nl.of(i) {
                let j = j as usize;
                let r = ((ax[j] - ax[i]).powi(2) + (az[j] - az[i]).powi(2)).sqrt();
                let wij = weight(r, c.re_lap);
                if wij > 0.0 {
                    let muj = phases[aph[j] as usize].viscosity;
                    let mij = if mui + muj > 0.0 {
                        2.0 * mui * muj / (mui + muj)
                    } else {
                        0.0
                    };
                    let mij = mij + nu_a * rho[i];
                    vx += mij * (au[j] - au[i]) * wij;
                    vz += mij * (aw[j] - aw[i]) * wij;
                }
            }
            let mut a = [coef * vx / rho[i] + fx[i], coef * vz / rho[i] + fz[i]];
            if tension_on {
                let s = tension::tension_force(i, ax, az, aph, grid, near_masks, interfaces, c.rs, l0);
                a[0] += s[0] / rho[i];
                a[1] += s[1] / rho[i];
            }
            a
        });
    }

    /// `u* = uⁿ + Δt a`, `r* = rⁿ + Δt u*` (u*'s buffers are reused from the last step).
    fn advance(&mut self, dt: f64) -> Star {
        let nf = self.particles.len();
        let (w, p) = (&mut self.w, &self.particles);
        let mut u = std::mem::take(&mut w.ustar);
        let mut ww = std::mem::take(&mut w.wstar);
        u.resize(nf, 0.0);
        ww.resize(nf, 0.0);
        let mut x = p.x.clone();
        let mut z = p.z.clone();
        for i in 0..nf {
            u[i] = p.u[i] + dt * w.acc[i][0];
            ww[i] = p.w[i] + dt * w.acc[i][1];
            x[i] += dt * u[i];
            z[i] += dt * ww[i];
        }
        Star { x, z, u, w: ww }
    }
}
