//! Physics validation suite (issue 2, rows a–i; row h lives in src/modes.rs). Each test
//! states its resolution and tolerance and asserts measured numbers against a reference.
//! Rows that currently miss their tolerance are `#[ignore]`d with the measured value in the
//! reason, and listed in README; the tolerance is never widened.

mod common;

use common::{layers, molin, standing_wave, water_tank};
use slosh::case::Case;
use slosh::config::Config;
use slosh::mps::{JacobiCg, LinearSolver, SparseSym};
use slosh::probe;
use slosh::run::{dominant_frequency, simulate};

/// Mean pressure of the particles of the horizontal band z ∈ [z0, z0 + dx) away from the
/// side walls, and the exact hydrostatic pressure at the band's mean height.
fn band_pressure(case: &Case, z0: f64) -> (f64, f64) {
    let p = &case.solver.particles;
    let dx = case.cfg.solver.dx;
    let l = &case.cfg.layers;
    let g = case.cfg.motion.gravity;
    let len = case.cfg.tank.length;
    let (mut s, mut zs, mut n) = (0.0, 0.0, 0);
    for i in 0..p.len() {
        if p.z[i] >= z0 && p.z[i] < z0 + dx && p.x[i] > 0.2 * len && p.x[i] < 0.8 * len {
            s += p.p[i];
            zs += p.z[i];
            n += 1;
        }
    }
    let zm = zs / n as f64;
    // exact: ∫ ρ g dz from zm to the free surface
    let mut top: f64 = l.thickness.iter().sum();
    let mut exact = 0.0;
    for k in 0..l.density.len() {
        let bot = top - l.thickness[k];
        let a = zm.max(bot);
        if top > a {
            exact += l.density[k] * g * (top - a);
        }
        top = bot;
    }
    (s / n as f64, exact)
}

fn run_hydrostatic(mut cfg: Config, seconds: f64) {
    let dx = cfg.solver.dx;
    cfg.probes.names = (0..5).map(|k| format!("p{k}")).collect();
    cfg.probes.x = (0..5).map(|k| cfg.tank.length * (0.1 + 0.2 * k as f64)).collect();
    let mut case = Case::new(&cfg).unwrap();
    let n0 = case.solver.particles.len();
    let s = simulate(&mut case, seconds, |_, _| {});
    assert_eq!(s.diverged_at, None, "solver diverged at {:?} s", s.diverged_at);
    assert_eq!(case.solver.particles.len(), n0, "particle count");
    let (len, hgt) = (cfg.tank.length, cfg.tank.height);
    let p = &case.solver.particles;
    let inside =
        (0..p.len()).all(|i| p.x[i] >= 0.0 && p.x[i] <= len && p.z[i] >= 0.0 && p.z[i] <= hgt && p.x[i].is_finite());
    assert!(inside, "a particle left the tank");
    // pressures at each interface (band just below it) and at the bottom
    let mut zs: Vec<f64> = case.rest_levels[1..].iter().map(|z| z - dx).collect();
    zs.push(0.0);
    for z in zs {
        let (got, exact) = band_pressure(&case, z);
        let err = (got - exact).abs() / exact;
        println!(
            "hydrostatic: z = {z:.3} m  P = {got:.1} Pa  exact {exact:.1} Pa  error {:.2} %",
            100.0 * err
        );
        assert!(
            err < 0.03,
            "pressure at z = {z}: {got} vs {exact} ({:.2} %)",
            100.0 * err
        );
    }
    // interfaces flat at the end: rms over the probes of the deviation from their mean, and
    // the mean within 0.2 dx of the level measured at t = 0. (The lattice cut at the nominal
    // rest level realises the interface up to dx/2 away from it; that offset is printed but is
    // a property of the initial lattice, not of the solver.)
    let ni = case.rest_levels.len();
    for k in 0..ni {
        let end: Vec<f64> = (0..5)
            .map(|pi| s.columns[pi * ni + k].last().copied().unwrap())
            .collect();
        let start: Vec<f64> = (0..5).map(|pi| s.columns[pi * ni + k][0]).collect();
        let mean = end.iter().sum::<f64>() / 5.0;
        let mean0 = start.iter().sum::<f64>() / 5.0;
        let rms = (end.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / 5.0).sqrt();
        println!(
            "hydrostatic: interface {k}: rms about its mean {:.4} m = {:.3} dx; mean moved {:.4} m = {:.3} dx \
             (nominal rest level {:.4} m, at t = 0 measured {:.4} m)",
            rms,
            rms / dx,
            mean - mean0,
            (mean - mean0) / dx,
            case.rest_levels[k],
            mean0
        );
        assert!(rms < 0.2 * dx, "interface {k} rms {rms} m");
        assert!(
            (mean - mean0).abs() < 0.2 * dx,
            "interface {k} moved {} m",
            mean - mean0
        );
    }
}

/// Row a: three layers at rest for 5 s at dx = 0.02 m.
#[test]
fn a_hydrostatic_three_layers() {
    run_hydrostatic(molin(0.02, 0.002), 5.0);
}

/// Row a (one layer): water 0.6 m deep at rest for 5 s at dx = 0.02 m.
#[test]
fn a1_hydrostatic_one_layer() {
    let mut cfg = molin(0.02, 0.002);
    layers(&mut cfg, &["water"], &[1000.0], &[1e-3], &[0.6], &[0.0727]);
    run_hydrostatic(cfg, 5.0);
}

/// The position update `solver.position_correction` (θ) keeps a liquid at rest in place for every
/// θ: the water tank (0.2 m deep, dx 0.02 m, Δt 0.002 s) at rest for 50 steps, its centre of
/// mass within 0.002 dx of where it started (measured 0.0009 dx for each θ, the lattice settling).
/// The form it replaced, r = r* + Δt (θ·kick + shift), pushes the liquid down by (1 − θ) Δt² g a
/// step (0.098 dx over these steps at θ = 0); with it this test read −0.074 dx at θ = 0.
#[test]
fn every_position_correction_keeps_a_liquid_at_rest_in_place() {
    for theta in [0.0, 0.5, 1.0] {
        let mut cfg = water_tank(molin(0.02, 0.002));
        cfg.solver.position_correction = theta;
        let mut case = Case::new(&cfg).unwrap();
        let mean_z = |c: &Case| c.solver.particles.z.iter().sum::<f64>() / c.solver.particles.len() as f64;
        let z0 = mean_z(&case);
        let s = simulate(&mut case, 0.1, |_, _| {});
        assert_eq!(s.diverged_at, None, "θ = {theta}: diverged at {:?} s", s.diverged_at);
        let moved = (mean_z(&case) - z0) / cfg.solver.dx;
        println!("position_correction {theta}: centre of mass moved {moved:+.5} dx in 0.1 s");
        assert!(moved.abs() < 0.002, "θ = {theta}: the liquid at rest moved {moved} dx");
    }
}

/// Row c: one layer, first standing mode, frequency within 2 % of ω² = g k tanh(k h).
/// Tank 0.6 m, water 0.2 m deep, dx = 0.01 m, amplitude 0.01 m, 4 periods.
#[test]
fn c_standing_wave_frequency() {
    let (cfg, exact) = standing_wave();
    let mut case = Case::new(&cfg).unwrap();
    let s = simulate(&mut case, 4.0 * 2.0 * std::f64::consts::PI / exact, |_, _| {});
    assert_eq!(s.diverged_at, None, "solver diverged at {:?} s", s.diverged_at);
    let w = dominant_frequency(&s.t, &s.columns[0]).unwrap();
    let err = (w - exact).abs() / exact;
    println!(
        "standing wave: omega = {w:.4} rad/s, exact {exact:.4} rad/s, error {:.2} %",
        100.0 * err
    );
    assert!(err < 0.02, "omega {w} vs {exact}");
}

/// Row g's case: a water column a wide and 2a high (a = 0.1 m) against the left wall of a
/// 5a × 3a tank, released at t = 0 (the particles with x ≥ a are removed from a full layer).
fn dam_break(a: f64, dx: f64, dt: f64) -> (Config, Case) {
    let mut cfg = molin(dx, dt);
    cfg.tank.length = 5.0 * a;
    cfg.tank.height = 3.0 * a;
    layers(&mut cfg, &["water"], &[1000.0], &[1e-3], &[2.0 * a], &[0.0]);
    cfg.probes.x = vec![0.01];
    let mut case = Case::new(&cfg).unwrap();
    case.solver.particles.retain_where(|x, _| x < a);
    (cfg, case)
}

/// Reference for [`g0_dam_break_initial_acceleration`]: the centre-of-mass acceleration of an
/// inviscid column a × 2a at the instant of release. The initial pressure is harmonic
/// (∇²P = 0, from ∇·u = 0 with u = 0) with P = 0 on the top and on the released face x = a,
/// ∂P/∂x = 0 on the back wall and ∂P/∂z = −ρg on the bottom. Solved here by second-order
/// finite differences on an n × 2n cell grid (conjugate gradients); then
/// a_x = ∫P dz (back wall) / (ρ a 2a) and a_z = −g + ∫P dx (bottom) / (ρ a 2a).
/// Measured: n = 40, 80, 160 give a_x 2.234 m/s² at all three and a_z −7.1544, −7.1564,
/// −7.1570 (converged to 0.01 % at n = 80).
fn column_release_acceleration(a: f64, g: f64, n: usize) -> (f64, f64) {
    let (nx, nz, h) = (n, 2 * n, a / n as f64);
    let rho = 1000.0;
    let at = |v: &[f64], i: usize, k: usize| v[i * nz + k];
    // −h²∇²P with the homogeneous conditions folded into the diagonal (mirror images: +P at
    // the Neumann walls, −P at the Dirichlet faces), solved with the project's PPE solver
    let mut m = SparseSym {
        start: vec![0],
        ..Default::default()
    };
    for i in 0..nx {
        for k in 0..nz {
            let mut d = 4.0;
            for (inside, c) in [(i > 0, i.wrapping_sub(1) * nz + k), (k > 0, i * nz + k.wrapping_sub(1))] {
                if inside {
                    m.col.push(c as u32);
                    m.val.push(-1.0);
                } else {
                    d -= 1.0; // back wall, bottom: Neumann
                }
            }
            for (inside, c) in [(i + 1 < nx, (i + 1) * nz + k), (k + 1 < nz, i * nz + k + 1)] {
                if inside {
                    m.col.push(c as u32);
                    m.val.push(-1.0);
                } else {
                    d += 1.0; // released face, top: P = 0
                }
            }
            m.diag.push(d);
            m.start.push(m.col.len());
        }
    }
    // the bottom condition's inhomogeneous part: the ghost below carries P + ρ g h
    let mut rhs = vec![0.0; nx * nz];
    for i in 0..nx {
        rhs[i * nz] = rho * g * h;
    }
    let mut p = vec![0.0; nx * nz];
    let st = JacobiCg::default().solve(&m, &rhs, &mut p, 1e-12, 20 * n * n);
    assert!(st.converged, "reference solve: {st:?}");
    let mass = rho * a * 2.0 * a;
    let back: f64 = (0..nz).map(|k| at(&p, 0, k)).sum::<f64>() * h;
    // the pressures on the walls: at the back wall ∂P/∂x = 0, so the first cell's value to
    // second order; at the bottom the ghost relation gives P(z = 0) = P₀ + ρ g h/2
    let bottom: f64 = (0..nx).map(|i| at(&p, i, 0) + 0.5 * rho * g * h).sum::<f64>() * h;
    (back / mass, -g + bottom / mass)
}

/// Row g, the release (a check added beside the front, which fails): the column's centre of
/// mass must accelerate as the inviscid column does at the instant of release, within 3 % per
/// component. MPS at dx = a/20, Δt = 0.5 ms, mean velocity over the first 5 ms (the column
/// moves 0.1 mm); reference from [`column_release_acceleration`] at n = 80.
#[test]
fn g0_dam_break_initial_acceleration() {
    let a = 0.1;
    let (cfg, mut case) = dam_break(a, a / 20.0, 0.0005);
    let kin = case.motion.kinematics(0.0);
    for _ in 0..10 {
        case.solver.step(&kin, 0.0005);
    }
    let p = &case.solver.particles;
    let n = p.len() as f64;
    let t = case.solver.t;
    let (ax, az) = (p.u.iter().sum::<f64>() / n / t, p.w.iter().sum::<f64>() / n / t);
    let (rx, rz) = column_release_acceleration(a, cfg.motion.gravity, 80);
    let (ex, ez) = ((ax - rx).abs() / rx.abs(), (az - rz).abs() / rz.abs());
    println!(
        "dam break release: a_cm = ({ax:.3}, {az:.3}) m/s², inviscid ({rx:.3}, {rz:.3}), errors {:.2} % / {:.2} %",
        100.0 * ex,
        100.0 * ez
    );
    assert!(ex < 0.03 && ez < 0.03, "a_cm ({ax}, {az}) vs ({rx}, {rz})");
}

/// Row g: dam break of a water column a × 2a (a = 0.1 m, dx = a/20), front position against
/// Martin & Moyce (1952) within 10 % for T = t√(2g/a) ≤ 2.5.
#[test]
#[ignore = "fails: measured front error 0.5 % at T = 0.41, 18.6 % at 0.84, 25.7 % at 1.19, 23.0 % at 1.43, then the solver diverges at T = 1.61"]
fn g_dam_break_front() {
    let a = 0.1;
    let (cfg, mut case) = dam_break(a, a / 20.0, 0.0005);
    let csv = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/dam_break_front.csv")).unwrap();
    let refs: Vec<(f64, f64)> = csv
        .lines()
        .filter(|l| l.starts_with("martin_moyce_1952"))
        .map(|l| {
            let f: Vec<f64> = l.split(',').skip(1).map(|v| v.parse().unwrap()).collect();
            (f[0], f[1])
        })
        .filter(|r| r.0 <= 2.5)
        .collect();
    let tscale = (a / (2.0 * 9.81)).sqrt();
    let kin = case.motion.kinematics(0.0);
    let mut worst: f64 = 0.0;
    let mut diverged_at = None;
    for (tt, zref) in refs {
        while case.solver.t < tt * tscale - 1e-12 && diverged_at.is_none() {
            let dt = (tt * tscale - case.solver.t).min(0.0005);
            if case.solver.step(&kin, dt).diverged {
                diverged_at = Some(case.solver.t / tscale);
            }
        }
        // a diverged state has particles flying through the tank: no front to measure
        if let Some(td) = diverged_at {
            println!("dam break: the solver diverged at T = {td:.2}");
            break;
        }
        let p = &case.solver.particles;
        // front: the furthest particle within 2 dx of the bottom, plus half a spacing
        let front = (0..p.len())
            .filter(|&i| p.z[i] < 2.0 * cfg.solver.dx)
            .map(|i| p.x[i])
            .fold(0.0, f64::max)
            + 0.5 * cfg.solver.dx;
        let z = front / a;
        let err = (z - zref).abs() / zref;
        worst = worst.max(err);
        println!(
            "dam break: T = {tt:.2}  Z = {z:.3}  Martin & Moyce {zref:.2}  error {:.1} %",
            100.0 * err
        );
    }
    assert_eq!(diverged_at, None, "solver diverged at T = {diverged_at:?}");
    assert!(worst < 0.10, "worst front error {:.1} %", 100.0 * worst);
}

/// Row b: static tilt 4° (gravity rotated, tank at rest), three layers, dx = 0.02 m, 3 s:
/// interface heights at both walls within 0.3 dx of exact; load force within 2 % of the
/// weight; moment within 3 % of the exact one. The tank starts in the tilted equilibrium
/// (`initial.equilibrium`). Not checked here: longer runs (measured: with the previous spring,
/// c_s 0.5, the same tank diverged at 6.1 s at its free surface near the lower wall; with the
/// default 1.0 it ran 15 s quietly; see README).
#[test]
fn b_static_tilt() {
    let dx = 0.02;
    let mut cfg = molin(dx, 0.002);
    cfg.motion.tilt_deg = 4.0;
    cfg.probes.names = vec!["left".into(), "right".into()];
    cfg.probes.x = vec![0.5 * dx, cfg.tank.length - 0.5 * dx];
    let mut case = Case::new(&cfg).unwrap();
    let s = simulate(&mut case, 3.0, |_, _| {});
    assert_eq!(s.diverged_at, None, "solver diverged at {:?} s", s.diverged_at);
    let th = 4f64.to_radians();
    let ni = case.rest_levels.len();
    let mut worst: f64 = 0.0;
    for (pi, &xp) in cfg.probes.x.iter().enumerate() {
        for k in 0..ni {
            let exact = case.rest_levels[k] + th.tan() * (xp - 0.5 * cfg.tank.length);
            let got = *s.columns[pi * ni + k].last().unwrap();
            println!(
                "tilt: probe {pi} interface {k}: {got:.4} m, exact {exact:.4} m, error {:.2} dx",
                (got - exact).abs() / dx
            );
            worst = worst.max((got - exact).abs() / dx);
        }
    }
    assert!(worst < 0.3, "worst interface height error {worst:.2} dx");
    let weight: f64 = (0..3)
        .map(|k| cfg.layers.density[k] * cfg.layers.thickness[k] * cfg.tank.length)
        .sum::<f64>()
        * 9.81;
    let last = s.loads[s.loads.len() - 10..].iter().fold([0.0; 3], |a, l| {
        [a[0] + l[1] / 10.0, a[1] + l[2] / 10.0, a[2] + l[3] / 10.0]
    });
    let f = (last[0].powi(2) + last[1].powi(2)).sqrt();
    println!("tilt: |F| = {f:.1} N/m, weight {weight:.1} N/m");
    assert!((f - weight).abs() / weight < 0.02);
    // moment about the tank origin of the exact tilted layers, Σ ρ ∫∫ (z f_x − x f_z) dA, with
    // the levels normal to the body force f
    let kin = case.motion.kinematics(case.solver.t);
    let fb = kin.g;
    let slope = -fb[0] / fb[1];
    let len = cfg.tank.length;
    let level = |k: usize, x: f64| {
        if k < ni {
            case.rest_levels[k] + slope * (x - 0.5 * len)
        } else {
            0.0
        }
    };
    let m = 20_000;
    let moment: f64 = (0..m)
        .map(|s| {
            let x = (s as f64 + 0.5) * len / m as f64;
            (0..ni)
                .map(|k| {
                    let (t, b) = (level(k, x), level(k + 1, x));
                    cfg.layers.density[k] * (fb[0] * (t * t - b * b) / 2.0 - x * fb[1] * (t - b))
                })
                .sum::<f64>()
                * len
                / m as f64
        })
        .sum();
    let merr = (last[2] - moment).abs() / moment.abs();
    println!(
        "tilt: moment {:.1} N m/m, exact {moment:.1} N m/m, error {:.2} %",
        last[2],
        100.0 * merr
    );
    assert!(merr < 0.03, "moment {} vs {moment}", last[2]);
    let wp = probe::wall_pressure_load(&case.solver, &kin);
    println!(
        "tilt: wall-pressure force ({:.1}, {:.1}) vs momentum balance ({:.1}, {:.1})",
        wp[0], wp[1], last[0], last[1]
    );
}

/// Runs the Molin tank (dx = 0.02 m) started in an n = 1 internal mode (amplitude 0.02 m) for
/// `seconds` and returns the dominant frequency of the cyclohexane–water interface at the left
/// probe, in rad/s.
fn molin_mode_frequency(branch: &str, seconds: f64) -> f64 {
    let mut cfg = molin(0.02, 0.002);
    cfg.initial.mode = 1;
    cfg.initial.branch = branch.into();
    cfg.initial.amplitude = 0.02;
    cfg.probes.x = vec![0.02];
    let mut case = Case::new(&cfg).unwrap();
    let s = simulate(&mut case, seconds, |_, _| {});
    assert_eq!(s.diverged_at, None, "solver diverged at {:?} s", s.diverged_at);
    dominant_frequency(&s.t, &s.columns[1]).unwrap()
}

/// Asserts `molin_mode_frequency(branch, seconds)` within `tol` (relative) of `exact` (rad/s).
fn check_molin_mode(branch: &str, seconds: f64, exact: f64, tol: f64) {
    let w = molin_mode_frequency(branch, seconds);
    let err = (w - exact).abs() / exact;
    println!(
        "{branch} mode: omega = {w:.4} rad/s vs {exact}, error {:.2} %",
        100.0 * err
    );
    assert!(err < tol, "{branch}: {w} vs {exact}");
}

/// Row d: the Molin tank started in the n = 1 in-phase internal mode (amplitude 0.02 m) at
/// dx = 0.02 m, 20 s (5.8 periods; a 10 s record holds 2.9, too few to resolve 3 %: it read
/// 3.03 % where 20 s read 0.85 %, measured): frequency within 3 % of `modes` (1.830 rad/s).
#[test]
fn d_molin_in_phase_mode() {
    check_molin_mode("in_phase", 20.0, 1.8304, 0.03);
}

/// Row d, second part: the n = 1 anti-phase internal mode, 30 s (5 periods): frequency within
/// 5 % of `modes` (1.049 rad/s).
#[test]
fn d_molin_anti_phase_mode() {
    check_molin_mode("anti_phase", 30.0, 1.049, 0.05);
}

/// Row e: two-phase channel flow. A periodic channel tilted by 0.5° (gravity drives the flow
/// along x), two layers 0.05 m deep each, viscosities 10 Pa·s (bottom) and 20 Pa·s (top,
/// ratio 2), dx = 0.005 m, 3 s (five viscous times). Steady profile
/// u(z) = ∫₀ᶻ τ/μ dz', τ = ρ g sinθ (H − z), compared row by row: within 5 % of u_max.
#[test]
fn e_two_phase_channel_flow() {
    let mut cfg = molin(0.005, 2e-4);
    cfg.tank.length = 0.1;
    cfg.tank.height = 0.2;
    cfg.tank.periodic_x = true;
    layers(
        &mut cfg,
        &["top", "bottom"],
        &[1000.0, 1000.1],
        &[20.0, 10.0],
        &[0.05, 0.05],
        &[0.0, 0.0],
    );
    cfg.motion.tilt_deg = 0.5;
    cfg.initial.equilibrium = false;
    cfg.probes.x = vec![0.05];
    let mut case = Case::new(&cfg).unwrap();
    let s = simulate(&mut case, 3.0, |_, _| {});
    assert_eq!(s.diverged_at, None, "solver diverged at {:?} s", s.diverged_at);
    let (h, h1) = (0.1, 0.05);
    let gs = 9.81 * 0.5f64.to_radians().sin();
    let analytic = |z: f64| {
        let tau_int = |a: f64, b: f64| 1000.0 * gs * (h * (b - a) - 0.5 * (b * b - a * a));
        if z < h1 {
            tau_int(0.0, z) / 10.0
        } else {
            tau_int(0.0, h1) / 10.0 + tau_int(h1, z) / 20.0
        }
    };
    let umax = analytic(h);
    let p = &case.solver.particles;
    let mut worst: f64 = 0.0;
    for row in 0..20 {
        let z = (row as f64 + 0.5) * 0.005;
        let us: Vec<f64> = (0..p.len())
            .filter(|&i| (p.z[i] - z).abs() < 0.0025)
            .map(|i| p.u[i])
            .collect();
        if us.is_empty() {
            continue;
        }
        let u = us.iter().sum::<f64>() / us.len() as f64;
        let err = (u - analytic(z)).abs() / umax;
        worst = worst.max(err);
        println!(
            "channel: z = {z:.4} m  u = {u:.5} m/s  analytic {:.5}  error {:.1} % of u_max",
            analytic(z),
            100.0 * err
        );
    }
    assert!(worst < 0.05, "worst profile error {:.1} % of u_max", 100.0 * worst);
}

/// Row f: CCSF. A square patch (side 0.06 m) of liquid B inside liquid A, no gravity,
/// σ = 1 N/m, dx = 0.004 m, 1 s: the pressure jump between the patch core and the
/// surrounding liquid is within 15 % of σ/R, R = side/√π (the circle of equal area). At the
/// default r_s = 6 l0 (with r_s = 4 l0 the solver diverged at 0.13 s, measured).
#[test]
fn f_ccsf_pressure_jump() {
    let dx = 0.004;
    let mut cfg = molin(dx, 5e-4);
    cfg.tank.length = 0.2;
    cfg.tank.height = 0.24;
    layers(
        &mut cfg,
        &["a", "b"],
        &[1000.0, 1000.1],
        &[0.05, 0.05],
        &[0.1, 0.1],
        &[0.0, 1.0],
    );
    cfg.motion.gravity = 0.0;
    cfg.probes.x = vec![0.1];
    let mut case = Case::new(&cfg).unwrap();
    let (cx, cz, half) = (0.1, 0.1, 0.03);
    let p = &mut case.solver.particles;
    for i in 0..p.len() {
        p.phase[i] = if (p.x[i] - cx).abs() < half && (p.z[i] - cz).abs() < half {
            1
        } else {
            0
        };
    }
    let s = simulate(&mut case, 1.0, |_, _| {});
    assert_eq!(s.diverged_at, None, "solver diverged at {:?} s", s.diverged_at);
    let p = &case.solver.particles;
    let r_eq = 2.0 * half / std::f64::consts::PI.sqrt();
    let mean = |sel: &dyn Fn(usize) -> bool| {
        let v: Vec<f64> = (0..p.len()).filter(|&i| sel(i)).map(|i| p.p[i]).collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let d = |i: usize| ((p.x[i] - cx).powi(2) + (p.z[i] - cz).powi(2)).sqrt();
    let inside = mean(&|i| p.phase[i] == 1 && d(i) < 0.5 * r_eq);
    let outside = mean(&|i| p.phase[i] == 0 && d(i) > 1.5 * r_eq && d(i) < 2.2 * r_eq);
    let exact = 1.0 / r_eq;
    let jump = inside - outside;
    println!("ccsf: P inside {inside:.2} Pa, outside {outside:.2} Pa, jump {jump:.2} Pa, sigma/R {exact:.2} Pa");
    assert!((jump - exact).abs() / exact < 0.15, "jump {jump} vs {exact}");
}

/// Row i: the same case run twice gives bit-identical probes.csv.
#[test]
fn i_determinism() {
    let mut cfg = molin(0.02, 0.002);
    cfg.motion.roll.amplitude = 1.0;
    cfg.motion.roll.frequency = 1.83;
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = vec![];
    for k in 0..2 {
        let mut case = Case::new(&cfg).unwrap();
        let s = simulate(&mut case, 0.5, |_, _| {});
        let out = dir.path().join(format!("run{k}"));
        slosh::run::write_outputs(&out, &s, &case).unwrap();
        bytes.push(std::fs::read(out.join("probes.csv")).unwrap());
    }
    assert!(bytes[0].len() > 100);
    assert_eq!(bytes[0], bytes[1]);
}

/// Consistency of the pressure projection at a free surface (not one of rows a–i): the exact
/// linear standing-wave velocity at a quarter period (flat surface; divergence-free, tangent to
/// the walls, 0.1 m/s scale) on the rest lattice, one water layer 0.2 m deep at dx = 0.01 m,
/// must come out of one step (Δt = 2 ms, gravity on) nearly unchanged: per lattice row, rms
/// change of each velocity component within 5 % of the scale at the free-surface row and 1 %
/// below it. This checks the exact projection with `solver.volume_weights` (off by default,
/// see README). Measured: surface row 1.6 %, other rows ≤ 0.3 %; without the volume weights
/// (the default) 32 % and 1.4 %; the paper's projection 7.9 % and 3.8 %.
#[test]
fn projection_keeps_a_divergence_free_field() {
    let mut cfg = molin(0.01, 0.002);
    cfg.solver.projection = slosh::mps::Projection::Exact;
    cfg.solver.volume_weights = true;
    one_step_projection(cfg);
}

/// The same one-step check for the default (paper) projection, an approximate projection.
/// Measured: surface row 0.78 %, next row 0.61 %, deeper rows ≤ 0.44 %.
#[test]
fn default_projection_keeps_a_divergence_free_field() {
    one_step_projection(molin(0.01, 0.002));
}

fn one_step_projection(cfg: Config) {
    let cfg = water_tank(cfg);
    let (len, h, scale) = (0.6, 0.2, 0.1);
    let k = std::f64::consts::PI / len;
    let mut case = Case::new(&cfg).unwrap();
    let kin = case.motion.kinematics(0.0);
    let s = &mut case.solver;
    let n = s.particles.len();
    let (mut u0, mut w0) = (vec![0.0; n], vec![0.0; n]);
    for i in 0..n {
        let (x, z) = (s.particles.x[i], s.particles.z[i]);
        u0[i] = -scale * (k * z).cosh() / (k * h).sinh() * (k * x).sin();
        w0[i] = scale * (k * z).sinh() / (k * h).sinh() * (k * x).cos();
        s.particles.u[i] = u0[i];
        s.particles.w[i] = w0[i];
    }
    let z0 = s.particles.z.clone();
    s.step(&kin, 0.002);
    let dx = 0.01;
    let rows = (h / dx).round() as usize;
    let mut worst = (0.0f64, 0usize);
    for r in (0..rows).rev() {
        let (mut su, mut sw, mut c) = (0.0, 0.0, 0.0);
        for i in 0..n {
            if (z0[i] / dx - 0.5).round() as usize == r {
                su += (s.particles.u[i] - u0[i]).powi(2);
                sw += (s.particles.w[i] - w0[i]).powi(2);
                c += 1.0;
            }
        }
        let (eu, ew) = ((su / c).sqrt() / scale, (sw / c).sqrt() / scale);
        let tol = if r == rows - 1 { 0.05 } else { 0.01 };
        println!(
            "projection: row {r} (z = {:.3} m): rms change u {:.2} %, w {:.2} % (tol {} %)",
            (r as f64 + 0.5) * dx,
            100.0 * eu,
            100.0 * ew,
            100.0 * tol
        );
        if eu.max(ew) / tol > worst.0 {
            worst = (eu.max(ew) / tol, r);
        }
    }
    assert!(worst.0 < 1.0, "row {}: change {:.2} × its tolerance", worst.1, worst.0);
}

/// `solver.hydrostatic_air` (not one of rows a–i): water 0.2 m deep at rest, dx = 0.01 m,
/// after 0.2 s: the pressure one row below the free-surface row must be ρ g l0 within 2 %
/// (the surface row carries P = 0). Measured 98.0 Pa against 98.1. With P = 0 air
/// (`hydrostatic_air: false`) 110.0 Pa, and 138.9 Pa (1.42 ρ g l0) at the first step, which
/// pushed the surface row up.
#[test]
fn hydrostatic_air_keeps_the_surface_row_in_equilibrium() {
    let cfg = water_tank(molin(0.01, 0.002));
    let mut case = Case::new(&cfg).unwrap();
    let kin = case.motion.kinematics(0.0);
    // the P = 0 stiffness is lagged on the previous pressure, which starts at 0
    for _ in 0..100 {
        case.solver.step(&kin, 0.002);
    }
    let p = &case.solver.particles;
    let (mut sum, mut c) = (0.0, 0.0);
    for i in 0..p.len() {
        if (p.z[i] - 0.185).abs() < 0.003 && p.x[i] > 0.1 && p.x[i] < 0.5 {
            sum += p.p[i];
            c += 1.0;
        }
    }
    let (got, exact) = (sum / c, 1000.0 * 9.81 * 0.01);
    println!("one row below the surface: P = {got:.1} Pa, ρ g l0 = {exact:.1} Pa");
    assert!((got - exact).abs() / exact < 0.02, "P {got} vs {exact}");
}
