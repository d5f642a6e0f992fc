//! Linear sloshing modes of N stacked immiscible layers in a rectangular tank
//! (the project's SPEC section 6).
//!
//! Model: inviscid, irrotational (potential) flow, small-amplitude waves, no
//! rigid lid anywhere: the top layer has a free surface and every layer below
//! meets its neighbour at a sharp interface. The vertical walls at x = 0 and
//! x = L impose zero normal velocity, so each horizontal mode is cos(k x) with
//! k = n pi / L. Eliminating the layer potentials gives, for the interface
//! amplitudes a (free surface first),
//!
//! ```text
//! K a = (omega^2 / k) M a,
//! K  = diag( g (rho_i - rho_{i-1}) + sigma_i k^2 ),   rho_0 = 0,
//! M_ii = rho_{i-1} coth(k h_{i-1}) + rho_i coth(k h_i),   M_{i,i+1} = -rho_i csch(k h_i).
//! ```
//!
//! [`forced`] turns the modes into a forced, damped modal model and [`state_space`] exports
//! it for control design.
//!
//! The module is both a user feature (`slosh modes` prints the table) and a
//! test oracle: the particle solver's small-amplitude sloshing frequencies are
//! checked against these values.

pub mod damping;
pub mod forced;
pub mod state_space;

use std::fmt;

/// One liquid layer for the linear theory, listed top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerSpec {
    /// Density, kg/m^3.
    pub density: f64,
    /// Layer thickness at rest, m.
    pub thickness: f64,
    /// Tension of the interface on top of this layer (the free surface for
    /// the first layer), N/m.
    pub sigma_top: f64,
}

/// One natural mode of the stack.
#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    /// Horizontal mode number (1 = first).
    pub n: usize,
    /// Wavenumber n pi / L, rad/m.
    pub k: f64,
    /// Angular frequency, rad/s.
    pub omega: f64,
    /// 0 = lowest frequency for this n, N-1 = highest.
    pub branch: usize,
    /// "free_surface", "internal", "in_phase", "anti_phase" or `"internal_<j>"`.
    pub label: String,
    /// Interface amplitudes (dimensionless), free surface first; scaled so
    /// max |a_i| = 1 and that component is positive.
    pub shape: Vec<f64>,
}

/// Why the modes could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum ModesError {
    /// The layer list is empty.
    NoLayers,
    /// Mode number n must be >= 1.
    BadModeNumber(usize),
    /// A global parameter (tank length, gravity) is non-finite or <= 0.
    BadParameter { name: &'static str, value: f64 },
    /// A layer field is non-finite or out of range (index 0 = top layer).
    BadLayer {
        layer: usize,
        field: &'static str,
        value: f64,
    },
    /// Stiffness K_ii <= 0: the interface on top of `layer` is statically unstable.
    Unstable { layer: usize, stiffness: f64 },
    /// The Jacobi iteration did not converge (should not happen for SPD input).
    NoConvergence,
}

impl fmt::Display for ModesError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModesError::NoLayers => write!(f, "no layers given"),
            ModesError::BadModeNumber(n) => write!(f, "mode number n = {n} must be >= 1"),
            ModesError::BadParameter { name, value } => {
                write!(f, "{name} = {value} must be finite and positive")
            }
            ModesError::BadLayer { layer, field, value } => write!(
                f,
                "layer {layer} (0 = top): {field} = {value} is invalid (must be finite and {})",
                if *field == "sigma_top" {
                    "non-negative"
                } else {
                    "positive"
                }
            ),
            ModesError::Unstable { layer, stiffness } => write!(
                f,
                "interface on top of layer {layer} (0 = top) is unstable: \
                 g*(rho_below - rho_above) + sigma*k^2 = {stiffness} <= 0"
            ),
            ModesError::NoConvergence => write!(f, "eigenvalue iteration did not converge"),
        }
    }
}

impl std::error::Error for ModesError {}

fn validate(layers: &[LayerSpec], length: f64, g: f64, n: usize) -> Result<(), ModesError> {
    if layers.is_empty() {
        return Err(ModesError::NoLayers);
    }
    if n == 0 {
        return Err(ModesError::BadModeNumber(n));
    }
    for (name, value) in [("tank length", length), ("gravity", g)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(ModesError::BadParameter { name, value });
        }
    }
    for (j, l) in layers.iter().enumerate() {
        let bad = |field, value| Err(ModesError::BadLayer { layer: j, field, value });
        if !(l.density.is_finite() && l.density > 0.0) {
            return bad("density", l.density);
        }
        if !(l.thickness.is_finite() && l.thickness > 0.0) {
            return bad("thickness", l.thickness);
        }
        if !(l.sigma_top.is_finite() && l.sigma_top >= 0.0) {
            return bad("sigma_top", l.sigma_top);
        }
    }
    Ok(())
}

/// Stiffness diagonal K and tridiagonal mass matrix M (dense, N x N).
pub(crate) fn matrices(layers: &[LayerSpec], k: f64, g: f64) -> (Vec<f64>, Vec<Vec<f64>>) {
    let nl = layers.len();
    let mut kd = vec![0.0; nl];
    let mut m = vec![vec![0.0; nl]; nl];
    for i in 0..nl {
        let rho_above = if i == 0 { 0.0 } else { layers[i - 1].density };
        kd[i] = g * (layers[i].density - rho_above) + layers[i].sigma_top * k * k;
        let kh = k * layers[i].thickness;
        // coth/csch via tanh/sinh: csch underflows harmlessly to 0 for deep layers.
        let c = 1.0 / kh.tanh();
        let s = 1.0 / kh.sinh();
        m[i][i] += layers[i].density * c;
        if i + 1 < nl {
            // Layer i also lies under interface i+1.
            m[i + 1][i + 1] += layers[i].density * c;
            m[i][i + 1] = -layers[i].density * s;
            m[i + 1][i] = -layers[i].density * s;
        }
    }
    (kd, m)
}

/// Cyclic Jacobi for a symmetric matrix: returns eigenvalues and the
/// eigenvectors as columns of V (a = V[.][j]).
#[allow(clippy::needless_range_loop)] // index loops mirror the rotation formulas
fn jacobi(mut a: Vec<Vec<f64>>) -> Result<(Vec<f64>, Vec<Vec<f64>>), ModesError> {
    let n = a.len();
    let mut v = vec![vec![0.0; n]; n];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let total: f64 = a.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|p| (0..n).filter(move |&q| q != p).map(move |q| (p, q)))
            .map(|(p, q)| a[p][q] * a[p][q])
            .sum::<f64>()
            .sqrt();
        if off <= 1e-15 * total || off == 0.0 {
            let eig = (0..n).map(|i| a[i][i]).collect();
            return Ok((eig, v));
        }
        for p in 0..n {
            for q in p + 1..n {
                if a[p][q] == 0.0 {
                    continue;
                }
                // Rotation angle that zeroes a_pq; smaller root of t^2 + 2 theta t - 1 = 0 for stability.
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for r in 0..n {
                    let (arp, arq) = (a[r][p], a[r][q]);
                    a[r][p] = c * arp - s * arq;
                    a[r][q] = s * arp + c * arq;
                    let (vrp, vrq) = (v[r][p], v[r][q]);
                    v[r][p] = c * vrp - s * vrq;
                    v[r][q] = s * vrp + c * vrq;
                }
                for r in 0..n {
                    let (apr, aqr) = (a[p][r], a[q][r]);
                    a[p][r] = c * apr - s * aqr;
                    a[q][r] = s * apr + c * aqr;
                }
            }
        }
    }
    Err(ModesError::NoConvergence)
}

/// Labels for branches sorted by ascending omega. For N = 3 the in-phase
/// branch is the one whose internal amplitudes (shape[1], shape[2]) agree in
/// sign; comparing the normalized product keeps the two labels distinct even
/// for odd stratifications where both (or neither) agree.
fn labels(shapes: &[Vec<f64>]) -> Vec<String> {
    let nl = shapes.len();
    let same = |s: &Vec<f64>| s[1] * s[2] / (s[1] * s[1] + s[2] * s[2]).max(f64::MIN_POSITIVE);
    (0..nl)
        .map(|b| match (nl, b) {
            _ if b + 1 == nl => "free_surface".to_string(),
            (2, _) => "internal".to_string(),
            (3, _) if same(&shapes[b]) >= same(&shapes[1 - b]) => "in_phase".to_string(),
            (3, _) => "anti_phase".to_string(),
            _ => format!("internal_{}", b + 1),
        })
        .collect()
}

/// All N branches for horizontal mode n, sorted by ascending omega.
pub fn natural_modes(layers: &[LayerSpec], length: f64, g: f64, n: usize) -> Result<Vec<Mode>, ModesError> {
    validate(layers, length, g, n)?;
    let nl = layers.len();
    let k = n as f64 * std::f64::consts::PI / length;
    let (kd, m) = matrices(layers, k, g);
    if let Some((layer, &stiffness)) = kd.iter().enumerate().find(|&(_, &x)| x.is_nan() || x <= 0.0) {
        return Err(ModesError::Unstable { layer, stiffness });
    }
    // With b = K^{1/2} a the problem becomes D M D b = mu b, D = K^{-1/2},
    // mu = k / omega^2 > 0 because M is SPD; symmetric, so Jacobi applies.
    let d: Vec<f64> = kd.iter().map(|x| 1.0 / x.sqrt()).collect();
    let a: Vec<Vec<f64>> = (0..nl)
        .map(|i| (0..nl).map(|j| d[i] * m[i][j] * d[j]).collect())
        .collect();
    let (mu, v) = jacobi(a)?;
    let mut pairs: Vec<(f64, Vec<f64>)> = (0..nl)
        .map(|j| {
            let omega = (k / mu[j]).sqrt();
            let mut shape: Vec<f64> = (0..nl).map(|i| d[i] * v[i][j]).collect();
            let imax = (0..nl).fold(0, |b, i| if shape[i].abs() > shape[b].abs() { i } else { b });
            let scale = shape[imax];
            shape.iter_mut().for_each(|x| *x /= scale);
            (omega, shape)
        })
        .collect();
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
    let shapes: Vec<Vec<f64>> = pairs.iter().map(|p| p.1.clone()).collect();
    Ok(pairs
        .into_iter()
        .zip(labels(&shapes))
        .enumerate()
        .map(|(branch, ((omega, shape), label))| Mode {
            n,
            k,
            omega,
            branch,
            label,
            shape,
        })
        .collect())
}

/// Elevation of interface i (0 = free surface) of mode `m` with unit max
/// amplitude at x (m from the left wall): `shape[i] * cos(k x)`, dimensionless
/// (multiply by the physical amplitude in m). Out-of-range interfaces give 0.
pub fn shape_at(m: &Mode, interface: usize, x: f64) -> f64 {
    m.shape.get(interface).map_or(0.0, |a| a * (m.k * x).cos())
}

/// Picks the branch for a config string: "free_surface", "in_phase",
/// "anti_phase", "internal" (N = 2), `"internal_<j>"` (j = 1..N-1 counted from
/// the lowest frequency), or a bare branch index "0".."N-1".
pub fn find_branch<'a>(modes: &'a [Mode], branch: &str) -> Option<&'a Mode> {
    let branch = branch.trim();
    if let Some(m) = modes.iter().find(|m| m.label == branch) {
        return Some(m);
    }
    let nl = modes.iter().map(|m| m.shape.len()).max()?;
    let idx = if let Some(j) = branch.strip_prefix("internal_") {
        // internal_j works for any N, not only N >= 4 where it is the label.
        let j: usize = j.parse().ok()?;
        if j == 0 || j >= nl {
            return None;
        }
        j - 1
    } else {
        branch.parse::<usize>().ok()?
    };
    modes.iter().find(|m| m.branch == idx)
}

/// A plain-text table for the CLI `slosh modes`: for n = 1..=n_max every
/// branch: n, label, omega (rad/s), frequency (Hz), period (s), and the shape
/// vector. `names` labels the layers (missing names fall back to "layer j").
pub fn format_table(
    layers: &[LayerSpec],
    names: &[String],
    length: f64,
    g: f64,
    n_max: usize,
) -> Result<String, ModesError> {
    validate(layers, length, g, 1)?;
    let mut out = format!(
        "Linear sloshing modes: L = {length} m, g = {g} m/s^2, {} layer(s), top to bottom:\n",
        layers.len()
    );
    for (j, l) in layers.iter().enumerate() {
        let name = names.get(j).cloned().unwrap_or_else(|| format!("layer {j}"));
        out += &format!(
            "  {j}: {name:<16} rho = {:>8.2} kg/m^3  h = {:.4} m  sigma_top = {:.5} N/m\n",
            l.density, l.thickness, l.sigma_top
        );
    }
    out += &format!(
        "{:>3} {:>6} {:<14} {:>12} {:>10} {:>10}  shape (free surface first)\n",
        "n", "branch", "label", "omega[rad/s]", "f[Hz]", "T[s]"
    );
    for n in 1..=n_max {
        for m in natural_modes(layers, length, g, n)? {
            let f = m.omega / (2.0 * std::f64::consts::PI);
            let shape: Vec<String> = m.shape.iter().map(|a| format!("{a:+.4}")).collect();
            out += &format!(
                "{:>3} {:>6} {:<14} {:>12.4} {:>10.4} {:>10.4}  [{}]\n",
                n,
                m.branch,
                m.label,
                m.omega,
                f,
                1.0 / f,
                shape.join(", ")
            );
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer(density: f64, thickness: f64, sigma_top: f64) -> LayerSpec {
        LayerSpec {
            density,
            thickness,
            sigma_top,
        }
    }

    fn molin(sigma: [f64; 3]) -> Vec<LayerSpec> {
        vec![
            layer(780.0, 0.333, sigma[0]),
            layer(1000.0, 0.149, sigma[1]),
            layer(1300.0, 0.157, sigma[2]),
        ]
    }

    fn omega_of(modes: &[Mode], label: &str) -> f64 {
        find_branch(modes, label).unwrap().omega
    }

    #[test]
    fn single_layer_matches_dispersion_relation() {
        let (l, g) = (1.3, 9.81);
        for &h in &[0.01, 0.2, 1.0, 7.5] {
            for n in 1..=5 {
                let m = natural_modes(&[layer(1000.0, h, 0.0)], l, g, n).unwrap();
                let k = n as f64 * std::f64::consts::PI / l;
                let w2 = g * k * (k * h).tanh();
                assert_eq!(m.len(), 1);
                assert_eq!(m[0].label, "free_surface");
                assert!((m[0].omega.powi(2) / w2 - 1.0).abs() < 1e-9, "h={h} n={n}");
            }
        }
    }

    #[test]
    fn two_layers_match_lamb_quartic() {
        let (l, g) = (2.0, 9.81);
        for &(r1, h1, r2, h2) in &[
            (800.0, 0.3, 1000.0, 0.5),
            (999.0, 0.1, 1025.0, 2.0),
            (1.2, 1.0, 1000.0, 0.2),
        ] {
            for n in 1..=4 {
                let k = n as f64 * std::f64::consts::PI / l;
                let (c1, c2) = (1.0 / (k * h1).tanh(), 1.0 / (k * h2).tanh());
                let a = r1 + r2 * c1 * c2;
                let b = -g * k * r2 * (c1 + c2);
                let c = g * g * k * k * (r2 - r1);
                // Stable quadratic formula: the big root first, the small one from the product.
                let q = -0.5 * (b - (b * b - 4.0 * a * c).sqrt());
                let (hi, lo) = (q / a, c / q);
                let m = natural_modes(&[layer(r1, h1, 0.0), layer(r2, h2, 0.0)], l, g, n).unwrap();
                assert!((m[0].omega.powi(2) / lo - 1.0).abs() < 1e-9);
                assert!((m[1].omega.powi(2) / hi - 1.0).abs() < 1e-9);
                assert_eq!((m[0].label.as_str(), m[1].label.as_str()), ("internal", "free_surface"));
            }
        }
    }

    #[test]
    fn molin_three_layer_frequencies() {
        let expect = [(1.049, 1.830, 5.167), (1.986, 2.958, 7.548), (2.775, 3.620, 9.252)];
        for (i, &(anti, inph, fs)) in expect.iter().enumerate() {
            let m = natural_modes(&molin([0.0; 3]), 1.08, 9.81, i + 1).unwrap();
            assert!((omega_of(&m, "anti_phase") - anti).abs() < 0.002, "{m:?}");
            assert!((omega_of(&m, "in_phase") - inph).abs() < 0.002, "{m:?}");
            assert!((omega_of(&m, "free_surface") - fs).abs() < 0.002, "{m:?}");
        }
    }

    #[test]
    fn surface_tension_is_a_small_correction() {
        for n in 1..=3 {
            let a = natural_modes(&molin([0.0; 3]), 1.08, 9.81, n).unwrap();
            let b = natural_modes(&molin([0.00247, 0.0727, 0.0278]), 1.08, 9.81, n).unwrap();
            for (x, y) in a.iter().zip(&b) {
                assert!(y.omega > x.omega && (y.omega / x.omega - 1.0) < 0.004, "{x:?} {y:?}");
            }
        }
    }

    #[test]
    fn shapes_solve_the_eigenproblem() {
        let stacks = [
            molin([0.00247, 0.0727, 0.0278]),
            vec![
                layer(700.0, 0.2, 0.0),
                layer(900.0, 0.05, 0.01),
                layer(1000.0, 0.3, 0.0),
                layer(1100.0, 0.1, 0.0),
                layer(1600.0, 0.4, 0.03),
            ],
        ];
        for layers in &stacks {
            for n in 1..=6 {
                let modes = natural_modes(layers, 1.08, 9.81, n).unwrap();
                let (kd, mm) = matrices(layers, modes[0].k, 9.81);
                for m in &modes {
                    let lam = m.omega * m.omega / m.k;
                    let ka: Vec<f64> = (0..kd.len()).map(|i| kd[i] * m.shape[i]).collect();
                    let r: f64 = (0..kd.len())
                        .map(|i| ka[i] - lam * (0..kd.len()).map(|j| mm[i][j] * m.shape[j]).sum::<f64>())
                        .map(|x| x * x)
                        .sum::<f64>()
                        .sqrt();
                    let norm = ka.iter().map(|x| x * x).sum::<f64>().sqrt();
                    assert!(r / norm < 1e-10, "residual {} for {m:?}", r / norm);
                    let amax = m.shape.iter().fold(0.0f64, |s, x| s.max(x.abs()));
                    assert!((amax - 1.0).abs() < 1e-14 && m.shape.contains(&1.0));
                }
                assert!(modes.windows(2).all(|w| w[0].omega < w[1].omega));
                assert_eq!(modes.last().unwrap().label, "free_surface");
            }
        }
    }

    #[test]
    fn labels_and_branch_lookup() {
        let m = natural_modes(&molin([0.0; 3]), 1.08, 9.81, 1).unwrap();
        assert_eq!(find_branch(&m, "0").unwrap().branch, 0);
        assert_eq!(find_branch(&m, "internal_1").unwrap().branch, 0);
        assert_eq!(find_branch(&m, "internal_2").unwrap().branch, 1);
        assert_eq!(find_branch(&m, "2").unwrap().label, "free_surface");
        assert!(find_branch(&m, "3").is_none() && find_branch(&m, "internal_3").is_none());
        assert!(find_branch(&m, "internal").is_none() && find_branch(&m, "bogus").is_none());
        let ap = find_branch(&m, "anti_phase").unwrap();
        assert!(ap.shape[1] * ap.shape[2] < 0.0);
        let four = [
            layer(700.0, 0.2, 0.0),
            layer(900.0, 0.2, 0.0),
            layer(1000.0, 0.2, 0.0),
            layer(1200.0, 0.2, 0.0),
        ];
        let m4 = natural_modes(&four, 1.0, 9.81, 2).unwrap();
        let labels: Vec<&str> = m4.iter().map(|m| m.label.as_str()).collect();
        assert_eq!(labels, ["internal_1", "internal_2", "internal_3", "free_surface"]);
        assert!((shape_at(&m[2], 0, 1.08) + m[2].shape[0]).abs() < 1e-12);
        assert!(shape_at(&m[2], 1, 0.54).abs() < 1e-12 && shape_at(&m[2], 9, 0.0) == 0.0);
    }

    #[test]
    fn invalid_input_is_an_error() {
        use ModesError::*;
        let ok = molin([0.0; 3]);
        let err = |l: &[LayerSpec], len, g, n| natural_modes(l, len, g, n).unwrap_err();
        assert_eq!(err(&[], 1.0, 9.81, 1), NoLayers);
        assert_eq!(err(&ok, 1.0, 9.81, 0), BadModeNumber(0));
        let bad_len = BadParameter {
            name: "tank length",
            value: -1.0,
        };
        assert_eq!(err(&ok, -1.0, 9.81, 1), bad_len);
        assert!(matches!(
            err(&ok, 1.0, f64::NAN, 1),
            BadParameter { name: "gravity", .. }
        ));
        let with = |j: usize, f: fn(&mut LayerSpec)| {
            let mut l = ok.clone();
            f(&mut l[j]);
            err(&l, 1.0, 9.81, 1)
        };
        let bad = |layer, field, value| BadLayer { layer, field, value };
        assert_eq!(with(1, |l| l.thickness = 0.0), bad(1, "thickness", 0.0));
        let inf = f64::INFINITY;
        assert_eq!(with(2, |l| l.density = f64::INFINITY), bad(2, "density", inf));
        assert_eq!(with(0, |l| l.sigma_top = -0.1), bad(0, "sigma_top", -0.1));
        // Heavier water over a lighter bottom layer.
        let e = with(2, |l| l.density = 900.0);
        assert!(matches!(e, Unstable { layer: 2, .. }) && e.to_string().contains("layer 2"));
        assert!(format_table(&[], &[], 1.0, 9.81, 2).is_err());
    }

    #[test]
    fn table_lists_every_branch() {
        let names: Vec<String> = ["cyclohexane", "water", "dichloromethane"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let t = format_table(&molin([0.0; 3]), &names, 1.08, 9.81, 4).unwrap();
        assert_eq!(t.lines().filter(|l| l.contains("free_surface")).count(), 4);
        assert_eq!(t.lines().filter(|l| l.contains("in_phase")).count(), 4);
        assert!(t.contains("dichloromethane") && t.contains("5.167"));
    }
}
