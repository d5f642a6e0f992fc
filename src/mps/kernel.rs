//! Kernels: the MPS weight of Eq. 3 and the Gaussian smoothing kernel of Eq. 12.

/// MPS weight function (paper Eq. 3) in the continuous form of MLParticle-SJTU:
/// `W(r) = r_e / (0.85 r + 0.15 r_e) − 1` for `r < r_e`, 0 beyond.
///
/// The paper prints it without the "− 1", which makes W jump from 1 to 0 at `r_e`; the "− 1"
/// form is continuous at `r_e` (W(r_e) = 0) and is what the solver the paper builds on uses.
#[inline(always)]
pub fn weight(r: f64, re: f64) -> f64 {
    if r < re {
        re / (0.85 * r + 0.15 * re) - 1.0
    } else {
        0.0
    }
}

/// Gaussian smoothing kernel of Eq. 12, `G(r) = 9/(π r_s²) exp(−9 r²/r_s²)`, truncated at r_s
/// (where it has fallen to e⁻⁹ ≈ 1.2e-4 of its peak). It integrates to 1 over the plane.
#[inline(always)]
pub fn gauss(r2: f64, rs: f64) -> f64 {
    let rs2 = rs * rs;
    if r2 < rs2 {
        9.0 / (std::f64::consts::PI * rs2) * (-9.0 * r2 / rs2).exp()
    } else {
        0.0
    }
}

/// Wendland C2 kernel (unnormalised) of support `h`: `(1 − r/h)⁴ (1 + 4 r/h)` for `r < h`.
///
/// Outside the paper: the volume measure of [`crate::mps::Params::density_kernel`]. Being
/// smooth with W′(0) = W′(h) = 0, its sum over a disordered arrangement is a far less biased
/// measure of the particle density than the convex MPS weight, which reads disorder as
/// compression (measured in the tests below).
#[inline(always)]
pub fn wendland(r: f64, h: f64) -> f64 {
    if r < h {
        let q = r / h;
        let a = 1.0 - q;
        a * a * a * a * (1.0 + 4.0 * q)
    } else {
        0.0
    }
}

/// Σ w(r) over the neighbours of an interior particle of the square lattice of spacing `l0`,
/// for a kernel `w` of support `h`.
pub fn lattice_sum(l0: f64, h: f64, w: impl Fn(f64) -> f64) -> f64 {
    let m = (h / l0).ceil() as i64 + 1;
    let mut n = 0.0;
    for i in -m..=m {
        for j in -m..=m {
            if i != 0 || j != 0 {
                n += w(l0 * ((i * i + j * j) as f64).sqrt());
            }
        }
    }
    n
}

/// Lattice sums of a full-support interior particle on a square lattice of spacing `l0`:
/// `(n0, lambda)` with n0 = Σ W (Eq. 6) and λ = Σ W r² / Σ W (Eq. 9).
pub fn lattice_constants(l0: f64, re: f64) -> (f64, f64) {
    let m = (re / l0).ceil() as i64 + 1;
    let (mut n0, mut wr2) = (0.0, 0.0);
    for i in -m..=m {
        for j in -m..=m {
            if i == 0 && j == 0 {
                continue;
            }
            let r = l0 * ((i * i + j * j) as f64).sqrt();
            let w = weight(r, re);
            n0 += w;
            wr2 += w * r * r;
        }
    }
    (n0, wr2 / n0)
}

/// |F⁰| of Eq. 19: the asymmetry function (Eq. 18) of a particle on a flat free surface of the
/// initial lattice (all neighbours on its own row or below).
pub fn surface_asymmetry(l0: f64, re: f64) -> f64 {
    let m = (re / l0).ceil() as i64 + 1;
    let (mut n, mut fz) = (0.0, 0.0);
    for i in -m..=m {
        for j in -m..=0 {
            if i == 0 && j == 0 {
                continue;
            }
            let r = l0 * ((i * i + j * j) as f64).sqrt();
            let w = weight(r, re);
            n += w;
            fz += (j as f64 * l0) / r * w;
        }
    }
    2.0 / n * fz.abs()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weight_is_continuous_and_positive_inside() {
        let re = 2.1;
        assert!((weight(re * (1.0 - 1e-12), re)).abs() < 1e-10);
        assert_eq!(weight(re, re), 0.0);
        assert!((weight(0.0, re) - (1.0 / 0.15 - 1.0)).abs() < 1e-12);
        let mut last = f64::INFINITY;
        for k in 0..100 {
            let w = weight(re * k as f64 / 100.0, re);
            assert!(w > 0.0 && w < last);
            last = w;
        }
    }

    #[test]
    fn gaussian_integrates_to_one() {
        let rs = 1.0;
        let h = 0.005;
        let m = (rs / h) as i64 + 1;
        let mut s = 0.0;
        for i in -m..=m {
            for j in -m..=m {
                let r2 = ((i * i + j * j) as f64) * h * h;
                s += gauss(r2, rs) * h * h;
            }
        }
        assert!((s - 1.0).abs() < 2e-4, "{s}");
    }

    #[test]
    fn lattice_lambda_close_to_continuum() {
        // λ → ∫W r³ dr / ∫W r dr for fine lattices; check n0 is lattice-independent in units.
        let (n1, l1) = lattice_constants(1.0, 2.1);
        let (n2, l2) = lattice_constants(0.01, 0.021);
        assert!((n1 - n2).abs() < 1e-9 && (l1 - l2 * 1e4).abs() < 1e-6);
    }

    /// Why the density term uses the Wendland sum: on a disordered arrangement with exactly the
    /// lattice's particle density, the convex MPS weight reads compression, and the Wendland sum
    /// reads much less of it. Lattice 60 × 60, each particle displaced uniformly by up to
    /// ±0.2 l0 per axis (fixed seed); interior particles only. Measured: MPS n/n⁰ = 1.034,
    /// Wendland (3 l0) 1.012 (1.005 at 4 l0). The test asks for under 40 % of the MPS bias.
    /// (In the sloshing Molin roll's own arrangement at 6 s the Wendland sum read 0.984 against
    /// a particle count of 0.985 of the lattice's, and the MPS n 0.999.)
    #[test]
    fn wendland_sum_is_less_biased_by_disorder() {
        let (l0, m) = (1.0, 60usize);
        let mut seed: u64 = 12345;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut pts = Vec::new();
        for i in 0..m {
            for j in 0..m {
                pts.push((i as f64 + 0.4 * rnd(), j as f64 + 0.4 * rnd()));
            }
        }
        let (re, hw) = (2.1, 3.0);
        let (n0, _) = lattice_constants(l0, re);
        let nw0 = lattice_sum(l0, hw, |r| wendland(r, hw));
        let (mut sm, mut sw, mut k) = (0.0, 0.0, 0.0);
        for &(xi, zi) in &pts {
            if !(10.0..=50.0).contains(&xi) || !(10.0..=50.0).contains(&zi) {
                continue;
            }
            let (mut n, mut nw) = (0.0, 0.0);
            for &(xj, zj) in &pts {
                let r = (xj - xi).hypot(zj - zi);
                if r > 0.0 {
                    n += weight(r, re);
                    nw += wendland(r, hw);
                }
            }
            sm += n / n0;
            sw += nw / nw0;
            k += 1.0;
        }
        let (mps, wend) = (sm / k, sw / k);
        println!("disordered lattice: MPS n/n0 = {mps:.4}, Wendland {wend:.4}");
        assert!(mps - 1.0 > 0.01, "MPS {mps}");
        assert!((wend - 1.0).abs() < 0.4 * (mps - 1.0), "Wendland {wend}, MPS {mps}");
    }

    #[test]
    fn wendland_is_one_at_zero_and_vanishes_at_its_support() {
        assert_eq!(wendland(0.0, 3.0), 1.0);
        assert_eq!(wendland(3.0, 3.0), 0.0);
        assert!(wendland(3.0 * (1.0 - 1e-4), 3.0) < 1e-15);
        // the lattice sum scales with l0 only through r/h
        let a = lattice_sum(1.0, 3.0, |r| wendland(r, 3.0));
        let b = lattice_sum(0.02, 0.06, |r| wendland(r, 0.06));
        assert!((a - b).abs() < 1e-12, "{a} {b}");
    }
}
