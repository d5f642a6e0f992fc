//! The catch-up rule that bounds the node's lag (README "Time", issue 15 item 4): when the
//! solver is more than `output.max_lag` seconds behind the newest accepted input, it skips
//! ahead to that input. The liquid state is kept and only its time line moves forward, so the
//! sloshing goes on under the kinematics of the newest input; the skipped interval is recorded
//! ([`Skips`]) and reported in `/diagnostics`. `output.max_lag: 0` never skips.
//!
//! Why a skip rule and not a resolution picked at start-up (`run.dx: auto`): the real-time
//! factor of a case depends on the motion (the PPE's iterations grow with the sloshing), on the
//! other work of the machine and on the parameters, all of which change after start-up; a
//! start-up measurement would bound nothing later. The skip bounds the lag whatever happens,
//! and a case that keeps up never skips.

use crate::msgs::Time;

/// s, the smallest `output.max_lag` other than 0. Below it a skip would follow nearly every
/// input sample (poses every 10 ms put the newest input up to 10 ms ahead of a solver that
/// keeps up), so the solver would hardly step.
pub(crate) const MIN_MAX_LAG_S: f64 = 0.05;

/// The range check of `output.max_lag` beyond [0, 3600]: 0 or at least [`MIN_MAX_LAG_S`].
pub(crate) fn validate(max_lag: f64) -> Result<(), String> {
    if max_lag > 0.0 && max_lag < MIN_MAX_LAG_S {
        return Err(format!(
            "parameter `output.max_lag` = {max_lag}: expected 0 (never skip) or a number in [{MIN_MAX_LAG_S}, 3600]"
        ));
    }
    Ok(())
}

/// Where the solver at solver time `t` skips to when the newest input is at solver time
/// `target`, more than `max_lag` > 0 ahead: the last time at or before the input that is a
/// whole number of steps `step` (the solver's next time step) after `t`, so the lag after a
/// skip is less than one step.
///
/// Why whole steps: skipping to the input's stamp itself left the next output time a fraction
/// of a step away, and that short step's pressure (the PPE's source scales with 1/Δt²) put
/// spikes of 10–14 % of the weight into F_z of the loads after a skip (Molin roll, dx 0.02,
/// 2026-12-18; below 0.2 % without skips). On whole steps the solver stays on the lattice of
/// its steps, which the output grid is on.
pub(crate) fn skip_to(max_lag: f64, t: f64, target: f64, step: f64) -> Option<f64> {
    if !(max_lag > 0.0 && target - t > max_lag && step > 0.0) {
        return None;
    }
    // the slack: a lag of exactly n steps is n steps, not n − 1 by rounding
    let n = ((target - t) / step + 1e-9).floor();
    (n >= 1.0).then(|| (t + n * step).min(target))
}

/// Skips over one diagnostics period, or over the whole run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Skips {
    pub count: u64,
    /// s of input time skipped
    pub seconds: f64,
    /// the last skipped interval [from, to] as output stamps
    pub last: Option<(Time, Time)>,
}

impl Skips {
    /// One skip from stamp `from` to stamp `to` (`seconds` = to − from).
    pub(crate) fn add(&mut self, from: Time, to: Time, seconds: f64) {
        self.count += 1;
        self.seconds += seconds;
        self.last = Some((from, to));
    }
}

/// A stamp as seconds with all nine decimals (what a user matches with message stamps).
pub(crate) fn stamp_text(t: Time) -> String {
    let ns = t.to_nanos();
    let sign = if ns < 0 { "-" } else { "" };
    let a = ns.unsigned_abs();
    format!("{sign}{}.{:09}", a / 1_000_000_000, a % 1_000_000_000)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rule_and_its_range() {
        assert_eq!(skip_to(0.5, 1.0, 1.5, 0.002), None, "exactly max_lag behind: no skip");
        // whole steps: 0.6 s is 300 steps (not 299 by rounding); 0.6013 s is 300 and a part
        for (target, want) in [(1.6, 1.6), (1.6013, 1.6)] {
            let to = skip_to(0.5, 1.0, target, 0.002).unwrap();
            assert!((to - want).abs() < 1e-12 && to <= target, "{to}");
        }
        assert_eq!(skip_to(0.0, 1.0, 100.0, 0.002), None, "0: never");
        assert_eq!(skip_to(0.5, 1.0, 1.6, 1.0), None, "less than one step behind");
        assert!(validate(0.0).is_ok() && validate(0.05).is_ok() && validate(2.0).is_ok());
        let e = validate(0.01).unwrap_err();
        assert!(e.contains("output.max_lag") && e.contains("[0.05, 3600]"), "{e}");
        let mut s = Skips::default();
        s.add(Time { sec: 1, nanosec: 5 }, Time { sec: 2, nanosec: 0 }, 1.0);
        s.add(
            Time { sec: 3, nanosec: 0 },
            Time {
                sec: 3,
                nanosec: 500_000_000,
            },
            0.5,
        );
        assert_eq!((s.count, s.seconds), (2, 1.5));
        assert_eq!(
            s.last.map(|(a, b)| (stamp_text(a), stamp_text(b))).unwrap(),
            ("3.000000000".into(), "3.500000000".into())
        );
        assert_eq!(stamp_text(Time { sec: 1, nanosec: 5 }), "1.000000005");
        assert_eq!(stamp_text(Time::from_nanos(-500_000_000)), "-0.500000000");
    }
}
