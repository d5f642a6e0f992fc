//! Helpers shared by the validation suites: the cases they build and the reductions of a
//! time series they assert on (logarithmic decrement, half peak-to-peak, linear sway theory).
#![allow(dead_code)] // each test crate uses its own subset

use slosh::config::Config;

/// Sets the layers of `cfg` (top to bottom).
pub fn layers(cfg: &mut Config, names: &[&str], rho: &[f64], mu: &[f64], h: &[f64], sigma: &[f64]) {
    cfg.layers.names = names.iter().map(|s| s.to_string()).collect();
    cfg.layers.density = rho.to_vec();
    cfg.layers.viscosity = mu.to_vec();
    cfg.layers.thickness = h.to_vec();
    cfg.layers.surface_tension = sigma.to_vec();
}

/// The default (Molin three-layer) case at spacing `dx` and step `dt`.
pub fn molin(dx: f64, dt: f64) -> Config {
    let mut c = Config::default();
    c.solver.dx = dx;
    c.solver.dt = dt;
    c
}

/// The standing-wave tank of rows c and j and the projection checks: 0.6 × 0.4 m, water
/// 0.2 m deep.
pub fn water_tank(mut cfg: Config) -> Config {
    cfg.tank.length = 0.6;
    cfg.tank.height = 0.4;
    layers(&mut cfg, &["water"], &[1000.0], &[1e-3], &[0.2], &[0.0]);
    cfg
}

/// Rows c and j: the standing-wave tank at dx = 0.01 m, Δt 0.002 s, started in its first
/// mode with 0.01 m at the walls, probe at x = 0.02 m sampled at 100 Hz; and the exact
/// angular frequency ω² = g k tanh(k h) (rad/s).
pub fn standing_wave() -> (Config, f64) {
    let mut cfg = water_tank(molin(0.01, 0.002));
    cfg.initial.mode = 1;
    cfg.initial.branch = "free_surface".into();
    cfg.initial.amplitude = 0.01;
    cfg.probes.x = vec![0.02];
    cfg.run.output_rate = 100.0;
    let k = std::f64::consts::PI / 0.6;
    (cfg, (9.81 * k * (k * 0.2f64).tanh()).sqrt())
}

/// The successive extrema of `y` from `t0` on (times refined by a parabola through three
/// samples), alternating maximum / minimum: a run of same-kind extrema (noise) keeps its most
/// extreme member.
pub fn extrema(t: &[f64], y: &[f64], t0: f64) -> Vec<(f64, f64, bool)> {
    let mut out: Vec<(f64, f64, bool)> = Vec::new();
    for i in 1..y.len().saturating_sub(1) {
        if t[i] < t0 || !(y[i - 1].is_finite() && y[i].is_finite() && y[i + 1].is_finite()) {
            continue;
        }
        let is_max = y[i] > y[i - 1] && y[i] >= y[i + 1];
        let is_min = y[i] < y[i - 1] && y[i] <= y[i + 1];
        if !(is_max || is_min) {
            continue;
        }
        let (a, b, c) = (y[i - 1], y[i], y[i + 1]);
        let d = a - 2.0 * b + c;
        let off = if d != 0.0 { 0.5 * (a - c) / d } else { 0.0 };
        let e = (t[i] + off * (t[i + 1] - t[i]), b - 0.25 * (a - c) * off, is_max);
        match out.last_mut() {
            Some(last) if last.2 == e.2 => {
                if (e.2 && e.1 > last.1) || (!e.2 && e.1 < last.1) {
                    *last = e;
                }
            }
            _ => out.push(e),
        }
    }
    out
}

/// Centred moving average of `y` over `window` seconds (samples evenly spaced in `t`); NaN
/// within half a window of either end, where a centred window does not fit.
pub fn moving_average(t: &[f64], y: &[f64], window: f64) -> Vec<f64> {
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    let h = (0.5 * window / dt).round() as usize;
    (0..y.len())
        .map(|i| {
            if i < h || i + h >= y.len() {
                return f64::NAN;
            }
            y[i - h..=i + h].iter().sum::<f64>() / (2 * h + 1) as f64
        })
        .collect()
}

/// Free decay of a record: the damping ratio ζ from the logarithmic decrement. The record is
/// smoothed over a quarter of `period` (the expected period, s) to suppress other modes (a
/// constant gain at the mode's own frequency, which cancels in ζ); then ln of the half
/// peak-to-peak of each half cycle from `t0` on, up to the first half cycle below 5 % of the
/// first one (the noise floor), is fitted by least squares against time. Returns (ζ, ω from the mean extremum spacing,
/// cycles fitted, first and last half peak-to-peak of the smoothed record in m); `None` with
/// fewer than four half cycles.
pub fn log_decrement(t: &[f64], y: &[f64], t0: f64, period: f64) -> Option<(f64, f64, f64, f64, f64)> {
    let ys = moving_average(t, y, 0.25 * period);
    let e = extrema(t, &ys, t0);
    if e.len() < 5 {
        return None;
    }
    let mut amps: Vec<(f64, f64)> = e
        .windows(2)
        .map(|w| (0.5 * (w[0].0 + w[1].0), 0.5 * (w[0].1 - w[1].1).abs()))
        .collect();
    let floor = 0.05 * amps[0].1;
    if let Some(k) = amps.iter().position(|a| a.1 < floor) {
        amps.truncate(k);
    }
    if amps.len() < 4 {
        return None;
    }
    let used = &e[..=amps.len()];
    let period = 2.0 * (used[used.len() - 1].0 - used[0].0) / (used.len() - 1) as f64;
    let omega = 2.0 * std::f64::consts::PI / period;
    let n = amps.len() as f64;
    let mx = amps.iter().map(|a| a.0).sum::<f64>() / n;
    let ml = amps.iter().map(|a| a.1.ln()).sum::<f64>() / n;
    let sxy: f64 = amps.iter().map(|a| (a.0 - mx) * (a.1.ln() - ml)).sum();
    let sxx: f64 = amps.iter().map(|a| (a.0 - mx).powi(2)).sum();
    let slope = sxy / sxx;
    let cycles = (used[used.len() - 1].0 - used[0].0) / period;
    Some((-slope / omega, omega, cycles, amps[0].1, amps[amps.len() - 1].1))
}

/// Half peak-to-peak (m) of `y` over t ∈ [t0, t1]; panics with fewer than two finite samples
/// there (a record that does not reach the window must not read as a number).
pub fn half_peak_to_peak(t: &[f64], y: &[f64], t0: f64, t1: f64) -> f64 {
    let (mut lo, mut hi, mut n) = (f64::INFINITY, f64::NEG_INFINITY, 0);
    for (&ti, &yi) in t.iter().zip(y) {
        if ti >= t0 && ti <= t1 && yi.is_finite() {
            lo = lo.min(yi);
            hi = hi.max(yi);
            n += 1;
        }
    }
    assert!(n >= 2, "{n} finite samples in [{t0}, {t1}] s");
    0.5 * (hi - lo)
}

/// The laminar damping estimates live in the library (the modal model's default damping).
#[allow(unused_imports)] // not every test crate uses them
pub use slosh::modes::damping::{
    laminar_zeta as laminar_zeta_layers, laminar_zeta_free_surface, ViscousLayer as Layer,
};

/// One layer of depth `h` in a tank of length `l` under sway `amp · sin(omega t)`, for
/// [`SwayTank::elevation`]; `sigma_rho` is σ/ρ (m³/s²).
pub struct SwayTank {
    pub l: f64,
    pub h: f64,
    pub g: f64,
    pub sigma_rho: f64,
    pub amp: f64,
    pub omega: f64,
}

impl SwayTank {
    /// Linear potential-flow elevation (m) at `x` (from the left wall), started at rest
    /// relative to the tank and forced by the tank-origin acceleration `a(t) = −A ω² sin ωt`,
    /// undamped: `η = Σ_n odd β_n cos(k_n x)`, `β̈_n + ω_n² β_n = (4/(nπ)) tanh(k_n h) a(t)`
    /// (Faltinsen & Timokha 2009), so `β_n = Γ_n (−Aω²)/(ω_n² − ω²) (sin ωt − (ω/ω_n) sin ω_n t)`.
    /// A tank accelerating toward +x raises the liquid at the left wall. Modes up to n = 99.
    pub fn elevation(&self, x: f64, t: f64) -> f64 {
        let (omega, amp) = (self.omega, self.amp);
        let mut eta = 0.0;
        for n in (1..100).step_by(2) {
            let k = n as f64 * std::f64::consts::PI / self.l;
            let wn = ((self.g * k + self.sigma_rho * k.powi(3)) * (k * self.h).tanh()).sqrt();
            let gamma = 4.0 / (n as f64 * std::f64::consts::PI) * (k * self.h).tanh();
            let beta = gamma * (-amp * omega * omega) / (wn * wn - omega * omega)
                * ((omega * t).sin() - omega / wn * (wn * t).sin());
            eta += beta * (k * x).cos();
        }
        eta
    }
}

/// The shipped configuration `config/<name>` at spacing `dx` (dt or its cap scaled with dx,
/// as `slosh run --dx`).
pub fn shipped_config(name: &str, dx: f64) -> Config {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config")
        .join(name);
    Config::from_file_at_dx(&path, Some(dx)).unwrap()
}

/// The ramped Molin roll of row k: the product's case, `config/molin_roll.yaml` (1° at 1.83 rad/s
/// about the bottom centre, its CFL step capped at 0.008 s at dx 0.02 m), faded in over two periods
/// (slosh's smoothstep, as the reference case), probes at both walls (x = 0.02 and 1.06 m), at
/// spacing `dx` with the cap scaled with dx (as `slosh bench`).
pub fn molin_ramped_roll(dx: f64) -> Config {
    let mut cfg = shipped_config("molin_roll.yaml", dx);
    assert_eq!((cfg.motion.roll.amplitude, cfg.motion.roll.frequency), (1.0, 1.83));
    assert_eq!((cfg.motion.pivot_x, cfg.motion.pivot_z), (0.54, 0.0));
    cfg.motion.ramp_time = 2.0 * 2.0 * std::f64::consts::PI / 1.83;
    cfg.probes.names = vec!["left".into(), "right".into()];
    cfg.probes.x = vec![0.02, 1.06];
    cfg
}

/// The independent reference of row k: multiphaseInterFoam (Debian `openfoam`, v1912) on the
/// same case at 0.01 m, `tests/data/molin_roll_openfoam/dx0.01.csv`, written by
/// `scripts/openfoam_case.py` (see its metadata there). Columns t, then left and right free
/// surface, cyclohexane/water, water/DCM (m above the tank bottom).
pub fn openfoam_reference() -> (Vec<f64>, Vec<Vec<f64>>) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/molin_roll_openfoam/dx0.01.csv");
    let text = std::fs::read_to_string(path).unwrap();
    let mut t = vec![];
    let mut cols = vec![vec![]; 6];
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap_or(f64::NAN)).collect();
        t.push(v[0]);
        for k in 0..6 {
            cols[k].push(v[k + 1]);
        }
    }
    (t, cols)
}
