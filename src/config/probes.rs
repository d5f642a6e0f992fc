//! `probes:` section: the wave probes (SPEC §5).

use super::error::{err, in_range, ConfigError};
use super::tank::TankConfig;
use serde::{Deserialize, Serialize};

/// Wave probes (SPEC §5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProbesConfig {
    /// Probe names. Default [left].
    pub names: Vec<String>,
    /// m, probe positions along the tank, each within [0, tank.length]. Default [0.02]
    /// (near the left wall, as in the paper).
    pub x: Vec<f64>,
}
impl Default for ProbesConfig {
    fn default() -> Self {
        Self {
            names: vec!["left".into()],
            x: vec![0.02],
        }
    }
}

impl ProbesConfig {
    /// One position per name, each inside `tank`.
    pub fn validate(&self, tank: &TankConfig) -> Result<(), ConfigError> {
        if self.names.len() != self.x.len() {
            return Err(err(
                "probes.x",
                format!("{} entries", self.x.len()),
                format!("{} entries, one per name in probes.names", self.names.len()),
            ));
        }
        for (k, x) in self.x.iter().enumerate() {
            in_range(
                &format!("probes.x[{k}]"),
                *x,
                0.0,
                tank.length,
                false,
                "m (inside the tank)",
            )?;
        }
        Ok(())
    }
}
