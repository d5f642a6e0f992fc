//! `initial:` section: the initial state.

use super::error::{err, in_range, ConfigError};
use serde::{Deserialize, Serialize};

/// Initial state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialConfig {
    /// Horizontal mode number n of a linear mode shape (SPEC §6) to displace the interfaces
    /// in; 0 = at rest. Default 0. Range [0, 20].
    pub mode: usize,
    /// Branch of that mode: "free_surface", "in_phase", "anti_phase", "internal",
    /// "internal_<j>" or an index. Default "in_phase".
    pub branch: String,
    /// m, largest interface displacement of the mode shape. Default 0. Range [0, 1].
    pub amplitude: f64,
    /// Interfaces start normal to the initial body force (equilibrium of a tilted or
    /// accelerating tank) rather than level. Default true.
    pub equilibrium: bool,
}
impl Default for InitialConfig {
    fn default() -> Self {
        Self {
            mode: 0,
            branch: "in_phase".into(),
            amplitude: 0.0,
            equilibrium: true,
        }
    }
}

impl InitialConfig {
    /// Checks every range (the branch is checked against the modes when the case is built).
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.mode > 20 {
            return Err(err("initial.mode", self.mode, "an integer in [0, 20] (0 = at rest)"));
        }
        in_range("initial.amplitude", self.amplitude, 0.0, 1.0, false, "m")
    }
}
