//! `linear:` section: the forced, damped modal model beside the MPS (SPEC §6,
//! `crate::modes::forced`): `slosh modes --state-space` exports it and the node publishes it
//! on `linear/...`.

use super::error::{err, in_range, ConfigError};
use serde::{Deserialize, Serialize};

/// The linear modal model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinearConfig {
    /// The node runs the modal model and publishes `linear/interface_heights` and
    /// `linear/loads`. Default true.
    pub enabled: bool,
    /// Horizontal modes per branch, K: n = 1, 3, …, 2K−1 (the even n are not driven by sway or
    /// roll), so N·K oscillators for N layers. Default 4. Range [1, 200].
    pub modes: usize,
    /// Damping ratios, dimensionless, each in [0, 1). Default [] = the laminar boundary-layer
    /// estimate of each mode (walls, bottom and interfaces; `modes::damping`, 2e-4 to 3e-3 for
    /// the Molin tank). One value: every mode. N values: one per branch, lowest frequency
    /// first. N·K values: one per mode, branch by branch, n ascending.
    pub damping: Vec<f64>,
}
impl Default for LinearConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            modes: 4,
            damping: vec![],
        }
    }
}

impl LinearConfig {
    /// Checks the ranges and that `damping` has 0, 1, N or N·K entries (N = `layers`).
    pub fn validate(&self, layers: usize) -> Result<(), ConfigError> {
        in_range("linear.modes", self.modes as f64, 1.0, 200.0, false, "modes per branch")?;
        let n = self.damping.len();
        if ![0, 1, layers, layers * self.modes].contains(&n) {
            return Err(err(
                "linear.damping",
                format!("{n} entries"),
                format!(
                    "0 (laminar), 1 (every mode), {layers} (one per branch) or {} (one per mode) entries",
                    layers * self.modes
                ),
            ));
        }
        for (i, z) in self.damping.iter().enumerate() {
            if !(z.is_finite() && (0.0..1.0).contains(z)) {
                return Err(err(&format!("linear.damping[{i}]"), z, "a damping ratio in [0, 1)"));
            }
        }
        Ok(())
    }
}
