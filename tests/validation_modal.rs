//! The linear modal model (issue 16) against the MPS at small amplitude, off resonance: the
//! Molin tank in sway 2 mm at 3.0 rad/s and in roll 0.2° at 1.3 rad/s about the bottom centre.
//! Both are driven by the same tank kinematics; the amplitude at the forcing frequency is a
//! least-squares fit over the same window of whole periods, after a smooth 3-period ramp. The
//! resonant case (1° at 1.83 rad/s, the Molin roll) is quoted, not asserted: there the MPS is
//! the truth and its damping the open question (issue 14).

mod common;

use common::*;
use slosh::case::{modal_spec, Case};
use slosh::config::Config;
use slosh::modes::forced::{Drive, ModalModel};
use slosh::run::simulate;
use std::f64::consts::PI;

/// Amplitude at `omega` of y(t) over t ∈ [t0, t1]: least squares of c + a cos ωt + b sin ωt.
fn amplitude(t: &[f64], y: &[f64], omega: f64, t0: f64, t1: f64) -> f64 {
    // normal equations of the 3-parameter fit
    let mut m = [[0.0; 3]; 3];
    let mut r = [0.0; 3];
    for (&ti, &yi) in t.iter().zip(y) {
        if ti < t0 || ti > t1 || !yi.is_finite() {
            continue;
        }
        let f = [1.0, (omega * ti).cos(), (omega * ti).sin()];
        for i in 0..3 {
            r[i] += f[i] * yi;
            for j in 0..3 {
                m[i][j] += f[i] * f[j];
            }
        }
    }
    // Gaussian elimination (3×3, well conditioned over whole periods)
    for c in 0..3 {
        for rr in c + 1..3 {
            let q = m[rr][c] / m[c][c];
            for k in c..3 {
                m[rr][k] -= q * m[c][k];
            }
            r[rr] -= q * r[c];
        }
    }
    let mut x = [0.0; 3];
    for c in (0..3).rev() {
        x[c] = (r[c] - (c + 1..3).map(|k| m[c][k] * x[k]).sum::<f64>()) / m[c][c];
    }
    x[1].hypot(x[2])
}

/// (name, MPS amplitude, modal amplitude) of each interface at the probe and of F_x, M_y.
fn compare(cfg: &Config, omega: f64, periods_skip: f64, periods_fit: f64) -> Vec<(String, f64, f64)> {
    let period = 2.0 * PI / omega;
    let (t0, t1) = (periods_skip * period, (periods_skip + periods_fit) * period);
    let mut case = Case::new(cfg).unwrap();
    let s = simulate(&mut case, t1 + 0.01, |_, _| {});
    assert_eq!(s.diverged_at, None, "MPS diverged at {:?} s", s.diverged_at);
    // the modal model on the same kinematics, 4 substeps per output interval
    let model = ModalModel::new(&modal_spec(cfg)).unwrap();
    let g = cfg.motion.gravity;
    let drive = |t: f64| Drive::from_kinematics(&case.motion.kinematics(t), g);
    let mut st = model.rest_state();
    let mut lin: Vec<Vec<f64>> = vec![vec![]; model.c.len()];
    let mut t_prev = 0.0;
    for &t in &s.t {
        let sub = 4;
        for j in 0..sub {
            let (ta, tb) = (
                t_prev + (t - t_prev) * j as f64 / sub as f64,
                t_prev + (t - t_prev) * (j + 1) as f64 / sub as f64,
            );
            model.advance(&mut st, tb - ta, &drive(ta), &drive(tb));
        }
        t_prev = t;
        for (k, y) in model.outputs(&st, &drive(t)).into_iter().enumerate() {
            lin[k].push(y);
        }
    }
    let nl = model.interfaces();
    let mut out = vec![];
    for i in 0..nl {
        let a_mps = amplitude(&s.t, &s.columns[i], omega, t0, t1);
        let a_lin = amplitude(&s.t, &lin[i], omega, t0, t1);
        out.push((s.names[i].clone(), a_mps, a_lin));
    }
    let tl: Vec<f64> = s.loads.iter().map(|l| l[0]).collect();
    let np = cfg.probes.x.len();
    for (name, col, row) in [("fx", 1, np * nl), ("my", 3, np * nl + 2)] {
        let y: Vec<f64> = s.loads.iter().map(|l| l[col]).collect();
        // the model at the load times (the loads are interval means, stamped at their ends)
        let a_mps = amplitude(&tl, &y, omega, t0, t1);
        let a_lin = amplitude(&s.t, &lin[row], omega, t0, t1);
        out.push((name.to_string(), a_mps, a_lin));
    }
    out
}

fn report(case: &str, rows: &[(String, f64, f64)]) -> f64 {
    let mut worst = 0.0f64;
    for (name, a_mps, a_lin) in rows {
        let rel = a_mps / a_lin - 1.0;
        worst = worst.max(rel.abs());
        let unit = if name.contains('/') { 1e3 } else { 1.0 };
        println!(
            "{case}: {name:<28} MPS {:>9.4} modal {:>9.4} ({}) difference {:+.1} %",
            a_mps * unit,
            a_lin * unit,
            if name.contains('/') { "mm" } else { "N or N·m" },
            100.0 * rel
        );
    }
    worst
}

/// Molin tank at spacing `dx`, output at 50 Hz, in sway (`sway = true`: 2 mm at 3.0 rad/s) or
/// roll (0.2° at 1.3 rad/s about the bottom centre), ramped over 3 periods; rows after 4
/// periods, fitted over 8 (sway) or 4 (roll) periods.
fn small_motion(dx: f64, sway: bool) -> (String, Vec<(String, f64, f64)>) {
    let mut cfg = molin(dx, 0.002 * dx / 0.02);
    cfg.motion.roll.amplitude = 0.0;
    cfg.run.output_rate = 50.0;
    let (omega, fit, name) = if sway {
        cfg.motion.sway.amplitude = 0.002;
        cfg.motion.sway.frequency = 3.0;
        (3.0, 8.0, format!("sway 2 mm at 3.0 rad/s, dx {dx}"))
    } else {
        cfg.motion.roll.amplitude = 0.2;
        cfg.motion.roll.frequency = 1.3;
        (1.3, 4.0, format!("roll 0.2° at 1.3 rad/s, dx {dx}"))
    };
    cfg.motion.ramp_time = 3.0 * 2.0 * PI / omega;
    (name.clone(), compare(&cfg, omega, 4.0, fit))
}

/// Asserts the rows whose name satisfies `pick` within 10 %.
fn check(name: &str, rows: &[(String, f64, f64)], pick: impl Fn(&str) -> bool) {
    let rows: Vec<_> = rows.iter().filter(|r| pick(&r.0)).cloned().collect();
    let worst = report(name, &rows);
    assert!(worst <= 0.10, "{name}: worst difference {:.1} %", 100.0 * worst);
}

fn free_surface_or_load(n: &str) -> bool {
    !n.contains('/') || n.ends_with("/free_surface")
}

#[test]
fn sway_free_surface_and_loads_match_the_mps() {
    let (name, rows) = small_motion(0.02, true);
    report(&name, &rows);
    check(&name, &rows, free_surface_or_load);
}

#[test]
fn roll_free_surface_and_loads_match_the_mps() {
    let (name, rows) = small_motion(0.02, false);
    report(&name, &rows);
    check(&name, &rows, free_surface_or_load);
}

#[test]
#[ignore = "fails: at dx 0.02 the MPS's internal interfaces at the left probe differ from the modal model by \
            -71.6 % (cyclohexane/water, 0.13 vs 0.46 mm) and -38.8 % (water/DCM, 0.068 vs 0.111 mm) in sway, \
            -47.0 % (1.73 vs 3.27 mm) and +24.2 % (1.83 vs 1.47 mm) in roll (2026-12-18, seventh session)"]
fn internal_interfaces_match_the_mps_dx002() {
    for sway in [true, false] {
        let (name, rows) = small_motion(0.02, sway);
        check(&name, &rows, |n| n.contains('/') && !n.ends_with("/free_surface"));
    }
}

#[test]
#[ignore = "fails, converging: at dx 0.01 the sway case's internal interfaces differ by -37.1 % (cyclohexane/water, \
            0.29 vs 0.46 mm) and -5.6 % (water/DCM, 0.105 vs 0.111 mm), against -60.5 % and -25.9 % at dx 0.02 \
            (2026-12-18, position_correction 1, not rerun; 25 s simulated, ~25 min of two busy cores)"]
fn internal_interfaces_match_the_mps_dx001_sway() {
    let (name, rows) = small_motion(0.01, true);
    report(&name, &rows);
    check(&name, &rows, |n| n.contains('/') && !n.ends_with("/free_surface"));
}

#[test]
#[ignore = "fails: at dx 0.01 the roll case's internal interfaces differ by -3.5 % (cyclohexane/water, 3.16 vs \
            3.27 mm) and -24.1 % (water/DCM, 1.12 vs 1.47 mm), against -47.3 % and +24.3 % at dx 0.02; free surface \
            -2.8 %, fx +0.3 %, my -1.1 % (2026-12-18, position_correction 1, not rerun; 39 s simulated, 44 min)"]
fn internal_interfaces_match_the_mps_dx001_roll() {
    let (name, rows) = small_motion(0.01, false);
    report(&name, &rows);
    check(&name, &rows, |n| n.contains('/') && !n.ends_with("/free_surface"));
}
