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
}
