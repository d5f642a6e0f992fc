//! Physics in motion (issue 14): free decay by logarithmic decrement (row j), the loads'
//! momentum balance against the integrated wall pressure during the Molin roll (row l), and
//! peer_sway against linear theory. Each test states its resolution and tolerance and asserts
//! measured numbers; a row that misses is `#[ignore]`d with its measured value in the reason
//! (README "Validation"), never loosened.

mod common;

use common::*;
use slosh::case::Case;
use slosh::config::Config;
use slosh::modes::{self, LayerSpec};
use slosh::probe::{self, LoadMeter};
use slosh::run::simulate;
use std::f64::consts::PI;

/// The free decay of a case started in a linear mode: (ζ, ω, cycles, first and last half
/// peak-to-peak) of probe column `col`, `periods` periods of `period` s.
fn free_decay(cfg: &Config, col: usize, period: f64, periods: f64) -> (f64, f64, f64, f64, f64) {
    let mut case = Case::new(cfg).unwrap();
    let s = simulate(&mut case, periods * period, |_, _| {});
    assert_eq!(s.diverged_at, None, "solver diverged at {:?} s", s.diverged_at);
    log_decrement(&s.t, &s.columns[col], 0.0, period).expect("enough half cycles")
}

/// The Molin layers for the laminar estimate, with the n = 1 mode of `branch`: (layers, k, ω,
/// shape, tank length).
fn molin_mode(branch: &str) -> (Vec<Layer>, f64, f64, Vec<f64>, f64) {
    let c = Config::default();
    let l = &c.layers;
    let specs: Vec<LayerSpec> = (0..l.density.len())
        .map(|i| LayerSpec {
            density: l.density[i],
            thickness: l.thickness[i],
            sigma_top: l.surface_tension[i],
        })
        .collect();
    let ms = modes::natural_modes(&specs, c.tank.length, 9.81, 1).unwrap();
    let m = modes::find_branch(&ms, branch).unwrap();
    let layers = (0..l.density.len())
        .map(|i| Layer {
            rho: l.density[i],
            nu: l.viscosity[i] / l.density[i],
            h: l.thickness[i],
        })
        .collect();
    (layers, m.k, m.omega, m.shape.clone(), c.tank.length)
}

/// The laminar estimate agrees with the one-layer closed form of the shared notes (walls and
/// bottom), to 1 %: a check of [`laminar_zeta_layers`] itself, quoted beside row j.
#[test]
fn j0_laminar_estimate_one_layer() {
    let (l, h, nu, g) = (0.6, 0.2, 1e-6, 9.81);
    let k = PI / l;
    let omega = (g * k * (k * h).tanh()).sqrt();
    let lay = [Layer { rho: 1000.0, nu, h }];
    let ours = laminar_zeta_layers(&lay, &[1.0], k, omega, l, g);
    // the closed form includes the bulk term 2νk²/ω, which laminar_zeta_layers leaves out
    let closed = laminar_zeta_free_surface(l, h, nu, g) - 2.0 * nu * k * k / omega;
    println!("laminar zeta, one layer: {ours:.3e} (closed form {closed:.3e})");
    for branch in ["in_phase", "anti_phase"] {
        let (layers, k, omega, shape, l) = molin_mode(branch);
        let z = laminar_zeta_layers(&layers, &shape, k, omega, l, 9.81);
        println!("laminar zeta, Molin n = 1 {branch} ({omega:.3} rad/s): {z:.2e}");
    }
    assert!((ours - closed).abs() < 0.01 * closed, "{ours} vs {closed}");
}

/// Row j, standing wave: the row c tank (0.6 m, water 0.2 m deep, dx = 0.01 m, Δt 0.002 s)
/// started in its first mode (0.01 m), 10.5 periods: ζ ≤ 0.003 by logarithmic decrement
/// (laminar boundary-layer estimate 6.0e-4).
#[test]
#[ignore = "fails: measured zeta = 0.0102 over 9.5 cycles (8.92 -> 4.84 mm); laminar estimate 6.0e-4. With the paper's \
            position update (position_correction 1) 0.0126, of which backward Euler's omega dt / 2 = 0.0063; the \
            trapezoidal default halves that term"]
fn j_standing_wave_free_decay() {
    let (cfg, omega) = standing_wave();
    let (z, w, cyc, a0, a1) = free_decay(&cfg, 0, 2.0 * PI / omega, 10.5);
    let lam = laminar_zeta_free_surface(0.6, 0.2, 1e-6, 9.81);
    println!(
        "row j, standing wave: zeta = {z:.4} over {cyc:.1} cycles (omega {w:.3} rad/s, {:.2} -> {:.2} mm); \
         laminar estimate {lam:.1e}",
        1e3 * a0,
        1e3 * a1
    );
    assert!(cyc >= 9.5, "{cyc} cycles");
    assert!(z <= 0.003, "zeta {z}");
}

/// Checks the free decay of the Molin n = 1 internal mode `branch` (started at 0.02 m,
/// dx = 0.02 m, Δt 0.002 s, 10.5 periods) on interface column `col`: ζ ≤ `tol`.
fn check_molin_decay(branch: &str, col: usize, tol: f64) {
    let (layers, k, omega, shape, l) = molin_mode(branch);
    let lam = laminar_zeta_layers(&layers, &shape, k, omega, l, 9.81);
    let mut cfg = molin(0.02, 0.002);
    cfg.initial.mode = 1;
    cfg.initial.branch = branch.into();
    cfg.initial.amplitude = 0.02;
    cfg.probes.x = vec![0.02];
    let (z, w, cyc, a0, a1) = free_decay(&cfg, col, 2.0 * PI / omega, 10.5);
    println!(
        "row j, Molin {branch}: zeta = {z:.4} over {cyc:.1} cycles (omega {w:.3} rad/s, {:.2} -> {:.2} mm); \
         laminar estimate {lam:.1e}",
        1e3 * a0,
        1e3 * a1
    );
    assert!(z <= tol, "zeta {z}");
}

/// Row j, Molin in-phase internal mode (1.830 rad/s), cyclohexane–water interface at the
/// left wall: ζ ≤ 0.01.
#[test]
#[ignore = "fails: measured zeta = 0.0190 over 9.5 cycles (16.20 -> 5.28 mm); laminar estimate 1.3e-3. Over 12 s the \
            pair spring makes most of it: 0.029 at c_s 1.0 m/s, 0.016 at 0.5, 0.013 with the spring off and shifting 0.05"]
fn j_molin_in_phase_free_decay() {
    check_molin_decay("in_phase", 1, 0.01);
}

/// Row j, Molin anti-phase internal mode (1.049 rad/s), water–dichloromethane interface at
/// the left wall: ζ ≤ 0.02.
#[test]
#[ignore = "fails: the decay leaves fewer than four half cycles above the 5 % noise floor (panics 'enough half \
            cycles'; amplitude fitted per period 13.1, 4.9, 2.4, 1.1, 0.75 mm, zeta about 0.1); with position_correction \
            1 it read zeta = 0.0896 over 5 cycles; laminar estimate 3.1e-3"]
fn j_molin_anti_phase_free_decay() {
    check_molin_decay("anti_phase", 2, 0.02);
}

/// Row l: during the Molin roll (1° at 1.83 rad/s about the bottom centre, dx = 0.02 m,
/// Δt 0.002 s, 10 s), the loads from the momentum balance (the published ones) against the
/// force and moment of the wall pressure (`probe::wall_pressure_load`, averaged over the same
/// output intervals of 0.02 s), from t = 1 s on. Tolerance: the rms difference of F_x and of
/// M_y within 10 % of the rms of their fluctuation about the mean (the sloshing part; the
/// means, hydrostatic, agree to 0.15 % in row b), F_z's within 1 % of the weight. Viscous
/// wall shear, which only the momentum balance contains, is far below that.
#[test]
#[ignore = "fails: measured rms differences Fx 61.9 N/m = 66 % of its fluctuation (93.8), My 121.8 N m/m = 270 % (45.2), \
            Fz 169 N/m = 2.6 % of the weight; already the means differ (Fz -6496 vs -6363 N/m, My 3504 vs 3430 N m/m), so \
            the wall-pressure integral of probe::wall_pressure_load is itself off by ~2 % at the hydrostatic level"]
fn l_loads_cross_check_in_motion() {
    let mut cfg = molin(0.02, 0.002);
    cfg.motion.roll.amplitude = 1.0;
    cfg.motion.roll.frequency = 1.83;
    cfg.motion.pivot_x = 0.54;
    cfg.motion.pivot_z = 0.0;
    let mut case = Case::new(&cfg).unwrap();
    let weight: f64 = (0..case.solver.particles.len())
        .map(|i| case.solver.mass(i) * 9.81)
        .sum();
    let mut meter = LoadMeter::new(&case.solver);
    let (mut wall, mut nw) = ([0.0; 3], 0);
    let (mut mom, mut prs): (Vec<[f64; 3]>, Vec<[f64; 3]>) = (vec![], vec![]);
    // its own loop rather than `simulate`: the wall pressure is integrated at every step, at
    // the configured fixed Δt
    let (out_dt, dt) = (0.02, 0.002);
    let mut next_out = out_dt;
    while case.solver.t < 10.0 - 1e-9 {
        let kin = case.motion.kinematics(case.solver.t);
        let st = case.solver.step(&kin, dt);
        assert!(!st.diverged, "diverged at {}", case.solver.t);
        meter.add(&st);
        let kin1 = case.motion.kinematics(case.solver.t);
        let w = probe::wall_pressure_load(&case.solver, &kin1);
        (0..3).for_each(|k| wall[k] += w[k]);
        nw += 1;
        if case.solver.t >= next_out - 1e-9 {
            let m = meter.take(&case.solver).unwrap();
            if case.solver.t > 1.0 {
                mom.push(m);
                prs.push(wall.map(|v| v / nw as f64));
            }
            (wall, nw) = ([0.0; 3], 0);
            next_out += out_dt;
        }
    }
    let n = mom.len() as f64;
    let rms = |f: &dyn Fn(usize) -> f64| ((0..mom.len()).map(|i| f(i).powi(2)).sum::<f64>() / n).sqrt();
    // printed for the record, not asserted: the same comparison after a centred 0.5 s moving
    // average of both series (the sloshing band, 1.83 rad/s, has a period of 3.4 s)
    let t: Vec<f64> = (0..mom.len()).map(|i| i as f64 * out_dt).collect();
    for (k, name) in [(0, "Fx"), (2, "My")] {
        let a = moving_average(&t, &mom.iter().map(|m| m[k]).collect::<Vec<_>>(), 0.5);
        let b = moving_average(&t, &prs.iter().map(|m| m[k]).collect::<Vec<_>>(), 0.5);
        // the averages are NaN within half a window of the ends
        let pairs: Vec<(f64, f64)> = a
            .iter()
            .zip(&b)
            .filter(|(x, _)| x.is_finite())
            .map(|(x, y)| (*x, *y))
            .collect();
        let m = pairs.len() as f64;
        let mean = pairs.iter().map(|p| p.0).sum::<f64>() / m;
        let fluct = (pairs.iter().map(|p| (p.0 - mean).powi(2)).sum::<f64>() / m).sqrt();
        let diff = (pairs.iter().map(|p| (p.0 - p.1).powi(2)).sum::<f64>() / m).sqrt();
        println!(
            "row l, 0.5 s averages: {name}: fluctuation rms {fluct:.3}, rms difference {diff:.3} = {:.1} %",
            100.0 * diff / fluct
        );
    }
    let mut failures = vec![];
    for (k, name) in [(0, "Fx"), (1, "Fz"), (2, "My")] {
        let mean = mom.iter().map(|m| m[k]).sum::<f64>() / n;
        let fluct = rms(&|i| mom[i][k] - mean);
        let diff = rms(&|i| mom[i][k] - prs[i][k]);
        let mean_p = prs.iter().map(|m| m[k]).sum::<f64>() / n;
        println!(
            "row l: {name}: mean {mean:.2} (wall pressure {mean_p:.2}), fluctuation rms {fluct:.3}, \
             rms difference {diff:.3} = {:.1} % of the fluctuation, {:.3} % of the weight",
            100.0 * diff / fluct,
            100.0 * diff / weight
        );
        let ok = if k == 1 {
            diff < 0.01 * weight
        } else {
            diff < 0.1 * fluct
        };
        if !ok {
            failures.push(format!(
                "{name}: rms difference {diff:.3}, fluctuation {fluct:.3}, weight {weight:.1}"
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// peer_sway (config/peer_sway.yaml: tank 1.08 m, water 0.3 m, sway 0.01 m at 4.0 rad/s) at
/// spacing `dx`: runs 10 s without divergence, and the left-probe elevation (x = 0.02 m) over
/// the first two periods against the linear theory of Faltinsen ([`SwayTank::elevation`]):
/// the rms difference within 10 % of the largest linear elevation there.
fn check_peer_sway(dx: f64) {
    let cfg = shipped_config("peer_sway.yaml", dx);
    let mut case = Case::new(&cfg).unwrap();
    let s = simulate(&mut case, 10.0, |_, _| {});
    let (amp, omega) = (cfg.motion.sway.amplitude, cfg.motion.sway.frequency);
    let sigma_rho = cfg.layers.surface_tension[0] / cfg.layers.density[0];
    let rest = s.columns[0][0];
    let t_end = 2.0 * 2.0 * PI / omega;
    let tank = SwayTank {
        l: 1.08,
        h: 0.3,
        g: 9.81,
        sigma_rho,
        amp,
        omega,
    };
    let (mut d2, mut n, mut peak) = (0.0, 0.0, 0.0f64);
    for (i, &t) in s.t.iter().enumerate().filter(|(_, &t)| t <= t_end) {
        let lin = tank.elevation(0.02, t);
        d2 += (s.columns[0][i] - rest - lin).powi(2);
        n += 1.0;
        peak = peak.max(lin.abs());
    }
    let rel = (d2 / n).sqrt() / peak;
    println!(
        "peer_sway dx {dx}: diverged at {:?}; first two periods: rms difference from linear theory {:.2} mm = {:.1} % \
         of its peak {:.2} mm",
        s.diverged_at,
        1e3 * (d2 / n).sqrt(),
        100.0 * rel,
        1e3 * peak
    );
    assert_eq!(s.diverged_at, None, "solver diverged at {:?} s", s.diverged_at);
    assert!(rel < 0.1, "rms difference {:.1} % of the linear peak", 100.0 * rel);
}

/// peer_sway at dx = 0.01 m (its configured resolution).
#[test]
fn peer_sway_dx_001_linear_theory() {
    check_peer_sway(0.01);
}

/// peer_sway at dx = 0.02 m.
#[test]
fn peer_sway_dx_002_linear_theory() {
    check_peer_sway(0.02);
}

/// Row k: runs the ramped roll at `dx` for `duration` s and compares the half peak-to-peak of
/// the two liquid–liquid interfaces at both walls over [t0, duration] with the OpenFOAM
/// reference at 0.01 m: each within `tol` (relative).
fn check_resonant_build_up(dx: f64, duration: f64, t0: f64, tol: f64) {
    let cfg = molin_ramped_roll(dx);
    let mut case = Case::new(&cfg).unwrap();
    let s = simulate(&mut case, duration, |_, _| {});
    assert_eq!(s.diverged_at, None, "solver diverged at {:?} s", s.diverged_at);
    let (rt, rc) = openfoam_reference();
    // slosh columns: per probe (left, right) free surface, cyclohexane/water, water/DCM
    let mut failures = vec![];
    for (p, wall) in ["left", "right"].iter().enumerate() {
        for (i, name) in [(1, "cyclohexane/water"), (2, "water/DCM")] {
            let ours = half_peak_to_peak(&s.t, &s.columns[3 * p + i], t0, duration);
            let theirs = half_peak_to_peak(&rt, &rc[3 * p + i], t0, duration);
            let err = (ours - theirs) / theirs;
            println!(
                "row k, dx {dx}, {wall} {name}: half peak-to-peak over {t0}-{duration} s {:.1} mm, OpenFOAM 0.01 m \
                 {:.1} mm ({:+.1} %)",
                1e3 * ours,
                1e3 * theirs,
                100.0 * err
            );
            if err.is_nan() || err.abs() > tol {
                failures.push(format!("{wall} {name}: {:.1} vs {:.1} mm", 1e3 * ours, 1e3 * theirs));
            }
        }
        let fs = half_peak_to_peak(&s.t, &s.columns[3 * p], t0, duration);
        let fs_ref = half_peak_to_peak(&rt, &rc[3 * p], t0, duration);
        println!(
            "row k, dx {dx}, {wall} free surface: {:.1} mm, OpenFOAM {:.1} mm (not asserted)",
            1e3 * fs,
            1e3 * fs_ref
        );
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// Row k, the CI form: dx 0.02 m over the first 15 s, half peak-to-peak over 10–15 s within
/// 15 % of the OpenFOAM reference at 0.01 m (26.2 / 25.9 mm cyclohexane/water and 19.8 / 19.0 mm
/// water/DCM at the left / right wall).
#[test]
#[ignore = "fails: measured 21.7 / 21.3 mm cyclohexane/water (-17.3 / -17.6 %) and 17.1 / 16.9 mm water/DCM \
            (-13.9 / -10.9 %) at the left / right wall; the free surface agrees (12.0 / 11.1 mm against 11.4)"]
fn k_resonant_build_up_first_15_s() {
    check_resonant_build_up(0.02, 15.0, 10.0, 0.15);
}

/// Row k: dx 0.01 m, 40 s, half peak-to-peak over 30–40 s within 15 % of the reference
/// (79.3 / 79.7 mm cyclohexane/water, 64.7 / 65.9 mm water/DCM).
#[test]
#[ignore = "fails: measured over 30-40 s cyclohexane/water 55.5 / 55.9 mm (-30.0 / -29.8 %), water/DCM 45.9 / 45.8 mm \
            (-29.2 / -30.5 %) at the left / right wall; the free surface 16.7 / 17.6 mm (18.3 / 18.5); 3.2 min"]
fn k_resonant_build_up_40_s_dx_001() {
    check_resonant_build_up(0.01, 40.0, 30.0, 0.15);
}

/// Row k at dx 0.02 m over 40 s, quoted beside the dx 0.01 m row (same tolerance).
#[test]
#[ignore = "fails: measured over 30-40 s cyclohexane/water 49.5 / 49.3 mm (-37.7 / -38.1 %), water/DCM 40.9 / 40.7 mm \
            (-36.9 / -38.2 %) at the left / right wall, against 79.3 / 79.7 and 64.7 / 65.9 mm"]
fn k_resonant_build_up_40_s_dx_002() {
    check_resonant_build_up(0.02, 40.0, 30.0, 0.15);
}
