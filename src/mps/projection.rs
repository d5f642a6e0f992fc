//! The consistent ("exact") pressure projection, an option that departs from the paper's
//! approximate projection.
//!
//! The paper solves ⟨∇²P⟩ = RHS with the MPS Laplacian (r_e = 4 l0) and then kicks the
//! particles with a gradient at r_e = 2.1 l0. The two operators do not match: near the free
//! surface and the walls, where the supports are truncated, the divergence left after the kick
//! can exceed the one before for some particle patterns, so the step amplifies them (a water
//! column at rest at dx = 0.02 m diverged after ~4.5 s; the trace is in CHANGELOG.md).
//!
//! Here the kick operator K (the first-order corrected gradient of Eq. 5's pair difference,
//! with the pair coefficient 2/(ρ_i+ρ_j)) is primary, and the constraint operator is its
//! mass-weighted adjoint B = Kᵀ diag(ρ). The PPE matrix is A = B K = Kᵀ diag(ρ) K: symmetric
//! positive definite (with P = 0 on the free surface), solved matrix-free by the same PCG.
//! After the kick B u = b holds to the solver tolerance, and the kick is the orthogonal
//! projection in the kinetic-energy norm: it can remove kinetic energy, never add it.
//!
//! B u approximates −∇·u. The source keeps Eq. 17's mix: after the kick ∇·u = γ (∇·u* +
//! (n* − n⁰)/(n⁰ Δt)), i.e. `Δt A P = (1 − γ) B u* + γ (n* − n⁰)/(n⁰ Δt) − Δt B k₀` (the
//! divergence part, and the number-density relaxation that keeps the particle spacing).
//!
//! Walls: a ghost's pressure is its source's plus the hydrostatic offset ρ f·(r_g − r_i), so
//! its terms in K fold onto the source's column plus a constant. The adjoint of that even
//! reflection of P is the odd reflection of the normal velocity, so B includes no-penetration.

use super::kernel::weight;
use super::neighbours::NeighbourList;
use super::par;
use super::ppe::Operator;
use super::state::Clock;
use super::walls::GhostLink;
use super::{Solver, StepStats};

/// K in compressed rows: particle j's kick is `−Δt (Σ_m val·P_m + k0_j)`.
#[derive(Clone, Debug, Default)]
pub struct Kick {
    pub start: Vec<usize>,
    pub col: Vec<u32>,
    pub val: Vec<[f64; 2]>,
    /// Constant part from the ghosts' hydrostatic offsets, Pa/m per (kg/m³) (i.e. m/s² · …).
    pub k0: Vec<[f64; 2]>,
    /// Smallest eigenvalue of each row's moment matrix C_j = Σ r⊗r W/r² (n⁰/2 on the full
    /// lattice, about half that at a flat free surface).
    pub lmin: Vec<f64>,
    /// Transpose: for column m the rows j and values, `t_start` indexed by m.
    t_start: Vec<usize>,
    t_row: Vec<u32>,
    t_val: Vec<[f64; 2]>,
}

/// Inputs of [`Kick::build`].
pub struct KickInputs<'a> {
    pub nf: usize,
    pub ax: &'a [f64],
    pub az: &'a [f64],
    pub nl: &'a NeighbourList,
    pub links: &'a [GhostLink],
    /// Smoothed density of the fluid particles.
    pub rho: &'a [f64],
    /// Hydrostatic pressure offset of every ghost (Pa), indexed like `links`.
    pub offset: &'a [f64],
    /// Use 2/(ρ_i+ρ_j) (else 1/ρ_i).
    pub pair: bool,
    pub re: f64,
    pub n0: f64,
}

impl Kick {
    /// Builds K at the current positions (corrected gradient; the plain MPS gradient where
    /// the correction matrix is near singular).
    pub fn build(&mut self, a: &KickInputs) -> &Self {
        let nf = a.nf;
        let rows: Vec<KickRow> = {
            let mut v = vec![(Vec::new(), [0.0; 2], 0.0); nf];
            par::fill(&mut v, |j| row(a, j));
            v
        };
        self.start.clear();
        self.col.clear();
        self.val.clear();
        self.k0.clear();
        self.lmin.clear();
        self.start.push(0);
        for (entries, k0, lmin) in rows {
            self.lmin.push(lmin);
            for (m, c) in entries {
                self.col.push(m);
                self.val.push(c);
            }
            self.k0.push(k0);
            self.start.push(self.col.len());
        }
        // transpose by counting sort (deterministic order: rows ascending)
        self.t_start.clear();
        self.t_start.resize(nf + 1, 0);
        for &m in &self.col {
            self.t_start[m as usize + 1] += 1;
        }
        for m in 0..nf {
            self.t_start[m + 1] += self.t_start[m];
        }
        let mut fillp = self.t_start.clone();
        self.t_row.clear();
        self.t_row.resize(self.col.len(), 0);
        self.t_val.clear();
        self.t_val.resize(self.col.len(), [0.0; 2]);
        for j in 0..nf {
            for e in self.start[j]..self.start[j + 1] {
                let m = self.col[e] as usize;
                let q = fillp[m];
                self.t_row[q] = j as u32;
                self.t_val[q] = self.val[e];
                fillp[m] += 1;
            }
        }
        self
    }

    /// out_j = Σ_m K_jm x_m (without the constant part).
    pub fn apply(&self, x: &[f64], out: &mut [[f64; 2]]) {
        par::fill(out, |j| {
            let (mut gx, mut gz) = (0.0, 0.0);
            for e in self.start[j]..self.start[j + 1] {
                let v = x[self.col[e] as usize];
                gx += self.val[e][0] * v;
                gz += self.val[e][1] * v;
            }
            [gx, gz]
        });
    }

    /// out_m = Σ_j w_j K_jm · v_j (the weighted adjoint).
    pub fn apply_t(&self, w: &[f64], v: &[[f64; 2]], out: &mut [f64]) {
        par::fill(out, |m| {
            let mut s = 0.0;
            for q in self.t_start[m]..self.t_start[m + 1] {
                let j = self.t_row[q] as usize;
                s += w[j] * (self.t_val[q][0] * v[j][0] + self.t_val[q][1] * v[j][1]);
            }
            s
        });
    }
}

/// One row of K: its (column, coefficient) entries, the constant part, and λ_min(C_j).
type KickRow = (Vec<(u32, [f64; 2])>, [f64; 2], f64);

/// Row j of K, duplicates merged (a neighbour and its ghosts share a column).
fn row(a: &KickInputs, j: usize) -> KickRow {
    let (ax, az) = (a.ax, a.az);
    let nf = a.nf;
    let rho_of = |k: usize| {
        if k < nf {
            a.rho[k]
        } else {
            a.rho[a.links[k - nf].src as usize]
        }
    };
    let (mut cxx, mut cxz, mut czz) = (0.0, 0.0, 0.0);
    let mut terms: Vec<(usize, f64, f64)> = Vec::with_capacity(24);
    for &k in a.nl.of(j) {
        let k = k as usize;
        let (dx, dz) = (ax[k] - ax[j], az[k] - az[j]);
        let r2 = dx * dx + dz * dz;
        let w = weight(r2.sqrt(), a.re);
        if w > 0.0 && r2 > 1e-24 {
            let q = w / r2;
            cxx += dx * dx * q;
            cxz += dx * dz * q;
            czz += dz * dz * q;
            let beta = if a.pair {
                2.0 / (a.rho[j] + rho_of(k))
            } else {
                1.0 / a.rho[j]
            };
            terms.push((k, dx * q * beta, dz * q * beta));
        }
    }
    let det = cxx * czz - cxz * cxz;
    // C⁻¹ (or the plain MPS factor d/n⁰ for a degenerate neighbourhood)
    let inv = if det > 1e-6 * (cxx + czz).powi(2) {
        [czz / det, -cxz / det, cxx / det]
    } else {
        let f = 2.0 / a.n0;
        [f, 0.0, f]
    };
    let mut out: Vec<(u32, [f64; 2])> = Vec::with_capacity(terms.len() + 1);
    let mut k0 = [0.0; 2];
    let mut own = [0.0; 2];
    let add = |out: &mut Vec<(u32, [f64; 2])>, m: usize, c: [f64; 2]| {
        if let Some(e) = out.iter_mut().find(|e| e.0 as usize == m) {
            e.1[0] += c[0];
            e.1[1] += c[1];
        } else {
            out.push((m as u32, c));
        }
    };
    for (k, ex, ez) in terms {
        let c = [inv[0] * ex + inv[1] * ez, inv[1] * ex + inv[2] * ez];
        own[0] -= c[0];
        own[1] -= c[1];
        let m = if k < nf {
            k
        } else {
            let g = k - nf;
            k0[0] += c[0] * a.offset[g];
            k0[1] += c[1] * a.offset[g];
            a.links[g].src as usize
        };
        add(&mut out, m, c);
    }
    add(&mut out, j, own);
    let lmin = 0.5 * (cxx + czz) - (0.25 * (cxx - czz).powi(2) + cxz * cxz).sqrt();
    (out, k0, lmin)
}

/// A = Kᵀ diag(ρ) K on the unknown pressures; rows of fixed particles (P = 0: the free
/// surface) are the identity.
pub struct ProjectionOp<'a> {
    pub k: &'a Kick,
    pub rho: &'a [f64],
    pub fixed: &'a [bool],
}

impl Operator for ProjectionOp<'_> {
    fn n(&self) -> usize {
        self.rho.len()
    }
    fn matvec(&self, x: &[f64], y: &mut [f64]) {
        let n = self.n();
        let xm: Vec<f64> = (0..n).map(|i| if self.fixed[i] { 0.0 } else { x[i] }).collect();
        let mut g = vec![[0.0; 2]; n];
        self.k.apply(&xm, &mut g);
        self.k.apply_t(self.rho, &g, y);
        for i in 0..n {
            if self.fixed[i] {
                y[i] = x[i];
            }
        }
    }
    fn diagonal(&self) -> Vec<f64> {
        let n = self.n();
        let mut d = vec![0.0; n];
        let k = self.k;
        par::fill(&mut d, |m| {
            if self.fixed[m] {
                return 1.0;
            }
            let mut s = 0.0;
            for q in k.t_start[m]..k.t_start[m + 1] {
                let j = k.t_row[q] as usize;
                s += self.rho[j] * (k.t_val[q][0].powi(2) + k.t_val[q][1].powi(2));
            }
            s
        });
        d
    }
}

impl Solver {
    /// Stage 2–3 with the consistent projection (see the module doc): builds K at r*, solves
    /// `A P = [(1−γ) B u* + γ (n* − n⁰)/(n⁰ Δt)]/Δt − B k₀` (B u ≈ −∇·u) and returns the velocity kicks
    /// `−Δt (K P + k₀)`. Stores P in the particles and the warm start.
    pub(super) fn exact_projection(
        &mut self,
        ustar: &[f64],
        wstar: &[f64],
        dt: f64,
        stats: &mut StepStats,
        clock: &mut Clock,
    ) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
        let nf = self.particles.len();
        let c = self.consts;
        let prm = &self.params;
        let w = &mut self.w;
        let offset: Vec<f64> = w
            .links
            .iter()
            .map(|l| {
                let s = l.src as usize;
                w.rho[s] * (w.fx[s] * l.dr[0] + w.fz[s] * l.dr[1])
            })
            .collect();
        let inputs = KickInputs {
            nf,
            ax: &w.ax,
            az: &w.az,
            nl: &w.nl,
            links: &w.links,
            rho: &w.rho,
            offset: &offset,
            pair: prm.variable_density_ppe,
            re: c.re,
            n0: c.n0,
        };
        w.kick.build(&inputs);
        let k = &w.kick;
        // kinetic-energy weights: the particles' masses per volume (phase densities; smoothed ρ
        // only shapes K) times the volume weight ω of `Params::volume_weights`, so the kick is
        // orthogonal in that weighted kinetic energy and cannot add to it
        let mass_rho: Vec<f64> = self
            .particles
            .phase
            .iter()
            .enumerate()
            .map(|(j, &ph)| {
                let omega = if prm.volume_weights {
                    (k.lmin[j] / (0.5 * c.n0)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                self.phases[ph as usize].density * omega
            })
            .collect();
        let rho = &mass_rho;
        let mut fixed = w.surface.clone();
        let vstar: Vec<[f64; 2]> = (0..nf).map(|i| [ustar[i], wstar[i]]).collect();
        let mut bu = vec![0.0; nf];
        k.apply_t(rho, &vstar, &mut bu);
        let mut bk0 = vec![0.0; nf];
        k.apply_t(rho, &k.k0, &mut bk0);
        {
            let op = ProjectionOp { k, rho, fixed: &fixed };
            let d = op.diagonal();
            for i in 0..nf {
                fixed[i] |= d[i] <= 0.0; // no coupling at all: an isolated particle
            }
        }
        let g = prm.gamma;
        let split = prm.split_density_correction;
        // the density term relaxes compression only: a deficit at and below a free surface
        // is the truncated support, not spreading, and relaxing it (the paper's signed term)
        // drove a growing surface mode; in the interior the signed term stopped the
        // body-force-driven channel flow (row e) (both measured)
        let dens = |i: usize| {
            let e = (w.nd[i] - c.n0) / c.n0;
            g * (if prm.compression_only { e.max(0.0) } else { e }) / dt
        };
        let rhs: Vec<f64> = (0..nf)
            .map(|i| {
                if fixed[i] {
                    0.0
                } else {
                    let d = if split { 0.0 } else { dens(i) };
                    ((1.0 - g) * bu[i] + d) / dt - bk0[i]
                }
            })
            .collect();
        let mut pnew = w.pdiv_prev.clone();
        pnew.resize(nf, 0.0);
        for i in 0..nf {
            if fixed[i] {
                pnew[i] = 0.0;
            }
        }
        let op = ProjectionOp { k, rho, fixed: &fixed };
        stats.times.assemble += clock.lap();
        stats.ppe = self.linear.solve(&op, &rhs, &mut pnew, prm.ppe_tol, prm.ppe_max_iter);
        stats.times.solve += clock.lap();
        for v in pnew.iter_mut() {
            if !v.is_finite() {
                *v = 0.0; // a failed solve must not poison the state
            }
        }
        let mut gp = vec![[0.0; 2]; nf];
        k.apply(&pnew, &mut gp);
        let kick: Vec<[f64; 2]> = (0..nf)
            .map(|j| [-dt * (gp[j][0] + k.k0[j][0]), -dt * (gp[j][1] + k.k0[j][1])])
            .collect();
        // split: the density term moves positions only, r += −Δt² K P_d with A P_d = γ e/Δt²
        // (the same change of the particle spacing, without kinetic energy)
        let mut shift = vec![[0.0; 2]; nf];
        if split && g > 0.0 {
            let rhs_d: Vec<f64> = (0..nf).map(|i| if fixed[i] { 0.0 } else { dens(i) / dt }).collect();
            let mut pd = w.pdens_prev.clone();
            pd.resize(nf, 0.0);
            for i in 0..nf {
                if fixed[i] {
                    pd[i] = 0.0;
                }
            }
            let st = self.linear.solve(&op, &rhs_d, &mut pd, prm.ppe_tol, prm.ppe_max_iter);
            stats.ppe.iterations += st.iterations;
            stats.ppe.residual = stats.ppe.residual.max(st.residual);
            stats.ppe.converged &= st.converged;
            for v in pd.iter_mut() {
                if !v.is_finite() {
                    *v = 0.0;
                }
            }
            k.apply(&pd, &mut gp);
            for j in 0..nf {
                shift[j] = [-dt * gp[j][0], -dt * gp[j][1]];
            }
            w.pdens_prev = pd;
        }
        for i in 0..nf {
            self.particles.p[i] = if prm.clamp_negative_pressure {
                pnew[i].max(0.0)
            } else {
                pnew[i]
            };
        }
        w.pdiv_prev = pnew;
        (kick, shift)
    }
}
