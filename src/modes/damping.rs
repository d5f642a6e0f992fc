//! Laminar boundary-layer damping of the linear modes: the default damping ratio of the
//! modal model ([`super::forced`]) and the physical floor that the MPS free decays of the
//! validation suite (row j) are judged against.
//!
//! Stokes layers, dissipation ½ρU²√(νω/2) per unit area, ζ = D/(2ωE) (Keulegan 1959;
//! Faltinsen & Timokha 2009, ch. 6; the shared notes, consistent-mps-operators.md).

/// One liquid layer for [`laminar_zeta`]: density (kg/m³), kinematic viscosity (m²/s) and
/// thickness (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViscousLayer {
    pub rho: f64,
    pub nu: f64,
    pub h: f64,
}

/// Free-surface mode n = 1 of one layer in a 2-D tank (length `l`, depth `h`, kinematic
/// viscosity `nu`): Stokes layers on the walls and the bottom plus the bulk,
/// `ζ ≈ √(ν/(2ω)) [1/L + k(1 − 2h/L)/sinh 2kh] + 2νk²/ω` (after Keulegan 1959).
pub fn laminar_zeta_free_surface(l: f64, h: f64, nu: f64, g: f64) -> f64 {
    let k = std::f64::consts::PI / l;
    let omega = (g * k * (k * h).tanh()).sqrt();
    (nu / (2.0 * omega)).sqrt() * (1.0 / l + k * (1.0 - 2.0 * h / l) / (2.0 * k * h).sinh()) + 2.0 * nu * k * k / omega
}

/// Laminar boundary-layer estimate of the damping ratio of a linear mode of N layers (top to
/// bottom) in a 2-D tank of length `l`: wavenumber `k`, frequency `omega`, interface
/// amplitudes `shape` (free surface first). The potential flow of each layer follows from the
/// interfaces' kinematic conditions; the time-averaged dissipation is that of Stokes layers,
/// `½ ρ U² √(νω/2)` per unit area on the side walls (vertical velocity) and the bottom, and
/// `½ ΔU² √(ω/2) a₁a₂/(a₁+a₂)`, `a = ρ√ν`, at each liquid–liquid interface (the slip of the two
/// potential flows); ζ = D/(2ωE) with E = Σ ½ g Δρ_i a_i² L/2. For two layers under a lid
/// this is the interfacial formula of the shared notes; the free-surface meniscus and the bulk
/// are left out (both smaller here).
pub fn laminar_zeta(layers: &[ViscousLayer], shape: &[f64], k: f64, omega: f64, l: f64, g: f64) -> f64 {
    let n = layers.len();
    let amp = |i: usize| if i < n { shape[i] } else { 0.0 };
    let mut energy = 0.0;
    for i in 0..n {
        let drho = layers[i].rho - if i == 0 { 0.0 } else { layers[i - 1].rho };
        energy += 0.5 * g * drho * amp(i).powi(2) * 0.5 * l;
    }
    // tangential velocity amplitudes at the bottom (s = 0) and top (s = h) of layer j
    let u_bottom = |j: usize| {
        let (h, at, ab) = (layers[j].h, amp(j), amp(j + 1));
        omega / (k * h).sinh() * (at - ab * (k * h).cosh())
    };
    let u_top = |j: usize| {
        let (h, at, ab) = (layers[j].h, amp(j), amp(j + 1));
        omega / (k * h).sinh() * (at * (k * h).cosh() - ab)
    };
    let mut diss = 0.0;
    for (j, lay) in layers.iter().enumerate() {
        let stokes = 0.5 * lay.rho * (lay.nu * omega / 2.0).sqrt();
        // both side walls: ∫ w(s)² ds, w = ω (a_top sinh ks + a_bot sinh k(h − s)) / sinh kh
        let m = 400;
        let ds = lay.h / m as f64;
        let mut int = 0.0;
        for q in 0..=m {
            let s = q as f64 * ds;
            let w = omega * (amp(j) * (k * s).sinh() + amp(j + 1) * (k * (lay.h - s)).sinh()) / (k * lay.h).sinh();
            let wt = if q == 0 || q == m { 0.5 } else { 1.0 };
            int += wt * w * w * ds;
        }
        diss += 2.0 * stokes * int;
        if j == n - 1 {
            diss += stokes * u_bottom(j).powi(2) * 0.5 * l;
        } else {
            let below = &layers[j + 1];
            let (a1, a2) = (lay.rho * lay.nu.sqrt(), below.rho * below.nu.sqrt());
            let slip = u_bottom(j) - u_top(j + 1);
            diss += 0.5 * slip * slip * (omega / 2.0).sqrt() * a1 * a2 / (a1 + a2) * 0.5 * l;
        }
    }
    diss / (2.0 * omega * energy)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// N = 1 against the closed form less its bulk term (which `laminar_zeta` leaves out).
    #[test]
    fn one_layer_matches_the_closed_form() {
        let (l, h, nu, g) = (0.6, 0.2, 1e-6, 9.81);
        let k = std::f64::consts::PI / l;
        let omega = (g * k * (k * h).tanh()).sqrt();
        let ours = laminar_zeta(&[ViscousLayer { rho: 1000.0, nu, h }], &[1.0], k, omega, l, g);
        let closed = laminar_zeta_free_surface(l, h, nu, g) - 2.0 * nu * k * k / omega;
        assert!((ours / closed - 1.0).abs() < 0.01, "{ours} vs {closed}");
    }
}
