//! `run:` section: offline run control.

use super::error::{in_range, ConfigError};
use serde::{Deserialize, Serialize};

/// Offline run control.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// s, simulated duration. Default 10. Range (0, 1e6].
    pub duration: f64,
    /// Hz, rate of probe and load output. Default 50. Range (0, 10000].
    pub output_rate: f64,
}
impl Default for RunConfig {
    fn default() -> Self {
        Self {
            duration: 10.0,
            output_rate: 50.0,
        }
    }
}

impl RunConfig {
    /// Checks every range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range("run.duration", self.duration, 0.0, 1e6, true, "s")?;
        in_range("run.output_rate", self.output_rate, 0.0, 1e4, true, "Hz")
    }
}
