//! Stage 2 of the step, the pressure Poisson equation (paper Eq. 17): the number density
//! (Eq. 6), free-surface test (Eqs. 18–19) and divergence of u* (Eq. 7) at r*, the row
//! assembly with its virtual-air and wall-ghost terms, and the linear algebra: a sparse
//! symmetric matrix with its diagonal stored apart, and a Jacobi-preconditioned
//! conjugate-gradient solver behind the [`LinearSolver`] trait (as in MPS-Basic, so another
//! solver can be swapped in; the default is [`super::DeflatedCg`]).

use super::deflation::aggregates;
use super::kernel::{self, weight};
use super::state::Clock;
use super::{neighbours, par, walls, DensityKernel, Solver, StepStats, DIM};

/// Symmetric sparse matrix: `diag` plus off-diagonal entries in compressed rows. Duplicate
/// column entries in a row are allowed (they add up), which lets a row gather a neighbour and
/// that neighbour's wall ghosts without merging.
#[derive(Clone, Debug, Default)]
pub struct SparseSym {
    pub diag: Vec<f64>,
    pub start: Vec<usize>,
    pub col: Vec<u32>,
    pub val: Vec<f64>,
    /// Coarse-space hint for [`super::deflation::DeflatedCg`]: row i belongs to aggregate
    /// `agg[i]` (ids 0..m, or `NO_AGGREGATE`). Empty = none (plain Jacobi-PCG).
    pub agg: Vec<u32>,
}

/// A symmetric positive definite linear operator: what a [`LinearSolver`] needs to know of
/// its matrix (so the matrix may be assembled, as [`SparseSym`], or applied matrix-free).
pub trait Operator: Sync {
    fn n(&self) -> usize;
    /// y = A x
    fn matvec(&self, x: &[f64], y: &mut [f64]);
    /// The diagonal of A (for the Jacobi preconditioner).
    fn diagonal(&self) -> Vec<f64>;
    /// The assembled matrix, where there is one (a coarse-space solver needs its rows).
    fn assembled(&self) -> Option<&SparseSym> {
        None
    }
    /// y = A x, returning x·y (fused where the operator can; same sum order as `par::sum`).
    fn matvec_dot(&self, x: &[f64], y: &mut [f64]) -> f64 {
        self.matvec(x, y);
        par::sum(x.len(), |i| x[i] * y[i])
    }
}

impl Operator for SparseSym {
    fn n(&self) -> usize {
        self.diag.len()
    }
    fn matvec(&self, x: &[f64], y: &mut [f64]) {
        SparseSym::matvec(self, x, y)
    }
    fn diagonal(&self) -> Vec<f64> {
        self.diag.clone()
    }
    fn assembled(&self) -> Option<&SparseSym> {
        Some(self)
    }
    fn matvec_dot(&self, x: &[f64], y: &mut [f64]) -> f64 {
        par::fill_sum(y, |off, yc| {
            let mut s = 0.0;
            for (k, yk) in yc.iter_mut().enumerate() {
                let i = off + k;
                let v = self.row_dot(i, x);
                *yk = v;
                s += x[i] * v;
            }
            s
        })
    }
}

impl SparseSym {
    pub fn n(&self) -> usize {
        self.diag.len()
    }

    /// (A x)_i
    #[inline(always)]
    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        let mut s = self.diag[i] * x[i];
        let (lo, hi) = (self.start[i], self.start[i + 1]);
        for (v, &c) in self.val[lo..hi].iter().zip(&self.col[lo..hi]) {
            s += v * x[c as usize];
        }
        s
    }

    /// y = A x
    pub fn matvec(&self, x: &[f64], y: &mut [f64]) {
        par::fill(y, |i| self.row_dot(i, x));
    }
}

/// Outcome of one linear solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveStats {
    pub iterations: usize,
    /// ‖b − A x‖ / ‖b‖ at exit.
    pub residual: f64,
    pub converged: bool,
}

/// A solver for `A x = b` with `x` holding the initial guess on entry (warm start).
pub trait LinearSolver: Send + Sync {
    fn solve(&mut self, a: &dyn Operator, b: &[f64], x: &mut [f64], rel_tol: f64, max_iter: usize) -> SolveStats;
}

/// Work vectors of the preconditioned CG iterations, kept between solves, and the iteration
/// loop shared by [`JacobiCg`] and [`super::deflation::DeflatedCg`].
#[derive(Default)]
pub(crate) struct CgVectors {
    pub r: Vec<f64>,
    pub z: Vec<f64>,
    pub p: Vec<f64>,
    pub q: Vec<f64>,
    pub inv_d: Vec<f64>,
}

impl CgVectors {
    /// Sizes the vectors for n rows and sets the Jacobi preconditioner D⁻¹ from `diag`.
    pub fn prepare(&mut self, diag: &[f64]) {
        for v in [&mut self.r, &mut self.z, &mut self.p, &mut self.q, &mut self.inv_d] {
            v.resize(diag.len(), 0.0);
        }
        par::fill(&mut self.inv_d, |i| if diag[i] != 0.0 { 1.0 / diag[i] } else { 1.0 });
    }

    /// r = b − A x; returns ‖r‖.
    pub fn residual(&mut self, a: &dyn Operator, b: &[f64], x: &[f64]) -> f64 {
        a.matvec(x, &mut self.q);
        let q = &self.q;
        par::fill(&mut self.r, |i| b[i] - q[i]);
        par::sum(b.len(), |i| self.r[i] * self.r[i]).sqrt()
    }

    /// z = D⁻¹ r.
    pub fn precondition(&mut self) {
        let (r, d) = (&self.r, &self.inv_d);
        par::fill(&mut self.z, |i| r[i] * d[i]);
    }

    /// CG iterations from the residual r, z = D⁻¹ r and a first direction p, until
    /// ‖r‖/‖b‖ ≤ `rel_tol` or `max_iter`; `direction(z, p, β)` makes the next direction from z
    /// (p = z + βp for plain CG). Three passes per iteration: q = A p with p·q; the x, r, z
    /// updates with |r|² and r·z; the new direction.
    pub fn iterate(
        &mut self,
        a: &dyn Operator,
        x: &mut [f64],
        bnorm: f64,
        rel_tol: f64,
        max_iter: usize,
        mut direction: impl FnMut(&[f64], &mut [f64], f64),
    ) -> SolveStats {
        let n = x.len();
        let mut rz = par::sum(n, |i| self.r[i] * self.z[i]);
        let mut rnorm = par::sum(n, |i| self.r[i] * self.r[i]).sqrt();
        let mut it = 0;
        while it < max_iter && rnorm / bnorm > rel_tol {
            it += 1;
            let pq = a.matvec_dot(&self.p, &mut self.q);
            if pq <= 0.0 || !pq.is_finite() {
                break; // lost positive definiteness (should not happen); keep the best x
            }
            let alpha = rz / pq;
            let [rr, rz_new] = {
                let (p, q, d) = (&self.p, &self.q, &self.inv_d);
                par::update3_sum2(x, &mut self.r, &mut self.z, |off, xc, rc, zc| {
                    let (mut rr, mut rz) = (0.0, 0.0);
                    for k in 0..xc.len() {
                        let i = off + k;
                        xc[k] += alpha * p[i];
                        rc[k] -= alpha * q[i];
                        zc[k] = rc[k] * d[i];
                        rr += rc[k] * rc[k];
                        rz += rc[k] * zc[k];
                    }
                    [rr, rz]
                })
            };
            rnorm = rr.sqrt();
            if rnorm / bnorm <= rel_tol {
                break;
            }
            let beta = rz_new / rz;
            rz = rz_new;
            direction(&self.z, &mut self.p, beta);
        }
        let res = rnorm / bnorm;
        SolveStats {
            iterations: it,
            residual: res,
            converged: res <= rel_tol,
        }
    }
}

/// Conjugate gradients with the Jacobi (diagonal) preconditioner. Work vectors are kept
/// between calls.
#[derive(Default)]
pub struct JacobiCg {
    cg: CgVectors,
}

impl LinearSolver for JacobiCg {
    fn solve(&mut self, a: &dyn Operator, b: &[f64], x: &mut [f64], rel_tol: f64, max_iter: usize) -> SolveStats {
        let n = a.n();
        let bnorm = par::sum(n, |i| b[i] * b[i]).sqrt();
        if bnorm == 0.0 {
            x.iter_mut().for_each(|v| *v = 0.0);
            return SolveStats {
                iterations: 0,
                residual: 0.0,
                converged: true,
            };
        }
        let cg = &mut self.cg;
        cg.prepare(&a.diagonal());
        cg.residual(a, b, x);
        cg.precondition();
        cg.p.copy_from_slice(&cg.z);
        cg.iterate(a, x, bnorm, rel_tol, max_iter, |z, p, beta| {
            par::update(p, |i, pi| *pi = z[i] + beta * *pi)
        })
    }
}

/// Passes of the lagged defect correction of `Params::hydrostatic_air` in the first step.
const START_PASSES: usize = 4;

/// Fraction of n⁰ (Laplacian radius) above which a particle's support counts as full.
const FULL_SUPPORT: f64 = 0.97;

impl Solver {
    /// Stage 2 at r* (points and r_e list built by the caller): the number density n*
    /// (Eq. 6), the free-surface flags (Eqs. 18–19, by the [`super::SurfaceDetector`]) and,
    /// with `need_div`, the divergence of u* (Eq. 7, from the ghost velocities gathered by the
    /// caller). Returns the number of free-surface particles.
    pub(super) fn surface_and_divergence(&mut self, need_div: bool) -> usize {
        let nf = self.particles.len();
        let c = self.consts;
        let w = &mut self.w;
        w.nd.resize(nf, 0.0);
        w.surface.resize(nf, false);
        w.div.resize(nf, 0.0);
        let (ax, az, au, aw, nl) = (&w.ax, &w.az, &w.au, &w.aw, &w.nls);
        let det = &*self.detector;
        let mut tmp: Vec<(f64, bool, f64)> = vec![(0.0, false, 0.0); nf];
        par::fill(&mut tmp, |i| {
            let (mut n, mut fx, mut fz, mut dv) = (0.0, 0.0, 0.0, 0.0);
            for &j in nl.of(i) {
                let j = j as usize;
                let (dx, dz) = (ax[j] - ax[i], az[j] - az[i]);
                let r2 = dx * dx + dz * dz;
                let r = r2.sqrt();
                let wij = weight(r, c.re);
                if wij > 0.0 && r2 > 1e-24 {
                    n += wij;
                    fx += dx / r * wij;
                    fz += dz / r * wij;
                    if need_div {
                        dv += ((au[j] - au[i]) * dx + (aw[j] - aw[i]) * dz) / r2 * wij;
                    }
                }
            }
            let fabs = if n > 0.0 {
                DIM / n * (fx * fx + fz * fz).sqrt()
            } else {
                0.0
            };
            (n, det.is_surface(n, fabs), DIM / c.n0 * dv)
        });
        for (i, (n, s, d)) in tmp.into_iter().enumerate() {
            w.nd[i] = n;
            w.surface[i] = s;
            w.div[i] = d;
        }
        w.surface.iter().filter(|&&s| s).count()
    }

    /// The paper's pressure stage (Eq. 17, P = 0 on the free surface): assembles the rows and
    /// solves them, warm-started from the last step's pressure; with
    /// `Params::split_density_correction` the density part is solved apart. Stores P in the
    /// particles and returns its divergence and density parts. The first step after a start or
    /// reset iterates the lagged defect correction of `hydrostatic_air` ([`START_PASSES`]).
    pub(super) fn solve_pressure(&mut self, dt: f64, stats: &mut StepStats, clock: &mut Clock) -> (Vec<f64>, Vec<f64>) {
        let nf = self.particles.len();
        // The P = 0 stiffness of `hydrostatic_air` is lagged on the previous pressure; at a
        // start (or a reset) there is none, so the defect correction is iterated to
        // convergence within the step instead of leaving a kick at the free surface.
        let prm = &self.params;
        let passes = if prm.virtual_air && prm.hydrostatic_air && self.w.pdiv_prev.len() != nf {
            START_PASSES
        } else {
            1
        };
        let (mut pdiv, mut pdens): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
        for pass in 0..passes {
            self.assemble(dt);
            stats.times.assemble += clock.lap();
            let prm = &self.params;
            let w = &mut self.w;
            let finite = |v: f64| if v.is_finite() { v } else { 0.0 }; // a failed solve must not poison the state
            w.pnew.clear();
            w.pnew.extend_from_slice(&w.pdiv_prev);
            w.pnew.resize(nf, 0.0);
            for i in 0..nf {
                if w.surface[i] {
                    w.pnew[i] = 0.0;
                }
            }
            stats.ppe = self
                .linear
                .solve(&w.mat, &w.rhs, &mut w.pnew, prm.ppe_tol, prm.ppe_max_iter);
            pdiv = w.pnew.iter().map(|&v| finite(v)).collect();
            pdens = if prm.split_density_correction {
                let mut pd = w.pdens_prev.clone();
                pd.resize(nf, 0.0);
                for i in 0..nf {
                    if w.surface[i] {
                        pd[i] = 0.0;
                    }
                }
                let st = self
                    .linear
                    .solve(&w.mat, &w.rhs_d, &mut pd, prm.ppe_tol, prm.ppe_max_iter);
                stats.ppe.iterations += st.iterations;
                stats.ppe.residual = stats.ppe.residual.max(st.residual);
                stats.ppe.converged &= st.converged;
                pd.iter().map(|&v| finite(v)).collect()
            } else {
                vec![0.0; nf]
            };
            for i in 0..nf {
                let mut p = pdiv[i] + pdens[i];
                if prm.clamp_negative_pressure && p < 0.0 {
                    p = 0.0;
                }
                self.particles.p[i] = p;
            }
            if pass + 1 < passes {
                w.pdiv_prev.clone_from(&pdiv);
            }
            stats.times.solve += clock.lap();
        }
        (pdiv, pdens)
    }

    /// Assembles the PPE rows (Eq. 17 divided by ρ_i) at r* into the work matrix and
    /// right-hand sides, with the deflation's aggregates.
    fn assemble(&mut self, dt: f64) {
        let nf = self.particles.len();
        let c = self.consts;
        let prm = &self.params;
        let l0 = prm.dx;
        let w = &mut self.w;
        let scale = c.lambda_lap * c.n0_lap / (2.0 * DIM);
        let air = prm.virtual_air;
        let hydro_air = prm.hydrostatic_air;
        let pprev = &self.particles.p;
        let split = prm.split_density_correction;
        let wendland = prm.density_kernel == DensityKernel::Wendland;
        let (ax, az, nl, links, surf, rho, fx, fz, nd, div) = (
            &w.ax, &w.az, &w.nl, &w.links, &w.surface, &w.rho, &w.fx, &w.fz, &w.nd, &w.div,
        );
        // rows are assembled in parallel into per-row scratch slices (a row has at
        // most as many entries as neighbours), then compacted in row order
        w.scratch.clear();
        w.scratch.resize(nl.idx.len(), (0, 0.0));
        let mut slices = neighbours::split_rows(&mut w.scratch, &nl.start);
        // per row: (diagonal, right-hand side, its density part, entries used)
        let mut rows: Vec<(f64, f64, f64, usize)> = vec![(1.0, 0.0, 0.0, 0); nf];
        par::for_each2(&mut slices, &mut rows, |i, row, out| {
            if surf[i] {
                *out = (1.0, 0.0, 0.0, 0);
                return;
            }
            let mut k = 0;
            // Eq. 17 divided by ρ_i; with the variable-density form the Laplacian carries
            // the pair coefficient 2/(ρ_i+ρ_j) (= 1/ρ for one phase, so Eq. 17 exactly)
            // Eq. 17 divided by ρ_i: divergence part here, density part below
            let mut b = -scale * (1.0 - prm.gamma) / dt * div[i];
            let mut d = 0.0;
            let mut nlap = 0.0;
            let (mut srx, mut srz) = (0.0, 0.0);
            let (mut nw, mut near_surface) = (0.0, false);
            for &j in nl.of(i) {
                let j = j as usize;
                let r = ((ax[j] - ax[i]).powi(2) + (az[j] - az[i]).powi(2)).sqrt();
                if wendland && r < c.re_w {
                    nw += kernel::wendland(r, c.re_w);
                    let m = walls::source(links, nf, j);
                    near_surface |= surf[m];
                }
                let wij = weight(r, c.re_lap);
                if wij <= 0.0 {
                    continue;
                }
                nlap += wij;
                srx += (ax[j] - ax[i]) * wij;
                srz += (az[j] - az[i]) * wij;
                let rj = rho[walls::source(links, nf, j)];
                let wij = wij
                    * if prm.variable_density_ppe {
                        2.0 / (rho[i] + rj)
                    } else {
                        1.0 / rho[i]
                    };
                d += wij;
                // A ghost's pressure is its source's plus the hydrostatic offset ρ f·dr
                // (the same as in the gradient). The body-force part of u* is not
                // mirrored in the ghost velocities (see `gather_velocity`), so the wall
                // condition is not counted twice (measured 2.1× hydrostatic when it was).
                let (m, cst) = if j < nf {
                    (j, 0.0)
                } else {
                    let l = &links[j - nf];
                    let s = l.src as usize;
                    (s, rho[s] * (fx[s] * l.dr[0] + fz[s] * l.dr[1]))
                };
                b += wij * cst;
                if m == i {
                    d -= wij; // own ghost: P_i cancels, only the constant remains
                } else if !surf[m] {
                    row[k] = (m as u32, -wij);
                    k += 1;
                }
            }
            // density-invariance part of Eq. 17 (number density of r_e, or the
            // Wendland volume measure away from the free surface: `DensityKernel`)
            let deep = wendland && !near_surface;
            let e = if deep {
                (nw - c.n0_w) / c.n0_w
            } else {
                (nd[i] - c.n0) / c.n0
            };
            // a deficit is relaxed only with a full Laplacian support: near a free
            // surface it is the truncated support, not spreading (see `compression_only`)
            let e = if prm.compression_only && nlap < FULL_SUPPORT * c.n0_lap && !deep {
                e.max(0.0)
            } else {
                e
            };
            let bd = scale * prm.gamma / (dt * dt) * e;
            if air && hydro_air {
                // the missing part of the support carries the hydrostatic extrapolation
                // P_i + ρ_i f·r_ij, with Σ_missing r W = −Σ_present r W: the row is then
                // exact for a hydrostatic field on any arrangement. The P = 0 air's
                // stiffness is kept for the change of pressure since the last step
                // (defect correction lagged by one step; see `Params::hydrostatic_air`).
                b -= fx[i] * srx + fz[i] * srz;
                let wm = (c.n0_lap - nlap).max(0.0) / rho[i];
                d += wm;
                b += wm * pprev[i];
            } else if air {
                // neighbours missing from the Laplacian's support (the air above a free
                // surface) count as points at P = 0, so the surface condition acts where
                // the liquid ends rather than only at the surface particles
                d += (c.n0_lap - nlap).max(0.0) / rho[i];
            }
            *out = if d <= 0.0 {
                // no coupling at all: treat as free surface (isolated particle)
                (1.0, 0.0, 0.0, 0)
            } else {
                (d, if split { b } else { b + bd }, bd, k)
            };
        });
        let mat = &mut w.mat;
        mat.diag.clear();
        mat.diag.extend(rows.iter().map(|r| r.0));
        w.rhs.clear();
        w.rhs.extend(rows.iter().map(|r| r.1));
        w.rhs_d.clear();
        w.rhs_d.extend(rows.iter().map(|r| r.2));
        mat.start.clear();
        mat.start.push(0);
        let mut end = 0;
        mat.start.extend(rows.iter().map(|r| {
            end += r.3;
            end
        }));
        // the rows are compacted in parallel: an entry-by-entry serial copy was 6 % of the
        // wall time of a Molin step at dx 0.02 on two threads (perf)
        mat.col.resize(end, 0);
        mat.val.resize(end, 0.0);
        let mut cols = neighbours::split_rows(&mut mat.col, &mat.start);
        let mut vals = neighbours::split_rows(&mut mat.val, &mat.start);
        let slices = &slices;
        par::for_each2(&mut cols, &mut vals, |i, c, v| {
            for (t, &(cidx, x)) in slices[i][..c.len()].iter().enumerate() {
                c[t] = cidx;
                v[t] = x;
            }
        });
        aggregates(
            &w.ax[..nf],
            &w.az[..nf],
            &w.surface,
            &rows,
            prm.deflation_cell * l0,
            &mut mat.agg,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 1-D Dirichlet Laplacian, a classic SPD test matrix.
    fn lap1d(n: usize) -> SparseSym {
        let mut a = SparseSym {
            diag: vec![2.0; n],
            start: vec![0],
            ..Default::default()
        };
        for i in 0..n {
            if i > 0 {
                a.col.push((i - 1) as u32);
                a.val.push(-1.0);
            }
            if i + 1 < n {
                a.col.push((i + 1) as u32);
                a.val.push(-1.0);
            }
            a.start.push(a.col.len());
        }
        a
    }

    #[test]
    fn cg_solves_laplacian() {
        let n = 200;
        let a = lap1d(n);
        let xs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.1).sin()).collect();
        let mut b = vec![0.0; n];
        a.matvec(&xs, &mut b);
        let mut x = vec![0.0; n];
        let st = JacobiCg::default().solve(&a, &b, &mut x, 1e-12, 1000);
        assert!(st.converged, "{st:?}");
        let err = xs.iter().zip(&x).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        assert!(err < 1e-8, "{err}");
        // a warm start at the solution needs no iteration
        let st2 = JacobiCg::default().solve(&a, &b, &mut x, 1e-9, 1000);
        assert_eq!(st2.iterations, 0);
    }
}
