//! The node's `/diagnostics`: what the solver thread counts between two diagnostics messages
//! ([`Window`]) and the message built from it and a [`Snapshot`] of the loop's state. Built
//! from plain values, so its texts and keys are testable without a solver or DDS.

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
        if let Some(e) = self.reasons.iter_mut().find(|(k, _, _)| *k == shape) {
            e.2 += 1;
        } else if self.reasons.len() < 16 {
            self.reasons.push((shape, text, 1));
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
}

/// Lag beyond which the solver status says it cannot keep up, s.
const BEHIND_S: f64 = 0.5;

/// The `/diagnostics` message: `slosh_node: solver`, `slosh_node: input`, and
/// `slosh_node: recording` when the tap reports.
pub(crate) fn array(w: &Window, s: Snapshot) -> DiagnosticArray {
    let sim_adv = if w.resets > 0 { f64::NAN } else { s.sim_now - w.sim0 };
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
    } else if behind {
        format!("cannot keep up: real-time factor {rtf:.2}, lag {lag:.2} s")
    } else {
        "running".to_string()
    };
    let solver_level = if !s.running || w.divergences > 0 || w.nonfinite_outputs > 0 || behind {
        DiagnosticStatus::WARN
    } else {
        DiagnosticStatus::OK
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
        ],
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
        ],
    };
    let mut status = vec![solver, input];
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
}
