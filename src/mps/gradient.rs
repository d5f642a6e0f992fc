//! Stage 3 of the step with the paper's projection: the pressure gradient (Eq. 5, in the form
//! `Params::gradient` selects), the velocity kick `−Δt ρ⁻¹∇P`, and the correction
//! `u = u* + kick`, `r = r* + Δt (kick + shift)` (shared with the exact projection).

use super::kernel::weight;
use super::neighbours::NeighbourList;
use super::predict::Star;
use super::{par, Gradient, Solver, DIM};

/// What a gradient at a fluid particle reads: the positions, pressures and densities of all
/// points (fluid particles first, then ghosts) and the neighbour list within r_e.
pub(super) struct PointView<'a> {
    pub ax: &'a [f64],
    pub az: &'a [f64],
    /// Pa, point pressures ([`Solver::point_pressures`])
    pub ap: &'a [f64],
    /// kg/m³, point densities (a ghost has its source's)
    pub arho: &'a [f64],
    /// the pair 1/ρ is 2/(ρ_i+ρ_j) (`Params::variable_density_ppe`), else 1/ρ_i
    pub pair: bool,
    pub nl: &'a NeighbourList,
    /// m, r_e of the gradient
    pub re: f64,
    /// n⁰ of r_e (Eq. 6)
    pub n0: f64,
}

impl PointView<'_> {
    /// The 1/ρ of a pair: 2/(ρ_i+ρ_j) in the variable-density form (consistent with the PPE's
    /// Laplacian), else 1/ρ_i (the paper's −∇P/ρ_i).
    #[inline(always)]
    fn inv_rho(&self, i: usize, j: usize) -> f64 {
        if self.pair {
            2.0 / (self.arho[i] + self.arho[j])
        } else {
            1.0 / self.arho[i]
        }
    }

    /// Eq. 5 as printed: `(d/n⁰) Σ (P_j − P_i,min) r_ij/r_ij² W`, P_min over the neighbours
    /// within r_e and the particle itself.
    pub fn pmin(&self, i: usize) -> [f64; 2] {
        let (ax, az, ap, re) = (self.ax, self.az, self.ap, self.re);
        let mut pmin = ap[i];
        for &j in self.nl.of(i) {
            let j = j as usize;
            if (ax[j] - ax[i]).powi(2) + (az[j] - az[i]).powi(2) < re * re {
                pmin = pmin.min(ap[j]);
            }
        }
        self.plain(i, pmin)
    }

    /// `(d/n⁰) Σ (P_j − p_ref) r_ij/r_ij² W` (times the pair 1/ρ): Eq. 5 with p_ref = P_i,min,
    /// and the symmetric form of [`Gradient::Symmetric`] with p_ref = −P_i.
    pub fn plain(&self, i: usize, p_ref: f64) -> [f64; 2] {
        let (ax, az, ap) = (self.ax, self.az, self.ap);
        let (mut gx, mut gz) = (0.0, 0.0);
        for &j in self.nl.of(i) {
            let j = j as usize;
            let (dx, dz) = (ax[j] - ax[i], az[j] - az[i]);
            let r2 = dx * dx + dz * dz;
            let wij = weight(r2.sqrt(), self.re);
            if wij > 0.0 && r2 > 1e-24 {
                let f = (ap[j] - p_ref) / r2 * wij * self.inv_rho(i, j);
                gx += f * dx;
                gz += f * dz;
            }
        }
        [DIM / self.n0 * gx, DIM / self.n0 * gz]
    }

    /// First-order corrected gradient `C_i⁻¹ Σ (P_j − P_i) r_ij/r_ij² W`,
    /// `C_i = Σ r_ij⊗r_ij/r_ij² W` (the d/n⁰ factors cancel). Exact for linear fields on any
    /// arrangement, so the hydrostatic balance does not depend on particle disorder. `None`
    /// when the neighbourhood is degenerate (C_i near singular).
    pub fn corrected(&self, i: usize) -> Option<[f64; 2]> {
        let (ax, az, ap) = (self.ax, self.az, self.ap);
        let (mut axx, mut axz, mut azz, mut bx, mut bz) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &j in self.nl.of(i) {
            let j = j as usize;
            let (dx, dz) = (ax[j] - ax[i], az[j] - az[i]);
            let r2 = dx * dx + dz * dz;
            let wij = weight(r2.sqrt(), self.re);
            if wij > 0.0 && r2 > 1e-24 {
                let q = wij / r2;
                axx += dx * dx * q;
                axz += dx * dz * q;
                azz += dz * dz * q;
                let f = (ap[j] - ap[i]) * q * self.inv_rho(i, j);
                bx += f * dx;
                bz += f * dz;
            }
        }
        let det = axx * azz - axz * axz;
        if det > 1e-6 * (axx + azz).powi(2) {
            Some([(azz * bx - axz * bz) / det, (axx * bz - axz * bx) / det])
        } else {
            None
        }
    }
}

impl Solver {
    /// Stage 3 with the paper's projection, from the PPE's divergence part `pdiv` and density
    /// part `pdens` (zero unless `Params::split_density_correction`): the velocity kicks and
    /// position shifts. The divergence part corrects velocity and position; with the split the
    /// density part only shifts positions (no kinetic energy from density relaxation). Keeps
    /// both parts as the next step's warm starts.
    pub(super) fn paper_kick(&mut self, pdiv: Vec<f64>, pdens: Vec<f64>, dt: f64) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
        let nf = self.particles.len();
        let (kick, shift) = if self.params.split_density_correction {
            let ap = self.point_pressures(&pdiv, true);
            let apd = self.point_pressures(&pdens, false);
            (self.pressure_kick(&ap, dt), self.pressure_kick(&apd, dt))
        } else {
            let ap = self.point_pressures(&self.particles.p, true);
            (self.pressure_kick(&ap, dt), vec![[0.0; 2]; nf])
        };
        self.w.pdiv_prev = pdiv;
        self.w.pdens_prev = pdens;
        (kick, shift)
    }

    /// Pressures of all points (fluid then ghosts) from the fluid pressures `p`; with
    /// `offset` the ghosts get the hydrostatic correction ρ f·(r_g − r_i).
    pub(super) fn point_pressures(&self, p: &[f64], offset: bool) -> Vec<f64> {
        let w = &self.w;
        let mut ap = Vec::with_capacity(p.len() + w.links.len());
        ap.extend_from_slice(p);
        for l in &w.links {
            let s = l.src as usize;
            let c = if offset {
                w.rho[s] * (w.fx[s] * l.dr[0] + w.fz[s] * l.dr[1])
            } else {
                0.0
            };
            ap.push(p[s] + c);
        }
        ap
    }

    /// Velocity change `−Δt ρ⁻¹∇P` of every fluid particle for point pressures `ap`.
    pub(super) fn pressure_kick(&self, ap: &[f64], dt: f64) -> Vec<[f64; 2]> {
        let w = &self.w;
        let c = self.consts;
        let prm = &self.params;
        let nf = self.particles.len();
        let rho = &w.rho;
        // density of every point (ghosts take their source's) for the pairwise 1/ρ
        let mut arho: Vec<f64> = rho.clone();
        arho.extend(w.links.iter().map(|l| rho[l.src as usize]));
        let view = PointView {
            ax: &w.ax,
            az: &w.az,
            ap,
            arho: &arho,
            pair: prm.variable_density_ppe,
            nl: &w.nls,
            re: c.re,
            n0: c.n0,
        };
        let mut out = vec![[0.0; 2]; nf];
        par::fill(&mut out, |i| {
            let g = match prm.gradient {
                Gradient::Corrected => view.corrected(i),
                Gradient::Symmetric => Some(view.plain(i, -ap[i])),
                _ => None,
            };
            // with `pair` the 1/ρ is inside the sum, else divide by ρ_i here
            let g = g.unwrap_or_else(|| view.pmin(i));
            [-dt * g[0], -dt * g[1]]
        });
        out
    }

    /// The correction `u = u* + kick` and `r = rⁿ + Δt ((1 − θ) uⁿ + θ uⁿ⁺¹ + shift)` (θ =
    /// `Params::position_correction`), computed from r* = rⁿ + Δt u* as
    /// `r = r* + Δt (θ·kick + (1 − θ)(uⁿ − u*) + shift)`, which at θ = 1 is the paper's
    /// `r* + Δt (kick + shift)` exactly; u*'s buffers go back to the work arrays for the next
    /// step.
    pub(super) fn correct(&mut self, star: Star, kick: &[[f64; 2]], shift: &[[f64; 2]], dt: f64) {
        let th = self.params.position_correction;
        let p = &mut self.particles;
        for i in 0..p.len() {
            let (du, dw) = (kick[i][0], kick[i][1]);
            // uⁿ is still in p.u, p.w
            let (bu, bw) = ((1.0 - th) * (p.u[i] - star.u[i]), (1.0 - th) * (p.w[i] - star.w[i]));
            p.u[i] = star.u[i] + du;
            p.w[i] = star.w[i] + dw;
            p.x[i] = star.x[i] + dt * (th * du + bu + shift[i][0]);
            p.z[i] = star.z[i] + dt * (th * dw + bw + shift[i][1]);
        }
        self.w.ustar = star.u;
        self.w.wstar = star.w;
    }
}
