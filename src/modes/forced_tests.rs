//! The modal model against closed forms: Faltinsen's one-layer forced response, an exact
//! static tilt, a direct (non-modal) solve of the layered equations, and its own time
//! stepping against its frequency response.

use super::*;

fn layer(density: f64, thickness: f64, sigma_top: f64) -> LayerSpec {
    LayerSpec {
        density,
        thickness,
        sigma_top,
    }
}

fn molin() -> Vec<LayerSpec> {
    vec![
        layer(780.0, 0.333, 0.00247),
        layer(1000.0, 0.149, 0.0727),
        layer(1300.0, 0.157, 0.0278),
    ]
}

fn spec(layers: Vec<LayerSpec>, length: f64, k: usize, damping: Vec<f64>, probes: Vec<f64>) -> ModalSpec {
    let n = layers.len();
    ModalSpec {
        layers,
        viscosity: vec![1e-3; n],
        length,
        gravity: 9.81,
        breadth: 1.0,
        probes,
        modes_per_branch: k,
        damping,
    }
}

fn abs(c: (f64, f64)) -> f64 {
    c.0.hypot(c.1)
}

/// Faltinsen's one-layer equation (shared notes): β̈ + σ²β = (4/(nπ)) tanh(kh) [ẍ − gθ −
/// (2/k) tanh(kh/2) θ̈] for sway x and roll θ about the centre of the mean free surface; the
/// wall elevation of the steady response at Ω is Σ β_n. Summed as the static part in closed
/// form, Σ 4/(nπ g k) = L/(2g), plus the dynamic remainder (terms fall as n⁻³).
fn faltinsen_wall(l: f64, h: f64, g: f64, big_omega: f64, sway_acc: f64, theta: f64) -> f64 {
    let theta_dd = -big_omega * big_omega * theta;
    let mut sum = (sway_acc - g * theta) * l / (2.0 * g);
    let mut n = 1;
    while n < 400_001 {
        let k = n as f64 * PI / l;
        let s2 = g * k * (k * h).tanh();
        let p = 4.0 / (n as f64 * PI) * (k * h).tanh();
        let force = p * (sway_acc - g * theta - 2.0 / k * (k * h / 2.0).tanh() * theta_dd);
        let static_part = p * (sway_acc - g * theta) / s2;
        sum += force / (s2 - big_omega * big_omega) - static_part;
        n += 2;
    }
    sum
}

#[test]
fn one_layer_sway_and_roll_match_faltinsen() {
    let (l, h, g) = (1.0, 0.5, 9.81);
    let m = ModalModel::new(&spec(vec![layer(1000.0, h, 0.0)], l, 1000, vec![0.0], vec![0.0])).unwrap();
    let w1 = m.modes[0].omega;
    for big_omega in [0.6 * w1, 1.4 * w1, 3.0] {
        // sway: unit acceleration amplitude, e_x = −ẍ
        let ours = m.frequency_response(
            big_omega,
            &Drive {
                ex: -1.0,
                ez: 0.0,
                alpha: 0.0,
            },
        )[0];
        let theirs = faltinsen_wall(l, h, g, big_omega, 1.0, 0.0);
        assert!(ours.1.abs() < 1e-12 * ours.0.abs(), "undamped: real response");
        assert!(
            (ours.0 / theirs - 1.0).abs() < 1e-6,
            "sway Ω = {big_omega}: {} vs {theirs}",
            ours.0
        );
        // roll about the free surface's centre (L/2, h): the corner accelerates by
        // a_O = (−θ̈ h, θ̈ L/2), so e_x = gθ + θ̈h (e_z does not reach the waves)
        let theta = 0.01;
        let tdd = -big_omega * big_omega * theta;
        let d = Drive {
            ex: g * theta + tdd * h,
            ez: -tdd * l / 2.0,
            alpha: tdd,
        };
        let ours = m.frequency_response(big_omega, &d)[0];
        let theirs = faltinsen_wall(l, h, g, big_omega, 0.0, theta);
        assert!(
            (ours.0 / theirs - 1.0).abs() < 1e-6,
            "roll Ω = {big_omega}: {} vs {theirs}",
            ours.0
        );
    }
    // the default K = 4 with the static feedthrough, off resonance: quoted in the README
    let m4 = ModalModel::new(&spec(vec![layer(1000.0, h, 0.0)], l, 4, vec![0.0], vec![0.0])).unwrap();
    let big_omega = 0.6 * w1;
    let e4 = m4.frequency_response(
        big_omega,
        &Drive {
            ex: -1.0,
            ez: 0.0,
            alpha: 0.0,
        },
    )[0]
    .0;
    let rel = e4 / faltinsen_wall(l, h, g, big_omega, 1.0, 0.0) - 1.0;
    println!("K = 4, sway at 0.6 ω₁: wall elevation {rel:+.2e} relative");
    assert!(rel.abs() < 1e-3, "{rel}");
}

#[test]
fn three_layer_response_peaks_at_the_natural_frequencies() {
    let m = ModalModel::new(&spec(molin(), 1.08, 4, vec![1e-8], vec![0.0, 0.3])).unwrap();
    for drive in [
        Drive {
            ex: 1.0,
            ez: 0.0,
            alpha: 0.0,
        },
        Drive {
            ex: 0.0,
            ez: 0.0,
            alpha: 1.0,
        },
    ] {
        for mode in &m.modes {
            let natural = natural_modes(&molin(), 1.08, 9.81, mode.n).unwrap();
            let w = natural[mode.branch].omega;
            // the interface this mode moves most, at the wall
            let i = (0..3).fold(0, |b, i| {
                if mode.shape[i].abs() > mode.shape[b].abs() {
                    i
                } else {
                    b
                }
            });
            let mag = |x: f64| abs(m.frequency_response(x, &drive)[i]);
            // golden section for the maximum in w (1 ± 1e-4)
            let (mut a, mut b) = (w * (1.0 - 1e-4), w * (1.0 + 1e-4));
            let r = (5f64.sqrt() - 1.0) / 2.0;
            while b - a > 1e-13 * w {
                let (c, d) = (b - r * (b - a), a + r * (b - a));
                if mag(c) > mag(d) {
                    b = d;
                } else {
                    a = c;
                }
            }
            let peak = 0.5 * (a + b);
            assert!(
                (peak / w - 1.0).abs() < 1e-9,
                "n {} {}: peak {peak} vs {w}",
                mode.n,
                mode.label
            );
            // the peak stands far above the response 1 % beside it (weakest: n = 5 anti-phase, 6e3
            // times under roll at ζ = 1e-8): the mode is driven and seen
            assert!(
                mag(peak) > 1e3 * mag(w * 1.01),
                "n {} {}: {:e} vs {:e} force {:?}",
                mode.n,
                mode.label,
                mag(peak),
                mag(w * 1.01),
                mode.force
            );
        }
    }
}

/// The modal sum equals a direct solve of (K − Ω²M/k) β = b_n (Δρ e_x − G α) for the kept n,
/// plus K⁻¹F summed directly over the left-out n (no closed form, no modes).
#[test]
fn modal_sum_equals_a_direct_solve() {
    let (l, g, xp) = (1.08, 9.81, 0.02);
    let layers = molin();
    let m = ModalModel::new(&spec(layers.clone(), l, 3, vec![0.0], vec![xp])).unwrap();
    let (z, drho) = stack(&layers);
    let (big_omega, d) = (
        1.3,
        Drive {
            ex: 0.3,
            ez: 0.0,
            alpha: -0.7,
        },
    );
    let ours = m.frequency_response(big_omega, &d);
    let mut direct = [0.0; 3];
    let mut n = 1;
    while n < N_SERIES {
        let k = n as f64 * PI / l;
        let (kd, mm) = crate::modes::matrices(&layers, k, g);
        let gv = g_vector(&layers, &z, &drho, k);
        let f: Vec<f64> = (0..3).map(|i| b_n(n, l) * (drho[i] * d.ex - gv[i] * d.alpha)).collect();
        let beta = if n <= 5 {
            let a: Vec<Vec<f64>> = (0..3)
                .map(|i| {
                    (0..3)
                        .map(|j| (if i == j { kd[i] } else { 0.0 }) - big_omega * big_omega * mm[i][j] / k)
                        .collect()
                })
                .collect();
            solve3(&a, &f)
        } else {
            (0..3).map(|i| f[i] / kd[i]).collect()
        };
        for i in 0..3 {
            direct[i] += beta[i] * (k * xp).cos();
        }
        n += 2;
    }
    for i in 0..3 {
        assert!(
            (ours[i].0 - direct[i]).abs() < 1e-9 * direct[i].abs(),
            "interface {i}: {:?} vs {}",
            ours[i],
            direct[i]
        );
    }
}

fn solve3(a: &[Vec<f64>], f: &[f64]) -> Vec<f64> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let am = [
        [a[0][0], a[0][1], a[0][2]],
        [a[1][0], a[1][1], a[1][2]],
        [a[2][0], a[2][1], a[2][2]],
    ];
    let d0 = det(am);
    (0..3)
        .map(|c| {
            let mut m = am;
            for r in 0..3 {
                m[r][c] = f[r];
            }
            det(m) / d0
        })
        .collect()
}

/// A steady tilt without tension: every interface is the plane perpendicular to the body
/// force, η_i = (e_x/g)(x − L/2), and the loads are those of the tilted liquid.
#[test]
fn static_tilt_is_exact() {
    let (l, g) = (1.08, 9.81);
    let layers: Vec<LayerSpec> = molin()
        .into_iter()
        .map(|s| layer(s.density, s.thickness, 0.0))
        .collect();
    let xs = vec![0.0, 0.02, 0.4, 1.08];
    let mut sp = spec(layers.clone(), l, 4, vec![0.0], xs.clone());
    sp.breadth = 2.0;
    let m = ModalModel::new(&sp).unwrap();
    let ex = 0.17;
    let y = m.frequency_response(
        0.0,
        &Drive {
            ex,
            ez: 0.0,
            alpha: 0.0,
        },
    );
    for (p, x) in xs.iter().enumerate() {
        for i in 0..3 {
            let want = ex / g * (x - l / 2.0);
            assert!(
                (y[p * 3 + i].0 - want).abs() < 1e-10,
                "x {x} interface {i}: {} vs {want}",
                y[p * 3 + i].0
            );
        }
    }
    let (_, drho) = stack(&layers);
    let mass: f64 = layers.iter().map(|s| s.density * s.thickness * l).sum();
    let z1: f64 = molin_z1(&layers, l);
    // δX₁ = Σ Δρ_i ∫ x η_i dx = Σ Δρ_i (e_x/g) L³/12, and M_y gains g δX₁
    let dx1: f64 = drho.iter().map(|r| r * ex / g * l.powi(3) / 12.0).sum();
    let nf = xs.len() * 3;
    assert!((y[nf].0 - 2.0 * mass * ex).abs() < 1e-9 * mass, "fx {}", y[nf].0);
    assert!(y[nf + 1].0.abs() < 1e-12, "fz {}", y[nf + 1].0);
    let my = 2.0 * (z1 * ex + g * dx1);
    assert!((y[nf + 2].0 - my).abs() < 1e-7 * my.abs(), "my {} vs {my}", y[nf + 2].0);
    assert!(
        (m.y_rest[nf + 1] + 2.0 * mass * g).abs() < 1e-9 && (m.y_rest[nf + 2] - 2.0 * mass * g * l / 2.0).abs() < 1e-9
    );
}

fn molin_z1(layers: &[LayerSpec], l: f64) -> f64 {
    let (z, _) = stack(layers);
    (0..layers.len())
        .map(|j| layers[j].density * layers[j].thickness * l * (z[j] - layers[j].thickness / 2.0))
        .sum()
}

/// With tension the static response is the Neumann solution of gΔρ η − σ η'' = Δρ e_x (x − L/2):
/// checked against the series Σ b_n cos(kx) Δρ/(gΔρ + σk²) summed directly.
#[test]
fn static_tilt_with_tension_matches_its_series() {
    let (l, g) = (1.08, 9.81);
    for &(drho, sigma) in &[(220.0f64, 0.0727f64), (780.0, 0.00247), (10.0, 0.5)] {
        let kc = (g * drho / sigma).sqrt();
        for x in [0.0, 0.001, 0.02, 0.3, 0.54, 1.07, 1.08] {
            let closed = static_tilt(x, l, kc);
            let mut series = 0.0;
            let mut n = 1;
            while n < 4_000_001 {
                let k = n as f64 * PI / l;
                series += b_n(n, l) * (k * x).cos() / (1.0 + (k / kc).powi(2));
                n += 2;
            }
            assert!(
                (closed - series).abs() < 1e-6 * l,
                "Δρ {drho} σ {sigma} x {x}: {closed} vs {series}"
            );
        }
    }
}

/// Lamb (Hydrodynamics §72): liquid filling a rotating square opposes 0.1565 of the frozen
/// liquid's moment of inertia about the centre.
#[test]
fn effective_inertia_of_a_square_is_lambs() {
    let i_corner = effective_inertia(&[layer(1.0, 1.0, 0.0)], 1.0);
    // parallel axes: the relative flow carries no momentum, so the shift is that of the solid
    let about_centre = i_corner - 0.5;
    let ratio = about_centre / (1.0 / 6.0);
    assert!((ratio - 0.1565).abs() < 5e-4, "{ratio}");
}

/// The exact first-order-hold step reproduces the frequency response once the start has
/// decayed, and one long step equals many short ones under a linear drive.
#[test]
fn time_stepping_matches_the_frequency_response() {
    let m = ModalModel::new(&spec(molin(), 1.08, 2, vec![0.05], vec![0.02])).unwrap();
    let (big_omega, h) = (2.4, 0.01);
    let amp = Drive {
        ex: 0.05,
        ez: 0.0,
        alpha: -0.2,
    };
    let drive = |t: f64| Drive {
        ex: amp.ex * (big_omega * t).cos(),
        ez: 0.0,
        alpha: amp.alpha * (big_omega * t).cos(),
    };
    let resp = m.frequency_response(big_omega, &amp);
    let mut st = m.rest_state();
    let mut worst = 0.0f64;
    let steps = 30_000;
    for s in 0..steps {
        let t = s as f64 * h;
        m.advance(&mut st, h, &drive(t), &drive(t + h));
        let t1 = t + h;
        if t1 > 250.0 {
            let y = m.outputs(&st, &drive(t1));
            for r in 0..y.len() {
                let want = m.y_rest[r] + resp[r].0 * (big_omega * t1).cos() - resp[r].1 * (big_omega * t1).sin();
                worst = worst.max((y[r] - want).abs() / abs(resp[r]).max(1e-300));
            }
        }
    }
    // first-order hold of a cosine sampled at ΩΔt = 0.024: interpolation error ~ (ΩΔt)²/8
    assert!(worst < 1e-4, "{worst}");
    let (d0, d1) = (
        Drive {
            ex: 0.1,
            ez: 0.0,
            alpha: 0.3,
        },
        Drive {
            ex: -0.2,
            ez: 0.0,
            alpha: 0.1,
        },
    );
    let (mut a, mut b) = (m.rest_state(), m.rest_state());
    a.q[0] = 0.01;
    b.q[0] = 0.01;
    m.advance(&mut a, 0.5, &d0, &d1);
    let lerp = |s: f64| Drive {
        ex: d0.ex + (d1.ex - d0.ex) * s,
        ez: 0.0,
        alpha: d0.alpha + (d1.alpha - d0.alpha) * s,
    };
    for j in 0..500 {
        m.advance(&mut b, 0.001, &lerp(j as f64 / 500.0), &lerp((j + 1) as f64 / 500.0));
    }
    for i in 0..a.q.len() {
        assert!(
            (a.q[i] - b.q[i]).abs() < 1e-12 && (a.qd[i] - b.qd[i]).abs() < 1e-11,
            "{a:?} {b:?}"
        );
    }
}

#[test]
fn bad_specs_are_errors() {
    let ok = spec(molin(), 1.08, 4, vec![], vec![0.02]);
    assert!(ModalModel::new(&ok).is_ok());
    let with = |f: fn(&mut ModalSpec)| {
        let mut s = ok.clone();
        f(&mut s);
        ModalModel::new(&s).unwrap_err().to_string()
    };
    assert!(with(|s| s.damping = vec![1.0]).contains("damping"));
    assert!(with(|s| s.damping = vec![0.1, 0.1]).contains("damping"));
    assert!(with(|s| s.probes = vec![2.0]).contains("probe"));
    assert!(with(|s| s.modes_per_branch = 0).contains("mode number"));
    assert!(with(|s| s.breadth = 0.0).contains("breadth"));
    // the laminar default: small, positive, per mode
    let m = ModalModel::new(&ok).unwrap();
    assert!(
        m.modes.iter().all(|md| md.zeta > 1e-5 && md.zeta < 1e-2),
        "{:?}",
        m.modes.iter().map(|x| x.zeta).collect::<Vec<_>>()
    );
}
