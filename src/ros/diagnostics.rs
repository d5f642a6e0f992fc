//! The node's `/diagnostics`: what the solver thread counts between two diagnostics messages
//! ([`Window`]) and the message built from it and a [`Snapshot`] of the loop's state. Built
//! from plain values, so its texts and keys are testable without a solver or DDS.

use super::catch_up::{stamp_text, Skips};
use super::TapStatus;
use crate::motion::platform::OutOfPlane;
use crate::msgs::*;
use std::time::Instant;

/// Counts over one diagnostics period (reset each time a message is built).
#[derive(Default)]
pub(crate) struct Window {
    pub wall0: Option<Instant>,
    pub sim0: f64,
    pub steps: usize,
    pub step_wall: f64,
    pub step_wall_max: f64,
    pub ppe_iter: usize,
    pub ppe_res_max: f64,
    pub ppe_unconverged: usize,
    pub clamped: usize,
    pub collisions: usize,
    pub rejected: usize,
    pub clamped_inputs: usize,
    pub resets: usize,
    pub divergences: usize,
    /// loads not published because a component was not finite
    pub nonfinite_outputs: usize,
    /// skips ahead to the newest input (`output.max_lag`)
    pub skips: Skips,
    /// (shape, first text, count)
    pub reasons: Vec<(String, String, usize)>,
}

impl Window {
    /// Adds an input or solver reason to the period's list.
    pub fn reason(&mut self, r: &str) {
        // "pose at t=12.3: ..." -> "pose: ..."; reasons that differ only in numbers share an
        // entry (the first text is shown), so one noisy reason cannot crowd out the others
        let text = match r.split_once(": ") {
            Some((head, tail))
                if head.starts_with("pose at") || head.starts_with("twist at") || head.starts_with("imu at") =>
            {
                format!("{}: {}", head.split(" at").next().unwrap_or(head), tail)
            }
            _ => r.to_string(),
        };
        let shape: String = text.chars().filter(|c| !c.is_ascii_digit() && *c != '.').collect();
        // at most 16 entries: 15 reasons, then one entry counting all others (every reason is
        // counted once)
        if let Some(e) = self.reasons.iter_mut().find(|(k, _, _)| *k == shape) {
            e.2 += 1;
        } else if self.reasons.len() < 15 {
            self.reasons.push((shape, text, 1));
        } else if self.reasons.len() == 15 {
            self.reasons.push((String::new(), "other reasons".into(), 1));
        } else {
            self.reasons[15].2 += 1;
        }
    }
}

/// The solver loop's state when a diagnostics message is built, beyond the [`Window`].
pub(crate) struct Snapshot {
    /// wall time of the period, s
    pub wall: f64,
    /// a case exists (false while waiting for the first input)
    pub running: bool,
    pub sim_now: f64,
    pub lag: f64,
    pub particles: usize,
    /// the topic the solver waits for ("/clock" for prescribed motion)
    pub waiting_for: String,
    pub total_divergences: usize,
    pub total_nonfinite_outputs: usize,
    /// every skip ahead so far, and `output.max_lag`
    pub skips_total: Skips,
    pub max_lag: f64,
    /// wall seconds since the last input, `None` before the first
    pub input_age: Option<f64>,
    /// the input is older than `input.timeout` (or absent) where the solver needs it
    pub stale: bool,
    pub source: String,
    pub out_of_plane: OutOfPlane,
    pub accepted: u64,
    pub imu_used: u64,
    pub in_dropped: u64,
    pub out_dropped: u64,
    pub stamp: Time,
    pub tap: Option<TapStatus>,
    /// `None`: the node runs without the linear thread (no status for it)
    pub linear: Option<LinearReport>,
}

/// The linear model against the MPS, for `slosh_node: linear`.
#[derive(Clone, Debug, Default)]
pub(crate) struct LinearReport {
    /// `linear.enabled`
    pub enabled: bool,
    /// why the model does not run although enabled
    pub error: Option<String>,
    /// the probe whose elevations are compared (the first), `None` without probes
    pub probe: Option<String>,
    pub interfaces: Vec<String>,
    /// rms of linear − MPS over the window: the probe's elevations (m), F_x, F_z (N), M_y
    /// (N·m); NaN where nothing was compared
    pub rms: Vec<f64>,
    /// MPS outputs compared in the window
    pub compared: usize,
    /// s of MPS output stamps in the window
    pub window_s: f64,
    pub published_total: u64,
    /// linear outputs dropped as not finite, this period and in all
    pub nonfinite: u64,
    pub nonfinite_total: u64,
    /// MPS outputs that found no linear output to compare with
    pub uncompared_total: u64,
}

impl LinearReport {
    /// `slosh_node: linear`: keys `linear rms diff <interface> [mm]` (at the first probe) and
    /// `linear rms diff fx [N]`, `fz [N]`, `my [N·m]`, then the window and the counts. WARN
    /// after a dropped non-finite output or when the model could not be built.
    fn status(self) -> DiagnosticStatus {
        let kv = |k: String, v: String| KeyValue { key: k, value: v };
        let nl = if self.probe.is_some() { self.interfaces.len() } else { 0 };
        let mut values = vec![];
        for (k, name) in self.interfaces.iter().take(nl).enumerate() {
            let v = self.rms.get(k).copied().unwrap_or(f64::NAN);
            values.push(kv(format!("linear rms diff {name} [mm]"), format!("{:.3}", 1e3 * v)));
        }
        for (k, (name, unit)) in [("fx", "N"), ("fz", "N"), ("my", "N·m")].iter().enumerate() {
            let v = self.rms.get(nl + k).copied().unwrap_or(f64::NAN);
            values.push(kv(format!("linear rms diff {name} [{unit}]"), format!("{v:.4}")));
        }
        values.extend([
            kv("linear_rms_probe".into(), self.probe.clone().unwrap_or_default()),
            kv("linear_rms_window_s".into(), format!("{}", self.window_s)),
            kv("linear_rms_compared_outputs".into(), self.compared.to_string()),
            kv("linear_published_total".into(), self.published_total.to_string()),
            kv("linear_nonfinite_outputs".into(), self.nonfinite.to_string()),
            kv(
                "linear_nonfinite_outputs_total".into(),
                self.nonfinite_total.to_string(),
            ),
            kv(
                "linear_uncompared_outputs_total".into(),
                self.uncompared_total.to_string(),
            ),
        ]);
        let (level, message) = if !self.enabled {
            (DiagnosticStatus::OK, "off (linear.enabled false)".to_string())
        } else if let Some(e) = self.error {
            (DiagnosticStatus::WARN, e)
        } else if self.nonfinite > 0 {
            (
                DiagnosticStatus::WARN,
                format!("{} non-finite linear output(s) not published", self.nonfinite),
            )
        } else if self.compared == 0 {
            (DiagnosticStatus::OK, "running; no MPS output compared yet".to_string())
        } else {
            (
                DiagnosticStatus::OK,
                format!(
                    "running; rms of linear - MPS over the last {} s of MPS outputs ({} compared)",
                    self.window_s, self.compared
                ),
            )
        };
        DiagnosticStatus {
            level,
            name: "slosh_node: linear".into(),
            message,
            hardware_id: "slosh".into(),
            values,
        }
    }
}

/// Lag beyond which the solver status says it cannot keep up, s.
const BEHIND_S: f64 = 0.5;

/// The `/diagnostics` message: `slosh_node: solver`, `slosh_node: input`, `slosh_node: linear`
/// with the linear thread, and `slosh_node: recording` when the tap reports.
pub(crate) fn array(w: &Window, s: Snapshot) -> DiagnosticArray {
    // the real-time factor counts the simulated time only, not the skipped
    let sim_adv = if w.resets > 0 {
        f64::NAN
    } else {
        s.sim_now - w.sim0 - w.skips.seconds
    };
    let rtf = sim_adv / s.wall;
    let lag = s.lag;
    let kv = |k: &str, v: String| KeyValue {
        key: k.into(),
        value: v,
    };
    let steps = w.steps.max(1) as f64;
    let behind = lag > BEHIND_S;
    let solver_msg = if !s.running {
        format!("waiting for input on {}", s.waiting_for)
    } else if w.divergences > 0 {
        format!("solver diverged {} time(s): reset to rest", w.divergences)
    } else if w.nonfinite_outputs > 0 {
        format!("{} non-finite load(s) not published", w.nonfinite_outputs)
    } else if w.skips.count > 0 {
        format!(
            "cannot keep up: real-time factor {rtf:.2}, lag {lag:.2} s; skipped ahead to the newest input {} \
             time(s), {:.2} s in all (output.max_lag {} s)",
            w.skips.count, w.skips.seconds, s.max_lag
        )
    } else if behind {
        format!("cannot keep up: real-time factor {rtf:.2}, lag {lag:.2} s")
    } else {
        "running".to_string()
    };
    let solver_level = if !s.running || w.divergences > 0 || w.nonfinite_outputs > 0 || behind || w.skips.count > 0 {
        DiagnosticStatus::WARN
    } else {
        DiagnosticStatus::OK
    };
    let last_skip = match s.skips_total.last {
        Some((a, b)) => (stamp_text(a), stamp_text(b)),
        None => ("none".into(), "none".into()),
    };
    let solver = DiagnosticStatus {
        level: solver_level,
        name: "slosh_node: solver".into(),
        message: solver_msg,
        hardware_id: "slosh".into(),
        values: vec![
            kv("real_time_factor", format!("{rtf:.4}")),
            kv("lag_s", format!("{lag:.4}")),
            kv("sim_time_s", format!("{:.4}", s.sim_now)),
            kv("steps", w.steps.to_string()),
            kv("step_time_mean_ms", format!("{:.3}", 1e3 * w.step_wall / steps)),
            kv("step_time_max_ms", format!("{:.3}", 1e3 * w.step_wall_max)),
            kv("ppe_iterations_mean", format!("{:.1}", w.ppe_iter as f64 / steps)),
            kv("ppe_residual_max", format!("{:.3e}", w.ppe_res_max)),
            kv("ppe_unconverged_steps", w.ppe_unconverged.to_string()),
            kv("particles", s.particles.to_string()),
            kv("clamped_particles", w.clamped.to_string()),
            kv("collisions", w.collisions.to_string()),
            kv("divergence_resets", w.divergences.to_string()),
            kv("divergence_resets_total", s.total_divergences.to_string()),
            kv("nonfinite_outputs", w.nonfinite_outputs.to_string()),
            kv("nonfinite_outputs_total", s.total_nonfinite_outputs.to_string()),
            kv("max_lag_s", format!("{}", s.max_lag)),
            kv("lag_skips", w.skips.count.to_string()),
            kv("lag_skips_total", s.skips_total.count.to_string()),
            kv("lag_skipped_s", format!("{:.4}", w.skips.seconds)),
            kv("lag_skipped_total_s", format!("{:.4}", s.skips_total.seconds)),
            kv("lag_last_skip_from", last_skip.0),
            kv("lag_last_skip_to", last_skip.1),
        ]
        .into_iter()
        .chain(crate::heap::live_bytes().map(|b| kv("heap_live_mb", format!("{:.2}", b as f64 / 1048576.0))))
        .collect(),
    };
    let mut reasons: Vec<String> = w.reasons.iter().map(|(_, r, c)| format!("{r} (x{c})")).collect();
    if s.stale {
        reasons.insert(
            0,
            match s.input_age {
                Some(a) => format!("no input for {a:.1} s: solver holds"),
                None => "no input received yet".into(),
            },
        );
    }
    let oop = s.out_of_plane;
    let input = DiagnosticStatus {
        level: if reasons.is_empty() {
            DiagnosticStatus::OK
        } else {
            DiagnosticStatus::WARN
        },
        name: "slosh_node: input".into(),
        message: if reasons.is_empty() {
            "ok".into()
        } else {
            reasons.join("; ")
        },
        hardware_id: "slosh".into(),
        values: vec![
            kv("source", s.source),
            kv("samples_accepted_total", s.accepted.to_string()),
            kv("samples_with_imu_total", s.imu_used.to_string()),
            kv("rejected", w.rejected.to_string()),
            kv("clamped", w.clamped_inputs.to_string()),
            kv("resets", w.resets.to_string()),
            kv(
                "input_age_s",
                s.input_age.map(|a| format!("{a:.3}")).unwrap_or_else(|| "inf".into()),
            ),
            kv("out_of_plane_gravity_m_s2", format!("{:.4}", oop.gravity)),
            kv("out_of_plane_acceleration_m_s2", format!("{:.4}", oop.acceleration)),
            kv("out_of_plane_omega_rad_s", format!("{:.4}", oop.omega)),
            kv("out_of_plane_alpha_rad_s2", format!("{:.4}", oop.alpha)),
            kv("input_queue_dropped_total", s.in_dropped.to_string()),
            kv("output_queue_dropped_total", s.out_dropped.to_string()),
            kv("publisher_renewals_total", super::out_pub::renewals_total().to_string()),
        ],
    };
    let mut status = vec![solver, input];
    if let Some(l) = s.linear {
        status.push(l.status());
    }
    if let Some(ts) = s.tap {
        status.push(DiagnosticStatus {
            level: if ts.warning.is_some() {
                DiagnosticStatus::WARN
            } else {
                DiagnosticStatus::OK
            },
            name: "slosh_node: recording".into(),
            message: ts.warning.unwrap_or_else(|| "recording".into()),
            hardware_id: "slosh".into(),
            values: ts.values.into_iter().map(|(k, v)| kv(&k, v)).collect(),
        });
    }
    DiagnosticArray {
        header: Header {
            stamp: s.stamp,
            frame_id: String::new(),
        },
        status,
    }
}

/// The value of `key` in the status named `status` (for tests and tools).
#[cfg(test)]
pub(crate) fn value<'a>(d: &'a DiagnosticArray, status: &str, key: &str) -> Option<&'a str> {
    d.status
        .iter()
        .find(|s| s.name == status)?
        .values
        .iter()
        .find(|kv| kv.key == key)
        .map(|kv| kv.value.as_str())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn snapshot() -> Snapshot {
        Snapshot {
            wall: 1.0,
            running: true,
            sim_now: 2.0,
            lag: 0.0,
            particles: 300,
            waiting_for: "/ns/platform/pose".into(),
            total_divergences: 0,
            total_nonfinite_outputs: 0,
            skips_total: Skips::default(),
            max_lag: 0.5,
            input_age: Some(0.01),
            stale: false,
            source: "pose_twist".into(),
            out_of_plane: OutOfPlane::default(),
            accepted: 10,
            imu_used: 0,
            in_dropped: 0,
            out_dropped: 0,
            stamp: Time { sec: 5, nanosec: 6 },
            tap: None,
            linear: None,
        }
    }

    #[test]
    fn reasons_that_differ_only_in_numbers_share_an_entry() {
        let mut w = Window::default();
        w.reason("pose at t=1.25: stamp not after the previous one");
        w.reason("pose at t=3.5: stamp not after the previous one");
        w.reason("twist at t=3.5: NaN");
        assert_eq!(w.reasons.len(), 2);
        assert_eq!(w.reasons[0].1, "pose: stamp not after the previous one");
        assert_eq!(w.reasons[0].2, 2);
        assert_eq!(w.reasons[1].1, "twist: NaN");
        for k in 0..40 {
            w.reason(&format!("reason {}", "x".repeat(k)));
        }
        assert_eq!(w.reasons.len(), 16);
    }

    #[test]
    fn the_solver_status_names_its_worst_condition() {
        let w = Window {
            sim0: 1.5,
            ..Default::default()
        };
        let d = array(&w, snapshot());
        assert_eq!(d.header.stamp, Time { sec: 5, nanosec: 6 });
        assert_eq!(d.status.len(), 2);
        assert_eq!(d.status[0].message, "running");
        assert_eq!(d.status[0].level, DiagnosticStatus::OK);
        assert_eq!(value(&d, "slosh_node: solver", "real_time_factor"), Some("0.5000"));
        assert_eq!(d.status[1].message, "ok");

        let d = array(
            &w,
            Snapshot {
                lag: 0.75,
                ..snapshot()
            },
        );
        assert_eq!(d.status[0].message, "cannot keep up: real-time factor 0.50, lag 0.75 s");
        assert_eq!(d.status[0].level, DiagnosticStatus::WARN);

        let nonfinite = Window {
            nonfinite_outputs: 2,
            ..Default::default()
        };
        let d = array(
            &nonfinite,
            Snapshot {
                total_nonfinite_outputs: 3,
                ..snapshot()
            },
        );
        assert_eq!(d.status[0].message, "2 non-finite load(s) not published");
        assert_eq!(d.status[0].level, DiagnosticStatus::WARN);
        assert_eq!(value(&d, "slosh_node: solver", "nonfinite_outputs"), Some("2"));
        assert_eq!(value(&d, "slosh_node: solver", "nonfinite_outputs_total"), Some("3"));

        let d = array(
            &w,
            Snapshot {
                running: false,
                ..snapshot()
            },
        );
        assert_eq!(d.status[0].message, "waiting for input on /ns/platform/pose");

        let d = array(
            &w,
            Snapshot {
                stale: true,
                input_age: None,
                ..snapshot()
            },
        );
        assert_eq!(d.status[1].message, "no input received yet");
        assert_eq!(value(&d, "slosh_node: input", "input_age_s"), Some("inf"));
    }
    #[test]
    fn the_linear_status_names_each_interface_and_warns_on_non_finite_outputs() {
        let lin = LinearReport {
            enabled: true,
            probe: Some("left".into()),
            interfaces: vec!["free_surface".into(), "a/b".into()],
            rms: vec![0.0012, f64::NAN, 1.5, 2.25, 0.125],
            compared: 40,
            window_s: 10.0,
            published_total: 7,
            ..Default::default()
        };
        let d = array(
            &Window::default(),
            Snapshot {
                linear: Some(lin.clone()),
                ..snapshot()
            },
        );
        let st = "slosh_node: linear";
        assert_eq!(d.status[2].name, st);
        assert_eq!(d.status[2].level, DiagnosticStatus::OK);
        assert_eq!(value(&d, st, "linear rms diff free_surface [mm]"), Some("1.200"));
        assert_eq!(value(&d, st, "linear rms diff a/b [mm]"), Some("NaN"));
        assert_eq!(value(&d, st, "linear rms diff fx [N]"), Some("1.5000"));
        assert_eq!(value(&d, st, "linear rms diff fz [N]"), Some("2.2500"));
        assert_eq!(value(&d, st, "linear rms diff my [N·m]"), Some("0.1250"));
        assert_eq!(value(&d, st, "linear_rms_compared_outputs"), Some("40"));
        assert_eq!(value(&d, st, "linear_published_total"), Some("7"));
        let d = array(
            &Window::default(),
            Snapshot {
                linear: Some(LinearReport {
                    nonfinite: 2,
                    nonfinite_total: 3,
                    ..lin.clone()
                }),
                ..snapshot()
            },
        );
        assert_eq!(d.status[2].level, DiagnosticStatus::WARN);
        assert_eq!(d.status[2].message, "2 non-finite linear output(s) not published");
        assert_eq!(value(&d, st, "linear_nonfinite_outputs_total"), Some("3"));
        let d = array(
            &Window::default(),
            Snapshot {
                linear: Some(LinearReport { enabled: false, ..lin }),
                ..snapshot()
            },
        );
        assert_eq!(d.status[2].message, "off (linear.enabled false)");
    }
}
