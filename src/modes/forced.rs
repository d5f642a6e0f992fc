//! The forced, damped linear modal model of the layered tank (SPEC §6): the natural modes of
//! [`super::natural_modes`], each a damped oscillator driven by the linearised tank-frame body
//! force, summed at the probes for the interface elevations and integrated for the force and
//! moment, in the frames, units and breadth scaling of the MPS loads (`probe::LoadMeter`).
//!
//! # Equations
//! Tank frame, origin at the bottom-left corner, x ∈ [0, L]; N layers numbered from the top,
//! interface i on top of layer i at rest height z_i (z_0 = free surface), Δρ_i = ρ_i − ρ_{i−1}
//! (ρ_{−1} = 0). Linearised, the body force of SPEC §3 is `f = (e_x − αz, −g + e_z + αx)`
//! with `e = Rᵀg − a_O + g ẑ` at the origin and α = θ̈ (Coriolis and centrifugal terms are
//! quadratic). The absolute flow of layer j is `v_O·r + θ̇ Ψ_j + φ_j`: Ψ_j is the
//! Stokes–Joukowski potential of the rest rectangle of layer j and φ_j carries the interface
//! motion. With η_i = Σ_n β_in cos(k_n x), k_n = nπ/L, and x = L/2 + Σ_n b_n cos(k_n x),
//! `b_n = −4/(L k_n²)` for odd n (0 for even n, which the drive does not excite), each
//! horizontal mode obeys
//!
//! ```text
//! (1/k) M β̈ + K β = b_n (Δρ e_x − G α),   G_i = Δρ_i z_i − (2/k)(ρ_i tanh(k h_i/2) + ρ_{i−1} tanh(k h_{i−1}/2))
//! ```
//!
//! with K, M those of the natural modes; for N = 1 this is Faltinsen's
//! `β̈ + σ²β = (4/(nπ)) tanh(kh) [−e_x − (2/k) tanh(kh/2) θ̈]` (about the free surface). In
//! the modal coordinates β = Σ_m e_m q_m (M-orthogonal shapes, modal mass μ_m = e_mᵀMe_m/k)
//! `q̈_m + 2ζ_m ω_m q̇_m + ω_m² q_m = b_n e_mᵀ(Δρ e_x − G α)/μ_m`. The loads follow from the
//! momentum balance `F = Σ m f − d/dt Σ m v`, `M_y = Σ m r×f − d/dt Σ m r×v` (the MPS's):
//!
//! ```text
//! F_x = m e_x − Z₁ α − Σ_m w_m q̈_m
//! F_z = m (e_z − g) + X₁ α
//! M_y = Z₁ e_x − X₁ (e_z − g) − I_Ψ α + g Σ_m w_m q_m − Σ_m v_m q̈_m
//! w_m = (L/2) b_n Δρᵀe_m,   v_m = (L/2) b_n Gᵀe_m,   I_Ψ = Σ_j ρ_j [L(z_t³ − z_b³)/3 + (64/L) Σ_odd tanh(k h_j/2)/k⁵]
//! ```
//!
//! (m, X₁, Z₁ the liquid's mass and first moments per metre; I_Ψ its effective moment of inertia
//! about the origin, 0.156 of the frozen liquid's for a full square about its centre), times the
//! breadth. The modes kept are n = 1, 3, …, 2K−1 for each of the N branches. The quasi-static
//! response of the modes left out is added as a feedthrough (the exact static sum minus that of
//! the kept modes), so a slow tilt or sway gives the exact linear elevations; their inertia
//! (a (ω/ω_n)² fraction) is left out.

use super::damping::{laminar_zeta, ViscousLayer};
use super::{natural_modes, LayerSpec, ModesError};
use std::f64::consts::PI;

/// Terms of the series sums (static correction, I_Ψ): odd n up to this. Their terms fall as
/// n⁻³ or faster, so the truncation is below 1e-10 relative.
const N_SERIES: usize = 200_001;

/// Everything the model is built from.
#[derive(Clone, Debug)]
pub struct ModalSpec {
    /// Layers top to bottom (density, thickness, tension of the interface on top).
    pub layers: Vec<LayerSpec>,
    /// Pa·s, dynamic viscosity of each layer (for the laminar default damping).
    pub viscosity: Vec<f64>,
    /// m, tank length.
    pub length: f64,
    /// m/s².
    pub gravity: f64,
    /// m, breadth normal to the section; the loads are per metre times this.
    pub breadth: f64,
    /// m from the left wall, one per probe.
    pub probes: Vec<f64>,
    /// Horizontal modes kept per branch (n = 1, 3, …, 2K−1). At least 1.
    pub modes_per_branch: usize,
    /// Damping ratios: empty = the laminar estimate of each mode ([`laminar_zeta`]); one value
    /// for every mode; N values, one per branch (ascending frequency); or N·K values, one per
    /// mode (branch-major in n). Each in [0, 1).
    pub damping: Vec<f64>,
}

/// The linearised drive: the body force at the tank origin less gravity, and the angular
/// acceleration (SPEC §3, tank frame).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Drive {
    /// m/s², e_x = g_x − a_Ox (gravity tilt less the origin's acceleration along x).
    pub ex: f64,
    /// m/s², e_z = g_z − a_Oz + g (zero at rest).
    pub ez: f64,
    /// rad/s², α = θ̈ about +y.
    pub alpha: f64,
}

impl Drive {
    /// From the solver's kinematics (ω enters only quadratically).
    pub fn from_kinematics(kin: &crate::mps::Kinematics, gravity: f64) -> Self {
        Self {
            ex: kin.g[0] - kin.a_o[0],
            ez: kin.g[1] - kin.a_o[1] + gravity,
            alpha: kin.alpha,
        }
    }
    pub fn as_array(&self) -> [f64; 3] {
        [self.ex, self.ez, self.alpha]
    }
}

/// One kept mode.
#[derive(Clone, Debug, PartialEq)]
pub struct ForcedMode {
    /// Horizontal mode number (odd).
    pub n: usize,
    /// rad/m
    pub k: f64,
    /// 0 = lowest frequency of this n.
    pub branch: usize,
    pub label: String,
    /// rad/s
    pub omega: f64,
    /// Damping ratio.
    pub zeta: f64,
    /// Interface amplitudes, free surface first, max |·| = 1: q_m is in metres.
    pub shape: Vec<f64>,
    /// (m/s²)/(m/s²) and (m/s²)/(rad/s²): q̈ + 2ζωq̇ + ω²q = force[0] e_x + force[2] α
    /// (force[1], the e_z column, is 0).
    pub force: [f64; 3],
}

/// The model: modes, and the outputs as `y = y_rest + C [q; q̇] + D d` with d = [e_x, e_z, α].
/// Outputs: the elevation (m above the bottom) of each interface at each probe, probe-major
/// (probe p, interface i at p·N + i), then F_x, F_z (N) and M_y (N·m), the load the liquid
/// exerts on the tank in the tank frame, moment about the origin.
#[derive(Clone, Debug)]
pub struct ModalModel {
    pub spec: ModalSpec,
    pub modes: Vec<ForcedMode>,
    /// Output rows over the states [q_0, q̇_0, q_1, q̇_1, …].
    pub c: Vec<Vec<f64>>,
    /// Output rows over the drive [e_x, e_z, α].
    pub d: Vec<[f64; 3]>,
    /// Rest outputs: rest levels, 0, −m g B, X₁ g B.
    pub y_rest: Vec<f64>,
    /// Output names: `<probe>/<interface index>` is set by the caller; here "eta_p<p>_i<i>",
    /// "fx", "fz", "my".
    pub output_names: Vec<String>,
}

/// The modal state: q and q̇ per mode, m and m/s.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModalState {
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
}

/// Odd n = 1, 3, … up to `n_max`.
fn odd(from: usize, n_max: usize) -> impl Iterator<Item = usize> {
    (from..=n_max).filter(|n| n % 2 == 1)
}

fn b_n(n: usize, length: f64) -> f64 {
    let k = n as f64 * PI / length;
    if n % 2 == 1 {
        -4.0 / (length * k * k)
    } else {
        0.0
    }
}

/// Rest geometry of the stack: interface heights z_i (free surface first), Δρ_i.
fn stack(layers: &[LayerSpec]) -> (Vec<f64>, Vec<f64>) {
    let mut z = Vec::with_capacity(layers.len());
    let mut level: f64 = layers.iter().map(|l| l.thickness).sum();
    for l in layers {
        z.push(level);
        level -= l.thickness;
    }
    let drho = (0..layers.len())
        .map(|i| layers[i].density - if i == 0 { 0.0 } else { layers[i - 1].density })
        .collect();
    (z, drho)
}

/// G_i of the α forcing for wavenumber k (module docs).
fn g_vector(layers: &[LayerSpec], z: &[f64], drho: &[f64], k: f64) -> Vec<f64> {
    (0..layers.len())
        .map(|i| {
            let t = |j: usize| layers[j].density * (k * layers[j].thickness / 2.0).tanh();
            let above = if i == 0 { 0.0 } else { t(i - 1) };
            drho[i] * z[i] - 2.0 / k * (t(i) + above)
        })
        .collect()
}

/// Stiffness K_ii = g Δρ_i + σ_i k².
fn stiffness(layers: &[LayerSpec], drho: &[f64], g: f64, k: f64) -> Vec<f64> {
    (0..layers.len())
        .map(|i| g * drho[i] + layers[i].sigma_top * k * k)
        .collect()
}

/// Σ_n b_n cos(k_n x) / (1 + (k_n/k_c)²) over all odd n: the static response of an interface
/// with tension to a unit tilt of the body force, times g, in closed form: the Neumann solution
/// of y − y''/k_c² = x − L/2, `y = (x − L/2) − sinh(k_c (x − L/2)) / (k_c cosh(k_c L/2))`
/// (k_c = √(gΔρ/σ); the second term is absent without tension).
fn static_tilt(x: f64, length: f64, kc: f64) -> f64 {
    let xs = x - length / 2.0;
    if !kc.is_finite() {
        return xs;
    }
    // sinh(k_c xs)/cosh(k_c L/2) without overflow (k_c L/2 reaches ~10³ at a free surface)
    let a = xs.abs();
    let ratio = ((kc * (a - length / 2.0)).exp() - (-kc * (a + length / 2.0)).exp()) / (1.0 + (-kc * length).exp());
    xs - xs.signum() * ratio / kc
}

impl ModalModel {
    pub fn new(spec: &ModalSpec) -> Result<Self, ModesError> {
        let nl = spec.layers.len();
        let kk = spec.modes_per_branch;
        if kk == 0 {
            return Err(ModesError::BadModeNumber(0));
        }
        let bad = |name: &'static str, value: f64| ModesError::BadParameter { name, value };
        if !(spec.breadth.is_finite() && spec.breadth > 0.0) {
            return Err(bad("breadth", spec.breadth));
        }
        if spec.viscosity.len() != nl || spec.viscosity.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(bad("viscosity (one per layer, >= 0)", spec.viscosity.len() as f64));
        }
        if ![0, 1, nl, nl * kk].contains(&spec.damping.len()) {
            return Err(bad("damping (count: 0, 1, N or N*K)", spec.damping.len() as f64));
        }
        if let Some(&z) = spec
            .damping
            .iter()
            .find(|z| !(z.is_finite() && (0.0..1.0).contains(*z)))
        {
            return Err(bad("damping ratio (in [0, 1))", z));
        }
        if let Some(&x) = spec
            .probes
            .iter()
            .find(|x| !(x.is_finite() && (0.0..=spec.length).contains(*x)))
        {
            return Err(bad("probe x (in [0, L])", x));
        }
        let (l, g) = (spec.length, spec.gravity);
        let (z, drho) = stack(&spec.layers);
        let visc: Vec<ViscousLayer> = (0..nl)
            .map(|j| ViscousLayer {
                rho: spec.layers[j].density,
                nu: spec.viscosity[j] / spec.layers[j].density,
                h: spec.layers[j].thickness,
            })
            .collect();
        let mut modes = Vec::with_capacity(nl * kk);
        // per mode: w_m, v_m (load weights)
        let mut weights = Vec::with_capacity(nl * kk);
        for (ni, n) in odd(1, 2 * kk - 1).enumerate() {
            let natural = natural_modes(&spec.layers, l, g, n)?;
            let k = natural[0].k;
            let (_, mm) = super::matrices(&spec.layers, k, g);
            let gv = g_vector(&spec.layers, &z, &drho, k);
            let bn = b_n(n, l);
            for m in natural {
                let e = &m.shape;
                let mu: f64 = (0..nl)
                    .map(|i| e[i] * (0..nl).map(|j| mm[i][j] * e[j]).sum::<f64>())
                    .sum::<f64>()
                    / k;
                let de: f64 = (0..nl).map(|i| drho[i] * e[i]).sum();
                let ge: f64 = (0..nl).map(|i| gv[i] * e[i]).sum();
                let zeta = match spec.damping.len() {
                    0 => laminar_zeta(&visc, e, k, m.omega, l, g),
                    1 => spec.damping[0],
                    x if x == nl => spec.damping[m.branch],
                    _ => spec.damping[m.branch * kk + ni],
                };
                weights.push((l / 2.0 * bn * de, l / 2.0 * bn * ge));
                modes.push(ForcedMode {
                    n,
                    k,
                    branch: m.branch,
                    label: m.label,
                    omega: m.omega,
                    zeta,
                    shape: m.shape,
                    force: [bn * de / mu, 0.0, -bn * ge / mu],
                });
            }
        }
        let nm = modes.len();
        let np = spec.probes.len();
        let nout = np * nl + 3;
        let mut c = vec![vec![0.0; 2 * nm]; nout];
        let mut d = vec![[0.0; 3]; nout];
        let mut y_rest = vec![0.0; nout];
        let mut names = Vec::with_capacity(nout);
        // elevations: kept modes plus the static response of the rest
        let n_kept = 2 * kk - 1;
        for (p, &xp) in spec.probes.iter().enumerate() {
            for i in 0..nl {
                let row = p * nl + i;
                names.push(format!("eta_p{p}_i{i}"));
                y_rest[row] = z[i];
                for (mi, m) in modes.iter().enumerate() {
                    c[row][2 * mi] = m.shape[i] * (m.k * xp).cos();
                }
                let kc = if spec.layers[i].sigma_top > 0.0 {
                    (g * drho[i] / spec.layers[i].sigma_top).sqrt()
                } else {
                    f64::INFINITY
                };
                // e_x: the closed-form full sum less the kept n (each n's static response is K⁻¹F)
                let mut ex = static_tilt(xp, l, kc) / g;
                let mut al = -z[i] * ex;
                for n in odd(1, n_kept) {
                    let k = n as f64 * PI / l;
                    let kii = stiffness(&spec.layers, &drho, g, k)[i];
                    ex -= b_n(n, l) * drho[i] / kii * (k * xp).cos();
                    al += z[i] * b_n(n, l) * drho[i] / kii * (k * xp).cos();
                }
                // the tanh part of G falls as n⁻³: summed directly over the left-out n
                for n in odd(n_kept + 2, N_SERIES) {
                    let k = n as f64 * PI / l;
                    let kii = g * drho[i] + spec.layers[i].sigma_top * k * k;
                    let gi = g_vector(&spec.layers, &z, &drho, k)[i];
                    al += -b_n(n, l) * (gi - drho[i] * z[i]) / kii * (k * xp).cos();
                }
                d[row] = [ex, 0.0, al];
            }
        }
        // loads, per metre, then times the breadth
        let mass: f64 = spec.layers.iter().map(|s| s.density * s.thickness * l).sum();
        let x1 = mass * l / 2.0;
        let z1: f64 = (0..nl)
            .map(|j| spec.layers[j].density * spec.layers[j].thickness * l * (z[j] - spec.layers[j].thickness / 2.0))
            .sum();
        let i_psi = effective_inertia(&spec.layers, l);
        // the left-out modes' static share of g δX₁ (terms fall as n⁻⁴)
        let mut my_static = [0.0; 3];
        for n in odd(n_kept + 2, N_SERIES) {
            let k = n as f64 * PI / l;
            let bn = b_n(n, l);
            let kd = stiffness(&spec.layers, &drho, g, k);
            let gv = g_vector(&spec.layers, &z, &drho, k);
            for i in 0..nl {
                let w = l / 2.0 * bn * drho[i] * bn / kd[i];
                my_static[0] += g * w * drho[i];
                my_static[2] -= g * w * gv[i];
            }
        }
        let (fx, fz, my) = (np * nl, np * nl + 1, np * nl + 2);
        names.extend(["fx".into(), "fz".into(), "my".into()]);
        let bb = spec.breadth;
        y_rest[fz] = -mass * g * bb;
        y_rest[my] = x1 * g * bb;
        d[fx] = [mass * bb, 0.0, -z1 * bb];
        d[fz] = [0.0, mass * bb, x1 * bb];
        d[my] = [(z1 + my_static[0]) * bb, -x1 * bb, (-i_psi + my_static[2]) * bb];
        for (mi, (m, &(w, v))) in modes.iter().zip(&weights).enumerate() {
            // q̈ = −ω² q − 2ζω q̇ + force·d
            let (w2, c1) = (m.omega * m.omega, 2.0 * m.zeta * m.omega);
            c[fx][2 * mi] = bb * w * w2;
            c[fx][2 * mi + 1] = bb * w * c1;
            c[my][2 * mi] = bb * (g * w + v * w2);
            c[my][2 * mi + 1] = bb * v * c1;
            for q in 0..3 {
                d[fx][q] -= bb * w * m.force[q];
                d[my][q] -= bb * v * m.force[q];
            }
        }
        Ok(Self {
            spec: spec.clone(),
            modes,
            c,
            d,
            y_rest,
            output_names: names,
        })
    }

    /// Number of interfaces (= layers).
    pub fn interfaces(&self) -> usize {
        self.spec.layers.len()
    }

    /// The state at rest.
    pub fn rest_state(&self) -> ModalState {
        ModalState {
            q: vec![0.0; self.modes.len()],
            qd: vec![0.0; self.modes.len()],
        }
    }

    /// Advances `st` by `h` seconds with the drive varying linearly from `d0` to `d1`: exact
    /// for such a drive (first-order hold; a damped oscillator's free response plus the
    /// particular solution of a ramp).
    pub fn advance(&self, st: &mut ModalState, h: f64, d0: &Drive, d1: &Drive) {
        if h.is_nan() || h <= 0.0 {
            return;
        }
        let (a0, a1) = (d0.as_array(), d1.as_array());
        for (mi, m) in self.modes.iter().enumerate() {
            let f0: f64 = (0..3).map(|q| m.force[q] * a0[q]).sum();
            let f1: f64 = (0..3).map(|q| m.force[q] * a1[q]).sum();
            let slope = (f1 - f0) / h;
            let w2 = m.omega * m.omega;
            // particular solution of q̈ + 2ζωq̇ + ω²q = f0 + slope·s
            let qp = |s: f64| (f0 + slope * s) / w2 - 2.0 * m.zeta * slope / (w2 * m.omega);
            let qdp = slope / w2;
            let phi = transition(m.omega, m.zeta, h);
            let (e, ed) = (st.q[mi] - qp(0.0), st.qd[mi] - qdp);
            st.q[mi] = qp(h) + phi[0][0] * e + phi[0][1] * ed;
            st.qd[mi] = qdp + phi[1][0] * e + phi[1][1] * ed;
        }
    }

    /// The outputs (module docs) at state `st` and drive `d`.
    pub fn outputs(&self, st: &ModalState, d: &Drive) -> Vec<f64> {
        let dd = d.as_array();
        (0..self.c.len())
            .map(|r| {
                let mut y = self.y_rest[r] + (0..3).map(|q| self.d[r][q] * dd[q]).sum::<f64>();
                for mi in 0..self.modes.len() {
                    y += self.c[r][2 * mi] * st.q[mi] + self.c[r][2 * mi + 1] * st.qd[mi];
                }
                y
            })
            .collect()
    }

    /// Steady harmonic response to the drive `amp · e^{iΩt}` (complex amplitude of each
    /// output's deviation from rest, as (re, im)).
    pub fn frequency_response(&self, big_omega: f64, amp: &Drive) -> Vec<(f64, f64)> {
        let a = amp.as_array();
        let modal: Vec<((f64, f64), (f64, f64))> = self
            .modes
            .iter()
            .map(|m| {
                let f: f64 = (0..3).map(|q| m.force[q] * a[q]).sum();
                // q = f / (ω² − Ω² + 2iζωΩ), q̇ = iΩ q
                let (re, im) = (
                    m.omega * m.omega - big_omega * big_omega,
                    2.0 * m.zeta * m.omega * big_omega,
                );
                let den = re * re + im * im;
                let q = (f * re / den, -f * im / den);
                (q, (-big_omega * q.1, big_omega * q.0))
            })
            .collect();
        (0..self.c.len())
            .map(|r| {
                let mut y = ((0..3).map(|q| self.d[r][q] * a[q]).sum::<f64>(), 0.0);
                for (mi, (q, qd)) in modal.iter().enumerate() {
                    y.0 += self.c[r][2 * mi] * q.0 + self.c[r][2 * mi + 1] * qd.0;
                    y.1 += self.c[r][2 * mi] * q.1 + self.c[r][2 * mi + 1] * qd.1;
                }
                y
            })
            .collect()
    }
}

/// I_Ψ per metre (kg·m²/m): the moment of inertia about the bottom-left corner that the
/// layers, each an inviscid liquid filling its rest rectangle, oppose to an angular
/// acceleration of the tank: `Σ_j ρ_j [L(z_t³ − z_b³)/3 + (64/L) Σ_odd tanh(k h_j/2)/k⁵]`
/// (from ∫ρ r×∇Ψ with the Stokes–Joukowski potential Ψ of each rectangle).
pub fn effective_inertia(layers: &[LayerSpec], length: f64) -> f64 {
    let (z, _) = stack(layers);
    (0..layers.len())
        .map(|j| {
            let (zt, h) = (z[j], layers[j].thickness);
            let zb = zt - h;
            let series: f64 = odd(1, N_SERIES)
                .map(|n| {
                    let k = n as f64 * PI / length;
                    (k * h / 2.0).tanh() / k.powi(5)
                })
                .sum();
            layers[j].density * (length * (zt.powi(3) - zb.powi(3)) / 3.0 + 64.0 / length * series)
        })
        .sum()
}

/// State transition e^{Ah} of q̈ + 2ζωq̇ + ω²q = 0 (0 ≤ ζ < 1), rows (q, q̇).
pub(crate) fn transition(omega: f64, zeta: f64, h: f64) -> [[f64; 2]; 2] {
    let wd = omega * (1.0 - zeta * zeta).sqrt();
    let e = (-zeta * omega * h).exp();
    let (s, c) = (wd * h).sin_cos();
    let r = zeta * omega / wd;
    [
        [e * (c + r * s), e * s / wd],
        [-e * omega * omega * s / wd, e * (c - r * s)],
    ]
}

#[cfg(test)]
#[path = "forced_tests.rs"]
mod tests;
