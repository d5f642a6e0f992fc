//! Linear algebra for the pressure Poisson equation (paper Eq. 17): a sparse symmetric matrix
//! with its diagonal stored apart, and a Jacobi-preconditioned conjugate-gradient solver
//! behind the [`LinearSolver`] trait (as in MPS-Basic, so another solver can be swapped in).

use super::par;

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
