//! Deflated conjugate gradients for the pressure Poisson equation (a two-level method: the
//! smooth error that a diagonal preconditioner is slowest on is removed by an exact solve on a
//! coarse space of aggregates; Saad, Yeung, Erhel & Guyomarc'h 2000, "A deflated version of
//! the conjugate gradient algorithm", SIAM J. Sci. Comput. 21, Algorithm 3.2).
//!
//! The coarse space is spanned by the indicator vectors `Z` of aggregates (groups of rows; for
//! the PPE, the particles in one square cell of side `deflation cell` · l0). With
//! `E = Zᵀ A Z` (small, banded, factored once per solve):
//! - the warm start is first corrected, `x ← x + Z E⁻¹ Zᵀ (b − A x)`, so `Zᵀ r = 0`;
//! - each new search direction is `p = z + β p − Z E⁻¹ (A Z)ᵀ z`, A-orthogonal to the
//!   coarse space, with `z = D⁻¹ r` (Jacobi).
//!
//! The iteration count then grows with the aggregate size in particles rather than with the
//! domain size in particles (measured in the README's benchmark table). Everything is summed
//! in a fixed order, so the solve is deterministic for any thread count.

use super::par;
use super::ppe::{CgVectors, JacobiCg, LinearSolver, Operator, SolveStats, SparseSym};

/// Most aggregates one row of A may touch: with cells no smaller than the Laplacian radius
/// (checked by the configuration) a row spans at most 3 × 3 cells, and a periodic image can
/// add as many on the far side. A row beyond it makes the solve fall back to Jacobi-PCG.
const SLOTS: usize = 32;

/// Rows outside every aggregate (their `Z` row is zero): free-surface and isolated rows.
pub const NO_AGGREGATE: u32 = u32::MAX;

/// Deflated, Jacobi-preconditioned CG. Falls back to [`JacobiCg`] for an operator that names
/// no aggregates. Work arrays are kept between calls.
#[derive(Default)]
pub struct DeflatedCg {
    plain: JacobiCg,
    cg: CgVectors,
    coarse: Coarse,
}

/// The coarse space of one solve: A Z by rows (row i's (aggregate, value) pairs are
/// `az[i][..az_len[i]]`), E = Zᵀ A Z factored, and the coarse work vector μ.
#[derive(Default)]
struct Coarse {
    az: Vec<[(u32, f64); SLOTS]>,
    az_len: Vec<u8>,
    e: BandCholesky,
    mu: Vec<f64>,
}

impl Coarse {
    /// `A Z` row by row, and `E = Zᵀ A Z` factored. Returns false if a row touches more than
    /// [`SLOTS`] aggregates or E is not positive definite (then the caller falls back to the
    /// plain solve).
    fn setup(&mut self, a: &SparseSym, m: usize) -> bool {
        let agg = &a.agg[..];
        let n = a.n();
        // A Z: row i of A applied to each aggregate's indicator (a few distinct aggregates per
        // row, in fixed slots so the rows fill in parallel without allocating)
        self.az.resize(n, [(0, 0.0); SLOTS]);
        self.az_len.resize(n, 0);
        par::for_each2(&mut self.az, &mut self.az_len, |i, out, len| {
            let mut k_used = 0usize;
            let mut last = 0usize;
            let mut add = |c: usize, v: f64| {
                let k = agg[c];
                if k == NO_AGGREGATE || k_used > SLOTS {
                    return;
                }
                // neighbours come in cell-scan order, so the last slot hit is usually the one
                if last < k_used && out[last].0 == k {
                    out[last].1 += v;
                    return;
                }
                match out[..k_used].iter().position(|e| e.0 == k) {
                    Some(p) => {
                        out[p].1 += v;
                        last = p;
                    }
                    None if k_used < SLOTS => {
                        out[k_used] = (k, v);
                        last = k_used;
                        k_used += 1;
                    }
                    None => k_used = SLOTS + 1,
                }
            };
            add(i, a.diag[i]);
            for e in a.start[i]..a.start[i + 1] {
                add(a.col[e] as usize, a.val[e]);
            }
            *len = k_used.min(SLOTS + 1) as u8;
        });
        if self.az_len.iter().any(|&l| l as usize > SLOTS) {
            return false;
        }
        // E = Zᵀ (A Z): row k of E sums the A Z rows of aggregate k. Only its lower band is
        // stored, as the symmetric part ½(E + Eᵀ) (E itself when A is symmetric, as the PPE's
        // is up to rounding with the pair coefficient)
        let mut bw = 0;
        for i in 0..n {
            let k = agg[i];
            if k == NO_AGGREGATE {
                continue;
            }
            for &(l, _) in &self.az[i][..self.az_len[i] as usize] {
                bw = bw.max(k.abs_diff(l) as usize);
            }
        }
        self.e.reset(m, bw);
        for i in 0..n {
            let k = agg[i];
            if k == NO_AGGREGATE {
                continue;
            }
            for &(l, v) in &self.az[i][..self.az_len[i] as usize] {
                let (hi, lo) = (k.max(l) as usize, k.min(l) as usize);
                self.e.add(hi, lo, if hi == lo { v } else { 0.5 * v });
            }
        }
        self.mu.resize(m, 0.0);
        self.e.factor()
    }

    /// μ = E⁻¹ Zᵀ v (Zᵀ v: the sum of v over each aggregate, in row order).
    fn solve_sum(&mut self, agg: &[u32], v: &[f64]) {
        self.mu.iter_mut().for_each(|x| *x = 0.0);
        for (i, &k) in agg.iter().enumerate() {
            if k != NO_AGGREGATE {
                self.mu[k as usize] += v[i];
            }
        }
        self.e.solve(&mut self.mu);
    }

    /// μ = E⁻¹ (A Z)ᵀ v.
    fn solve_az(&mut self, v: &[f64]) {
        self.mu.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..v.len() {
            for &(k, c) in &self.az[i][..self.az_len[i] as usize] {
                self.mu[k as usize] += c * v[i];
            }
        }
        self.e.solve(&mut self.mu);
    }
}

impl Coarse {
    /// (Z μ)_i: the coarse value of row i's aggregate (0 outside every aggregate).
    #[inline(always)]
    fn at(&self, agg: &[u32], i: usize) -> f64 {
        if agg[i] != NO_AGGREGATE {
            self.mu[agg[i] as usize]
        } else {
            0.0
        }
    }
}

impl LinearSolver for DeflatedCg {
    fn solve(&mut self, op: &dyn Operator, b: &[f64], x: &mut [f64], rel_tol: f64, max_iter: usize) -> SolveStats {
        let n = op.n();
        let a = match op.assembled() {
            Some(a) if a.agg.len() == n => a,
            _ => return self.plain.solve(op, b, x, rel_tol, max_iter),
        };
        let agg = &a.agg[..];
        let m = agg
            .iter()
            .filter(|&&k| k != NO_AGGREGATE)
            .map(|&k| k as usize + 1)
            .max()
            .unwrap_or(0);
        let bnorm = par::sum(n, |i| b[i] * b[i]).sqrt();
        let Self { plain, cg, coarse } = self;
        if m == 0 || bnorm == 0.0 || !coarse.setup(a, m) {
            return plain.solve(a, b, x, rel_tol, max_iter);
        }
        cg.prepare(&a.diag);
        // coarse correction of the warm start: x ← x + Z E⁻¹ Zᵀ (b − A x), and r −= (A Z) μ
        // (no second product with A)
        cg.residual(a, b, x);
        coarse.solve_sum(agg, &cg.r);
        {
            let c = &*coarse;
            par::for_each2(x, &mut cg.r, |i, xi, ri| {
                *xi += c.at(agg, i);
                for &(k, v) in &c.az[i][..c.az_len[i] as usize] {
                    *ri -= v * c.mu[k as usize];
                }
            });
        }
        // first direction p = z − Z E⁻¹ (A Z)ᵀ z, then p = z + β p − Z E⁻¹ (A Z)ᵀ z
        cg.precondition();
        coarse.solve_az(&cg.z);
        {
            let (c, z) = (&*coarse, &cg.z);
            par::update(&mut cg.p, |i, pi| *pi = z[i] - c.at(agg, i));
        }
        cg.iterate(a, x, bnorm, rel_tol, max_iter, |z, p, beta| {
            coarse.solve_az(z);
            let c = &*coarse;
            par::update(p, |i, pi| *pi = z[i] + beta * *pi - c.at(agg, i));
        })
    }
}

/// Cholesky factorisation of a symmetric positive definite band matrix, lower band stored
/// row by row: `l[k * (bw + 1) + (k − j)]` holds entry (k, j) for k − bw ≤ j ≤ k.
#[derive(Default)]
struct BandCholesky {
    m: usize,
    bw: usize,
    l: Vec<f64>,
}

impl BandCholesky {
    fn reset(&mut self, m: usize, bw: usize) {
        self.m = m;
        self.bw = bw;
        self.l.clear();
        self.l.resize(m * (bw + 1), 0.0);
    }

    #[inline(always)]
    fn at(&self, k: usize, j: usize) -> usize {
        k * (self.bw + 1) + (k - j)
    }

    /// Adds v to entry (k, j), j ≤ k.
    fn add(&mut self, k: usize, j: usize, v: f64) {
        let at = self.at(k, j);
        self.l[at] += v;
    }

    /// In place, A = L Lᵀ; false if a pivot is not positive, or below 1e-12 of its diagonal
    /// entry (E numerically singular).
    fn factor(&mut self) -> bool {
        let (m, bw) = (self.m, self.bw);
        for k in 0..m {
            let lo = k.saturating_sub(bw);
            let d0 = self.l[self.at(k, k)];
            for j in lo..=k {
                let mut s = self.l[self.at(k, j)];
                // Σ_{p < j} L_kp L_jp over the band of both rows
                for p in lo.max(j.saturating_sub(bw))..j {
                    s -= self.l[self.at(k, p)] * self.l[self.at(j, p)];
                }
                if j == k {
                    if s <= 1e-12 * d0 || !s.is_finite() {
                        return false;
                    }
                    let at = self.at(k, k);
                    self.l[at] = s.sqrt();
                } else {
                    let at = self.at(k, j);
                    self.l[at] = s / self.l[self.at(j, j)];
                }
            }
        }
        true
    }

    /// y ← A⁻¹ y with the factors.
    fn solve(&self, y: &mut [f64]) {
        let (m, bw) = (self.m, self.bw);
        for k in 0..m {
            let mut s = y[k];
            for j in k.saturating_sub(bw)..k {
                s -= self.l[self.at(k, j)] * y[j];
            }
            y[k] = s / self.l[self.at(k, k)];
        }
        for k in (0..m).rev() {
            let mut s = y[k];
            for j in k + 1..(k + bw + 1).min(m) {
                s -= self.l[self.at(j, k)] * y[j];
            }
            y[k] = s / self.l[self.at(k, k)];
        }
    }
}

/// The deflated CG's aggregates (see the module doc): the coupled particles binned in square
/// cells of side `cell` (m), numbered in cell order (z-major, so E = Zᵀ A Z is banded);
/// free-surface and uncoupled rows belong to none. `cell` = 0: no aggregates.
pub(super) fn aggregates(
    x: &[f64],
    z: &[f64],
    surf: &[bool],
    rows: &[(f64, f64, f64, usize)],
    cell: f64,
    agg: &mut Vec<u32>,
) {
    agg.clear();
    if cell <= 0.0 || x.is_empty() {
        return;
    }
    let coupled = |i: usize| !surf[i] && rows[i].3 > 0;
    let lo = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let (x0, z0) = (lo(x), lo(z));
    let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    // clamped in f64 first, so a stray (huge or non-finite) coordinate cannot overflow
    let cells = |v: f64| (v / cell).clamp(0.0, 65535.0) as usize;
    let ncx = cells(hi - x0) + 1;
    let key = |i: usize| cells(z[i] - z0) * ncx + cells(x[i] - x0).min(ncx - 1);
    let own: Vec<Option<usize>> = (0..x.len()).map(|i| coupled(i).then(|| key(i))).collect();
    let mut keys: Vec<usize> = own.iter().flatten().copied().collect();
    keys.sort_unstable();
    keys.dedup();
    agg.extend(own.iter().map(|k| match k {
        Some(k) => keys.binary_search(k).expect("key listed") as u32,
        None => NO_AGGREGATE,
    }));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mps::ppe::SparseSym;

    /// 2-D five-point Dirichlet Laplacian on an n × n grid, aggregates of a × a points.
    fn lap2d(n: usize, a: usize) -> SparseSym {
        let mut m = SparseSym {
            start: vec![0],
            ..Default::default()
        };
        let na = n.div_ceil(a);
        for iz in 0..n {
            for ix in 0..n {
                m.diag.push(4.0);
                for (dx, dz) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                    let (jx, jz) = (ix as i64 + dx, iz as i64 + dz);
                    if jx >= 0 && jz >= 0 && (jx as usize) < n && (jz as usize) < n {
                        m.col.push((jz as usize * n + jx as usize) as u32);
                        m.val.push(-1.0);
                    }
                }
                m.start.push(m.col.len());
                m.agg.push(((iz / a) * na + ix / a) as u32);
            }
        }
        m
    }

    #[test]
    fn band_cholesky_solves_a_band_system() {
        // tridiagonal [−1 4 −1] plus a second band of 0.5: solve against a known x
        let m = 30;
        let mut c = BandCholesky::default();
        c.reset(m, 2);
        let entry = |k: usize, j: usize| match k - j {
            0 => 4.0,
            1 => -1.0,
            _ => 0.5,
        };
        for k in 0..m {
            for j in k.saturating_sub(2)..=k {
                c.add(k, j, entry(k, j));
            }
        }
        let xs: Vec<f64> = (0..m).map(|i| (i as f64 * 0.3).cos()).collect();
        let mut y = vec![0.0; m];
        for k in 0..m {
            for j in 0..m {
                let (hi, lo) = (k.max(j), k.min(j));
                if hi - lo <= 2 {
                    y[k] += entry(hi, lo) * xs[j];
                }
            }
        }
        assert!(c.factor());
        c.solve(&mut y);
        let err = y.iter().zip(&xs).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(err < 1e-12, "{err}");
    }

    /// Same solution as plain Jacobi-PCG to the tolerance, in far fewer iterations on a
    /// Laplacian whose condition grows with the grid.
    #[test]
    fn deflation_matches_jacobi_and_cuts_iterations() {
        let n = 64;
        let a = lap2d(n, 8);
        let xs: Vec<f64> = (0..n * n)
            .map(|i| ((i % n) as f64 * 0.05).sin() + (i / n) as f64 * 0.01)
            .collect();
        let mut b = vec![0.0; n * n];
        a.matvec(&xs, &mut b);
        let mut x1 = vec![0.0; n * n];
        let mut x2 = vec![0.0; n * n];
        let s1 = JacobiCg::default().solve(&a, &b, &mut x1, 1e-10, 10_000);
        let s2 = DeflatedCg::default().solve(&a, &b, &mut x2, 1e-10, 10_000);
        assert!(s1.converged && s2.converged, "{s1:?} {s2:?}");
        let err = x2.iter().zip(&xs).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        assert!(err < 1e-7, "{err}");
        // measured 200 → 69 (64 aggregates of 8 × 8 points)
        assert!(s2.iterations * 2 < s1.iterations, "{s1:?} {s2:?}");
        // rows outside every aggregate are allowed (the free surface's identity rows)
        let mut a3 = a.clone();
        for k in 0..n {
            a3.agg[k] = NO_AGGREGATE;
        }
        let mut x3 = vec![0.0; n * n];
        let s3 = DeflatedCg::default().solve(&a3, &b, &mut x3, 1e-10, 10_000);
        assert!(s3.converged, "{s3:?}");
        let err3 = x3.iter().zip(&xs).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        assert!(err3 < 1e-7, "{err3}");
    }
}
