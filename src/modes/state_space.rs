//! The modal model as a linear state space `ẋ = A x + B u, y = C x + D u` (or its zero-order-
//! hold discretisation `x⁺ = Φ x + Γ u`) for control design: `slosh modes --state-space FILE`.
//! JSON with the matrices as nested lists (numpy, python-control and MATLAB's `jsondecode`
//! read it without glue), named and unit-tagged inputs, outputs and states, the mode
//! frequencies and shapes, and the rest outputs that turn y's deviations into totals.

use super::forced::{transition, ModalModel};
use serde::Serialize;

/// A named, unit-tagged signal.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Signal {
    pub name: String,
    pub unit: String,
    pub description: String,
}

fn signal(name: &str, unit: &str, description: &str) -> Signal {
    Signal {
        name: name.into(),
        unit: unit.into(),
        description: description.into(),
    }
}

/// One mode of the model, as exported.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModeInfo {
    pub n: usize,
    pub branch: usize,
    pub label: String,
    /// rad/m
    pub k: f64,
    /// rad/s
    pub omega: f64,
    pub frequency_hz: f64,
    pub zeta: f64,
    /// Interface amplitudes, free surface first, max |·| = 1.
    pub shape: Vec<f64>,
}

/// The exported system.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StateSpace {
    /// "slosh-state-space-1".
    pub format: String,
    pub description: String,
    /// "continuous" or "discrete".
    pub time_domain: String,
    /// s, the sample time of a discrete system (absent when continuous).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    pub c: Vec<Vec<f64>>,
    #[serde(rename = "D")]
    pub d: Vec<Vec<f64>>,
    pub inputs: Vec<Signal>,
    pub outputs: Vec<Signal>,
    pub states: Vec<Signal>,
    /// Outputs at rest: total = y + output_rest.
    pub output_rest: Vec<f64>,
    pub modes: Vec<ModeInfo>,
    /// The frame and conventions in words.
    pub frame: String,
}

/// Inputs: tank-frame motion of the tank origin (bottom-left corner of the section).
fn inputs() -> Vec<Signal> {
    vec![
        signal(
            "sway_acceleration",
            "m/s^2",
            "acceleration of the tank origin along the tank's x axis, in the tank frame",
        ),
        signal(
            "heave_acceleration",
            "m/s^2",
            "acceleration of the tank origin along the tank's z axis, in the tank frame",
        ),
        signal(
            "roll",
            "rad",
            "rotation of the tank about +y (REP-103: positive turns +z toward +x; gravity then has the tank-frame component +g sin(roll) along x)",
        ),
        signal(
            "roll_rate",
            "rad/s",
            "its rate: enters the body force only quadratically (Coriolis, centrifugal), so its B and D columns are zero in the linear model",
        ),
        signal("roll_acceleration", "rad/s^2", "its acceleration (Euler force about the tank origin)"),
    ]
}

/// The drive [e_x, e_z, α] per input: e_x = g·roll − a_x, e_z = −a_z, α = θ̈.
fn drive_map(g: f64) -> [[f64; 5]; 3] {
    [
        [-1.0, 0.0, g, 0.0, 0.0],
        [0.0, -1.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 1.0],
    ]
}

impl StateSpace {
    /// The continuous system of `model`. `probe_names` (one per probe) and `interface_names`
    /// (free surface first) name the elevation outputs `<probe>/<interface>`.
    pub fn continuous(model: &ModalModel, probe_names: &[String], interface_names: &[String]) -> Self {
        let nm = model.modes.len();
        let p = drive_map(model.spec.gravity);
        let times_p = |row: &[f64; 3]| -> Vec<f64> { (0..5).map(|u| (0..3).map(|q| row[q] * p[q][u]).sum()).collect() };
        let mut a = vec![vec![0.0; 2 * nm]; 2 * nm];
        let mut b = vec![vec![0.0; 5]; 2 * nm];
        let mut states = Vec::with_capacity(2 * nm);
        for (i, m) in model.modes.iter().enumerate() {
            a[2 * i][2 * i + 1] = 1.0;
            a[2 * i + 1][2 * i] = -m.omega * m.omega;
            a[2 * i + 1][2 * i + 1] = -2.0 * m.zeta * m.omega;
            b[2 * i + 1] = times_p(&m.force);
            let what = format!("mode n = {} {} ({:.4} rad/s)", m.n, m.label, m.omega);
            states.push(signal(
                &format!("q_n{}_{}", m.n, m.label),
                "m",
                &format!("amplitude of {what}: elevation at the left wall of the interface whose shape entry is 1"),
            ));
            states.push(signal(
                &format!("qdot_n{}_{}", m.n, m.label),
                "m/s",
                &format!("rate of {what}"),
            ));
        }
        let nl = model.interfaces();
        let mut outputs = Vec::with_capacity(model.c.len());
        for pn in probe_names {
            for iname in interface_names.iter().take(nl) {
                outputs.push(signal(
                    &format!("{pn}/{iname}"),
                    "m",
                    "interface elevation at the probe, deviation from rest (rest level above the tank bottom in output_rest)",
                ));
            }
        }
        let breadth = model.spec.breadth;
        for (name, unit, what) in [
            ("force_x", "N", "force of the liquid on the tank along x"),
            (
                "force_z",
                "N",
                "force of the liquid on the tank along z (rest: minus the weight)",
            ),
            (
                "moment_y",
                "N*m",
                "moment of the liquid on the tank about +y through the tank origin",
            ),
        ] {
            outputs.push(signal(
                name,
                unit,
                &format!("{what}, times the breadth {breadth} m; deviation from rest"),
            ));
        }
        Self {
            format: "slosh-state-space-1".into(),
            description: format!(
                "Linear modal model of {nl} layer(s) in a {} m tank (slosh modes --state-space): {nm} damped \
                 oscillators, n = 1, 3, ..., {} per branch; the quasi-static response of the modes left out is in D",
                model.spec.length,
                2 * model.spec.modes_per_branch - 1
            ),
            time_domain: "continuous".into(),
            dt: None,
            a,
            b,
            c: model.c.clone(),
            d: model.d.iter().map(times_p).collect(),
            inputs: inputs(),
            outputs,
            states,
            output_rest: model.y_rest.clone(),
            modes: model
                .modes
                .iter()
                .map(|m| ModeInfo {
                    n: m.n,
                    branch: m.branch,
                    label: m.label.clone(),
                    k: m.k,
                    omega: m.omega,
                    frequency_hz: m.omega / (2.0 * std::f64::consts::PI),
                    zeta: m.zeta,
                    shape: m.shape.clone(),
                })
                .collect(),
            frame: "tank frame (SPEC 3): x along the tank from the left wall, z up from the bottom, origin at the \
                    bottom-left corner of the section, rotation about +y; loads are those the liquid exerts on the \
                    tank, per metre of breadth times the breadth, as the MPS loads of slosh_node"
                .into(),
        }
    }

    /// The zero-order-hold discretisation with sample time `dt` (s): exact per mode,
    /// Φ = e^{A dt}, Γ = (I − Φ) A⁻¹ B; C and D unchanged.
    pub fn discrete(model: &ModalModel, probe_names: &[String], interface_names: &[String], dt: f64) -> Self {
        let mut s = Self::continuous(model, probe_names, interface_names);
        let nm = model.modes.len();
        let mut a = vec![vec![0.0; 2 * nm]; 2 * nm];
        let mut b = vec![vec![0.0; 5]; 2 * nm];
        for (i, m) in model.modes.iter().enumerate() {
            let phi = transition(m.omega, m.zeta, dt);
            for r in 0..2 {
                for c in 0..2 {
                    a[2 * i + r][2 * i + c] = phi[r][c];
                }
            }
            // a constant forcing f settles at q = f/ω²: Γ f = (I − Φ)(f/ω², 0)
            let w2 = m.omega * m.omega;
            let f = &s.b[2 * i + 1];
            b[2 * i] = f.iter().map(|x| (1.0 - phi[0][0]) * x / w2).collect();
            b[2 * i + 1] = f.iter().map(|x| -phi[1][0] * x / w2).collect();
        }
        s.a = a;
        s.b = b;
        s.time_domain = "discrete".into();
        s.dt = Some(dt);
        s.description += &format!("; zero-order hold, dt = {dt} s");
        s
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("plain numbers and strings")
    }
}

#[cfg(test)]
mod tests {
    use super::super::forced::{Drive, ModalSpec};
    use super::super::LayerSpec;
    use super::*;

    fn model() -> ModalModel {
        let layer = |density, thickness, sigma_top| LayerSpec {
            density,
            thickness,
            sigma_top,
        };
        ModalModel::new(&ModalSpec {
            layers: vec![
                layer(780.0, 0.333, 0.00247),
                layer(1000.0, 0.149, 0.0727),
                layer(1300.0, 0.157, 0.0278),
            ],
            viscosity: vec![1.014e-3, 1.0e-3, 3.9e-4],
            length: 1.08,
            gravity: 9.81,
            breadth: 0.5,
            probes: vec![0.02, 0.54],
            modes_per_branch: 3,
            damping: vec![],
        })
        .unwrap()
    }

    fn names() -> (Vec<String>, Vec<String>) {
        (
            vec!["left".into(), "centre".into()],
            vec!["free_surface".into(), "a/b".into(), "b/c".into()],
        )
    }

    /// The exported (A, B, C, D) reproduce the model's own frequency response at s = iΩ.
    #[test]
    fn continuous_system_matches_the_model() {
        let m = model();
        let (p, i) = names();
        let s = StateSpace::continuous(&m, &p, &i);
        let n = s.a.len();
        assert_eq!((n, s.b[0].len(), s.c.len(), s.d.len()), (18, 5, 9, 9));
        assert_eq!(s.outputs[1].name, "left/a/b");
        let big_omega = 1.7;
        // roll of unit amplitude: u = (0, 0, 1, iΩ, −Ω²) → drive e_x = g, α = −Ω²
        let u = [
            (0.0, 0.0),
            (0.0, 0.0),
            (1.0, 0.0),
            (0.0, big_omega),
            (-big_omega * big_omega, 0.0),
        ];
        let want = m.frequency_response(
            big_omega,
            &Drive {
                ex: 9.81,
                ez: 0.0,
                alpha: -big_omega * big_omega,
            },
        );
        // x = (iΩ − A)⁻¹ B u, block by block (A is block diagonal)
        let bu: Vec<(f64, f64)> = (0..n)
            .map(|r| {
                (0..5).fold((0.0, 0.0), |acc, c| {
                    (acc.0 + s.b[r][c] * u[c].0, acc.1 + s.b[r][c] * u[c].1)
                })
            })
            .collect();
        let mut x = vec![(0.0, 0.0); n];
        for blk in 0..n / 2 {
            // [iΩ, −1; −a10, iΩ − a11] x = bu
            let (a10, a11) = (s.a[2 * blk + 1][2 * blk], s.a[2 * blk + 1][2 * blk + 1]);
            let det = (-big_omega * big_omega - a10, -a11 * big_omega); // (iΩ)(iΩ − a11) − a10
            let (b0, b1) = (bu[2 * blk], bu[2 * blk + 1]);
            let mul = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
            let div = |a: (f64, f64), b: (f64, f64)| {
                let d = b.0 * b.0 + b.1 * b.1;
                ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
            };
            let x0n = mul((-a11, big_omega), b0);
            x[2 * blk] = div((x0n.0 + b1.0, x0n.1 + b1.1), det);
            let x1n = mul((0.0, big_omega), x[2 * blk]);
            x[2 * blk + 1] = (x1n.0 - b0.0, x1n.1 - b0.1);
        }
        for r in 0..s.c.len() {
            let mut y = (0..5).fold((0.0, 0.0), |acc, c| {
                (acc.0 + s.d[r][c] * u[c].0, acc.1 + s.d[r][c] * u[c].1)
            });
            for q in 0..n {
                y.0 += s.c[r][q] * x[q].0;
                y.1 += s.c[r][q] * x[q].1;
            }
            let scale = want[r].0.hypot(want[r].1);
            assert!(
                (y.0 - want[r].0).hypot(y.1 - want[r].1) < 1e-9 * scale,
                "{r}: {y:?} vs {:?}",
                want[r]
            );
        }
    }

    /// ZOH: a piecewise-constant input stepped by (Φ, Γ) equals the model's exact stepping.
    #[test]
    fn discrete_system_is_the_zero_order_hold() {
        let m = model();
        let (p, i) = names();
        let dt = 0.05;
        let s = StateSpace::discrete(&m, &p, &i, dt);
        let n = s.a.len();
        let mut x = vec![0.0; n];
        let mut st = m.rest_state();
        for k in 0..200 {
            let t = k as f64 * dt;
            let u = [
                0.3 * (2.0 * t).sin(),
                0.1,
                0.01 * (1.3 * t).cos(),
                0.0,
                -0.02 * (1.3 * t).cos(),
            ];
            let d = Drive {
                ex: -u[0] + 9.81 * u[2],
                ez: -u[1],
                alpha: u[4],
            };
            m.advance(&mut st, dt, &d, &d);
            x = (0..n)
                .map(|r| (0..n).map(|c| s.a[r][c] * x[c]).sum::<f64>() + (0..5).map(|c| s.b[r][c] * u[c]).sum::<f64>())
                .collect();
        }
        for j in 0..m.modes.len() {
            assert!(
                (x[2 * j] - st.q[j]).abs() < 1e-12 && (x[2 * j + 1] - st.qd[j]).abs() < 1e-11,
                "mode {j}"
            );
        }
        let json = s.to_json();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v["time_domain"], "discrete");
        assert_eq!(v["dt"], 0.05);
        assert_eq!(v["A"].as_array().unwrap().len(), n);
        assert_eq!(v["inputs"][2]["name"], "roll");
        assert!(StateSpace::continuous(&m, &p, &i)
            .to_json()
            .contains("\"time_domain\": \"continuous\""));
    }
}
